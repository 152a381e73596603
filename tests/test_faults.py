"""Runs that survive faults, each provoked for real in a child process: a sweep worker
SIGKILLed mid-case, two runs at once on one cache, a full disk (a file-size limit, and
a tiny tmpfs where this machine lets us mount one), and Ctrl-C (SIGINT)."""

import csv
import json
import os
import pathlib
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from agecharge_edu.studies.sweep import Case, run_cases, runner

ROOT = pathlib.Path(__file__).parents[1]
pytestmark = pytest.mark.skipif(sys.platform != "linux", reason="reads /proc, sends signals")

#: Cheap real charges (a second or so each): distinct protocol cases.
PROTOCOLS = [
    Case(strategy, "i_min=0", t, None, 100)
    for t in (60.0, 67.0, 80.0)
    for strategy in ("cccv", "mscc")
]

#: A sweep in a child process: its rows as JSON lines on stdout; a full disk and Ctrl-C
#: end it as the CLI would (exit 2 with the error, exit 130).
SCRIPT = textwrap.dedent(
    """
    import json, sys
    import agecharge_edu
    from agecharge_edu.storage import DiskFullError
    from agecharge_edu.studies.sweep import Case, run_cases

    print("package", agecharge_edu.__file__, flush=True)
    cases = [Case(*c) for c in json.loads(sys.argv[2])]
    try:
        rows = run_cases(cases, jobs=int(sys.argv[3]), cache_dir=sys.argv[1], progress=False)
    except DiskFullError as exc:
        print(f"agecharge-edu: error: {exc}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        print("agecharge-edu: interrupted", file=sys.stderr)
        sys.exit(130)
    for row in rows:
        print(json.dumps(row), flush=True)
    """
)


def _env():
    return {**os.environ, "PYTHONPATH": str(ROOT), "PYTHONUNBUFFERED": "1"}


