"""Wall time of solving CC-CV and MSCC for a charge time (the sweep's baselines).

    python benchmarks/protocols.py [--repeats 1] [--minutes 60 67 100 140]

Prints, for each t_f, the median time of ``cccv_for_time`` and ``mscc_for_time``,
how close each lands to t_f, and the charges the search simulated: fine (1 s) and
coarse runs (``ProtocolCharge.fine_runs`` and ``coarse_runs``).
"""

import argparse
import statistics
import time

from agecharge_edu import DFN
from agecharge_edu.charging.protocols import cccv_for_time, mscc_for_time

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--minutes", type=float, nargs="+", default=[60.0, 67.0, 100.0, 140.0])
    args = parser.parse_args()
    plant = DFN()
    for helper in (cccv_for_time, mscc_for_time):
        for minutes in args.minutes:
            times = []
            for _ in range(args.repeats):
                start = time.perf_counter()
                charge = helper(plant, minutes * 60.0)
                times.append(time.perf_counter() - start)
            print(
                f"{helper.__name__:14s} {minutes:5.0f} min: {statistics.median(times):5.2f} s, "
                f"charge time off by {charge.charge_time_s - 60.0 * minutes:+.2f} s, "
                f"{charge.fine_runs} fine + {charge.coarse_runs} coarse runs"
            )
