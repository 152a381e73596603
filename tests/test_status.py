"""A charge that misses its target SOC says so: ChargeResult, the sweep's rows, the plots."""

import dataclasses
import json

import matplotlib
import numpy as np
import pandas as pd
import pytest

from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.result import SOC_TOLERANCE, ChargeResult, Status
from agecharge_edu.charging.strategies import charge_table, protocol_charge

matplotlib.use("Agg")


@pytest.fixture(scope="module")
def gentle(plant):
    """10 min at 1 A from SOC 0.2: far below every bound, SOC about 0.23."""
    return plant.simulate(np.full(600, 1.0), soc0=0.2)


@pytest.fixture(scope="module")
def at_5A(plant):
    """10 min at 5 A (1C) from SOC 0.2."""
    return plant.simulate(np.full(600, 5.0), soc0=0.2)


def _result(traj, **problem):
    return ChargeResult(
        strategy="cccv",
        gamma=None,
        problem=ChargingProblem(**{"t_final_s": 600.0, **problem}),
        trajectory=traj,
        soc_est=None,
        voltage_est=None,
        charge_time_s=600.0,
        wall_time_s=0.0,
    )


def test_soc_tolerance_is_public():
    assert SOC_TOLERANCE == 2e-3


@pytest.mark.parametrize(
    ("text", "kind", "ok", "missed", "charged"),
    [
        ("ok", "ok", True, False, True),
        (
            "short: final SOC 0.5668 < target 0.9 (the plan fell short: x)",
            "short",
            False,
            True,
            True,
        ),
        ("over: final SOC 0.9150 > target 0.9", "over", False, True, True),
        ("infeasible: soc_final 0.9 cannot be reached", "infeasible", False, False, False),
        ("failed: its worker died, twice", "failed", False, False, False),
    ],
)
def test_a_status_is_its_text_with_a_kind_and_a_reason(text, kind, ok, missed, charged):
    import pickle

    status = Status.parse(text)
    assert str(status) == status == text and json.loads(json.dumps(status)) == text
    assert (status.kind, status.ok, status.missed, status.charged) == (kind, ok, missed, charged)
    assert Status(kind, status.reason) == status and status.reason == text.partition(": ")[2]
    again = pickle.loads(pickle.dumps(status))
    assert type(again) is Status and (again.kind, again.reason) == (kind, status.reason)
    with pytest.raises(AttributeError, match="frozen"):
        status.kind = "ok"


def test_a_status_of_another_kind_is_refused():
    with pytest.raises(ValueError, match="kind must be one of"):
        Status.parse("missed: it did")
    with pytest.raises(ValueError, match="no reason"):
        Status("ok", "fine")
    with pytest.raises(ValueError, match="a status is a text"):
        Status.parse(None)


def test_a_short_charge_says_so_and_by_how_much(gentle, plant):
    res = _result(gentle)
    final = float(gentle.soc[-1])
    assert 0.22 < final < 0.25
    assert res.shortfall == pytest.approx(0.9 - final, abs=1e-12)
    assert res.status == (
        f"short: final SOC {final:.4f} < target 0.9 (the plan fell short: the DFN reached "
        "neither the current cap nor an output bound)"
    )
    summary = res.summary(plant.capacity_Ah)
    assert summary["status"] == res.status
    assert summary["shortfall"] == res.shortfall
    json.dumps(summary)  # JSON-ready


def test_a_cap_held_throughout_is_named_as_the_reason(at_5A, gentle):
    res = _result(at_5A, i_max_A=5.0)
    assert res.status.startswith("short: final SOC")
    assert res.status.endswith(
        "(charge time: the current cap i_max = 5 A is held for 100 % of the charge)"
    )
    # a cap that the current never reaches is not named
    assert "is held for" not in _result(gentle, i_max_A=5.0).status
    # nor one held for less than most of the charge (the current is what is judged)
    mixed = dataclasses.replace(at_5A, current=np.r_[at_5A.current[:251], np.full(350, 1.0)])
    assert "is held for" not in _result(mixed, i_max_A=5.0).status
    mostly = dataclasses.replace(at_5A, current=np.r_[at_5A.current[:351], np.full(250, 1.0)])
    assert "is held for 58 % of the charge" in _result(mostly, i_max_A=5.0).status


