"""The robustness route: mismatched cells, sensors and a wrong initial SOC, by each charger."""

import numpy as np
import pytest

from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.result import SOC_TOLERANCE
from agecharge_edu.charging.strategies import charge
from agecharge_edu.plant.ageing import PLANT_CELLS
from agecharge_edu.studies import robustness
from agecharge_edu.studies.sweep import Case

PB = ChargingProblem(60 * 60.0, n_intervals=10)


def test_nominal_cases_keep_their_keys_and_rows():
    case = Case("closed-loop", "i_min=0", 90.0, 0.999)
    assert "plant_cell" not in case.fields() and "seed" not in case.fields()
    assert case.key() != Case("closed-loop", "i_min=0", 90.0, 0.999, plant_cell="aged").key()
    assert case.key() != Case("closed-loop", "i_min=0", 90.0, 0.999, seed=1).key()


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(strategy="cccv", plant_cell="old"), "plant_cell must be one of"),
        (dict(strategy="offline-dfn", plant_cell="aged"), "fresh plant only"),
        (dict(strategy="cccv", soc0_guess=0.3), "soc0_guess applies"),
        (dict(strategy="offline-surrogate", voltage_noise_V=0.01), "closed-loop cases only"),
        (dict(strategy="closed-loop", gamma=1.0, voltage_noise_V=0.5), r"\[0, 0.1\) V"),
        (dict(strategy="closed-loop", gamma=1.0, seed=-1), "seed must be an integer"),
    ],
)
def test_bad_perturbations_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Case(scenario="i_min=0", t_final_min=60.0, **kwargs)


def test_sensor_noise_is_seeded_and_reaches_only_the_observer(plant, surrogate):
    a = charge("closed-loop", plant, PB, surrogate=surrogate, voltage_noise_V=0.01, seed=3)
    b = charge("closed-loop", plant, PB, surrogate=surrogate, voltage_noise_V=0.01, seed=3)
    c = charge("closed-loop", plant, PB, surrogate=surrogate, voltage_noise_V=0.01, seed=4)
    clean = charge("closed-loop", plant, PB, surrogate=surrogate)
    assert a.q_loss_Ah == b.q_loss_Ah  # bit for bit
    assert np.array_equal(a.soc_est, b.soc_est)
    assert not np.array_equal(a.soc_est, c.soc_est)
    assert not np.array_equal(a.soc_est, clean.soc_est)
    # the plant got the commanded current and answered with its own, clean voltage:
    # replaying that current on the DFN gives the same trajectory bit for bit
    replay = plant.simulate(a.trajectory.current[1:], dt=PB.dt, soc0=PB.soc0)
    assert np.array_equal(replay.voltage, a.trajectory.voltage)


def test_a_current_offset_biases_the_soc_estimate(plant, surrogate):
    biased = charge("closed-loop", plant, PB, surrogate=surrogate, current_bias_A=0.5, gamma=1.0)
    clean = charge("closed-loop", plant, PB, surrogate=surrogate, gamma=1.0)
    err_b = biased.soc_est[-1] - biased.trajectory.soc[-1]
    err_c = clean.soc_est[-1] - clean.trajectory.soc[-1]
    assert err_b > err_c  # the EKF believes more charge went in
    with pytest.raises(ValueError, match="voltage_noise_V"):
        charge("closed-loop", plant, PB, surrogate=surrogate, voltage_noise_V=-1.0)


def test_a_wrong_start_misleads_the_open_loop_plan_by_its_whole_error(plant, surrogate):
    right = charge("offline-surrogate", plant, PB, surrogate=surrogate)
    wrong = charge("offline-surrogate", plant, PB, surrogate=surrogate, soc0_guess=0.3)
    # the plan delivers 0.6 of charge instead of 0.7: the DFN ends about 0.1 short
    assert right.final_soc - wrong.final_soc == pytest.approx(0.1, abs=0.02)
    loop = charge("closed-loop", plant, PB, surrogate=surrogate, soc0_guess=0.3, soc_std=0.1)
    assert abs(loop.final_soc - 0.9) < abs(wrong.final_soc - 0.9)  # feedback corrects


