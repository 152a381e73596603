"""Wall time of identifying the default surrogate (goal: <= 30 s), without cache.

    python benchmarks/identify.py [--repeats 3]

Prints the median over repeats of the whole identification (the plant runs of the
excitation, h(s) and the least squares) and of the least squares alone.
"""

import argparse
import statistics
import time

from agecharge_edu.dfn import DFN
from agecharge_edu.surrogate import collect_data, identify

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    plant = DFN()
    total, fit = [], []
    for _ in range(args.repeats):
        start = time.perf_counter()
        data = collect_data(plant)
        mid = time.perf_counter()
        identify(plant, data=data)
        end = time.perf_counter()
        total.append(end - start)
        fit.append(end - mid)
    steps = sum(c.size for c in data.currents)
    print(f"identification of the default surrogate, median of {args.repeats}:")
    print(f"  total           {statistics.median(total):6.2f} s  ({steps} plant steps)")
    print(f"  least squares   {statistics.median(fit):6.3f} s")
