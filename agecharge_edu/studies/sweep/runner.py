"""Running the sweep's cases: one at a time, or many in parallel, with a disk cache.

:func:`run_case` computes one case (or loads it from the cache); :func:`run_cases` runs
many through ``concurrent.futures`` or ``dask.distributed``. The cache holds per case a
row (``<key>.json``), its series (``<key>.npz``) and the version that wrote it, written
atomically, the row last, so an interrupted run leaves no corrupt entry and a rerun
skips every finished case; an unreadable entry is set aside and computed again.
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import os
import signal
import time
import warnings
from concurrent.futures import BrokenExecutor, ProcessPoolExecutor
from dataclasses import asdict

import numpy as np

from agecharge_edu import storage
from agecharge_edu.charging.problem import InfeasibleProblemError, default_output_bounds
from agecharge_edu.charging.result import Status
from agecharge_edu.charging.strategies import STRATEGIES
from agecharge_edu.config import deterministic
from agecharge_edu.storage import atomic_write
from agecharge_edu.studies.sweep.cases import SCENARIOS, Case, observer_of, surrogate_kind_of

__all__ = ["cached_row", "load_series", "row_labels", "run_case", "run_cases"]

#: The arrays every stored series has, of one length.
_SERIES_REQUIRED = ("time", "current", "voltage", "soc", "q_loss")

#: The labels a stored row must share with its case.
_ROW_LABELS = ("strategy", "scenario", "t_final_min")


def cache_dir_of(folder=None, create: bool = True) -> str:
    """The sweep's cache folder: ``folder``, else ``<cache root>/sweep``."""
    return storage.cache_dir("sweep", folder=folder, create=create)


def _compute(case: Case, cache_dir):
    """The case's plant and charge (DFN* after the charge it starts from)."""
    from agecharge_edu.charging.strategies import charge

    plant = case.plant()
    problem = case.problem()
    options = case.options()
    starts_from = STRATEGIES[case.strategy].starts_from
    if starts_from is not None:
        start = starts_from(case)
        run_case(start, cache_dir)
        options["initial_currents"] = load_series(start, cache_dir)["current"][1:]
    return plant, charge(case.strategy, plant, problem, **options)


def _complete(row: dict, case: Case, folder) -> dict:
    """A cached row, completed with the loss at the target SOC where it lacks it."""
    if "q_loss_at_target_Ah" in row:  # (a row without extension_s: its at_target says it)
        return row
    if row.get("q_loss_Ah") is None:  # infeasible: no charge, no series
        row.update(
            q_loss_at_target_Ah=None, dq_loss_dsoc_Ah=None, at_target="no charge", extension_s=None
        )
    else:
        from agecharge_edu.charging.result import ChargeResult

        try:
            series = load_series(case, folder)
            result = ChargeResult.from_series(case.strategy, case.problem(), series, case.gamma)
        except (OSError, ValueError) as exc:  # a series that cannot be read: say so, keep the row
            return {
                **row,
                "q_loss_at_target_Ah": None,
                "dq_loss_dsoc_Ah": None,
                "at_target": f"not computed: its series cannot be read ({exc})",
                "extension_s": None,
            }
        row.update(result.loss_at_target(case.plant()).as_row())
    stem = os.path.join(folder, case.key())
    atomic_write(stem + ".json", lambda tmp: _dump(row, tmp))
    return row


def row_labels(case: Case) -> dict:
    """The columns of a case's row that name it: its fields, observer and surrogate."""
    row = case.fields()
    fields = STRATEGIES[case.strategy].case_fields
    named = "observer" in fields or case.observer is not None  # DFN*: its start's
    row["observer"] = observer_of(case) if named else None
    row["surrogate"] = surrogate_kind_of(case) if "surrogate" in fields else None
    return row


@deterministic
def run_case(case: Case, cache_dir=None) -> dict:
    """Compute one case on the DFN, or load it from the cache.

    Returns
    -------
    dict
        The case's row of :func:`~agecharge_edu.studies.sweep.table.pareto`; a request
        that cannot be met has ``status`` ``"infeasible: <reason>"`` and None results.
    """
    folder = cache_dir_of(cache_dir)
    row = cached_row(case, folder)
    if row is not None:
        return _complete(row, case, folder)
    stem = os.path.join(folder, case.key())
    with _claim(stem):
        row = cached_row(case, folder)  # another run on this cache may have finished it
        if row is not None:
            return _complete(row, case, folder)
        return _computed_row(case, folder, stem)


