"""How much two sweep tables differ: the accuracy check of a change that should keep the numbers.

    git show 887833c:figures/pareto.csv > /tmp/old.csv
    python benchmarks/compare_pareto.py /tmp/old.csv figures/pareto.csv

Rows are matched on the case (strategy, scenario, t_f, gamma, observer, and the
surrogate where both tables have that column, as the sweep's since 0.7.0 and
``charges-67min.csv`` do). Works on ``pareto.csv`` and ``charges-67min.csv``. Printed: the
largest relative change of the DFN loss and the final SOC per strategy and observer,
the largest absolute change of the charge time and of each bound violation, and the
rows whose status text changed. Wall times are ignored.
"""

from __future__ import annotations

import argparse

import pandas as pd

KEYS = ["strategy", "scenario", "t_final_min", "gamma", "observer"]


def _keys(old: pd.DataFrame, new: pd.DataFrame) -> list:
    return KEYS + (["surrogate"] if "surrogate" in old and "surrogate" in new else [])


def compare(old: pd.DataFrame, new: pd.DataFrame) -> pd.DataFrame:
    """The matched rows, with the relative and absolute changes as columns."""
    both = old.merge(new, on=_keys(old, new), suffixes=("_old", "_new"), validate="one_to_one")
    if len(both) != len(old) or len(both) != len(new):
        raise ValueError(
            f"the tables hold different cases: {len(old)} and {len(new)} rows, {len(both)} shared"
        )
    for name in ("q_loss_Ah", "final_soc"):
        both[f"{name}_rel"] = (both[f"{name}_new"] / both[f"{name}_old"] - 1.0).abs()
    for name in ("charge_time_min", "max_violation_voltage", "max_violation_eta2"):
        both[f"{name}_abs"] = (both[f"{name}_new"] - both[f"{name}_old"]).abs()
    return both


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old")
    parser.add_argument("new")
    args = parser.parse_args()
    old, new = pd.read_csv(args.old), pd.read_csv(args.new)
    both = compare(old, new)
    changes = ["q_loss_Ah_rel", "final_soc_rel", "charge_time_min_abs"]
    changes += ["max_violation_voltage_abs", "max_violation_eta2_abs"]
    print(f"{len(both)} cases; largest change per strategy (loss, SOC relative; others absolute)")
    group = ["strategy", "observer"] + (["surrogate"] if "surrogate" in both else [])
    by = both.groupby(group, dropna=False)[changes].max()
    print(by.to_string(float_format=lambda v: f"{v:.2e}"))
    moved = both[both["status_old"] != both["status_new"]]
    print(f"{len(moved)} status texts changed")
    for _, row in moved.iterrows():
        print(f"  {row['strategy']} {row['t_final_min']:g} min: {row['status_old']!r}")
        print(f"  {'':{len(row['strategy'])}} -> {row['status_new']!r}")


if __name__ == "__main__":
    main()
