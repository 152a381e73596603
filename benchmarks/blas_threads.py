"""What one BLAS thread costs: a closed loop and an identification on one thread against
the BLAS libraries' own default (a thread per core), in one run.

    python benchmarks/blas_threads.py [--repeats 3] [--minutes 67]

The package runs its charges, identifications and sweep cases on one BLAS thread
(``AGECHARGE_BLAS_THREADS``, default 1) so that their results do not depend on the core
count, the load or ``--jobs``; ``AGECHARGE_BLAS_THREADS=0`` leaves BLAS as it is. Printed:
the median wall time of each setting, their ratio, and whether the two results agree
to the last digit (they need not: that is why the default is one thread).
"""

import argparse
import os
import statistics
import time

from threadpoolctl import threadpool_info

from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.strategies import charge
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.surrogate.identification import identify


def timed(job, threads: str, repeats: int):
    os.environ["AGECHARGE_BLAS_THREADS"] = threads
    times, out = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        out = job()
        times.append(time.perf_counter() - start)
    return statistics.median(times), out


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--minutes", type=float, default=67.0)
    args = parser.parse_args()
    cores = {info["num_threads"] for info in threadpool_info() if info["user_api"] == "blas"}
    print(f"{os.cpu_count()} cores; BLAS default threads {sorted(cores)}")
    plant = DFN()
    identify(plant, kind="scheduled")  # cached once, outside the timings
    problem = ChargingProblem.from_minutes(args.minutes)
    jobs = {
        f"closed loop, {args.minutes:g} min": lambda: (
            charge("closed-loop", plant, problem).q_loss_Ah
        ),
        "identify the paper ARX (no cache)": lambda: float(
            identify(plant, kind="paper", cache=False).residual_std.sum()
        ),
    }
    print(f"{'job':38s} {'1 thread [s]':>13s} {'default [s]':>12s} {'ratio':>6s}  same result")
    for name, job in jobs.items():
        one, a = timed(job, "1", args.repeats)
        default, b = timed(job, "0", args.repeats)
        print(f"{name:38s} {one:13.2f} {default:12.2f} {one / default:6.2f}  {a == b}")
