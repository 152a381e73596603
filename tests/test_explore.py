"""The explorer of lecture 08, driven headlessly (the widgets call the same update)."""

import json
import os
import re
from dataclasses import fields

import numpy as np
import pandas as pd
import pytest

from agecharge_edu.charging.mpc import LOSS_MODELS
from agecharge_edu.charging.problem import default_output_bounds
from agecharge_edu.charging.strategies import interactive_strategies
from agecharge_edu.course.explorer import SURROGATE_CHOICES, Explorer, Setting, Snapshot
from agecharge_edu.estimation.designs import DESIGNS
from agecharge_edu.studies.sweep import Case
from agecharge_edu.studies.sweep.runner import row_labels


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
        (dict(eta2_min_V=-0.2), r"eta2_min_V must be a number in \[-0.5, -0.3\], got -0.2"),
        (dict(eta2_min_V=-0.6), r"eta2_min_V must be a number in \[-0.5, -0.3\], got -0.6"),
        (dict(eta2_min_V="-0.4"), r"eta2_min_V must be a number in \[-0.5, -0.3\]"),
        (dict(surrogate="tenth"), "surrogate must be one of"),
        (dict(n_intervals=5), r"n_intervals must be an integer in \[10, 100\]"),
        (dict(loss_model="cubic"), r"loss_model must be one of \('exp', 'quadratic'\)"),
    ],
)
def test_bad_settings_name_the_argument_and_its_range(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Setting(**kwargs)


def test_every_declared_range_is_the_one_checked_and_named():
    """A field's metadata is where its range lives: the constructor accepts its ends,
    refuses just beyond them with the range in the message, and the docstring states it."""
    for spec in fields(Setting):
        name, meta = spec.name, spec.metadata
        assert meta["label"], name
        if "choices" in meta:
            for choice in meta["choices"]:
                assert getattr(Setting(**{name: choice}), name) == choice
            with pytest.raises(
                ValueError, match=re.escape(f"{name} must be one of {meta['choices']}")
            ):
                Setting(**{name: "nothing of the kind"})
            continue
        lo, hi = meta["range"]
        assert Setting(**{name: lo}) != Setting(**{name: hi})  # both ends are in
        kind = "an integer" if meta.get("integer") else "a number"
        nudge = 1 if meta.get("integer") else 1e-6
        for outside in (lo - nudge, hi + nudge):
            with pytest.raises(
                ValueError, match=re.escape(f"{name} must be {kind} in [{lo}, {hi}]")
            ):
                Setting(**{name: outside})
        assert f"in [{lo:g}, {hi:g}]" in Setting.__doc__, name  # the docs say the same
        assert all(lo <= p <= hi for p in meta.get("presets", ())), name
    choices = {f.name: f.metadata.get("choices") for f in fields(Setting)}
    assert choices["strategy"] == interactive_strategies()
    assert choices["surrogate"] == tuple(SURROGATE_CHOICES)
    assert choices["loss_model"] == LOSS_MODELS
    assert choices["observer"] == tuple(DESIGNS)
    assert Setting(i_max_c=None).i_max_c is None  # "none": no cap


def test_the_default_setting_plans_with_the_default_bounds(plant):
    default = Setting()
    assert default.output_bounds() == default_output_bounds()
    assert default.problem(plant).output_bounds == default_output_bounds()
    assert default.eta2_min_V == -plant.cell.side_reaction.U2_V  # no plating: eta2 >= -U2
    tight = Setting(eta2_min_V=-0.39, v_max_V=4.1)
    assert tight.problem(plant).output_bounds == {"voltage": (None, 4.1), "eta2": (-0.39, None)}
    assert not hasattr(default, "sn_max")


def test_only_a_default_bounds_setting_is_a_sweep_case(explorer):
    closed = dict(strategy="closed-loop", t_final_min=60.0, n_intervals=100, gamma=0.999)
    case = explorer._sweep_case(Setting(**closed))
    assert case == Case("closed-loop", "i_min=0", 60.0, 0.999)  # the sweep's own key
    assert explorer._sweep_case(Setting(**closed, eta2_min_V=-0.39)) is None
    assert explorer._sweep_case(Setting(**closed, v_max_V=4.1)) is None
    assert explorer._sweep_case(Setting(**closed, loss_model="quadratic")) is None
    # a protocol ignores the bounds: still its sweep case
    assert explorer._sweep_case(Setting("cccv", 60.0, eta2_min_V=-0.39)) == Case(
        "cccv", "i_min=0", 60.0
    )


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
    assert set(first.max_violation) == {"voltage", "eta2"}
    assert first.max_violation["eta2"] == pytest.approx(
        max(0.0, -0.4 - float(np.min(first.eta2_V[1:])))
    )
    # a tighter plating bound changes the plan and judges the charge by the new bound
    tight = explorer.update(eta2_min_V=-0.39)
    assert tight.source == "computed"
    assert tight.q_loss_Ah != first.q_loss_Ah  # the bound reached the planner
    assert tight.bounds == {"voltage": (None, 4.2), "eta2": (-0.39, None)}
    assert tight.max_violation["eta2"] == pytest.approx(
        max(0.0, -0.39 - float(np.min(tight.eta2_V[1:])))
    )
    assert explorer.setting.eta2_min_V == -0.39
    # the planner's QP model of the loss: a new computation, the same charge to 1e-3
    quadratic = explorer.update(eta2_min_V=-0.4, loss_model="quadratic")
    assert quadratic.source == "computed"
    assert quadratic.q_loss_Ah == pytest.approx(first.q_loss_Ah, rel=1e-3)


def test_the_closed_loop_shows_true_and_estimated_states(explorer):
    fractions = []
    snap = explorer.update(
        fractions.append, strategy="closed-loop", t_final_min=60.0, n_intervals=10, gamma=1.0
    )
    # the progress bar moves once per interval, from 0 to 1, and never back
    assert fractions[0] == 0.0 and fractions[-1] == 1.0
    assert np.all(np.diff(fractions) >= 0) and len(set(fractions)) == 11
    again = []
    assert explorer.update(again.append).source == "memory" and again == []  # a cache hit
    with pytest.raises(ValueError, match="progress must be a callable"):
        explorer.update(progress=0.5)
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
    _fake_case(folder, case, row, final_soc=0.9)
    snap = explorer.update(strategy="cccv", t_final_min=60.0)  # protocols ignore n
    assert snap.source == "sweep cache" and snap.q_loss_Ah == 1.25e-3 and snap.delivered
    # a row without the loss at the target: read off its series where it crossed 0.9
    assert snap.at_target.how == "interpolated"
    assert snap.q_loss_at_target_Ah == pytest.approx(1.25e-3, rel=1e-9)
    assert snap.max_violation["eta2"] == pytest.approx(0.02)  # eta2 = -0.42 < -0.4
    assert snap.max_violation["voltage"] == 0.0
    assert snap.eta2_V[-1] == -0.42 and snap.sn_surf[-1] == 0.95


def _fake_case(folder, case, row, final_soc):
    """A finished case in the sweep's cache: the runner's labels with ``row``, and a series."""
    (folder / (case.key() + ".json")).write_text(json.dumps({**row_labels(case), **row}))
    t = np.arange(3601.0)
    np.savez(
        os.path.join(folder, case.key() + ".npz"),
        time=t,
        current=np.full(t.size, 4.0),
        soc=np.linspace(0.2, final_soc, t.size),
        voltage=np.full(t.size, 4.0),
        eta2=np.full(t.size, -0.42),
        sn_surf=np.full(t.size, 0.95),
        q_loss=np.linspace(0.0, 1.25e-3, t.size),
        **{k: np.ones(t.size) for k in ("sp_surf", "ce0", "ceL", "j2")},
    )


def test_a_cached_short_charge_is_shown_flagged_not_emptied(explorer, tmp_path):
    case = Case("mscc", "i_min=0", 60.0)
    folder = tmp_path / "sweep"
    folder.mkdir()
    status = "short: final SOC 0.8500 < target 0.9 (the plan fell short: ...)"
    _fake_case(folder, case, {"status": status, "q_loss_Ah": 1.25e-3}, final_soc=0.85)
    snap = explorer.update(strategy="mscc", t_final_min=60.0)
    assert snap.source == "sweep cache" and snap.status == status
    assert snap.charged and not snap.delivered
    assert snap.q_loss_Ah == 1.25e-3 and snap.final_soc == pytest.approx(0.85)
    assert snap.time_s.size == 3601 and snap.max_violation["eta2"] == pytest.approx(0.02)
    assert snap.q_loss_at_target_Ah is None and "not computed" in snap.at_target.reason
    # an infeasible cached row is an empty snapshot
    other = Case("cccv", "i_min=0", 60.0)
    infeasible = {**row_labels(other), "status": "infeasible: slow"}
    (folder / (other.key() + ".json")).write_text(json.dumps(infeasible))
    empty = explorer.update(strategy="cccv")
    assert empty.status == "infeasible: slow" and not empty.charged and empty.q_loss_Ah is None


def test_a_computed_charge_that_misses_its_target_keeps_its_status(explorer, monkeypatch):
    from agecharge_edu.charging import strategies

    def short_protocol(plant, problem, protocol):  # 10 min at 1 A: SOC 0.2 -> 0.23
        traj = plant.simulate(np.full(600, 1.0), soc0=problem.soc0)
        return strategies.ChargeResult(protocol, None, problem, traj, None, None, 600.0, 0.0)

    monkeypatch.setattr(strategies, "protocol_charge", short_protocol)
    snap = explorer.update(strategy="cccv", t_final_min=60.0)
    assert snap.source == "computed"
    assert snap.status.startswith("short: final SOC 0.2")
    assert snap.charged and not snap.delivered and snap.final_soc < 0.25
    assert snap.q_loss_Ah == pytest.approx(float(np.max(snap.q_loss))) and snap.q_loss_Ah > 0
    with pytest.raises(ValueError, match="infeasible"):
        Snapshot(snap.setting, "infeasible: no", snap.charge)
    # the dashboard draws it like a delivered charge, its star hollow, and says why
    import matplotlib

    matplotlib.use("Agg")
    from agecharge_edu import plotting

    axes = plotting.plot_explorer(snap, explorer.plant.cell.nominal_capacity_Ah)
    assert np.array_equal(axes[3].lines[0].get_ydata(), 1e3 * snap.eta2_V)
    (star,) = [line for line in axes[4].lines if line.get_marker() == "*"]
    assert star.get_markerfacecolor() == "none" and "missed" in star.get_label()
    text = axes[5].texts[0].get_text()
    assert text.startswith("missed its target: short: final SOC") and "Q_l = " in text
    # carrying SOC 0.23 to 0.9 at 1 A takes hours, past the extension's cap: there is no
    # loss at the target, and the summary says why
    assert snap.at_target.how == "unreached" and "Q_l at the target SOC: unreached" in text
    matplotlib.pyplot.close(axes[0].figure)


def test_unknown_fields_are_refused(explorer):
    with pytest.raises(ValueError, match="unknown setting"):
        explorer.update(charge_time=60)


def test_every_surrogate_choice_is_a_valid_model_structure():
    assert SURROGATE_CHOICES[Setting().surrogate] == ("scheduled", None)
    for kind, orders in SURROGATE_CHOICES.values():
        assert kind in ("scheduled", "paper")
        assert orders is None if kind == "scheduled" else len(orders.na) == 6 == len(orders.nb)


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
    # the plating panel: the DFN's eta2 in mV against the bound at -400 mV
    assert "eta_2" in axes[3].get_title() and "mV" in axes[3].get_title()
    dfn, bound = axes[3].lines
    assert np.array_equal(dfn.get_ydata(), 1e3 * snap.eta2_V)
    assert list(bound.get_ydata()) == [-400.0, -400.0]
    star = [line for line in axes[4].lines if line.get_marker() == "*"]
    assert star and star[0].get_xdata()[0] == 60.0
    assert "Q_l" in axes[5].texts[0].get_text()
    matplotlib.pyplot.close(axes[0].figure)


def test_the_observer_choice_decides_what_gamma_does(explorer):
    """Lecture 08's experiment, gamma = 1 against 0.98: the paper's filter forgets every
    state, the SOC's too, so gamma moves its charge; the default observer forgets only
    its voltage disturbance. A paper-tuned design on the SOC-scheduled surrogate is
    refused with the fix named, and the setting stays as it was."""
    base = dict(strategy="closed-loop", t_final_min=60.0, n_intervals=10)
    before = explorer.setting
    with pytest.raises(ValueError, match=r"observer 'paper' is tuned by the paper ARX.*surrogate"):
        explorer.update(**base, observer="paper")
    assert explorer.setting == before
    assert Setting(observer="paper").observer == "paper"  # a field on its own is valid
    paper = dict(base, surrogate="paper (eq. 24)", observer="paper")
    one, forgets = (explorer.update(**paper, gamma=g) for g in (1.0, 0.98))
    assert forgets.source == "computed"  # gamma is part of the key of the paper's filter
    assert abs(forgets.soc_est[-1] - one.soc_est[-1]) > 0.005
    assert abs(forgets.q_loss_Ah / one.q_loss_Ah - 1) > 0.01
    ours = [explorer.update(**base, observer="disturbance", gamma=g) for g in (1.0, 0.98)]
    assert all(s.delivered for s in ours)
    assert abs(ours[1].q_loss_Ah / ours[0].q_loss_Ah - 1) < 0.01  # it counts the charge


def test_a_short_charges_extension_is_read_from_the_sweep_row(explorer, tmp_path):
    case = Case("mscc", "i_min=0", 60.0)
    folder = tmp_path / "sweep"
    folder.mkdir()
    status = "short: final SOC 0.8855 < target 0.9 (voltage bound 4.2 V reached)"
    reason = "extended from its final state by 130 s at 2.09 A (from SOC 0.8855)"
    row = {"status": status, "q_loss_Ah": 1.25e-3, "q_loss_at_target_Ah": 1.3e-3}
    _fake_case(folder, case, {**row, "at_target": reason}, final_soc=0.8855)
    snap = explorer.update(strategy="mscc", t_final_min=60.0)
    assert snap.missed and snap.at_target.extension_s == 130.0
    assert snap.extension_min == pytest.approx(130.0 / 60.0)
    assert snap.q_loss_at_target_Ah == 1.3e-3