def _start(folder, case_list, jobs=2, **kwargs):
    """The sweep of ``case_list`` in a child process on the cache ``folder``."""
    spec = json.dumps(
        [[c.strategy, c.scenario, c.t_final_min, c.gamma, c.n_intervals] for c in case_list]
    )
    return subprocess.Popen(
        [sys.executable, "-c", SCRIPT, str(folder), spec, str(jobs)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=_env(),
        **kwargs,
    )


def _finish(proc, timeout=120):
    out, err = proc.communicate(timeout=timeout)
    lines = out.splitlines()
    assert lines and lines[0] == f"package {ROOT / 'agecharge_edu' / '__init__.py'}", (out, err)
    return proc.returncode, [json.loads(line) for line in lines[1:]], err


def _descendants(pid) -> list:
    """The processes below ``pid`` (its sweep workers), from /proc."""
    found, todo = [], [pid]
    while todo:
        p = todo.pop()
        try:
            with open(f"/proc/{p}/task/{p}/children") as fh:
                kids = [int(k) for k in fh.read().split()]
        except OSError:
            continue
        found += kids
        todo += kids
    return found


def _locks_held(pid) -> set:
    """The case locks (``<key>.lock``) process ``pid`` has open: what it is computing."""
    held = set()
    try:
        for fd in os.listdir(f"/proc/{pid}/fd"):
            with_path = os.readlink(f"/proc/{pid}/fd/{fd}")
            if with_path.endswith(".lock"):
                held.add(os.path.basename(with_path)[: -len(".lock")])
    except OSError:
        pass
    return held


def _assert_whole(folder):
    """No temporary or lock file left, every row has its series, and both load."""
    names = os.listdir(folder)
    assert not [n for n in names if ".tmp" in n or n.endswith(".lock")], names
    rows = {n[:-5] for n in names if n.endswith(".json")}
    series = {n[:-4] for n in names if n.endswith(".npz")}
    assert rows == series, names
    for key in rows:
        with open(os.path.join(folder, key + ".json")) as fh:
            assert json.load(fh)["status"] == "ok"
        with np.load(os.path.join(folder, key + ".npz")) as data:
            assert data["time"].size > 100
    return rows


def _kill_computing(proc, key, times):
    """SIGKILL the worker computing the case ``key`` (it holds ``<key>.lock``), each
    time one does, up to ``times`` times, while ``proc`` runs; the pids killed."""
    killed = []
    while proc.poll() is None and len(killed) < times:
        for pid in _descendants(proc.pid):
            if pid not in killed and key in _locks_held(pid):
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
        time.sleep(0.01)
    return killed


def _recording(monkeypatch):
    """Cases computed (not loaded) by this process from now on."""
    computed, real = [], runner._compute

    def record(case, cache_dir):
        computed.append(case)
        return real(case, cache_dir)

    monkeypatch.setattr(runner, "_compute", record)
    return computed


@pytest.mark.slow
def test_a_worker_killed_mid_case_costs_that_case_one_retry(tmp_path, monkeypatch):
    folder = tmp_path / "sweep"
    target = PROTOCOLS[0]
    todo = PROTOCOLS[:4]
    proc = _start(folder, todo)
    assert len(_kill_computing(proc, target.key(), times=1)) == 1
    code, rows, err = _finish(proc)
    assert code == 0, err
    assert [r["status"] for r in rows] == ["ok"] * len(todo)
    assert "a worker died while cccv at 60 min (i_min=0) ran; it runs again" in err
    assert len(_assert_whole(folder)) == len(todo)
    computed = _recording(monkeypatch)
    assert run_cases(todo, jobs=1, cache_dir=str(folder), progress=False) == rows
    assert computed == []  # a rerun loads every case


@pytest.mark.slow
def test_a_case_whose_worker_dies_twice_fails_alone_and_a_rerun_retries_it(tmp_path, monkeypatch):
    folder = tmp_path / "sweep"
    target = PROTOCOLS[0]
    todo = PROTOCOLS[:4]
    proc = _start(folder, todo)
    assert len(_kill_computing(proc, target.key(), times=2)) == 2
    code, rows, err = _finish(proc)
    assert code == 0, err
    failed = rows[0]
    assert failed["status"] == ("failed: its worker was killed by SIGKILL (exit code -9), twice"), (
        failed
    )
    assert failed["q_loss_Ah"] is None and failed["strategy"] == "cccv"
    assert [r["status"] for r in rows[1:]] == ["ok"] * 3  # the others completed
    assert "sweep: cccv at 60 min (i_min=0) failed: its worker was killed by SIGKILL" in err
    assert target.key() not in _assert_whole(folder)  # never cached
    computed = _recording(monkeypatch)
    again = run_cases(todo, jobs=1, cache_dir=str(folder), progress=False)
    assert computed == [target] and again[0]["status"] == "ok" and again[1:] == rows[1:]


@pytest.mark.slow
def test_two_runs_at_once_on_one_cache_agree_and_compute_each_case_once(tmp_path):
    """Two sweeps of the same three cases (``jobs=1`` and ``jobs=2``) started together:
    a case is computed under its lock, so the second run waits and loads it; both
    tables are the same bytes (``wall_time_s`` included: one computation each)."""
    folder = tmp_path / "sweep"
    todo = PROTOCOLS[:3]
    first, second = _start(folder, todo, jobs=1), _start(folder, todo, jobs=2)
    tables = []
    for proc, name in ((first, "a.csv"), (second, "b.csv")):
        code, rows, err = _finish(proc)
        assert code == 0, err
        with open(tmp_path / name, "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
        tables.append((tmp_path / name).read_bytes())
    assert tables[0] == tables[1]
    assert len(_assert_whole(folder)) == len(todo)


def _limit_file_size(limit):
    def preexec():
        import resource

        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return preexec


@pytest.mark.slow
def test_a_full_disk_is_named_leaves_no_partial_entry_and_the_next_run_completes(tmp_path):
    """A file-size limit (``ulimit -f``: the child's RLIMIT_FSIZE, below one case's
    series) makes every write of a series fail with EFBIG."""
    folder = tmp_path / "sweep"
    todo = PROTOCOLS[:2]
    code, rows, err = _finish(_start(folder, todo, preexec_fn=_limit_file_size(100_000)))
    assert code == 2 and rows == []
    assert "Traceback" not in err
    message = err.strip().splitlines()[-1]
    assert message.startswith("agecharge-edu: error: cannot write ") and ".npz in " in message
    assert f" in {folder}: the file-size limit (ulimit -f) is reached; free space" in message
    assert _assert_whole(folder) == set()  # nothing half-written, no row without its series
    code, rows, err = _finish(_start(folder, todo))  # room again
    assert code == 0 and [r["status"] for r in rows] == ["ok"] * 2, err
    assert len(_assert_whole(folder)) == 2


@pytest.mark.slow
def test_a_full_tmpfs_is_named_and_the_next_run_resumes(tmp_path):
    """A real ENOSPC: the cache on a 400 KiB tmpfs holds one case's entry, not two."""
    mount = tmp_path / "small"
    mount.mkdir()
    tried = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=400k", "tmpfs", str(mount)], capture_output=True
    )
    if tried.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {tried.stderr.decode().strip()}")
    try:
        folder = mount / "sweep"
        todo = PROTOCOLS[1:3]
        code, rows, err = _finish(_start(folder, todo, jobs=1))
        assert code == 2 and "Traceback" not in err, err
        assert f"in {folder}: its disk is full; free space there" in err
        assert len(_assert_whole(folder)) == 1  # the first case, whole; the second, nothing
        subprocess.run(["mount", "-o", "remount,size=8m", str(mount)], check=True)
        code, rows, err = _finish(_start(folder, todo, jobs=1))
        assert code == 0 and [r["status"] for r in rows] == ["ok"] * 2, err
        assert len(_assert_whole(folder)) == 2
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=False)


