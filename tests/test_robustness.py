"""The robustness studies: mismatch, sensors and a wrong initial SOC, via the sweep."""

import numpy as np
import pytest

from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.result import SOC_TOLERANCE
from agecharge_edu.charging.strategies import charge
from agecharge_edu.studies import robustness
from agecharge_edu.studies.sweep import Case

PB = ChargingProblem(60 * 60.0, n_intervals=10)


@pytest.fixture()
def folder(tmp_path):
    return str(tmp_path / "sweep")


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


@pytest.mark.slow
def test_the_studies_run_through_the_sweep_runner_and_its_cache(folder, monkeypatch):
    table = robustness.initial_soc_study(
        (0.2, 0.3), t_final_min=60.0, n_intervals=10, cache_dir=folder, jobs=2
    )
    assert set(table["strategy"]) == set(robustness.STUDY_STRATEGIES)
    assert len(table) == 2 * 2 + 1  # CC-CV uses no estimate: once
    for column in ("max_violation_voltage", "max_violation_eta2", "max_sn_surf", "shortfall"):
        assert table[column].notna().all(), column
    assert "max_violation_sn_surf" not in table
    # the open-loop plan from a wrong start (0.3) misses SOC 0.9: kept, flagged, with its loss
    wrong = table[(table["strategy"] == "offline-surrogate") & (table["soc0_guess"] == 0.3)]
    assert len(wrong) == 1 and wrong["status"].iloc[0].startswith("short: final SOC")
    assert wrong["q_loss_mAh"].iloc[0] > 0
    assert wrong["shortfall"].iloc[0] == pytest.approx(0.9 - wrong["final_soc"].iloc[0])
    others = table.drop(wrong.index)
    assert (others["status"] == "ok").all()
    stats = robustness.summary(table, by=("strategy", "soc0_guess"))
    assert stats.loc[("offline-surrogate", 0.3), ("missed target", "count")] == 1
    assert stats.loc[("offline-surrogate", 0.3), ("q_loss_mAh", "count")] == 1  # not dropped
    # CC-CV's row, which has no guess, is a group too (not dropped by the grouping)
    assert "cccv" in stats.index.get_level_values("strategy")
    from agecharge_edu.studies.sweep import runner

    def boom(*args, **kwargs):
        raise AssertionError("a cached case was recomputed")

    monkeypatch.setattr(runner, "_compute", boom)
    again = robustness.initial_soc_study(
        (0.2, 0.3), t_final_min=60.0, n_intervals=10, cache_dir=folder, jobs=1
    )
    assert again["q_loss_mAh"].tolist() == table["q_loss_mAh"].tolist()


@pytest.mark.slow
def test_the_sensor_monte_carlo_has_one_row_per_seed(folder):
    table = robustness.sensor_study(
        n_runs=2, t_final_min=60.0, n_intervals=10, cache_dir=folder, jobs=2
    )
    noisy = table[table["voltage_noise_V"] > 0]
    assert len(table) == 5 and sorted(noisy["seed"]) == [0, 1]
    assert (table.drop(noisy.index)["status"] == "ok").all()  # the references deliver
    # a noisy charge may end short of SOC 0.9 (the biased EKF believes more went in):
    # it is a result of the study, kept with its status and its loss
    assert noisy["status"].str.startswith(("ok", "short: final SOC")).all()
    assert noisy["q_loss_mAh"].notna().all() and noisy["max_violation_eta2"].notna().all()
    assert noisy["q_loss_mAh"].nunique() == 2  # different draws, different charges
    stats = robustness.summary(table)
    assert stats.loc["closed-loop", ("q_loss_mAh", "count")] == 3  # short ones included
    loops = table[table["strategy"] == "closed-loop"]
    missed = int((loops["status"] != "ok").sum())
    assert stats.loc["closed-loop", ("missed target", "count")] == missed
    assert stats.loc["closed-loop", ("final_soc", "min")] == pytest.approx(
        loops["final_soc"].min(), abs=1e-4
    )
    with pytest.raises(ValueError, match="n_runs"):
        robustness.sensor_study(n_runs=0)


