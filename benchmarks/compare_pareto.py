"""How much two sweep tables differ, and whether they agree within the noise between environments.

    git show 887833c:figures/pareto.csv > /tmp/old.csv
    python benchmarks/compare_pareto.py /tmp/old.csv figures/pareto.csv
    python benchmarks/compare_pareto.py --tolerance 0 figures/quick/pareto.csv new/pareto.csv

Rows are matched on the case (strategy, scenario, t_f, gamma, observer, and the
surrogate where both tables have that column, as the sweep's since 0.7.0 and
``charges-67min.csv`` do). Works on ``pareto.csv`` and ``charges-67min.csv``. Printed: the
largest relative change of the DFN loss (as made and at the target SOC) and of the final
SOC per strategy and observer, the largest absolute change of the charge time and of each
bound violation, the rows whose status text changed, and a verdict:

* ``--tolerance 0``: the tables are identical, every cell of every column as text, wall
  times aside (what two runs in one environment give: the README's promise);
* ``--tolerance T`` (default :data:`DRIFT`, the largest drift measured between
  environments): every loss and final SOC within ``T`` relative, every charge time
  within ``T`` relative, and every status of the same kind (``ok``, ``short``, ``over``,
  ``infeasible``).

The exit code is 0 when the tables agree, 1 when they do not. ``--shared`` compares
only the cases both tables hold (a quick sweep against the full one).
"""

from __future__ import annotations

import argparse
import sys

import pandas as pd

KEYS = ["strategy", "scenario", "t_final_min", "gamma", "observer"]

#: The default tolerance: the largest relative change of a loss measured between the
#: committed environment (``figures/constraints.txt``) and another on the quick sweep,
#: rounded up. The lower bounds of ``pyproject.toml`` gave identical tables; another
#: OpenBLAS kernel (``OPENBLAS_CORETYPE=Sandybridge``, as a machine without AVX2 would
#: run) moved the paper filter's loops by 3.3e-4 at most (``benchmarks/README.md``).
DRIFT = 5e-4

#: Columns that may differ between two runs of one environment (the tables since 0.11.0
#: hold none: ``reproduce`` writes them to ``timings.csv``).
TIMES = ("wall_time_s",)

RELATIVE = ("q_loss_Ah", "q_loss_at_target_Ah", "final_soc", "charge_time_min")
ABSOLUTE = ("max_violation_voltage", "max_violation_eta2")


def _keys(old: pd.DataFrame, new: pd.DataFrame) -> list:
    return KEYS + (["surrogate"] if "surrogate" in old and "surrogate" in new else [])


def compare(old: pd.DataFrame, new: pd.DataFrame, shared: bool = False) -> pd.DataFrame:
    """The matched rows, with the relative and absolute changes as columns.

    Raises ValueError if the tables hold different cases (unless ``shared``).
    """
    both = old.merge(new, on=_keys(old, new), suffixes=("_old", "_new"), validate="one_to_one")
    if both.empty:
        raise ValueError(f"the tables share no case ({len(old)} and {len(new)} rows)")
    if not shared and (len(both) != len(old) or len(both) != len(new)):
        raise ValueError(
            f"the tables hold different cases: {len(old)} and {len(new)} rows, {len(both)} "
            "shared (--shared compares those)"
        )
    for name in RELATIVE:
        if f"{name}_old" in both:
            both[f"{name}_rel"] = (both[f"{name}_new"] / both[f"{name}_old"] - 1.0).abs()
    for name in ABSOLUTE:
        both[f"{name}_abs"] = (both[f"{name}_new"] - both[f"{name}_old"]).abs()
    return both


def _kind(status) -> str:
    """``ok``, ``short``, ``over``, ``infeasible``...: a status text's first word."""
    return str(status).split(":")[0].strip()