@pytest.mark.slow
def test_ctrl_c_stops_the_sweep_cleanly_and_a_rerun_resumes(tmp_path, monkeypatch):
    folder = tmp_path / "sweep"
    todo = PROTOCOLS[:4]
    proc = _start(folder, todo)
    deadline = time.monotonic() + 60
    # once a case is finished and the workers are in the next ones
    while not (
        folder.is_dir()
        and any(n.endswith(".json") for n in os.listdir(folder))
        and any(_locks_held(pid) for pid in _descendants(proc.pid))
    ):
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.01)
    os.kill(proc.pid, signal.SIGINT)  # the parent only: it stops its workers itself
    sent = time.monotonic()
    code, rows, err = _finish(proc, timeout=30)
    assert code == 130 and rows == [] and time.monotonic() - sent < 10
    assert err.strip() == "agecharge-edu: interrupted", err  # no traceback, no worker's
    finished = _assert_whole(folder)
    assert 1 <= len(finished) < len(todo)
    computed = _recording(monkeypatch)
    again = run_cases(todo, jobs=1, cache_dir=str(folder), progress=False)
    assert [r["status"] for r in again] == ["ok"] * len(todo)
    assert {c.key() for c in computed} == {c.key() for c in todo} - finished


@pytest.mark.slow
def test_ctrl_c_ends_reproduce_with_130_and_one_line(tmp_path):
    """``agecharge-edu reproduce --quick`` interrupted while its workers identify the
    surrogates (the sweep's first tasks)."""
    cache = tmp_path / "cache"
    env = {**_env(), "AGECHARGE_CACHE": str(cache)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "agecharge_edu.cli", "reproduce", "--quick", "--jobs", "2"]
        + ["--out", str(tmp_path / "figs"), "--no-progress"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    deadline = time.monotonic() + 60
    while len(_descendants(proc.pid)) < 2:
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.02)
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, (out, err)
    assert err.strip().splitlines() == [
        "agecharge-edu: interrupted (the finished charges are cached: a rerun resumes)"
    ]
    left = [p for p in cache.rglob("*") if ".tmp" in p.name or p.name.endswith(".lock")]
    assert left == []


@pytest.mark.slow
def test_a_full_disk_ends_the_cli_with_its_folder_named(tmp_path):
    """``agecharge-edu charge --json`` under a file-size limit below the JSON's size."""
    out = tmp_path / "out" / "charge.json"
    out.parent.mkdir()
    done = subprocess.run(
        [sys.executable, "-m", "agecharge_edu.cli", "charge", "--strategy", "cccv"]
        + ["--t-final", "60", "--json", str(out), "--no-progress"],
        capture_output=True,
        text=True,
        env=_env(),
        preexec_fn=_limit_file_size(50_000),
    )
    assert done.returncode == 2, done.stderr
    assert done.stderr.strip().splitlines() == [
        f"agecharge-edu: error: cannot write charge.json in {out.parent}: the file-size "
        "limit (ulimit -f) is reached; free space there (or choose another folder) and "
        "rerun: the files already written are kept"
    ]
    assert os.listdir(out.parent) == []
