"""Lecture 06's exercises: the Pareto fronts."""

from __future__ import annotations

import numpy as np

from agecharge_edu.course.exercise_sets.base import Exercise


def _pareto():
    """The committed sweep's uncapped rows, every status (``"ok"``, ``"short: ..."``,
    ``"over: ..."``, ``"infeasible: ..."``): each exercise filters what it needs."""
    import pandas as pd

    from agecharge_edu.config import figures_dir

    table = pd.read_csv(figures_dir() / "pareto.csv")
    return table[table["scenario"] == "i_min=0"]


def _ref_06_1():
    # the charge as made: a charge that missed SOC 0.9 still has a loss (only an
    # infeasible row has none)
    t = _pareto()
    row = t[(t["strategy"] == "offline-dfn") & (t["t_final_min"] == 100.0)]
    row = row[~row["status"].astype(str).str.startswith("infeasible")]
    if row.empty:
        raise RuntimeError("pareto.csv has no offline-DFN charge at t_f = 100 min (no cap)")
    return 1e3 * float(row["q_loss_Ah"].iloc[0])


def _ref_06_2():
    # losses compare only between charges that delivered the same SOC: delivered
    # charges only (status "ok"), at the charge times where both strategies delivered
    t = _pareto()
    ok = t[(t["status"] == "ok") & t["gamma"].isna()]
    pivot = ok.pivot_table(index="t_final_min", columns="strategy", values="q_loss_Ah")
    long = pivot.loc[pivot.index >= 100, ["cccv", "offline-dfn"]].dropna()
    if long.empty:
        raise RuntimeError("pareto.csv has no t_f >= 100 min where CC-CV and the DFN delivered")
    return float(np.median(100.0 * (long["cccv"] - long["offline-dfn"]) / long["cccv"]))


#: The lecture's exercises, in order.
EXERCISES = [
    Exercise(
        "06.1",
        "From the committed figures/pareto.csv: what is the offline DFN's capacity loss "
        "[mAh] at t_f = 100 min without the current cap? (Its status column says whether "
        "the charge delivered SOC 0.9; the loss is that of the charge as made.)",
        "mAh",
        _ref_06_1,
        rel=1e-3,
        hint="filter strategy, scenario 'i_min=0' and t_final_min",
    ),
    Exercise(
        "06.2",
        "For t_f >= 100 min (no cap), by what median percentage does the offline DFN "
        "lose less than CC-CV? Use delivered charges only (status 'ok'): the charge "
        "times at which both delivered SOC 0.9.",
        "%",
        _ref_06_2,
        abs=0.05,
        hint="keep rows with status == 'ok'; 100 (Q_cccv - Q_dfn) / Q_cccv at each t_f where "
        "both are present, then the median",
    ),
]
