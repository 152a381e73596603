"""Seconds per one-second plant step: the DFN's numpy and compiled kernels against PyBaMM.

All run the same 60-minute CC charge (0.7 x window capacity, SOC 0.2 -> 0.9) one
1-s step at a time: ours with ``DFN.step`` (``kernel="numpy"``, the reference;
``kernel="numba"`` stepwise, its chord iteration compiled and driven from Python,
``fused.compiled_steps = False``; and the default, each step one compiled call), and
``DFN.simulate`` (the default's steps in one loop); PyBaMM with ``Simulation.step``
(IDAKLU, ``save=False``), at PyBaMM's default mesh and at our reduced default. A
last row, at the reduced mesh, steps a closed loop's way: 4,020 steps, a new
current every second (3.5 + 1.5 sin(t / 50 s) A), so that most steps factor a new
Jacobian. Each figure is the median of ``--repeats`` runs, measured side by side in
one process whose numba cache is warm (compiled outside the clock); ours run on the
package's BLAS threads (``AGECHARGE_BLAS_THREADS``, one by default), as a charge does.

With ``--thermal``, a second table: the same steps on the thermal plant
(``DFN(thermal=LumpedThermal())``, each step also makes the parameters of its
temperature, the particles' matrices, the heat and the temperature's step), with and
without the heat of mixing, against the isothermal compiled step measured beside them
(the ratio is the thermal state's cost), and PyBaMM's lumped thermal DFN.

With ``--first``, also the first charge in a fresh process: ``import agecharge_edu``,
the plant and its 60-min charge, from an empty numba cache (it compiles) and from
the warm one (it loads), ``--repeats`` fresh processes each, medians.

    python benchmarks/plant_step.py [--repeats 5] [--steps 3600] [--thermal] [--first]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

from agecharge_edu.config import deterministic
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.mesh import DEFAULT_MESH, PYBAMM_MESH
from agecharge_edu.plant.thermal import LumpedThermal

KERNELS = ("numpy", "numba")  # (benchmarks/speed.py's: ours with each kernel's default)
#: Ours, in the table: (label, kernel, compiled steps, through simulate).
VARIANTS = (
    ("numpy", "numpy", False, False),
    ("stepwise", "numba", False, False),
    ("numba", "numba", True, False),
    ("simulate", "numba", True, True),
)


def ours(mesh, steps, current, kernel="numpy"):
    """Seconds for ``steps`` one-second steps of our plant at ``current`` [A]."""
    return variant(mesh, np.full(steps, float(current)), kernel)


@deterministic  # on the package's BLAS threads (one by default), as a charge runs
def variant(mesh, currents, kernel="numpy", compiled_steps=True, simulate=False, thermal=None):
    """Seconds for one-second steps of our plant at ``currents`` [A], one a step."""
    plant = DFN(mesh=mesh, kernel=kernel, thermal=thermal)
    if kernel == "numba":
        plant.fused.compiled_steps = compiled_steps
    plant.simulate(currents[:3], soc0=0.2)  # compiled (or loaded) outside the clock
    start = time.perf_counter()
    if simulate:
        plant.simulate(currents, soc0=0.2)
    else:
        state = plant.initial_state(0.2)
        for value in currents.tolist():
            state, _ = plant.step(state, value)
    return time.perf_counter() - start


def theirs(mesh, steps, current, thermal=None):
    """Seconds for ``steps`` one-second steps of PyBaMM's DFN at ``current`` [A]."""
    from agecharge_edu.references.pybamm import build_pybamm_simulation

    sim = build_pybamm_simulation(mesh=mesh, thermal=thermal)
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


def thermal_table(args, current):
    """The thermal plant's step beside the isothermal one (compiled), and PyBaMM's lumped DFN."""
    cases = (
        ("numba", None),
        ("thermal", LumpedThermal()),
        ("no mixing", LumpedThermal(heat_of_mixing=False)),
    )
    print(f"the thermal state: {args.steps} one-second steps, median of {args.repeats} runs [ms]")
    print(
        f"{'mesh':<31}" + "".join(f"{name:>10}" for name, _ in cases)
        + f"{'th/numba':>9}{'nomix/numba':>12}{'PyBaMM th':>10}{'th/PyB':>8}"
    )  # fmt: skip
    for label, mesh, currents in (
        ("PyBaMM default 20/20/20, r 20", PYBAMM_MESH, np.full(args.steps, current)),
        ("reduced default 10/5/10, r 10", DEFAULT_MESH, np.full(args.steps, current)),
    ):
        runs = {name: [] for name, _ in cases}
        runs["pybamm"] = []
        for _ in range(args.repeats):  # interleaved, so that the load falls on all alike
            for name, thermal in cases:
                runs[name].append(variant(mesh, currents, "numba", thermal=thermal))
            runs["pybamm"].append(theirs(mesh, args.steps, current, LumpedThermal()))
        ms = {k: 1e3 * statistics.median(v) / len(currents) for k, v in runs.items()}
        print(
            f"{label:<31}" + "".join(f"{ms[name]:>10.4f}" for name, _ in cases)
            + f"{ms['thermal'] / ms['numba']:>9.3f}{ms['no mixing'] / ms['numba']:>12.3f}"
            + f"{ms['pybamm']:>10.4f}{ms['thermal'] / ms['pybamm']:>8.3f}"
        )  # fmt: skip


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--steps", type=int, default=3600)
    parser.add_argument("--first", action="store_true", help="also a fresh process's first charge")
    parser.add_argument("--thermal", action="store_true", help="also the thermal plant's step")
    args = parser.parse_args()
    current = 0.7 * DFN().capacity_Ah
    print(f"{args.steps} one-second steps at {current:.3f} A, median of {args.repeats} runs [ms]")
    names = [label for label, *_ in VARIANTS]
    print(
        f"{'mesh':<31}" + "".join(f"{name:>10}" for name in names) + f"{'PyBaMM':>9}"
        f"{'numba/PyB':>10}{'numba/stepwise':>15}"
    )
    varying = 3.5 + 1.5 * np.sin(np.arange(4020) / 50.0)
    for label, mesh, currents in (
        ("PyBaMM default 20/20/20, r 20", PYBAMM_MESH, np.full(args.steps, current)),
        ("reduced default 10/5/10, r 10", DEFAULT_MESH, np.full(args.steps, current)),
        ("  the same, new current each s", DEFAULT_MESH, varying),
    ):
        runs = {name: [] for name in (*names, "pybamm")}
        for _ in range(args.repeats):  # interleaved, so that the load falls on all alike
            for name, kernel, compiled_steps, simulate in VARIANTS:
                runs[name].append(variant(mesh, currents, kernel, compiled_steps, simulate))
            runs["pybamm"].append(theirs(mesh, args.steps, current))
        ms = {k: 1e3 * statistics.median(v) / len(currents) for k, v in runs.items()}
        ms["pybamm"] = 1e3 * statistics.median(runs["pybamm"]) / args.steps
        print(
            f"{label:<31}" + "".join(f"{ms[name]:>10.4f}" for name in names)
            + f"{ms['pybamm']:>9.4f}{ms['numba'] / ms['pybamm']:>10.3f}"
            + f"{ms['numba'] / ms['stepwise']:>15.3f}"
        )  # fmt: skip
    if args.thermal:
        thermal_table(args, current)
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
