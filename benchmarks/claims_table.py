"""The paper's claims on the committed sweep (figures/pareto.csv), as docs/results.md quotes them.

Prints :func:`agecharge_edu.studies.sweep.claims` (the loss at exactly the target SOC,
and the threshold SOC_TOLERANCE x (m_a + m_b) from the marginal costs of charge), the
marginal costs and thresholds by strategy, and the losses as made beside those at the
target, so that the verdicts and the numbers of docs/results.md can be copied from it.

    python benchmarks/claims_table.py
"""

from __future__ import annotations

import pandas as pd

from agecharge_edu.charging.result import SOC_TOLERANCE
from agecharge_edu.config import figures_dir
from agecharge_edu.studies.sweep import claims, label, loss_to_compare


def main():
    table = pd.read_csv(figures_dir() / "pareto.csv")
    if "q_loss_at_target_Ah" not in table:
        print("figures/pareto.csv predates q_loss_at_target_Ah: regenerate it first")
    out = claims(table)
    print("| claim | holds in | ties | median gain [%] | threshold [%] | verdict |")
    print("| --- | --- | --- | --- | --- | --- |")
    for _, r in out.iterrows():
        print(
            f"| {r['claim']} | {r['holds_in']} | {r['ties']} | {r['median_gain_pct']:.2f} | "
            f"{r['threshold_pct']:.2f} | {r['verdict']} |"
        )
    print(f"\nbasis: {out['basis'].iloc[0]}")
    ok = table[table["status"] == "ok"].assign(label=label(table), q=loss_to_compare(table))
    ok["as_made_minus_at_target_pct"] = 100 * (ok["q_loss_Ah"] / ok["q"] - 1)
    if "dq_loss_dsoc_Ah" in ok:
        ok["threshold_one_side_pct"] = 100 * SOC_TOLERANCE * ok["dq_loss_dsoc_Ah"] / ok["q"]
        cols = ["dq_loss_dsoc_Ah", "threshold_one_side_pct", "as_made_minus_at_target_pct"]
    else:
        cols = ["as_made_minus_at_target_pct"]
    print("\nper strategy (delivered charges), min / median / max:")
    print(ok.groupby(["scenario", "label"])[cols].agg(["min", "median", "max"]).to_string())


if __name__ == "__main__":
    main()
