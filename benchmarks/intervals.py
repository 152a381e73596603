"""Does the offline DFN's Pareto curve rise at long charge times because n is fixed?

The paper (§4.2) says its offline-DFN front "exhibits an increasing behaviour over time"
because the number of intervals n is fixed: at longer t_f each constant-current
interval is longer. This script measures it: the offline DFN at the longest charge
time of the sweep with n = 50, 100 (the sweep's) and 200 intervals, and at the shortest
with n = 100 and 200, all judged on the DFN at 1 s (the loss at exactly SOC 0.9), and
prints the sweep's own offline-DFN curve (figures/pareto.csv) step by step.

    python benchmarks/intervals.py            # about 2-4 min on one core
    python benchmarks/intervals.py --quick    # t_f = 140 min, n = 25 and 50 only
"""

from __future__ import annotations

import argparse
import time


def run(t_final_min: float, n_intervals: int, plant=None) -> dict:
    """The offline DFN at ``t_final_min`` with ``n_intervals``: its loss at SOC 0.9 [mAh]."""
    from agecharge_edu.charging.problem import ChargingProblem
    from agecharge_edu.charging.strategies import charge
    from agecharge_edu.plant.dfn import DFN

    plant = DFN() if plant is None else plant
    problem = ChargingProblem.from_minutes(t_final_min, n_intervals=n_intervals)
    start = time.perf_counter()
    result = charge("offline-dfn", plant, problem)
    at = result.loss_at_target(plant)
    return dict(
        t_final_min=t_final_min,
        n=n_intervals,
        interval_s=problem.t_final_s / n_intervals,
        status=result.status,
        q_loss_mAh=1e3 * result.q_loss_Ah,
        q_at_target_mAh=None if at.q_loss_Ah is None else 1e3 * at.q_loss_Ah,
        wall_s=time.perf_counter() - start,
    )


def sweep_curve():
    """The committed sweep's offline-DFN loss against t_f (no cap) and its steps [mAh]."""
    import pandas as pd

    from agecharge_edu.config import figures_dir

    path = figures_dir() / "pareto.csv"
    if not path.exists():
        return None
    table = pd.read_csv(path)
    rows = table[(table["strategy"] == "offline-dfn") & (table["scenario"] == "i_min=0")]
    column = "q_loss_at_target_Ah" if "q_loss_at_target_Ah" in rows else "q_loss_Ah"
    curve = 1e3 * rows.set_index("t_final_min")[column].astype(float).sort_index()
    return pd.DataFrame({"Q_l [mAh]": curve, "step to next t_f [mAh]": curve.diff().shift(-1)})


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="two cheap runs only")
    args = parser.parse_args(argv)
    from agecharge_edu.plant.dfn import DFN

    curve = sweep_curve()
    if curve is not None:
        print("the sweep's offline DFN (figures/pareto.csv, no cap):")
        print(curve.round(5).to_string())
        rising = (curve["step to next t_f [mAh]"] > 0).sum()
        print(f"steps that rise: {rising} of {curve['step to next t_f [mAh]'].notna().sum()}\n")
    plant = DFN()
    grid = (
        [(140.0, 25), (140.0, 50)]
        if args.quick
        else [
            (140.0, 50),
            (140.0, 100),
            (140.0, 200),
            (60.0, 100),
            (60.0, 200),
        ]
    )
    rows = [run(t, n, plant) for t, n in grid]
    print(
        f"{'t_f':>5} {'n':>4} {'interval':>9} {'Q_l at 0.9':>11} {'as made':>9} {'wall':>6}  status"
    )
    for r in rows:
        print(
            f"{r['t_final_min']:5.0f} {r['n']:4d} {r['interval_s']:8.0f}s "
            f"{r['q_at_target_mAh']:11.5f} {r['q_loss_mAh']:9.5f} {r['wall_s']:5.0f}s  {r['status']}"
        )
    by = {(r["t_final_min"], r["n"]): r["q_at_target_mAh"] for r in rows}
    for t in sorted({r["t_final_min"] for r in rows}):
        ns = sorted(n for (tt, n) in by if tt == t)
        for a, b in zip(ns, ns[1:], strict=False):
            print(
                f"t_f = {t:g} min: n = {b} loses {100 * (by[(t, b)] / by[(t, a)] - 1):+.3f} % "
                f"against n = {a}"
            )
    return rows


if __name__ == "__main__":
    main()