def test_a_mismatch_names_its_bad_field():
    for kwargs, match in (
        (dict(cell="old"), "cell must be one of"),
        (dict(current_bias_A=6.0), r"current_bias_A must lie in \(-5, 5\) A"),
        (dict(voltage_noise_V=0.5), r"voltage_noise_V must lie in \[0, 0.1\) V"),
        (dict(seed=-1), "seed must be an integer"),
        (dict(soc0_guess=1.0), r"soc0_guess must be None or lie in \[0, 1\)"),
    ):
        with pytest.raises(ValueError, match=match):
            robustness.Mismatch(**kwargs)
    with pytest.raises(ValueError, match="who must be one of"):
        robustness.Mismatch().seen_by("loop 0.8")


def test_each_charger_sees_only_the_options_its_strategy_takes():
    m = robustness.Mismatch("aged", 0.05, 0.005, 3, 0.3, learnt=True)
    assert m.seen_by("closed loop") == m
    assert m.seen_by("oracle") == robustness.Mismatch("aged", 0.0, 0.005, 3, 0.3)  # true current
    assert m.seen_by("offline") == robustness.Mismatch("aged", soc0_guess=0.3)
    assert m.seen_by("cccv") == robustness.Mismatch("aged")
    assert m.options() == dict(current_bias_A=0.05, voltage_noise_V=0.005, seed=3, soc0_guess=0.3)


def test_cases_are_every_combination_by_name():
    grid = robustness.cases(("fresh", "aged"), (None, 0.3), seeds=range(2), current_bias_A=0.05)
    assert len(grid) == 8
    assert grid["aged, SOC guess 0.3, seed 1"] == robustness.Mismatch(
        "aged", current_bias_A=0.05, seed=1, soc0_guess=0.3
    )
    assert list(robustness.cases(tuple(PLANT_CELLS))) == list(PLANT_CELLS)


def test_a_charge_shared_by_cases_is_run_once(monkeypatch):
    ran = []

    def task(args):
        case, mismatch, who, t, n = args
        ran.append((who, mismatch))
        return {"case": case, "who": who, "t_final_min": t, "final_soc": 0.9, "status": "ok"}

    monkeypatch.setattr(robustness, "_task", task)
    grid = robustness.cases(seeds=range(3), voltage_noise_V=0.005)
    rows = robustness.study(grid, (60.0,), ("closed loop", "offline", "cccv"), n_intervals=10)
    assert len(rows) == 9 and len(ran) == 3 + 1 + 1  # the offline plan and CC-CV: once
    assert sorted(rows[rows["who"] == "offline"]["seed"]) == [0, 1, 2]  # each case's own row
    with pytest.raises(ValueError, match="who must be one of"):
        robustness.study(grid, (60.0,), ("loop 0.8",))
    with pytest.raises(ValueError, match="jobs"):
        robustness.study(grid, (60.0,), jobs=0)


@pytest.mark.slow
def test_a_study_charges_every_case_and_its_tables_read_them():
    grid = robustness.cases(("fresh", "aged"), (None, 0.3))
    table = robustness.study(grid, (60.0,), ("closed loop", "offline", "cccv"), n_intervals=10)
    assert len(table) == 12
    for column in ("max_violation_voltage", "max_violation_eta2", "max_sn_surf", "shortfall"):
        assert table[column].notna().all(), column
    by = table.set_index(["case", "who"])
    assert (table[table["case"] == "fresh"]["status"] == "ok").all()
    # the open-loop plan from a wrong start (0.3) misses SOC 0.9: kept, flagged, with its loss
    wrong = by.loc[("fresh, SOC guess 0.3", "offline")]
    assert wrong["status"].startswith("short: final SOC") and wrong["q_loss_mAh"] > 0
    assert wrong["shortfall"] == pytest.approx(0.9 - wrong["final_soc"])
    # the fresh cell's plan, open loop, puts its charge into the aged cell's smaller
    # window: the DFN ends above SOC 0.9, a result the study reports, flagged
    aged = by.loc[("aged", "offline")]
    assert aged["final_soc"] > 0.9 + SOC_TOLERANCE and aged["status"].startswith("over:")
    assert by.loc[("aged", "cccv"), "final_soc"] == pytest.approx(0.9, abs=1e-6)
    stats = robustness.summary(table, by=("who", "soc0_guess"))
    assert stats.loc[("offline", 0.3), ("missed target", "count")] == 2
    assert stats.loc[("offline", 0.3), ("q_loss_mAh", "count")] == 2  # not dropped
    value = robustness.feedback_value(table, "case").set_index("case")
    assert value.loc["fresh, SOC guess 0.3", "SOC miss, offline"] > 0.05
    # every charge's loss at the target SOC, and the minutes a short one was run on
    ok = table[table["status"] == "ok"]
    assert ok["q_loss_at_target_Ah"].notna().all() and (ok["extension_min"] >= 0).all()
    assert wrong["extension_min"] > 0 and wrong["at_target"].startswith(("extended", "unreached"))
    assert by.loc[("aged", "offline"), "extension_min"] == 0.0  # crossed 0.9 on its way


