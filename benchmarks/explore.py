"""How fast the explorer of lecture 08 answers a change of one control.

    python benchmarks/explore.py [--repeats 3] [--intervals 50]

A fixed sequence of single changes, as a student would make them, each answered by
``Explorer.update``; the first of every setting is computed, a repeated one comes from
memory. Prints the median wall time of each step over ``--repeats`` fresh explorers
(the surrogates come from the disk cache, identified beforehand), and beside it the
time to draw and encode the dashboard's figure of that step's charge: in place
(``plotting.ExplorerFigure``, the dashboard's default, one figure for the whole
sequence) and by the reference (``plotting.plot_explorer`` on one constrained-layout
figure, then ``plotting.png_bytes``), with their ratio.
"""

import argparse
import pathlib
import statistics
import tempfile
import time
from dataclasses import replace

import pandas as pd

from agecharge_edu import plotting
from agecharge_edu.config import figures_dir
from agecharge_edu.course.explorer import Explorer
from agecharge_edu.plant.dfn import DFN

STEPS = [
    ("closed loop, 67 min", dict(strategy="closed-loop", t_final_min=67.0)),
    ("t_f -> 90 min", dict(t_final_min=90.0)),
    ("gamma -> 0.995", dict(gamma=0.995)),
    ("cap 1C", dict(i_max_c=1.0)),
    ("plating bound -> -0.39 V", dict(eta2_min_V=-0.39)),
    ("offline surrogate", dict(strategy="offline-surrogate")),
    ("gamma -> 1 (ignored by it)", dict(gamma=1.0)),
    ("CC-CV", dict(strategy="cccv")),
    ("back to closed loop, gamma 0.995", dict(strategy="closed-loop", gamma=0.995)),
]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--intervals", type=int, default=50)
    args = parser.parse_args()
    plant = DFN()
    Explorer(plant).surrogate("paper (eq. 24)")  # identified (or loaded) outside the timing
    empty = tempfile.mkdtemp()
    table = pathlib.Path(figures_dir()) / "pareto.csv"
    pareto = pd.read_csv(table) if table.exists() else None  # the dashboard's front
    times = {label: [] for label, _ in STEPS}
    live, reference = ({label: [] for label, _ in STEPS} for _ in range(2))
    sources = {}
    capacity = plant.cell.nominal_capacity_Ah
    for _ in range(args.repeats):
        explorer = Explorer(plant, sweep_cache=empty)  # compute everything
        explorer.setting = replace(explorer.setting, n_intervals=args.intervals)
        figure = plotting.ExplorerFigure(capacity, pareto)
        fig, axes = plotting.explorer_figure()
        for label, change in STEPS:
            start = time.perf_counter()
            snap = explorer.update(**change)
            times[label].append(time.perf_counter() - start)
            sources[label] = snap.source
            start = time.perf_counter()
            figure.show(snap).png()
            live[label].append(time.perf_counter() - start)
            start = time.perf_counter()
            plotting.plot_explorer(snap, capacity, pareto=pareto, axes=axes)
            plotting.png_bytes(fig, 90)
            reference[label].append(time.perf_counter() - start)
    print(f"Explorer.update, {args.intervals} intervals, median of {args.repeats}:")
    print(f"  {'':34s} {'update':>8s}  {'figure: in place, reference, ratio':>36s}")
    for label, _ in STEPS:
        fast, slow = statistics.median(live[label]), statistics.median(reference[label])
        print(
            f"  {label:34s} {statistics.median(times[label]):6.2f} s  {fast:6.3f} s  "
            f"{slow:6.3f} s  {slow / fast:5.1f}x  ({sources[label]})"
        )


if __name__ == "__main__":
    main()
