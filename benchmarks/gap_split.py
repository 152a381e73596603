"""Where the surrogate strategies' loss above the DFN's optimum comes from (lecture 06).

    python benchmarks/gap_split.py [--t-final 60 80 100 120 140] [--cap]

For each charge time (and each surrogate, with the paper's eq. (13); the scheduled one
also with the corrected loss model): the offline plan's loss on the DFN above the DFN's
own optimum, split into what the loss model costs on the DFN's own dynamics and what the
surrogate's dynamics cost (:mod:`agecharge_edu.studies.gap`), and how much more the surrogate
prices the DFN's optimum than its own plan (``misranking``). With ``--cap`` the
1C-capped scenario.
"""

import argparse

import pandas as pd

from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.strategies import charge
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.studies.gap import gap_split, gap_table
from agecharge_edu.surrogate.identification import identify

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-final", type=float, nargs="+", default=[60, 80, 100, 120, 140])
    parser.add_argument("--cap", action="store_true", help="the 1C-capped scenario")
    args = parser.parse_args()
    plant = DFN()
    surrogates = {kind: identify(plant, kind=kind) for kind in ("paper", "scheduled")}
    splits = []
    for minutes in args.t_final:
        problem = ChargingProblem.from_minutes(
            minutes,
            i_max_c=1.0 if args.cap else None,
            nominal_capacity_Ah=plant.cell.nominal_capacity_Ah,
        )
        optimum = charge("offline-dfn", plant, problem)
        for kind, loss in (("paper", "paper"), ("scheduled", "paper"), ("scheduled", "corrected")):
            splits.append(gap_split(plant, surrogates[kind], problem, loss, optimum=optimum))
    pd.set_option("display.width", 140)
    print(gap_table(splits).round(3).to_string(index=False))