def test_the_voltage_bound_is_named_when_the_dfn_comes_within_5_mV(at_5A):
    v_peak = float(at_5A.voltage[1:].max())
    near = _result(at_5A, output_bounds={"voltage": (None, v_peak + 0.004)})
    assert f"(voltage bound {v_peak + 0.004:g} V reached, max {v_peak:.4g} V)" in near.status
    far = _result(at_5A, output_bounds={"voltage": (None, v_peak + 0.006)})
    assert "voltage bound" not in far.status
    assert "the plan fell short" in far.status


def test_the_tolerance_separates_ok_from_short_and_over(gentle):
    final = float(gentle.soc[-1])
    just = _result(gentle, soc_final=final + 0.0015)
    assert just.status == "ok"
    assert just.shortfall == pytest.approx(0.0015, abs=1e-12)  # small, but reported
    assert _result(gentle, soc_final=final + 0.0025).status.startswith("short:")
    over = _result(gentle, soc_final=final - 0.0025)
    assert over.status == f"over: final SOC {final:.4f} > target {final - 0.0025:g}"
    assert over.shortfall == 0.0


def test_a_charge_that_reaches_its_target_is_ok(plant):
    res = protocol_charge(plant, ChargingProblem(600.0, soc0=0.2, soc_final=0.25), "cccv")
    assert abs(res.final_soc - 0.25) <= SOC_TOLERANCE
    assert res.status == "ok"
    assert res.shortfall < SOC_TOLERANCE


def test_no_problem_means_no_target_to_miss(gentle):
    res = ChargeResult("cccv", None, None, gentle, None, None, 600.0, 0.0)
    assert res.status == "ok" and res.shortfall == 0.0


def test_charge_table_has_a_status_column(gentle, plant):
    table = charge_table([_result(gentle), _result(gentle, soc_final=0.2323)], plant.capacity_Ah)
    assert table["status"].iloc[0].startswith("short:")
    assert table["status"].iloc[1] == "ok"
    assert list(table.columns).index("status") == list(table.columns).index("final SOC") + 1


# --- the sweep -------------------------------------------------------------------


def test_a_short_case_reaches_the_sweep_row(tmp_path, surrogate):
    from agecharge_edu.studies.sweep import Case, load_series, run_case

    folder = str(tmp_path / "sweep")
    case = Case("offline-surrogate", "i_min=0", 10.0)  # 0.9 in 10 min: far out of reach
    row = run_case(case, folder)
    assert row["status"].startswith(f"short: final SOC {row['final_soc']:.4f} < target 0.9 (")
    assert row["final_soc"] < 0.7
    assert row["shortfall"] == pytest.approx(0.9 - row["final_soc"], abs=1e-12)
    assert row["q_loss_Ah"] > 0  # the results are kept
    # new columns last, in the order they came: pareto.csv keeps its order
    assert list(row)[-5:] == [
        "shortfall",
        "q_loss_at_target_Ah",
        "dq_loss_dsoc_Ah",
        "at_target",
        "extension_s",
    ]
    assert row["extension_s"] == 0.0 or row["at_target"].startswith(("extended", "unreached"))
    assert load_series(case, folder)["soc"][-1] == pytest.approx(row["final_soc"])
    assert run_case(case, folder) == row  # and cached as such

    infeasible = run_case(Case("cccv", "i_min=0, i_max=1C", 30.0), folder)
    assert infeasible["status"].startswith("infeasible")
    assert infeasible["shortfall"] is None and list(infeasible)[-5] == "shortfall"
    assert infeasible["extension_s"] is None


# --- the plots -------------------------------------------------------------------

SHORT = (  # 124 characters, as the 10-min offline surrogate's
    "short: final SOC 0.5668 < target 0.9 (voltage bound 4.2 V reached, max 4.221 V; "
    "sn_surf bound 0.93 reached, max 0.9902)"
)


