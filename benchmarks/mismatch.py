"""Feedback under mismatch: the closed loop against an oracle and the offline plan.

Every case of lecture 08 (``agecharge_edu.studies.robustness.ORACLE_CASES``: the cell
at 10 and 35 °C; aged by 0.25 Ah of lithium, on its first charge and after one
learning charge; a current sensor reading +-50 mA off; 5 mV of voltage noise; a wrong
initial SOC) and the cases the defaults were tuned on (``TUNING_CASES``: 20 °C and
+30 mA), at 60 and 90 min, charged by the closed loop (every option default), an
oracle (the closed loop on the test cell's own surrogate, told the true current) and
the offline plan (``robustness``'s module docstring).

Judged on the DFN: final SOC (goal: within 2e-3 of 0.9), the worst voltage over 4.2 V
(goal <= 5 mV), the worst plating (``eta2`` below ``-U2``; goal <= 2 mV), the loss
against the oracle's (goal <= +3 %) and no worse than the offline plan. Each charge is
stored in ``benchmarks/out/mismatch/`` as it ends, so an interrupted run resumes
(delete the folder after changing the code).

    python benchmarks/mismatch.py [--jobs N] [--times 60 90] [--cases ...] [--who ...]
    python benchmarks/mismatch.py --rows figures/oracle.csv --markdown

``--rows`` reads the rows of a run (``agecharge-edu reproduce`` writes the whole study to
``figures/oracle.csv``) instead of charging; ``--markdown`` prints the table of
``docs/results.md``.
"""

from __future__ import annotations

import argparse
import json
import os
from concurrent.futures import ProcessPoolExecutor

import pandas as pd

from agecharge_edu.studies.robustness import (
    ORACLE_CASES,
    ORACLE_CHARGERS,
    TUNING_CASES,
    charge_case,
    oracle_table,
)

OUT = os.path.join(os.path.dirname(__file__), "out", "mismatch")
ALL_CASES = {**ORACLE_CASES, **TUNING_CASES}


def _path(case, who, t):
    seen = ALL_CASES[case].seen_by(who)  # cases that differ in what it does not read: one
    key = json.dumps({"who": who, **vars(seen), "t": t}, sort_keys=True)
    safe = "".join(c if c.isalnum() else "_" for c in key)
    return os.path.join(OUT, f"{safe}.json")


def _task(args):
    case, who, t = args
    path = _path(case, who, t)
    if os.path.exists(path):
        with open(path) as fh:
            return {**json.load(fh), "case": case}
    row = charge_case(case, ALL_CASES[case].seen_by(who), who, t)
    tmp = path + ".tmp"
    with open(tmp, "w") as fh:
        json.dump(row, fh)
    os.replace(tmp, path)
    return row


def _identify_first(cases, who):
    """Every model once, before the parallel charges (no two processes identify one)."""
    from agecharge_edu.surrogate.identification import identify
    from agecharge_edu.surrogate.thermal import thermal_surrogate

    for case in cases:
        m = ALL_CASES[case]
        if "oracle" in who:
            identify(m.plant())
        temperature_K = m.plant().cell.temperature_K
        if "closed loop" in who and temperature_K != 298.15:
            thermal_surrogate().at(temperature_K)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--times", type=float, nargs="+", default=[60.0, 90.0])
    ap.add_argument("--cases", nargs="+", default=list(ALL_CASES))
    ap.add_argument("--who", nargs="+", default=list(ORACLE_CHARGERS))
    ap.add_argument("--rows", default=None, metavar="CSV", help="read the rows, do not charge")
    ap.add_argument("--markdown", action="store_true", help="the table of docs/results.md")
    args = ap.parse_args()
    rows = pd.read_csv(args.rows) if args.rows else _charge_all(args)
    if args.markdown:
        print(_markdown(oracle_table(rows)))
        return
    pd.set_option("display.width", 250)
    pd.set_option("display.max_columns", 60)
    table = oracle_table(rows)
    goals = ["SOC ok", "over ok", "plating ok", "loss ok", "beats offline"]
    print(table.drop(columns=[c for c in table if c in goals]).to_string(index=False))
    print()
    print(table[["case", "t_f [min]", *[g for g in goals if g in table]]].to_string(index=False))
    held = table[~table["case"].str.startswith("tuned")]
    for goal in goals:
        if goal in held:
            print(f"{goal}: {int(held[goal].sum())} of {len(held)} held-out (case, t_f)")


def _charge_all(args):
    os.makedirs(OUT, exist_ok=True)
    _identify_first(args.cases, args.who)
    tasks = [(c, w, t) for t in args.times for c in args.cases for w in args.who]
    unique = {}
    for task in tasks:  # one charge per distinct charge, then every case reads it
        unique.setdefault(_path(*task), task)
    with ProcessPoolExecutor(args.jobs) as pool:
        list(pool.map(_task, unique.values()))
    return [_task(task) for task in tasks]


def _cell(r, who):
    """One charger's cell: final SOC / mV over / mV of plating / Q_l at SOC 0.9 [mAh], and
    the minutes a short charge was run on to get there."""
    q = r[f"Q_l at target [mAh], {who}"]
    ext = r[f"extension [min], {who}"]
    at = "unreached" if q != q else f"{q:.3f}" + (f" (+{ext:.2f} min)" if ext >= 0.005 else "")
    return (
        f"{r[f'SOC, {who}']:.4f} / {r[f'over [mV], {who}']:.1f} / "
        f"{r[f'plating [mV], {who}']:.1f} / {at}"
    )


def _markdown(table):
    goals = ["SOC ok", "over ok", "plating ok", "loss ok", "beats offline"]
    lines = [
        "| case | t_f | closed loop | oracle | offline | loss vs oracle at 0.9 | verdict | "
        "goals (SOC, over, plating, loss, beats offline) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for _, r in table.iterrows():
        vs = r["loss vs oracle [%]"]
        loss = "-" if vs != vs else f"{vs:+.2f} % (noise {r['noise [%]']:.2f} %)"
        verdict = str(r["vs oracle"]).split(":")[0]
        marks = " ".join("y" if r[g] else "n" for g in goals)
        lines.append(
            f"| {r['case']} | {r['t_f [min]']:.0f} | {_cell(r, 'closed loop')} | "
            f"{_cell(r, 'oracle')} | {_cell(r, 'offline')} | {loss} | {verdict} | {marks} |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    main()
