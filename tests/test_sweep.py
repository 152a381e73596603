"""The sweep runner: cases, cache, parallel and dask execution, the Pareto table."""

import json
import os
from dataclasses import asdict

import numpy as np
import pytest

from agecharge_edu.charging.strategies import STRATEGIES
from agecharge_edu.studies.sweep import Case, cases, load_series, run_case, run_cases, runner, view

CHEAP = [Case("offline-surrogate", "i_min=0", 60.0), Case("offline-surrogate", "i_min=0", 70.0)]


@pytest.fixture()
def folder(tmp_path):
    return str(tmp_path / "sweep")


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(strategy="pulse", scenario="i_min=0", t_final_min=60.0), "strategy"),
        (dict(strategy="cccv", scenario="2C", t_final_min=60.0), "scenario"),
        (dict(strategy="cccv", scenario="i_min=0", t_final_min=-1.0), "t_final_min"),
        (dict(strategy="closed-loop", scenario="i_min=0", t_final_min=60.0), "gamma"),
        (dict(strategy="cccv", scenario="i_min=0", t_final_min=60.0, gamma=0.99), "gamma"),
        (dict(strategy="closed-loop", scenario="i_min=0", t_final_min=60.0, gamma=1.5), "gamma"),
    ],
)
def test_bad_cases_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Case(**kwargs)


def test_dfn_star_as_the_paper_ran_it_starts_from_the_papers_closed_loop():
    from agecharge_edu.studies.sweep import label

    star = Case("offline-dfn-star", "i_min=0", 60.0, observer="paper")
    start = STRATEGIES["offline-dfn-star"].starts_from(star)
    assert (start.strategy, start.gamma, start.observer) == ("closed-loop", 0.995, "paper")
    fair = STRATEGIES["offline-dfn-star"].starts_from(Case("offline-dfn-star", "i_min=0", 60.0))
    assert fair.observer is None and fair.gamma == 0.995
    assert runner._prerequisites(star) == (start,)
    assert runner.row_labels(star)["observer"] == "paper"
    import pandas as pd

    rows = pd.DataFrame([runner.row_labels(star), runner.row_labels(start)])
    assert label(rows).tolist() == ["offline-dfn-star-paper", "closed-loop 0.995"]
    with pytest.raises(ValueError, match="observer"):
        Case("offline-dfn", "i_min=0", 60.0, observer="paper")
    with pytest.raises(ValueError, match="'paper' only"):
        Case("offline-dfn-star", "i_min=0", 60.0, observer="coulomb")
    extra = cases((60.0,), ("i_min=0",), ("closed-loop", "offline-dfn-star"), observers=("paper",))
    assert [c.strategy for c in extra] == ["closed-loop"] * 3 + ["offline-dfn-star"]


def test_the_sweep_has_every_strategy_time_and_scenario():
    all_cases = cases()
    assert len(all_cases) == 2 * 9 * (5 + 3)
    keys = {c.key() for c in all_cases}
    assert len(keys) == len(all_cases)  # distinct cache entries
    assert Case("cccv", "i_min=0", 60.0).key() == Case("cccv", "i_min=0", 60).key()


def test_an_infeasible_case_is_a_row_not_a_nan(folder):
    row = run_case(Case("cccv", "i_min=0, i_max=1C", 30.0), folder)
    assert row["status"].startswith("infeasible") and "43." in row["status"]
    assert row["q_loss_Ah"] is None


@pytest.mark.slow
def test_cases_run_in_parallel_and_are_cached(folder, monkeypatch):
    rows = run_cases(CHEAP, jobs=2, cache_dir=folder, progress=False)
    assert [r["t_final_min"] for r in rows] == [60.0, 70.0]
    assert all(r["status"] == "ok" for r in rows)
    assert rows[0]["q_loss_Ah"] > rows[1]["q_loss_Ah"] > 0  # faster charges lose more
    series = load_series(CHEAP[0], folder)
    assert series["time"][-1] == pytest.approx(3600.0)
    assert series["q_loss"][-1] == pytest.approx(rows[0]["q_loss_Ah"])
    assert view(CHEAP[0], folder).soc_rmse < 0.05

    def boom(*args, **kwargs):
        raise AssertionError("a cached case was recomputed")

    monkeypatch.setattr(runner, "_compute", boom)
    again = run_cases(CHEAP, jobs=1, cache_dir=folder, progress=False)
    assert again == rows