def _table():
    rows = []
    for strategy, t, q, status in (
        ("cccv", 60.0, 6e-4, "ok"),
        ("cccv", 100.0, 4e-4, "ok"),
        ("offline-surrogate", 60.0, 5e-4, "ok"),
        ("offline-surrogate", 100.0, 3e-4, SHORT),
        ("mscc", 60.0, None, "infeasible: too slow"),
    ):
        rows.append(
            dict(
                strategy=strategy,
                scenario="i_min=0",
                gamma=None,
                t_final_min=t,
                q_loss_Ah=q,
                q_loss_pct=None if q is None else 100 * q / 5.0,
                status=status,
            )
        )
    return pd.DataFrame(rows)


def _legend(ax):
    return [t.get_text() for t in ax.get_legend().get_texts()]


def test_the_pareto_plot_draws_a_short_charge_hollow():
    from agecharge_edu import plotting

    axes = plotting.plot_pareto(_table())
    ax = axes[0]
    (hollow,) = ax.collections  # one short row, one hollow marker
    assert hollow.get_offsets().tolist() == [[100.0, pytest.approx(0.3)]]
    assert len(hollow.get_facecolors()) == 0  # facecolor "none"
    assert hollow.get_edgecolors()[0][3] == 1.0  # but a visible edge
    (sur,) = [line for line in ax.lines if line.get_label() == "offline-surrogate"]
    assert sur.get_markevery() == [True, False]  # filled marker for the ok row only
    assert list(sur.get_xdata()) == [60.0, 100.0]
    assert "hollow: target SOC missed" in _legend(ax)
    assert "mscc" not in _legend(ax)  # infeasible: left out, as before
    matplotlib.pyplot.close(ax.figure)

    ok_only = _table()
    ok_only.loc[ok_only["status"] == SHORT, "status"] = "ok"
    ax = plotting.plot_pareto(ok_only)[0]
    assert not ax.collections and "hollow: target SOC missed" not in _legend(ax)
    matplotlib.pyplot.close(ax.figure)


def test_the_pareto_plot_draws_losses_at_the_target_and_an_unreached_one_as_a_cross():
    from agecharge_edu import plotting

    table = _table()
    # at the target: cccv's 60-min charge is read back at SOC 0.9 (a little below as made);
    # the short surrogate charge never reached it: no loss at the target
    table["q_loss_at_target_Ah"] = [5.9e-4, 4e-4, 5e-4, None, None]
    ax = plotting.plot_pareto(table)[0]
    (cccv,) = [line for line in ax.lines if line.get_label() == "cccv"]
    assert list(cccv.get_ydata()) == [pytest.approx(0.59), pytest.approx(0.4)]
    (sur,) = [line for line in ax.lines if line.get_label() == "offline-surrogate"]
    assert np.isnan(sur.get_ydata()[1])  # off the curve
    (cross,) = ax.collections  # drawn as a cross at its loss as made, not hollow
    assert cross.get_offsets().tolist() == [[100.0, pytest.approx(0.3)]]
    labels = _legend(ax)
    assert "x: target SOC not reached, loss as made" in labels
    assert "hollow: target SOC missed" not in labels
    matplotlib.pyplot.close(ax.figure)


def test_the_explorer_draws_short_rows_hollow_and_states_a_missed_target(gentle):
    from agecharge_edu import plotting
    from agecharge_edu.course.explorer import Setting, Snapshot

    with pytest.raises(ValueError, match="infeasible"):  # a short charge has a charge
        Snapshot.infeasible(Setting(), SHORT, "sweep cache")
    snap = Snapshot(Setting(), SHORT, _result(gentle), source="sweep cache")
    axes = plotting.plot_explorer(snap, 5.0, pareto=_table())
    (hollow,) = axes[4].collections
    assert hollow.get_offsets().tolist() == [[100.0, pytest.approx(0.3)]]
    assert len(hollow.get_facecolors()) == 0
    assert "hollow: target SOC missed" in _legend(axes[4])
    text = axes[5].texts[0].get_text()
    # it says the target was missed, then the status whole: wrapped, not cut at 120 characters
    assert text.replace("\n", " ").startswith(f"missed its target: {SHORT}")
    matplotlib.pyplot.close(axes[0].figure)
