"""The sweep runner: cases, cache, parallel and dask execution, the Pareto table."""

import json
import os

import numpy as np
import pytest

from agecharge_edu import sweep
from agecharge_edu.sweep import Case, cases, load_series, run_case, run_cases, view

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

    monkeypatch.setattr(sweep, "_compute", boom)
    again = run_cases(CHEAP, jobs=1, cache_dir=folder, progress=False)
    assert again == rows


def test_an_interrupted_case_leaves_no_entry(folder, monkeypatch):
    def interrupted(row, path):
        with open(path, "w") as fh:
            fh.write('{"half": ')
        raise KeyboardInterrupt

    monkeypatch.setattr(sweep, "_dump", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_case(Case("cccv", "i_min=0, i_max=1C", 30.0), folder)
    assert os.listdir(folder) == []


def test_a_cap_that_does_not_bind_reuses_the_uncapped_charge(folder, monkeypatch):
    key = Case("cccv", "i_min=0", 60.0)
    stem = os.path.join(folder, key.key())
    os.makedirs(folder, exist_ok=True)
    fake = {**sweep.asdict(key), "status": "ok", "q_loss_Ah": 1e-3, "peak_current_A": 4.0}
    with open(stem + ".json", "w") as fh:
        json.dump(fake, fh)
    np.savez(stem + ".npz", time=np.arange(3.0))
    row = run_case(Case("cccv", "i_min=0, i_max=1C", 60.0), folder)  # 4 A < 1C = 5 A
    assert row["scenario"] == "i_min=0, i_max=1C" and row["q_loss_Ah"] == 1e-3
    assert load_series(Case("cccv", "i_min=0, i_max=1C", 60.0), folder)["time"].size == 3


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

    monkeypatch.setattr(sweep, "_run_task", fake_task)
    todo = cases((60, 100), ("i_min=0", "i_min=0, i_max=1C"))
    todo.append(todo[0])  # listed twice: runs once, fills both rows
    rows = [None] * len(todo)
    with ThreadPoolExecutor(max_workers=2) as pool:
        sweep._schedule(todo, list(range(len(todo))), rows, pool, 2, folder, None)
    assert [r["case"] for r in rows] == todo
    assert peak[0] == 2
    starts = [t for what, t in log if what == "start"]
    assert starts[0] == sweep.IDENTIFY
    assert len(starts) == len(set(starts)) == len(set(todo)) + 1
    for case in set(todo):
        for need in sweep._prerequisites(case):
            assert log.index(("end", need)) < log.index(("start", case)), case
    # tasks without prerequisites are always ready: they start in priority order
    prio = sweep._priorities([sweep.IDENTIFY, *set(todo)])
    free = [prio[t] for t in starts if t != sweep.IDENTIFY and not sweep._prerequisites(t)]
    assert free == sorted(free, reverse=True) and free[0] > free[-1]
    # the closed loops that DFN* waits for outrank the other closed loops
    loops = [t for t in starts if getattr(t, "strategy", "") == "closed-loop"]
    assert {t.gamma for t in loops[:4]} == {0.995}
