"""Wall time of identifying each surrogate without cache, serial and in parallel, beside PyBaMM.

    python benchmarks/identify.py [--repeats 3] [--jobs 2] [--kind scheduled paper]

Per kind, the median over ``--repeats`` runs of:

* the whole identification run serially (``identify(..., cache=False)``: the plant's
  experiments, h(s), the least squares and the loss models' fits);
* the same with ``jobs=--jobs`` worker processes for the plant's experiments (the
  surrogate is checked to be the same bit for bit as the serial one);
* the fits alone (the plant data collected once and handed to ``identify``).

The reference, measured in the same run as in ``benchmarks/speed.py``, is PyBaMM's
``Simulation.step`` (IDAKLU, ``save=False``) taking 1,800 one-second steps of a 1C
charge at our reduced default mesh. The goal (issue 30) is 15 s for the scheduled
surrogate from an empty cache. Nothing here is a timed test.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
import plant_step  # this folder's plant-step benchmark: PyBaMM's stepping

from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.mesh import DEFAULT_MESH
from agecharge_edu.surrogate.identification import collect_data, identify

ONE_C_STEPS = 1800  # the reference: 1,800 one-second steps of PyBaMM at 1C
GOAL_S = 15.0  # the scheduled surrogate's identification, empty cache (issue 30)


def _timed(function):
    start = time.perf_counter()
    value = function()
    return time.perf_counter() - start, value


def _same(a, b) -> bool:
    """Whether two surrogates hold the same arrays, bit for bit."""
    names = ("soc_grid", "h_grid", "A", "B", "C", "D", "residual_std")
    scalars = ("alpha1_fit", "alpha2_fit", "loss_correction", "input_scales_A")
    return all(
        np.asarray(getattr(a, n)).tobytes() == np.asarray(getattr(b, n)).tobytes() for n in names
    ) and all(getattr(a, n) == getattr(b, n) for n in scalars)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="runs per median (default 3)")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="worker processes")
    parser.add_argument("--kind", nargs="+", default=["scheduled", "paper"])
    args = parser.parse_args()
    if args.repeats < 1 or args.jobs < 1:
        parser.error("--repeats and --jobs must be >= 1")
    plant = DFN()
    one_c = plant.cell.nominal_capacity_Ah
    reference = statistics.median(
        plant_step.theirs(DEFAULT_MESH, ONE_C_STEPS, one_c) for _ in range(args.repeats)
    )
    print(f"reference: PyBaMM's {ONE_C_STEPS} one-second steps at 1C, reduced mesh, ", end="")
    print(f"median of {args.repeats}: {reference:.2f} s")
    for kind in args.kind:
        serial, parallel, fits, same = [], [], [], True
        for _ in range(args.repeats):
            seconds, one = _timed(lambda k=kind: identify(plant, kind=k, cache=False))
            serial.append(seconds)
            seconds, other = _timed(
                lambda k=kind: identify(plant, kind=k, cache=False, jobs=args.jobs)
            )
            parallel.append(seconds)
            same = same and _same(one, other)
        data = collect_data(plant, kind=kind, jobs=args.jobs)
        for _ in range(args.repeats):
            fits.append(_timed(lambda k=kind, d=data: identify(plant, data=d, kind=k))[0])
        steps = sum(c.size for c in data.currents)
        print(f"identification of the {kind} surrogate ({len(data.currents)} experiments, ", end="")
        print(f"{steps} plant steps), median of {args.repeats}:")
        rows = (("serial", serial), (f"jobs={args.jobs}", parallel), ("fits alone", fits))
        for label, times in rows:
            t = statistics.median(times)
            print(f"  {label:12s} {t:7.2f} s  ratio {t / reference:6.2f}", end="")
            if kind == "scheduled" and label != "fits alone":
                print(f"  (goal <= {GOAL_S:g} s: {'met' if t <= GOAL_S else 'not met'})", end="")
            print()
        print(f"  jobs={args.jobs} gives the serial surrogate bit for bit: {same}")


if __name__ == "__main__":
    main()
