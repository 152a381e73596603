"""The explorer of lecture 07, driven headlessly (the widgets call the same update)."""

import json
import os

import numpy as np
import pandas as pd
import pytest

from agecharge_edu.explore import ORDER_CHOICES, Explorer, Setting
from agecharge_edu.sweep import Case


@pytest.fixture()
def explorer(plant, surrogate, tmp_path):
    return Explorer(plant, sweep_cache=str(tmp_path / "sweep"))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(strategy="pulse"), "strategy must be one of"),
        (dict(t_final_min=10.0), r"t_final_min must be a number in \[30.0, 240.0\]"),
        (dict(gamma=0.5), r"gamma must be a number in \[0.98, 1.0\]"),
        (dict(i_max_c=9.0), r"i_max_c must be a number in \[0.5, 4.0\]"),
        (dict(sn_max=1.2), r"sn_max must be a number in \[0.8, 1.0\]"),
        (dict(orders="tenth"), "orders must be one of"),
        (dict(n_intervals=5), r"n_intervals must be an integer in \[10, 100\]"),
    ],
)
def test_bad_settings_name_the_argument_and_its_range(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Setting(**kwargs)


def test_an_update_computes_once_and_reuses_what_did_not_change(explorer):
    first = explorer.update(strategy="offline-surrogate", t_final_min=60.0, n_intervals=10)
    assert first.status == "ok" and first.source == "computed" and first.compute_s > 0
    assert first.final_soc == pytest.approx(0.9, abs=0.02)
    assert first.q_loss_Ah > 0 and first.soc_est is not None
    assert first.time_s[-1] == pytest.approx(3600.0)
    # gamma means nothing to the offline surrogate: the same charge, from memory
    again = explorer.update(gamma=0.995)
    assert again.source == "memory" and again.compute_s == 0.0
    assert again.q_loss_Ah == first.q_loss_Ah and again.setting.gamma == 0.995
    # a tighter plating bound changes the plan and judges the charge by the new bound
    tight = explorer.update(sn_max=0.9)
    assert tight.source == "computed"
    assert tight.max_violation["sn_surf"] == pytest.approx(
        max(0.0, float(np.max(tight.sn_surf[1:]) - 0.9))
    )
    assert explorer.setting.sn_max == 0.9


def test_the_closed_loop_shows_true_and_estimated_states(explorer):
    snap = explorer.update(strategy="closed-loop", t_final_min=60.0, n_intervals=10, gamma=1.0)
    assert snap.status == "ok"
    assert snap.soc_est.shape == snap.soc.shape
    assert np.sqrt(np.mean((snap.soc_est - snap.soc) ** 2)) < 0.05  # the EKF tracks


def test_an_infeasible_setting_is_a_status_not_a_nan(explorer):
    snap = explorer.update(strategy="cccv", t_final_min=30.0, i_max_c=1.0)
    assert snap.status.startswith("infeasible") and "min" in snap.status
    assert snap.q_loss_Ah is None and snap.final_soc is None and snap.max_violation == {}


def test_sweep_cases_come_from_the_sweep_cache(explorer, tmp_path):
    case = Case("cccv", "i_min=0", 60.0)
    folder = tmp_path / "sweep"
    folder.mkdir()
    row = {"status": "ok", "q_loss_Ah": 1.25e-3, "final_soc": 0.9, "max_violation_voltage": 0.0}
    (folder / (case.key() + ".json")).write_text(json.dumps(row))
    t = np.arange(3601.0)
    np.savez(
        os.path.join(folder, case.key() + ".npz"),
        time=t,
        current=np.full(t.size, 4.0),
        soc=np.linspace(0.2, 0.9, t.size),
        voltage=np.full(t.size, 4.0),
        sn_surf=np.full(t.size, 0.95),
        q_loss=np.linspace(0.0, 1.25e-3, t.size),
    )
    snap = explorer.update(strategy="cccv", t_final_min=60.0)  # protocols ignore n
    assert snap.source == "sweep cache" and snap.q_loss_Ah == 1.25e-3
    assert snap.max_violation["sn_surf"] == pytest.approx(0.02)


def test_unknown_fields_are_refused(explorer):
    with pytest.raises(ValueError, match="unknown setting"):
        explorer.update(charge_time=60)


def test_every_order_choice_is_a_valid_model_structure():
    for orders in ORDER_CHOICES.values():
        assert len(orders.na) == 6 and len(orders.nb) == 6


def test_the_dashboard_draws_a_snapshot_and_the_front(explorer):
    import matplotlib

    matplotlib.use("Agg")
    from agecharge_edu import plotting

    snap = explorer.update(strategy="offline-surrogate", t_final_min=60.0, n_intervals=10)
    table = pd.DataFrame(
        [
            {
                "strategy": s,
                "scenario": "i_min=0",
                "gamma": None,
                "status": "ok",
                "t_final_min": t,
                "q_loss_Ah": q,
            }
            for s in ("cccv", "offline-dfn")
            for t, q in ((60.0, 6e-4), (100.0, 4e-4))
        ]
    )
    axes = plotting.plot_explorer(snap, explorer.plant.cell.nominal_capacity_Ah, pareto=table)
    assert len(axes) == 6
    star = [line for line in axes[4].lines if line.get_marker() == "*"]
    assert star and star[0].get_xdata()[0] == 60.0
    assert "Q_l" in axes[5].texts[0].get_text()
    matplotlib.pyplot.close(axes[0].figure)
