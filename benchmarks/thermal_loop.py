"""Today's charges on the thermal plant: what a loop that plans isothermally does when the cell warms.

The default closed loop reads the cell's temperature once, at the rest before the
charge, and plans the whole charge on the surrogate blended at that temperature; CC-CV
and MSCC (their currents solved for the charge time on the isothermal plant) do not
look at the temperature at all. Here each charges the thermal plant
(``DFN(thermal=LumpedThermal(ambient_K, h))``) and is judged on the thermal DFN's own
trajectory: final SOC, the loss as made where the target SOC was reached (within 2e-3),
"missed" where not, the peak
temperature, and the largest voltage and the lowest ``eta2`` (plating margin).

    python benchmarks/thermal_loop.py [--minutes 60 90] [--ambient 10 25 40] [--h 10 50]
"""

from __future__ import annotations

import argparse
import time

from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.protocols import TIME_SOLVERS
from agecharge_edu.charging.strategies import charge
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.thermal import LumpedThermal

SOC_TOLERANCE = 2e-3  # as the sweeps judge a delivered charge


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, nargs="+", default=[60.0, 90.0])
    parser.add_argument("--ambient", type=float, nargs="+", default=[10.0, 25.0, 40.0])
    parser.add_argument("--h", type=float, nargs="+", default=[10.0])
    args = parser.parse_args()
    iso = DFN()
    print(
        f"{'min':>4} {'amb C':>6} {'h':>5} {'strategy':<12} {'final SOC':>9} {'Q_l mAh':>9} "
        f"{'peak C':>7} {'V max':>7} {'eta2 min mV':>11} {'wall s':>7}"
    )
    for minutes in args.minutes:
        problem = ChargingProblem.from_minutes(minutes)
        for ambient in args.ambient:
            for h in args.h:
                plant = DFN(thermal=LumpedThermal(ambient_K=ambient + 273.15, h_W_m2K=h))
                runs = [("closed-loop", lambda p=plant, pb=problem: charge("closed-loop", p, pb))]
                for name in TIME_SOLVERS:  # currents solved on the isothermal plant
                    protocol = TIME_SOLVERS[name](iso, minutes * 60.0).protocol
                    runs.append((name, lambda p=plant, pr=protocol, s=problem.soc0: pr.run(p, s)))
                for name, run in runs:
                    start = time.perf_counter()
                    result = run()
                    wall = time.perf_counter() - start
                    traj = result.trajectory
                    final = float(traj.soc[-1])
                    reached = abs(final - problem.soc_final) <= SOC_TOLERANCE
                    loss = f"{1e3 * float(traj.q_loss[-1]):9.4f}" if reached else "   missed"
                    print(
                        f"{minutes:4.0f} {ambient:6.0f} {h:5.0f} {name:<12} {final:9.4f} {loss} "
                        f"{traj.temperature_K.max() - 273.15:7.2f} {traj.voltage.max():7.4f} "
                        f"{1e3 * traj.eta2.min():11.2f} {wall:7.1f}",
                        flush=True,
                    )


if __name__ == "__main__":
    main()
