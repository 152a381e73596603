"""Seconds per one-second plant step: agecharge-edu's DFN against PyBaMM's.

Both run the same 60-minute CC charge (0.7 x window capacity, SOC 0.2 -> 0.9) one
1-s step at a time: ours with ``DFN.step``, PyBaMM with ``Simulation.step``
(IDAKLU, ``save=False``), at PyBaMM's default mesh and at our reduced default.
Each figure is the median of ``--repeats`` runs, measured side by side.

    python benchmarks/plant_step.py [--repeats 5] [--steps 3600]
"""

from __future__ import annotations

import argparse
import statistics
import time

from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.mesh import DEFAULT_MESH, PYBAMM_MESH


def ours(mesh, steps, current):
    plant = DFN(mesh=mesh)
    state = plant.initial_state(0.2)
    start = time.perf_counter()
    for _ in range(steps):
        state, _ = plant.step(state, current)
    return time.perf_counter() - start


def theirs(mesh, steps, current):
    from agecharge_edu.references.pybamm import build_pybamm_simulation

    sim = build_pybamm_simulation(mesh=mesh)
    inputs = {"Current function [A]": -current}
    sim.step(dt=1.0, save=False, inputs=inputs)  # build and compile outside the clock
    start = time.perf_counter()
    for _ in range(steps - 1):
        sim.step(dt=1.0, save=False, inputs=inputs)
    return (time.perf_counter() - start) * steps / (steps - 1)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--steps", type=int, default=3600)
    args = parser.parse_args()
    current = 0.7 * DFN().capacity_Ah
    print(f"{args.steps} one-second steps at {current:.3f} A, median of {args.repeats} runs")
    print(
        f"{'mesh':<32}{'ours [ms/step]':>16}{'PyBaMM [ms/step]':>18}{'ratio':>8}{'ours, 60 min [s]':>18}"
    )
    for label, mesh in (
        ("PyBaMM default 20/20/20, r 20", PYBAMM_MESH),
        ("reduced default 10/5/10, r 10", DEFAULT_MESH),
    ):
        a, b = [], []
        for _ in range(args.repeats):
            a.append(ours(mesh, args.steps, current))
            b.append(theirs(mesh, args.steps, current))
        ta, tb = statistics.median(a), statistics.median(b)
        print(
            f"{label:<32}{1e3 * ta / args.steps:>16.3f}{1e3 * tb / args.steps:>18.3f}"
            f"{ta / tb:>8.2f}{ta * 3600 / args.steps:>18.2f}"
        )


if __name__ == "__main__":
    main()