@pytest.mark.slow
def test_the_sensor_monte_carlo_has_one_row_per_seed():
    grid = robustness.cases(seeds=range(2), voltage_noise_V=0.005, current_bias_A=0.05)
    table = robustness.study(grid, (60.0,), ("closed loop",), n_intervals=10, jobs=2)
    assert len(table) == 2 and sorted(table["seed"]) == [0, 1]
    # a noisy charge may end short of SOC 0.9: a result of the study, kept with its loss
    assert table["status"].str.startswith(("ok", "short: final SOC")).all()
    assert table["q_loss_mAh"].nunique() == 2  # different draws, different charges
    stats = robustness.summary(table)
    assert stats.loc["closed loop", ("q_loss_mAh", "count")] == 2
    assert stats.loc["closed loop", ("final_soc", "min")] == pytest.approx(
        table["final_soc"].min(), abs=1e-4
    )


def test_the_summary_keeps_short_charges_and_counts_them():
    import pandas as pd

    def row(who, status, q, eta2):
        charged = not status.startswith("infeasible")
        return dict(
            who=who,
            status=status,
            q_loss_mAh=q,
            final_soc=0.9 if status == "ok" else (0.8 if charged else None),
            max_violation_voltage=0.0 if charged else None,
            max_violation_eta2=eta2,
        )

    table = pd.DataFrame(
        [
            row("closed loop", "ok", 0.5, 0.0),
            row("closed loop", "short: final SOC 0.8000 < target 0.9 (...)", 0.3, 0.004),
            row("cccv", "ok", 0.6, 0.0),
            row("offline", "infeasible: too slow", None, None),
        ]
    )
    stats = robustness.summary(table)
    loop = stats.loc["closed loop"]
    assert loop[("q_loss_mAh", "count")] == 2 and loop[("q_loss_mAh", "mean")] == 0.4
    assert loop[("max_violation_eta2", "max")] == 0.004
    assert (
        loop[("missed target", "count")] == 1 and stats.loc["cccv", ("missed target", "count")] == 0
    )
    assert stats.loc["offline", ("infeasible", "count")] == 1
    assert stats.loc["offline", ("q_loss_mAh", "count")] == 0
    assert "max_violation_sn_surf" not in stats.columns.get_level_values(0)


def test_feedback_value_sets_the_closed_loop_beside_the_offline_plan():
    import pandas as pd

    table = pd.DataFrame(
        [
            dict(cell="aged", who="closed loop", final_soc=0.899, q_loss_mAh=0.40),
            dict(cell="aged", who="offline", final_soc=0.93, q_loss_mAh=0.50),
            dict(cell="aged", who="cccv", final_soc=0.9, q_loss_mAh=0.60),
            dict(cell="cold", who="closed loop", final_soc=None, q_loss_mAh=None),
            dict(cell="cold", who="offline", final_soc=0.88, q_loss_mAh=0.5),
        ]
    ).assign(status=["ok", "over: ...", "ok", "infeasible: no", "short: ..."])
    out = robustness.feedback_value(table, "cell")
    assert out.to_dict("records") == [
        {
            "cell": "aged",
            "SOC miss, closed loop": 0.001,
            "SOC miss, offline": 0.03,
            "loss, closed loop / offline": 0.8,
        }
    ]  # "cold" has no closed-loop charge to compare
    with pytest.raises(ValueError, match="group"):
        robustness.feedback_value(table, "plant")
    # where the rows have the loss at the target SOC, that is what is compared
    at = table.assign(q_loss_at_target_Ah=[3e-4, 6e-4, 6e-4, None, None])
    ratio = robustness.feedback_value(at, "cell").iloc[0]["loss, closed loop / offline"]
    assert ratio == 0.5