def text_differences(old_path, new_path, shared: bool = False) -> list:
    """Every (case, column) whose text differs between two CSVs, wall times aside."""
    read = dict(dtype=str, keep_default_na=False)
    old, new = pd.read_csv(old_path, **read), pd.read_csv(new_path, **read)
    old, new = (t.drop(columns=list(TIMES), errors="ignore") for t in (old, new))
    if set(old.columns) != set(new.columns):
        return [("columns", sorted(set(old.columns) ^ set(new.columns)))]
    keys = _keys(old, new)
    both = old.merge(new, on=keys, suffixes=("_old", "_new"), validate="one_to_one")
    if not shared and (len(both) != len(old) or len(both) != len(new)):
        return [("cases", f"{len(old)} and {len(new)} rows, {len(both)} shared")]
    out = []
    for column in old.columns:
        if column in keys or column in TIMES:
            continue
        pairs = zip(both[f"{column}_old"], both[f"{column}_new"], strict=True)
        differ = [not _same(a, b) for a, b in pairs]
        out += [(tuple(both.loc[i, keys]), column) for i in both.index[differ]]
    return out


def _same(a: str, b: str) -> bool:
    """Two cells as written: the same text, or the same number written two ways (``0`` and
    ``0.0``: an integer column that holds an empty cell is written as floats)."""
    if a == b:
        return True
    try:
        return float(a) == float(b)
    except ValueError:
        return False


def verdict(both: pd.DataFrame, tolerance: float) -> list:
    """The reasons two matched tables do not agree within ``tolerance`` (empty: they do)."""
    reasons = []
    for name in RELATIVE:
        column = f"{name}_rel"
        if column in both and (worst := both[column].max(skipna=True)) > tolerance:
            reasons.append(f"{name} moved by {worst:.2e} relative > {tolerance:g}")
    kinds = both["status_old"].map(_kind) != both["status_new"].map(_kind)
    if kinds.any():
        reasons.append(f"{int(kinds.sum())} statuses changed kind (ok / short / over / infeasible)")
    return reasons


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old")
    parser.add_argument("new")
    parser.add_argument(
        "--tolerance",
        type=float,
        default=DRIFT,
        help=f"relative tolerance of the verdict (default {DRIFT:g}, the drift measured "
        "between environments; 0: identical as text, wall times aside)",
    )
    parser.add_argument("--shared", action="store_true", help="compare the shared cases only")
    args = parser.parse_args(argv)
    if not args.tolerance >= 0.0:
        parser.error(f"--tolerance must be >= 0, got {args.tolerance}")
    old, new = pd.read_csv(args.old), pd.read_csv(args.new)
    try:
        both = compare(old, new, shared=args.shared)
    except ValueError as exc:  # different or no shared cases: say so, no traceback
        parser.error(str(exc))
    changes = [f"{n}_rel" for n in RELATIVE if f"{n}_rel" in both]
    changes += [f"{n}_abs" for n in ABSOLUTE]
    print(
        f"{len(both)} cases; largest change per strategy (loss, SOC, time relative; others absolute)"
    )
    group = ["strategy", "observer"] + (["surrogate"] if "surrogate" in both else [])
    by = both.groupby(group, dropna=False)[changes].max()
    print(by.to_string(float_format=lambda v: f"{v:.2e}"))
    moved = both[both["status_old"] != both["status_new"]]
    print(f"{len(moved)} status texts changed")
    for _, row in moved.iterrows():
        print(f"  {row['strategy']} {row['t_final_min']:g} min: {row['status_old']!r}")
        print(f"  {'':{len(row['strategy'])}} -> {row['status_new']!r}")
    if args.tolerance == 0.0:
        differ = text_differences(args.old, args.new, shared=args.shared)
        for where, column in differ[:20]:
            print(f"  differs: {where} {column}")
        print(
            "identical, wall times aside" if not differ else f"NOT identical: {len(differ)} cells"
        )
        return 0 if not differ else 1
    reasons = verdict(both, args.tolerance)
    for reason in reasons:
        print(f"  {reason}")
    print(f"agree within {args.tolerance:g}" if not reasons else f"DISAGREE at {args.tolerance:g}")
    return 0 if not reasons else 1


if __name__ == "__main__":
    sys.exit(main())