@contextlib.contextmanager
def _claim(stem):
    """Hold ``<stem>.lock`` (an exclusive ``flock``, if there is one) while a case runs."""
    try:
        import fcntl

        fd = _locked(stem + ".lock", fcntl)
    except (ImportError, OSError):
        fd = None
    try:
        yield
    finally:
        if fd is not None:
            with contextlib.suppress(OSError):
                os.unlink(stem + ".lock")  # before the release: a waiter then retries
            os.close(fd)


def _locked(path, fcntl) -> int:
    """A descriptor of ``path`` holding its ``flock`` (retried if the file was removed)."""
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            if os.fstat(fd).st_ino == os.stat(path).st_ino:
                return fd
        except FileNotFoundError:
            pass
        except BaseException:
            os.close(fd)
            raise
        os.close(fd)


def _drop_stale_lock(stem) -> None:
    """Remove ``<stem>.lock`` if no process holds it: the lock a killed worker left."""
    try:
        import fcntl

        fd = os.open(stem + ".lock", os.O_RDWR)
    except (ImportError, OSError):
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        os.unlink(stem + ".lock")
    except OSError:
        pass  # held: a live run computes the case
    finally:
        os.close(fd)


def _no_results(status: Status, wall_time_s) -> dict:
    """The result columns of a row without a charge (infeasible, or failed)."""
    results = ("q_loss_Ah", "q_loss_pct", "final_soc", "charge_time_min")
    violations = tuple(f"max_violation_{k}" for k in default_output_bounds())
    return dict(
        status=str(status),
        **dict.fromkeys(results + violations + ("max_sn_surf", "fallbacks", "peak_current_A")),
        wall_time_s=wall_time_s,
        **dict.fromkeys(("shortfall", "q_loss_at_target_Ah", "dq_loss_dsoc_Ah")),
        at_target="no charge",
        extension_s=None,
    )


def _computed_row(case: Case, folder, stem) -> dict:
    """:func:`run_case`'s computation, for a case not in the cache."""
    start = time.perf_counter()
    row = row_labels(case)
    twin = _uncapped_twin(case, folder)
    if twin is not None:  # the cap does not bind: the same charge as without it
        row.update({k: v for k, v in twin.items() if k not in row}, wall_time_s=0.0)
        src = os.path.join(folder, Case(**{**asdict(case), "scenario": "i_min=0"}).key() + ".npz")
        atomic_write(stem + ".npz", lambda tmp: _copy(src, tmp))
        atomic_write(stem + ".json", lambda tmp: _dump(row, tmp))
        storage.record_version(stem + ".json")
        return row
    try:
        plant, result = _compute(case, folder)
    except InfeasibleProblemError as exc:
        row.update(_no_results(Status("infeasible", str(exc)), time.perf_counter() - start))
    else:
        row.update(result.row(plant.capacity_Ah))
        row.update(wall_time_s=time.perf_counter() - start, **result.loss_at_target(plant).as_row())
        arrays = result.series()

        def write_npz(tmp):
            with open(tmp, "wb") as fh:
                np.savez_compressed(fh, **arrays)

        atomic_write(stem + ".npz", write_npz)

    atomic_write(stem + ".json", lambda tmp: _dump(row, tmp))  # last: marks a finished case
    storage.record_version(stem + ".json")  # which version wrote it, for `agecharge-edu cache`
    return row


def cached_row(case: Case, cache_dir=None):
    """The cached row of a finished case, or None if it has not been run.

    An unreadable or wrong row or series is moved aside to ``<name>.corrupt``, with
    one :class:`~agecharge_edu.storage.CacheEntryWarning`, and is a miss.

    Parameters
    ----------
    case : Case
    cache_dir : str, optional
        The sweep's cache folder (default ``cache_dir_of``); not created.

    Returns
    -------
    dict or None
    """
    stem = os.path.join(cache_dir_of(cache_dir, create=False), case.key())
    row = storage.read_cached(stem + ".json", _load_json, check=_row_problem(case))
    if row is None or row.get("q_loss_Ah") is None:  # a miss, or no charge (no series)
        return row
    if not os.path.lexists(stem + ".npz"):
        storage.set_aside(stem + ".json", f"its series {case.key()}.npz is missing")
        return None
    series = storage.read_cached(
        stem + ".npz", storage.load_npz, check=_series_problem, also=(stem + ".json",)
    )
    return None if series is None else row