def test_the_summary_keeps_short_charges_and_counts_them():
    import pandas as pd

    def row(strategy, status, q, eta2):
        charged = not status.startswith("infeasible")
        return dict(
            strategy=strategy,
            status=status,
            q_loss_mAh=q,
            final_soc=0.9 if status == "ok" else (0.8 if charged else None),
            max_violation_voltage=0.0 if charged else None,
            max_violation_eta2=eta2,
        )

    table = pd.DataFrame(
        [
            row("closed-loop", "ok", 0.5, 0.0),
            row("closed-loop", "short: final SOC 0.8000 < target 0.9 (...)", 0.3, 0.004),
            row("cccv", "ok", 0.6, 0.0),
            row("mscc", "infeasible: too slow", None, None),
        ]
    )
    stats = robustness.summary(table)
    loop = stats.loc["closed-loop"]
    assert loop[("q_loss_mAh", "count")] == 2 and loop[("q_loss_mAh", "mean")] == 0.4
    assert loop[("max_violation_eta2", "max")] == 0.004
    assert (
        loop[("missed target", "count")] == 1 and stats.loc["cccv", ("missed target", "count")] == 0
    )
    assert stats.loc["mscc", ("infeasible", "count")] == 1
    assert stats.loc["mscc", ("q_loss_mAh", "count")] == 0
    assert "max_violation_sn_surf" not in stats.columns.get_level_values(0)


@pytest.mark.slow
def test_the_mismatch_study_charges_each_plant(folder):
    table = robustness.mismatch_study(
        ("fresh", "aged"), t_final_min=60.0, n_intervals=10, cache_dir=folder, jobs=2
    )
    assert len(table) == 6 and table["q_loss_mAh"].notna().all()  # every charge kept
    assert (table[table["plant_cell"] == "fresh"]["status"] == "ok").all()
    aged = table[table["plant_cell"] == "aged"].set_index("strategy")
    # the fresh cell's plan, open loop, puts its charge into the aged cell's smaller
    # window: the DFN ends above SOC 0.9, a result the study reports, flagged
    assert aged.loc["offline-surrogate", "final_soc"] > 0.9 + SOC_TOLERANCE
    assert aged.loc["offline-surrogate", "status"].startswith("over: final SOC")
    assert aged.loc["offline-surrogate", "shortfall"] == 0.0
    assert aged.loc["closed-loop", "status"].startswith(("ok", "over:", "short:"))
    cccv = table[table["strategy"] == "cccv"].set_index("plant_cell")
    # CC-CV charges each plant to its own SOC 0.9
    assert cccv["final_soc"].tolist() == pytest.approx([0.9, 0.9], abs=1e-6)


def test_feedback_value_sets_the_closed_loop_beside_the_offline_plan():
    import pandas as pd

    table = pd.DataFrame(
        [
            dict(plant_cell="aged", strategy="closed-loop", final_soc=0.899, q_loss_mAh=0.40),
            dict(plant_cell="aged", strategy="offline-surrogate", final_soc=0.93, q_loss_mAh=0.50),
            dict(plant_cell="aged", strategy="cccv", final_soc=0.9, q_loss_mAh=0.60),
            dict(plant_cell="cold", strategy="closed-loop", final_soc=None, q_loss_mAh=None),
            dict(plant_cell="cold", strategy="offline-surrogate", final_soc=0.88, q_loss_mAh=0.5),
        ]
    ).assign(status=["ok", "over: ...", "ok", "infeasible: no", "short: ..."])
    out = robustness.feedback_value(table, "plant_cell")
    assert out.to_dict("records") == [
        {
            "plant_cell": "aged",
            "SOC miss, closed loop": 0.001,
            "SOC miss, offline": 0.03,
            "loss, closed loop / offline": 0.8,
        }
    ]  # "cold" has no closed-loop charge to compare
    with pytest.raises(ValueError, match="group"):
        robustness.feedback_value(table, "plant")


def test_a_case_the_sweep_could_not_compute_stops_the_study_naming_it(monkeypatch):
    """A failed row (its worker died twice; not cached) has no results: the study says so
    rather than averaging a missing number."""
    from agecharge_edu.studies.sweep.runner import row_labels

    def run_cases(case_list, *args, **kwargs):
        killed = "failed: its worker was killed by SIGKILL (exit code -9), twice"
        return [
            {**row_labels(c), "status": killed if i == 0 else "ok", "q_loss_Ah": None}
            for i, c in enumerate(case_list)
        ]

    monkeypatch.setattr(robustness, "run_cases", run_cases)
    with pytest.raises(RuntimeError, match=r"1 case\(s\) could not be computed: .*SIGKILL"):
        robustness.initial_soc_study((0.2, 0.3), t_final_min=60.0, n_intervals=10)
