"""Seconds per one-second plant step: the DFN's numpy and compiled kernels against PyBaMM.

All run the same 60-minute CC charge (0.7 x window capacity, SOC 0.2 -> 0.9) one
1-s step at a time: ours with ``DFN.step`` (``kernel="numpy"``, the reference and default, and
``kernel="numba"``, the compiled kernel), PyBaMM with ``Simulation.step`` (IDAKLU,
``save=False``), at PyBaMM's default mesh and at our reduced default. Each figure is
the median of ``--repeats`` runs, measured side by side in one process whose numba
cache is warm (compiled outside the clock); ours run on the package's BLAS threads
(``AGECHARGE_BLAS_THREADS``, one by default), as a charge does.

With ``--first``, also the first charge in a fresh process: ``import agecharge_edu``,
the plant and its 60-min charge, from an empty numba cache (it compiles) and from
the warm one (it loads), ``--repeats`` fresh processes each, medians.

    python benchmarks/plant_step.py [--repeats 5] [--steps 3600] [--first]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

from agecharge_edu.config import deterministic
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.mesh import DEFAULT_MESH, PYBAMM_MESH

KERNELS = ("numpy", "numba")


@deterministic  # on the package's BLAS threads (one by default), as a charge runs
def ours(mesh, steps, current, kernel="numpy"):
    """Seconds for ``steps`` one-second steps of our plant at ``current`` [A]."""
    plant = DFN(mesh=mesh, kernel=kernel)
    plant.step(plant.initial_state(0.2), current)  # compiled (or loaded) outside the clock
    state = plant.initial_state(0.2)
    start = time.perf_counter()
    for _ in range(steps):
        state, _ = plant.step(state, current)
    return time.perf_counter() - start


def theirs(mesh, steps, current):
    """Seconds for ``steps`` one-second steps of PyBaMM's DFN at ``current`` [A]."""
    from agecharge_edu.references.pybamm import build_pybamm_simulation

    sim = build_pybamm_simulation(mesh=mesh)
    inputs = {"Current function [A]": -current}
    sim.step(dt=1.0, save=False, inputs=inputs)  # build and compile outside the clock
    start = time.perf_counter()
    for _ in range(steps - 1):
        sim.step(dt=1.0, save=False, inputs=inputs)
    return (time.perf_counter() - start) * steps / (steps - 1)


_FIRST = """
import time
start = time.perf_counter()
from agecharge_edu.plant.dfn import DFN
plant = DFN(kernel={kernel!r})
state = plant.initial_state(0.2)
current = 0.7 * plant.capacity_Ah
for _ in range({steps}):
    state, _ = plant.step(state, current)
print(time.perf_counter() - start)
"""


def first_charge(steps, cache, kernel="numba"):
    """Seconds of a fresh process's import, plant and first charge, numba cache ``cache``."""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["AGECHARGE_CACHE"] = cache
    done = subprocess.run(
        [sys.executable, "-c", _FIRST.format(steps=steps, kernel=kernel)],
        env=env,
        check=True,
        capture_output=True,
        text=True,
    )
    return float(done.stdout.split()[-1])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--steps", type=int, default=3600)
    parser.add_argument("--first", action="store_true", help="also a fresh process's first charge")
    args = parser.parse_args()
    current = 0.7 * DFN().capacity_Ah
    print(f"{args.steps} one-second steps at {current:.3f} A, median of {args.repeats} runs")
    print(
        f"{'mesh':<31}{'numpy [ms]':>11}{'numba [ms]':>11}{'PyBaMM [ms]':>12}"
        f"{'numpy/PyB':>10}{'numba/PyB':>10}{'numba/numpy':>12}"
    )
    for label, mesh in (
        ("PyBaMM default 20/20/20, r 20", PYBAMM_MESH),
        ("reduced default 10/5/10, r 10", DEFAULT_MESH),
    ):
        runs = {name: [] for name in (*KERNELS, "pybamm")}
        for _ in range(args.repeats):  # interleaved, so that the load falls on all alike
            for kernel in KERNELS:
                runs[kernel].append(ours(mesh, args.steps, current, kernel))
            runs["pybamm"].append(theirs(mesh, args.steps, current))
        a, b, c = (1e3 * statistics.median(runs[k]) / args.steps for k in (*KERNELS, "pybamm"))
        print(
            f"{label:<31}{a:>11.4f}{b:>11.4f}{c:>12.4f}{a / c:>10.3f}{b / c:>10.3f}{b / a:>12.3f}"
        )
    if args.first:
        print(f"first charge in a fresh process ({args.steps} steps, import included), medians:")
        with tempfile.TemporaryDirectory() as folder:
            cold = []
            for k in range(args.repeats):
                cold.append(first_charge(args.steps, os.path.join(folder, str(k))))
            warm = [first_charge(args.steps, os.path.join(folder, "0")) for _ in cold]
            numpy = [first_charge(args.steps, folder, "numpy") for _ in cold]
        print(f"  empty numba cache (compiles): {statistics.median(cold):.2f} s")
        print(f"  warm numba cache (loads):     {statistics.median(warm):.2f} s")
        print(f"  numpy kernel (no numba):      {statistics.median(numpy):.2f} s")


if __name__ == "__main__":
    main()