def _row_problem(case: Case):
    """``check(row)`` of a stored row of ``case``: None if it is the case's, else why not."""
    labels = {k: v for k, v in case.fields().items() if k not in ("observer", "surrogate")}

    def check(row):
        if not isinstance(row, dict):
            return f"a row is a JSON object, not {type(row).__name__}"
        if not isinstance(row.get("status"), str):
            return "it has no status"
        missing = [k for k in _ROW_LABELS if k not in row]
        if missing:
            return f"it lacks the labels {missing}"
        other = {k: row[k] for k in labels if k in row and row[k] != labels[k]}
        if other:
            wanted = {k: labels[k] for k in other}
            return f"it is another case's row ({other}, not {wanted})"
        return None

    return check


def _series_problem(series: dict):
    """What is wrong with a stored series ``{name: ndarray}``, or None."""
    missing = [name for name in _SERIES_REQUIRED if name not in series]
    if missing:
        return f"it lacks the arrays {missing}"
    time_ = np.asarray(series["time"])
    if time_.ndim != 1 or time_.size == 0:
        return f"its time has shape {time_.shape}"
    uneven = sorted(k for k, v in series.items() if np.ndim(v) and np.shape(v) != time_.shape)
    if uneven:
        return f"{uneven} are not of the length of its time ({time_.size})"
    if not np.all(np.isfinite(time_)):
        return "its time is not finite"
    return None


def _load_json(path):
    with open(path, encoding="utf-8") as fh:
        return json.load(fh)


def _dump(row, path):
    with open(path, "w") as fh:
        json.dump(row, fh)


def _copy(src, dst):
    with open(src, "rb") as fi, open(dst, "wb") as fo:
        fo.write(fi.read())


def _uncapped_twin(case: Case, folder):
    """For a capped CC-CV / MSCC case: the uncapped row, if its peak current obeys the cap."""
    cap = SCENARIOS[case.scenario]
    if cap is None or STRATEGIES[case.strategy].kind != "protocol":
        return None
    from agecharge_edu.plant.cells import chen2020

    twin = run_case(Case(**{**asdict(case), "scenario": "i_min=0"}), folder)
    limit = cap * chen2020().nominal_capacity_Ah
    if not Status.parse(twin["status"]).ok or twin["peak_current_A"] > limit * (1 + 1e-9):
        return None
    return twin


def load_series(case: Case, cache_dir=None) -> dict:
    """The time series of a finished case (``time``, ``current``, ``voltage``, ...).

    Raises
    ------
    FileNotFoundError
        If the case has not been run (or was infeasible), or its series is unreadable.
    """
    stem = os.path.join(cache_dir_of(cache_dir, create=False), case.key())
    path = stem + ".npz"
    series = storage.read_cached(path, storage.load_npz, _series_problem, (stem + ".json",))
    if series is None:
        raise FileNotFoundError(f"no series of {case} in the sweep's cache: {path}")
    return series


def run_cases(
    case_list, jobs: int | None = None, scheduler=None, cache_dir=None, progress: bool = True
) -> list:
    """Run cases in parallel (finished ones come from the cache).

    Parameters
    ----------
    case_list : sequence of Case
    jobs : int, optional
        Worker processes (default: all cores; ``1``: this process).
    scheduler : str or dask.distributed.Client, optional
        A ``dask.distributed`` scheduler address or client to run the cases on.
    cache_dir : str, optional
        Default ``<cache root>/sweep``.
    progress : bool
        Show a tqdm progress bar.

    Returns
    -------
    list of dict
        One row per case, in order; a case whose worker died twice has
        ``status="failed: <reason>"``, no results, and is not cached.

    Raises
    ------
    KeyboardInterrupt
        On Ctrl-C, once the workers are stopped (the finished cases stay cached).
    agecharge_edu.storage.DiskFullError
        When the cache's disk is full.
    """
    case_list = list(case_list)
    folder = cache_dir_of(cache_dir)
    jobs = (os.cpu_count() or 1) if jobs is None else int(jobs)
    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs}")
    rows = [None] * len(case_list)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(case_list), unit="case", desc="sweep")
    try:
        for i, case in enumerate(case_list):  # finished cases: no worker needed
            row = cached_row(case, folder)
            rows[i] = None if row is None else _complete(row, case, folder)
            if rows[i] is not None and bar is not None:
                bar.update(1)
        todo = [i for i, row in enumerate(rows) if row is None]
        if not todo:
            return rows
        if scheduler is not None:
            client = _dask_client(scheduler)
            executor = client.get_executor(pure=False)
            slots = max(1, sum(client.nthreads().values()))
            _schedule(case_list, todo, rows, executor, slots, folder, bar)
        elif jobs == 1:
            for i in todo:
                rows[i] = run_case(case_list[i], folder)
                if bar is not None:
                    bar.update(1)
        else:
            workers = _Workers(jobs)
            try:
                _schedule(case_list, todo, rows, workers, jobs, folder, bar)
            except (KeyboardInterrupt, SystemExit):
                workers.close(stop=True)
                raise
            finally:
                workers.close()
    finally:
        if bar is not None:
            bar.close()
    return rows