@pytest.mark.slow
def test_an_interrupted_case_leaves_no_entry(folder, monkeypatch):
    def interrupted(row, path):
        with open(path, "w") as fh:
            fh.write('{"half": ')
        raise KeyboardInterrupt

    monkeypatch.setattr(runner, "_dump", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_case(Case("cccv", "i_min=0, i_max=1C", 30.0), folder)
    assert os.listdir(folder) == []


def test_a_cap_that_does_not_bind_reuses_the_uncapped_charge(folder, monkeypatch):
    key = Case("cccv", "i_min=0", 60.0)
    stem = os.path.join(folder, key.key())
    os.makedirs(folder, exist_ok=True)
    fake = {**asdict(key), "status": "ok", "q_loss_Ah": 1e-3, "peak_current_A": 4.0}
    with open(stem + ".json", "w") as fh:
        json.dump(fake, fh)
    np.savez(
        stem + ".npz",
        **{k: np.arange(3.0) for k in ("time", "current", "voltage", "soc", "q_loss")},
    )
    row = run_case(Case("cccv", "i_min=0, i_max=1C", 60.0), folder)  # 4 A < 1C = 5 A
    assert row["scenario"] == "i_min=0, i_max=1C" and row["q_loss_Ah"] == 1e-3
    assert load_series(Case("cccv", "i_min=0, i_max=1C", 60.0), folder)["time"].size == 3


@pytest.mark.slow
def test_dask_local_cluster_runs_the_same_cases(folder):
    from dask import distributed  # in the test extra

    local = run_cases(CHEAP[:1], jobs=1, cache_dir=folder + "-local", progress=False)
    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        remote = run_cases(CHEAP[:1], scheduler=client, cache_dir=folder, progress=False)
    for key in ("q_loss_Ah", "final_soc", "max_violation_eta2"):
        assert remote[0][key] == local[0][key]  # bit for bit: same code, same seeds


def test_the_schedule_runs_prerequisites_first_and_longest_cases_first(folder, monkeypatch):
    """Priority list scheduling: at most ``slots`` in flight; the identification before
    the surrogate strategies, DFN* after its closed loop and a capped protocol after
    its uncapped twin; among ready tasks the highest priority first."""
    import threading
    from concurrent.futures import ThreadPoolExecutor

    log, lock, running, peak = [], threading.Lock(), [0], [0]

    def fake_task(task, cache_dir):
        with lock:
            running[0] += 1
            peak[0] = max(peak[0], running[0])
            log.append(("start", task))
        threading.Event().wait(0.01)
        with lock:
            running[0] -= 1
            log.append(("end", task))
        return {"case": task}

    monkeypatch.setattr(runner, "_run_task", fake_task)
    todo = cases((60, 100), ("i_min=0", "i_min=0, i_max=1C"))
    todo.append(todo[0])  # listed twice: runs once, fills both rows
    rows = [None] * len(todo)
    with ThreadPoolExecutor(max_workers=2) as pool:
        runner._schedule(todo, list(range(len(todo))), rows, pool, 2, folder, None)
    assert [r["case"] for r in rows] == todo
    assert peak[0] == 2
    starts = [t for what, t in log if what == "start"]
    # the fair strategies plan on the scheduled surrogate: only it is identified
    assert starts[0] == runner._IDENTIFY["scheduled"]
    assert runner._IDENTIFY["paper"] not in starts
    assert len(starts) == len(set(starts)) == len(set(todo)) + 1
    for case in set(todo):
        for need in runner._prerequisites(case):
            assert log.index(("end", need)) < log.index(("start", case)), case
    # tasks without prerequisites are always ready: they start in priority order
    prio = runner._priorities([runner._IDENTIFY["scheduled"], *set(todo)])
    free = [
        prio[t]
        for t in starts
        if t not in runner._IDENTIFY.values() and not runner._prerequisites(t)
    ]
    assert free == sorted(free, reverse=True) and free[0] > free[-1]
    # the closed loops that DFN* waits for outrank the other closed loops
    loops = [t for t in starts if getattr(t, "strategy", "") == "closed-loop"]
    assert {t.gamma for t in loops[:4]} == {0.995}


def _claims_table():
    """Two charge times, one scenario: the closed loop beats the offline surrogate at 60
    min by 10 % and ties it at 100 min; a short charge and the paper's filter are
    ignored."""
    import pandas as pd

    rows = []
    for t, offline, loop in ((60.0, 1.0e-3, 0.9e-3), (100.0, 0.5e-3, 0.5e-3)):
        rows.append(
            dict(strategy="offline-surrogate", gamma=None, t_final_min=t, q_loss_Ah=offline)
        )
        rows.append(dict(strategy="closed-loop", gamma=1.0, t_final_min=t, q_loss_Ah=loop))
    rows.append(dict(strategy="closed-loop", gamma=0.995, t_final_min=60.0, q_loss_Ah=1e-6))
    rows.append(
        dict(
            strategy="closed-loop", gamma=0.995, t_final_min=100.0, q_loss_Ah=1e-6, observer="paper"
        )
    )
    table = pd.DataFrame(rows).assign(scenario="i_min=0", status="ok")
    table.loc[4, "status"] = "short: final SOC 0.8 < target 0.9 (...)"
    return table


def test_the_claims_compare_delivered_charges_pairwise():
    from agecharge_edu.studies.sweep import claims, label

    table = _claims_table()
    assert label(table).tolist()[:2] == ["offline-surrogate", "closed-loop 1"]
    out = claims(table).set_index("claim")
    first = out.loc["closed loop (gamma = 1) beats the offline surrogate"]
    assert first["holds_in"] == "1/2" and first["ties"] == 1 and first["verdict"] == "partly"
    assert first["median_gain_pct"] == pytest.approx(5.0)  # median of 10 % and 0 %
    # gamma = 0.995: its short charge and the paper's filter's row are not compared
    assert out.loc["closed loop (gamma = 0.995) beats the offline surrogate", "holds_in"] == "0/0"
    assert out.loc["closed loop (gamma = 0.995) beats the offline surrogate", "verdict"] == (
        "not compared (no pairs)"
    )
    assert out.loc["DFN* improves on the offline DFN", "verdict"] == "not compared (no pairs)"
    with pytest.raises(ValueError, match="margin"):
        claims(table, margin=0.5)
