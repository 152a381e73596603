"""Wall time of identifying each surrogate, without cache.

    python benchmarks/identify.py [--repeats 3] [--kind scheduled paper]

Prints, per kind, the median over repeats of the whole identification (the plant runs
of the excitation, h(s), the least squares and the loss models' fits) and of the fits
alone (the plant data collected once per repeat and handed to ``identify``).
"""

import argparse
import statistics
import time

from agecharge_edu.plant.dfn import DFN
from agecharge_edu.surrogate.identification import collect_data, identify

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--kind", nargs="+", default=["scheduled", "paper"])
    args = parser.parse_args()
    plant = DFN()
    for kind in args.kind:
        total, fit = [], []
        for _ in range(args.repeats):
            start = time.perf_counter()
            data = collect_data(plant, kind=kind)
            mid = time.perf_counter()
            identify(plant, data=data, kind=kind)
            end = time.perf_counter()
            total.append(end - start)
            fit.append(end - mid)
        steps = sum(c.size for c in data.currents)
        print(f"identification of the {kind} surrogate, median of {args.repeats}:")
        print(f"  total           {statistics.median(total):6.2f} s  ({steps} plant steps)")
        print(f"  fits            {statistics.median(fit):6.3f} s")