#: Tasks of the schedule besides the cases: each surrogate's identification.
_IDENTIFY = {
    "scheduled": "identify the scheduled surrogate",
    "paper": "identify the paper surrogate",
}


def _prerequisites(case: Case) -> tuple:
    """What a case waits for: DFN*'s start, a capped protocol's twin, an identification."""
    entry = STRATEGIES[case.strategy]
    if entry.starts_from is not None:
        return (entry.starts_from(case),)
    if SCENARIOS[case.scenario] is not None and entry.kind == "protocol":
        return (Case(**{**asdict(case), "scenario": "i_min=0"}),)
    if entry.needs_surrogate:
        return (_IDENTIFY[surrogate_kind_of(case)],)
    return ()


class _Stop(SystemExit):
    """Raised in a worker by SIGTERM: its case unwinds, then the worker ends."""


def _on_sigterm(signum, frame):
    signal.signal(signal.SIGTERM, signal.SIG_IGN)  # a second one must not cut the cleanup
    raise _Stop(128 + signum)


def _worker_init():
    """A sweep worker: Ctrl-C is its parent's, SIGTERM ends its case cleanly."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _on_sigterm)


class _Workers:
    """The sweep's local worker processes (a one-worker pool per task retried alone)."""

    def __init__(self, jobs: int):
        self.jobs = jobs
        self.others = set(multiprocessing.active_children())  # not ours to stop
        self.pool = self._new(jobs)
        self.alone = {}  # future of a task run alone -> (its pool, its processes)

    @staticmethod
    def _new(workers: int):
        return ProcessPoolExecutor(max_workers=workers, initializer=_worker_init)

    def submit(self, fn, *args, alone: bool = False):
        if not alone:
            return self.pool.submit(fn, *args)
        before = set(multiprocessing.active_children())
        pool = self._new(1)
        future = pool.submit(fn, *args)
        self.alone[future] = (pool, set(multiprocessing.active_children()) - before)
        return future

    @staticmethod
    def died(future) -> bool:
        """Whether the future's worker died (the pool broke) before it returned."""
        return not future.cancelled() and isinstance(future.exception(), BrokenExecutor)

    def renew(self):
        """A fresh pool in place of a broken one."""
        self.pool.shutdown(wait=False)
        self.pool = self._new(self.jobs)

    def why(self, future) -> str:
        """How the worker of a task run alone ended: its exit code (signal)."""
        pool, processes = self.alone.get(future, (None, ()))
        for process in processes:
            process.join(timeout=5)  # its exit code, once the pool has reaped it
        codes = [p.exitcode for p in processes if p.exitcode]
        if not codes:
            return "its worker died"
        code = codes[0]
        if code < 0:
            return f"its worker was killed by {signal.Signals(-code).name} (exit code {code})"
        return f"its worker exited with code {code}"

    def release(self, future):
        """Done with a future: the one-worker pool of a task run alone is shut down."""
        pool, _ = self.alone.pop(future, (None, ()))
        if pool is not None:
            pool.shutdown(wait=False)

    def close(self, stop: bool = False):
        """Shut the pools down; ``stop``: end the running cases first (SIGTERM)."""
        pools = [self.pool] + [pool for pool, _ in self.alone.values()]
        if stop:
            for process in multiprocessing.active_children():
                if process not in self.others:
                    process.terminate()
        for pool in pools:
            pool.shutdown(wait=True, cancel_futures=True)
        self.alone.clear()


