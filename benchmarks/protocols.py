"""Wall time of solving CC-CV and MSCC for a charge time (the sweep's baselines).

    python benchmarks/protocols.py [--repeats 1]

Prints, for t_f = 60, 100, 140 min, the median time of ``cccv_for_time`` and
``mscc_for_time`` and how close each lands to t_f.
"""

import argparse
import statistics
import time

from agecharge_edu import DFN
from agecharge_edu.protocols import cccv_for_time, mscc_for_time

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    plant = DFN()
    for helper in (cccv_for_time, mscc_for_time):
        for minutes in (60, 100, 140):
            times = []
            for _ in range(args.repeats):
                start = time.perf_counter()
                charge = helper(plant, minutes * 60.0)
                times.append(time.perf_counter() - start)
            print(
                f"{helper.__name__:14s} {minutes:4d} min: {statistics.median(times):5.1f} s, "
                f"charge time off by {charge.charge_time_s - 60.0 * minutes:+.2f} s"
            )
