"""The committed sweep table (figures/pareto.csv) carries the loss at the target SOC.

This fails until ``agecharge-edu reproduce`` has regenerated ``figures/`` with the column.
"""

import os

import numpy as np
import pandas as pd

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_the_committed_table_has_a_finite_loss_at_target_for_every_delivered_charge():
    table = pd.read_csv(os.path.join(ROOT, "figures", "pareto.csv"))
    assert "q_loss_at_target_Ah" in table, "figures/pareto.csv predates q_loss_at_target_Ah"
    assert "dq_loss_dsoc_Ah" in table
    ok = table[table["status"] == "ok"]
    assert len(ok) > 0
    for column in ("q_loss_at_target_Ah", "dq_loss_dsoc_Ah"):
        values = pd.to_numeric(ok[column], errors="coerce").to_numpy()
        bad = ok.loc[~np.isfinite(values), ["strategy", "scenario", "t_final_min"]]
        assert bad.empty, f"{column} not finite for delivered rows:\n{bad}"
    # the paper's DFN* (from its own closed loop) is in the sweep beside today's
    paper_star = table["strategy"].eq("offline-dfn-star") & table["observer"].eq("paper")
    assert paper_star.any()