def _name(task) -> str:
    """A task as the warnings name it: ``"cccv at 67 min (i_min=0)"``."""
    if not isinstance(task, Case):
        return task
    what = task.strategy + ("" if task.gamma is None else f" {task.gamma:g}")
    what += "" if task.observer is None else f", observer {task.observer}"
    return f"{what} at {task.t_final_min:g} min ({task.scenario})"


def _run_task(task, folder):
    try:
        return _task(task, folder)
    except _Stop:  # SIGTERM: the case has unwound (no temporary file left); now end by it
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        os.kill(os.getpid(), signal.SIGTERM)
        raise


def _task(task, folder):
    for kind, name in _IDENTIFY.items():
        if task == name:
            from agecharge_edu.surrogate.identification import identify

            with _claim(os.path.join(folder, f"identify-{kind}")):  # two runs: once
                identify(kind=kind)  # into the surrogate cache, where the cases find it
            return None
    return run_case(task, folder)


def _priorities(tasks) -> dict:
    """Each task's cost plus that of the tasks waiting for it (a critical-path rank)."""
    prio = {t: (STRATEGIES[t.strategy].cost if isinstance(t, Case) else 0.0) for t in tasks}
    for t in tasks:
        if isinstance(t, Case):
            for need in _prerequisites(t):
                if need in prio:
                    prio[need] += prio[t] if need not in _IDENTIFY.values() else 0.0
    for name in _IDENTIFY.values():
        if name in prio:
            prio[name] = float("inf")
    return prio


def _schedule(case_list, todo, rows, executor, slots, folder, bar):
    """Priority list scheduling on ``slots`` workers (a task waits for its prerequisites)."""
    from concurrent.futures import FIRST_COMPLETED, wait

    slots_of = {}  # a case listed twice runs once
    for i in todo:
        slots_of.setdefault(case_list[i], []).append(i)
    tasks = list(slots_of)
    needed = {name for c in tasks for name in _prerequisites(c) if name in _IDENTIFY.values()}
    tasks = [name for name in _IDENTIFY.values() if name in needed] + tasks
    prio = _priorities(tasks)
    pending = sorted(range(len(tasks)), key=lambda j: -prio[tasks[j]])
    unfinished = set(tasks)
    running = {}
    robust = isinstance(executor, _Workers)  # local processes: a dead worker is survived
    retried = set()
    while pending or running:
        ready = [
            j
            for j in pending
            if not isinstance(tasks[j], Case)
            or not any(p in unfinished for p in _prerequisites(tasks[j]))
        ]
        for j in ready[: slots - len(running)]:
            pending.remove(j)
            alone = {"alone": True} if j in retried else {}  # only _Workers retry
            running[executor.submit(_run_task, tasks[j], folder, **alone)] = j
        done, _ = wait(running, return_when=FIRST_COMPLETED)
        if robust and any(executor.died(f) and f not in executor.alone for f in done):
            # the pool broke: every task in it is lost (or has just finished)
            done = set(done) | wait([f for f in running if f not in executor.alone])[0]
            executor.renew()
        for fut in done:
            j = running.pop(fut)
            task = tasks[j]
            if robust and executor.died(fut):
                if j not in retried:
                    retried.add(j)
                    pending.append(j)
                    pending.sort(key=lambda k: -prio[tasks[k]])
                    warnings.warn(
                        f"sweep: a worker died while {_name(task)} ran; it runs again, "
                        "alone in a fresh worker",
                        RuntimeWarning,
                        stacklevel=2,
                    )
                    continue
                why = executor.why(fut)
                executor.release(fut)
                warnings.warn(
                    f"sweep: {_name(task)} failed: {why}, twice; it is not cached "
                    "(a rerun retries it), the other cases go on",
                    RuntimeWarning,
                    stacklevel=2,
                )
                result = None
                if isinstance(task, Case):
                    failed = Status("failed", f"{why}, twice")  # never cached
                    result = {**row_labels(task), **_no_results(failed, None)}
                    _drop_stale_lock(os.path.join(folder, task.key()))
            else:
                if robust:
                    executor.release(fut)
                result = fut.result()
            unfinished.discard(task)
            for i in slots_of.get(task, ()):
                rows[i] = result
                if bar is not None:
                    bar.update(1)


def _dask_client(scheduler):
    try:
        from dask.distributed import Client
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "--scheduler needs dask.distributed: pip install 'dask[distributed]'"
        ) from exc
    if isinstance(scheduler, Client):
        return scheduler
    return Client(scheduler)  # an address, or a cluster object (e.g. LocalCluster)
