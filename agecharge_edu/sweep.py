"""The Pareto sweep of §4.2 (Fig. 4): every strategy at every charge time, on the DFN.

A sweep is a list of :class:`Case` s. :func:`run_case` computes one (or loads it
from the on-disk cache); :func:`run_cases` runs many in parallel, through
``concurrent.futures`` or a ``dask.distributed`` scheduler, with a progress bar;
:func:`pareto` is the paper's sweep as a tidy ``pandas.DataFrame``.

The cache holds one ``<key>.json`` (the row) and one ``<key>.npz`` (the time series)
per case, keyed by a hash of the case and the package version. Both are written to
a temporary file and renamed, the row last, so an interrupted run leaves no corrupt
entry and a rerun skips every finished case.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass

import numpy as np

from . import __version__
from .metrics import rmse

__all__ = [
    "GAMMAS",
    "SCENARIOS",
    "STRATEGIES",
    "T_FINALS_MIN",
    "Case",
    "ChargeView",
    "observer_of",
    "cases",
    "load_series",
    "pareto",
    "run_case",
    "run_cases",
    "view",
]

#: Strategies of Fig. 4, in legend order.
STRATEGIES = ("cccv", "mscc", "offline-surrogate", "closed-loop", "offline-dfn", "offline-dfn-star")
#: Scenarios: the current cap as a C-rate (None: only ``i_min = 0``).
SCENARIOS = {"i_min=0": None, "i_min=0, i_max=1C": 1.0}
#: Charge times of the sweep [min].
T_FINALS_MIN = tuple(range(60, 141, 10))
#: Forgetting factors of the closed loops.
GAMMAS = (1.0, 0.999, 0.995)


@dataclass(frozen=True)
class Case:
    """One charge of the sweep.

    Attributes
    ----------
    strategy : str
        One of :data:`STRATEGIES`.
    scenario : str
        A key of :data:`SCENARIOS`.
    t_final_min : float
        Charge time [min] (the sweep's edge unit).
    gamma : float or None
        Forgetting factor (closed loop only).
    n_intervals : int
    plant, soc0_guess, voltage_noise_V, current_bias_A, seed
        The robustness study's perturbations (:mod:`agecharge_edu.experiments.robustness`).
    observer : str or None
        The closed loop's observer design (:data:`agecharge_edu.estimation.OBSERVER_DESIGNS`);
        None (or the name of the default) is the default,
        :data:`agecharge_edu.estimation.DEFAULT_OBSERVER`; ``"paper"`` is the paper's
        filter and planner, for its own Fig. 4. (Resolved when the case runs, so that
        the sweep module imports no solver.)
    """

    strategy: str
    scenario: str
    t_final_min: float
    gamma: float | None = None
    n_intervals: int = 100
    plant: str = "fresh"
    soc0_guess: float | None = None
    voltage_noise_V: float = 0.0
    current_bias_A: float = 0.0
    seed: int = 0
    observer: str | None = None

    def __post_init__(self):
        if self.strategy not in STRATEGIES:
            raise ValueError(f"strategy must be one of {STRATEGIES}, got {self.strategy!r}")
        if self.scenario not in SCENARIOS:
            raise ValueError(f"scenario must be one of {tuple(SCENARIOS)}, got {self.scenario!r}")
        if not (isinstance(self.t_final_min, (int, float)) and self.t_final_min > 0):
            raise ValueError(
                f"t_final_min must be a positive number of minutes, got {self.t_final_min!r}"
            )
        if (self.strategy == "closed-loop") != (self.gamma is not None):
            raise ValueError("gamma is given for closed-loop cases, and only for them")
        if self.gamma is not None and not 0.0 < self.gamma <= 1.0:
            raise ValueError(f"gamma must lie in (0, 1], got {self.gamma!r}")
        if self.observer is not None:
            from .estimation import DEFAULT_OBSERVER, OBSERVER_DESIGNS

            if self.observer not in OBSERVER_DESIGNS:
                raise ValueError(
                    f"observer must be one of {OBSERVER_DESIGNS} (or None), got {self.observer!r}"
                )
            if self.observer == DEFAULT_OBSERVER:  # one key per charge
                object.__setattr__(self, "observer", None)
            elif self.strategy != "closed-loop":
                raise ValueError("observer applies to closed-loop cases only")
        # one key per case: 60 and 60.0 min are the same charge
        object.__setattr__(self, "t_final_min", float(self.t_final_min))
        if self.gamma is not None:
            object.__setattr__(self, "gamma", float(self.gamma))
        self._check_perturbations()

    def _check_perturbations(self):
        from .ageing import PLANT_CELLS

        if self.plant not in PLANT_CELLS:
            raise ValueError(f"plant must be one of {tuple(PLANT_CELLS)}, got {self.plant!r}")
        if self.plant != "fresh" and self.strategy in ("offline-dfn", "offline-dfn-star"):
            raise ValueError("plant: the offline DFN optimises the fresh plant only")
        if self.soc0_guess is not None:
            if self.strategy not in ("closed-loop", "offline-surrogate"):
                raise ValueError("soc0_guess applies to closed-loop and offline-surrogate cases")
            if not 0.0 <= self.soc0_guess < 1.0:
                raise ValueError(f"soc0_guess must lie in [0, 1), got {self.soc0_guess!r}")
            object.__setattr__(self, "soc0_guess", float(self.soc0_guess))
        sensors = (self.voltage_noise_V, self.current_bias_A, self.seed) != (0.0, 0.0, 0)
        if sensors and self.strategy != "closed-loop":
            raise ValueError(
                "voltage_noise_V, current_bias_A and seed apply to closed-loop cases only"
            )
        if not (
            isinstance(self.voltage_noise_V, (int, float)) and 0.0 <= self.voltage_noise_V < 0.1
        ):
            raise ValueError(
                f"voltage_noise_V must lie in [0, 0.1) V, got {self.voltage_noise_V!r}"
            )
        if not (isinstance(self.current_bias_A, (int, float)) and abs(self.current_bias_A) < 5.0):
            raise ValueError(f"current_bias_A must lie in (-5, 5) A, got {self.current_bias_A!r}")
        if not (isinstance(self.seed, int) and self.seed >= 0):
            raise ValueError(f"seed must be an integer >= 0, got {self.seed!r}")
        object.__setattr__(self, "voltage_noise_V", float(self.voltage_noise_V))
        object.__setattr__(self, "current_bias_A", float(self.current_bias_A))

    def fields(self) -> dict:
        """The case as a dict, without the perturbations left at their defaults (so
        that the sweep's keys and rows do not depend on the robustness studies)."""
        out = asdict(self)
        for name, default in _PERTURBATION_DEFAULTS.items():
            if out[name] == default:
                del out[name]
        return out

    def key(self) -> str:
        """Hash of the case and the package version (the cache file name)."""
        text = json.dumps({**self.fields(), "version": __version__}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:20]


#: The robustness fields of a Case and their defaults (the nominal charge).
_PERTURBATION_DEFAULTS = {
    "plant": "fresh",
    "soc0_guess": None,
    "voltage_noise_V": 0.0,
    "current_bias_A": 0.0,
    "seed": 0,
    "observer": None,
}


def cases(
    t_finals_min=T_FINALS_MIN,
    scenarios=tuple(SCENARIOS),
    strategies=STRATEGIES,
    gammas=GAMMAS,
    n_intervals: int = 100,
    observers=(None,),
) -> list:
    """The sweep's cases: every strategy (and gamma, and observer for the closed loop)
    at every charge time and scenario."""
    out = []
    for scenario in scenarios:
        for t in t_finals_min:
            for strategy in strategies:
                loop = strategy == "closed-loop"
                for obs in observers if loop else (None,):
                    for g in gammas if loop else (None,):
                        out.append(Case(strategy, scenario, float(t), g, n_intervals, observer=obs))
    return out


def observer_of(case: Case) -> str:
    """The observer design a closed-loop case runs (its own, or the default)."""
    from .estimation import DEFAULT_OBSERVER

    return DEFAULT_OBSERVER if case.observer is None else case.observer


def _default_bounds() -> dict:
    from .mpc import default_output_bounds

    return default_output_bounds()


def _cache_dir(cache_dir=None, create: bool = True) -> str:
    if cache_dir is None:
        from .surrogate import cache_dir as base

        cache_dir = os.path.join(base(), "sweep")
    if create:
        os.makedirs(cache_dir, exist_ok=True)
    return os.fspath(cache_dir)


def _atomic(path, write):
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


_SERIES = ("time", "current", "voltage", "soc", "sn_surf", "eta2", "ce0", "ceL", "q_loss")


def _compute(case: Case, cache_dir):
    from .ageing import PLANT_CELLS
    from .dfn import DFN
    from .experiments import closed_loop, offline_surrogate, protocol_charge
    from .mpc import ChargingProblem
    from .offline_dfn import offline_dfn, offline_dfn_star

    plant = DFN(PLANT_CELLS[case.plant]())
    cap = SCENARIOS[case.scenario]
    problem = ChargingProblem(
        60.0 * case.t_final_min,
        n_intervals=case.n_intervals,
        i_max_A=None if cap is None else cap * plant.cell.nominal_capacity_Ah,
    )
    problem.check(plant.capacity_Ah)
    if case.strategy in ("cccv", "mscc"):
        return plant, protocol_charge(plant, problem, case.strategy)
    if case.strategy == "offline-dfn":
        return plant, offline_dfn(plant, problem)
    if case.strategy == "offline-dfn-star":  # started from the closed loop at gamma = 0.995
        seed = Case("closed-loop", case.scenario, case.t_final_min, 0.995, case.n_intervals)
        run_case(seed, cache_dir)
        series = load_series(seed, cache_dir)
        return plant, offline_dfn_star(plant, problem, series["current"][1:])
    from .surrogate import identify

    surrogate = identify(DFN())  # always the fresh cell's: the mismatch is the point
    if case.strategy == "offline-surrogate":
        return plant, offline_surrogate(plant, surrogate, problem, soc0_guess=case.soc0_guess)
    return plant, closed_loop(
        plant,
        surrogate,
        problem,
        gamma=case.gamma,
        soc0_guess=case.soc0_guess,
        voltage_noise_V=case.voltage_noise_V,
        current_bias_A=case.current_bias_A,
        seed=case.seed,
        observer=observer_of(case),
    )


def run_case(case: Case, cache_dir=None) -> dict:
    """Compute one case on the DFN, or load it from the cache.

    Returns
    -------
    dict
        The case's row of the sweep table (see :func:`pareto`). Its ``status`` is
        the charge's :attr:`~agecharge_edu.experiments.ChargeResult.status`:
        ``"ok"`` when the DFN delivered the target SOC, ``"short: ..."`` or
        ``"over: ..."`` when it missed it (the results are kept, and ``shortfall``
        says by how much SOC it stayed below). A request that cannot be met (e.g.
        a protocol too slow for ``t_f`` under the cap) gives a row whose
        ``status`` is ``"infeasible: <reason>"`` and whose results are empty
        (``None``, ``shortfall`` included), never a silent NaN.
    """
    folder = _cache_dir(cache_dir)
    row = _cached_row(case, folder)
    if row is not None:
        return row
    from .protocols import InfeasibleProblemError

    stem = os.path.join(folder, case.key())

    start = time.perf_counter()
    row = case.fields()
    row["observer"] = observer_of(case) if case.strategy == "closed-loop" else None
    twin = _uncapped_twin(case, folder)
    if twin is not None:  # the cap does not bind: the same charge as without it
        row.update({k: v for k, v in twin.items() if k not in row}, wall_time_s=0.0)
        src = os.path.join(folder, Case(**{**asdict(case), "scenario": "i_min=0"}).key() + ".npz")
        _atomic(stem + ".npz", lambda tmp: _copy(src, tmp))
        _atomic(stem + ".json", lambda tmp: _dump(row, tmp))
        return row
    try:
        plant, result = _compute(case, folder)
    except InfeasibleProblemError as exc:
        row.update(
            status=f"infeasible: {exc}",
            q_loss_Ah=None,
            q_loss_pct=None,
            final_soc=None,
            charge_time_min=None,
            **{f"max_violation_{k}": None for k in _default_bounds()},
            max_sn_surf=None,
            fallbacks=None,
            peak_current_A=None,
            wall_time_s=time.perf_counter() - start,
            shortfall=None,
        )
    else:
        traj = result.trajectory
        row.update(
            status=result.status,
            q_loss_Ah=result.q_loss_Ah,
            q_loss_pct=100.0 * result.q_loss_Ah / plant.capacity_Ah,
            final_soc=result.final_soc,
            charge_time_min=result.charge_time_s / 60.0,
            **{f"max_violation_{k}": v for k, v in result.max_violation.items()},
            max_sn_surf=float(np.max(traj.sn_surf)),
            fallbacks=result.fallbacks,
            peak_current_A=float(np.max(traj.current)),
            wall_time_s=time.perf_counter() - start,
            shortfall=result.shortfall,
        )
        arrays = {name: np.asarray(getattr(traj, name)) for name in _SERIES}
        if result.soc_est is not None:
            arrays["soc_est"] = np.asarray(result.soc_est)
            arrays["voltage_est"] = np.asarray(result.voltage_est)

        def write_npz(tmp):
            with open(tmp, "wb") as fh:
                np.savez_compressed(fh, **arrays)

        _atomic(stem + ".npz", write_npz)

    _atomic(stem + ".json", lambda tmp: _dump(row, tmp))  # last: marks a finished case
    return row


def _cached_row(case: Case, folder):
    """The cached row of a finished case, or None."""
    path = os.path.join(folder, case.key() + ".json")
    if not os.path.exists(path):
        return None
    with open(path) as fh:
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
    if cap is None or case.strategy not in ("cccv", "mscc"):
        return None
    from .cells import chen2020

    twin = run_case(Case(**{**asdict(case), "scenario": "i_min=0"}), folder)
    limit = cap * chen2020().nominal_capacity_Ah
    if twin["status"] != "ok" or twin["peak_current_A"] > limit * (1 + 1e-9):
        return None
    return twin


def load_series(case: Case, cache_dir=None) -> dict:
    """The time series of a finished case: ``time``, ``current``, ``voltage``, ``soc``,
    ``sn_surf``, ``eta2``, ``ce0``, ``ceL``, ``q_loss`` (and ``soc_est``,
    ``voltage_est`` for the closed loop and the offline surrogate).

    Raises
    ------
    FileNotFoundError
        If the case has not been run (or was infeasible).
    """
    path = os.path.join(_cache_dir(cache_dir), case.key() + ".npz")
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def run_cases(
    case_list, jobs: int | None = None, scheduler=None, cache_dir=None, progress: bool = True
) -> list:
    """Run cases in parallel (finished ones come from the cache).

    Parameters
    ----------
    case_list : sequence of Case
    jobs : int, optional
        Worker processes (default: all cores). ``1`` runs in this process.
    scheduler : str or dask.distributed.Client, optional
        A ``dask.distributed`` scheduler address (``"tcp://host:port"``) or client;
        the cases then run on its workers instead of local processes.
    cache_dir : str, optional
        Default ``<surrogate cache>/sweep``.
    progress : bool
        Show a tqdm progress bar.

    Returns
    -------
    list of dict
        One row per case, in the order of ``case_list``.
    """
    case_list = list(case_list)
    folder = _cache_dir(cache_dir)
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
            rows[i] = _cached_row(case, folder)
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
            with ProcessPoolExecutor(max_workers=jobs) as pool:
                _schedule(case_list, todo, rows, pool, jobs, folder, bar)
    finally:
        if bar is not None:
            bar.close()
    return rows


#: Rough relative run times of the strategies, for the schedule (longest first).
_COST = {
    "offline-dfn-star": 4.0,
    "offline-dfn": 3.0,
    "closed-loop": 1.5,
    "mscc": 1.2,
    "cccv": 0.7,
    "offline-surrogate": 0.5,
}

#: A task of the schedule besides the cases: the surrogate's identification, which
#: the surrogate strategies wait for instead of identifying it on every worker.
IDENTIFY = "identify the surrogate"


def _prerequisites(case: Case) -> tuple:
    """What a case waits for: DFN* its closed loop at gamma = 0.995, a capped
    protocol its uncapped twin (whose result it may reuse), the surrogate strategies
    the identification."""
    if case.strategy == "offline-dfn-star":
        return (Case("closed-loop", case.scenario, case.t_final_min, 0.995, case.n_intervals),)
    if SCENARIOS[case.scenario] is not None and case.strategy in ("cccv", "mscc"):
        return (Case(**{**asdict(case), "scenario": "i_min=0"}),)
    if case.strategy in ("offline-surrogate", "closed-loop"):
        return (IDENTIFY,)
    return ()


def _run_task(task, folder):
    if task == IDENTIFY:
        from .surrogate import identify

        identify()  # into the surrogate cache, where the cases find it
        return None
    return run_case(task, folder)


def _priorities(tasks) -> dict:
    """Each task's cost plus that of the tasks waiting for it (a critical-path rank:
    a closed loop that DFN* waits for goes before the other closed loops)."""
    prio = {t: (_COST[t.strategy] if isinstance(t, Case) else 0.0) for t in tasks}
    for t in tasks:
        if isinstance(t, Case):
            for need in _prerequisites(t):
                if need in prio:
                    prio[need] += prio[t] if need != IDENTIFY else 0.0
    if IDENTIFY in prio:
        prio[IDENTIFY] = float("inf")
    return prio


def _schedule(case_list, todo, rows, executor, slots, folder, bar):
    """Priority list scheduling on ``slots`` workers.

    At most ``slots`` tasks are in flight, so a free worker takes the ready task of
    the highest priority (:func:`_priorities`, longest first). A task whose
    prerequisite (:func:`_prerequisites`) is still to run waits for it instead of
    computing it a second time on another worker; prerequisites outside the list
    are computed (or loaded) by the case itself.
    """
    from concurrent.futures import FIRST_COMPLETED, wait

    slots_of = {}  # a case listed twice runs once
    for i in todo:
        slots_of.setdefault(case_list[i], []).append(i)
    tasks = list(slots_of)
    if any(IDENTIFY in _prerequisites(c) for c in tasks):
        tasks.insert(0, IDENTIFY)
    prio = _priorities(tasks)
    pending = sorted(range(len(tasks)), key=lambda j: -prio[tasks[j]])
    unfinished = set(tasks)
    running = {}
    while pending or running:
        ready = [
            j
            for j in pending
            if not isinstance(tasks[j], Case)
            or not any(p in unfinished for p in _prerequisites(tasks[j]))
        ]
        for j in ready[: slots - len(running)]:
            pending.remove(j)
            running[executor.submit(_run_task, tasks[j], folder)] = j
        done, _ = wait(running, return_when=FIRST_COMPLETED)
        for fut in done:
            task = tasks[running.pop(fut)]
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
    if isinstance(scheduler, str):
        return Client(scheduler)
    return Client(scheduler)  # a cluster object, e.g. LocalCluster


def pareto(
    t_finals_min=T_FINALS_MIN,
    scenarios=tuple(SCENARIOS),
    strategies=STRATEGIES,
    gammas=GAMMAS,
    jobs: int | None = None,
    scheduler=None,
    cache_dir=None,
    csv=None,
    progress: bool = True,
):
    """The sweep of Fig. 4 as a tidy DataFrame (and optionally a CSV).

    Returns
    -------
    pandas.DataFrame
        One row per case: ``strategy``, ``scenario``, ``t_final_min``, ``gamma``,
        ``q_loss_Ah``, ``q_loss_pct`` (of capacity), ``final_soc``,
        ``charge_time_min``, ``max_violation_voltage``, ``max_violation_eta2``,
        ``max_sn_surf``, ``shortfall``, ``observer`` (closed loops),
        ``fallbacks``, ``wall_time_s``, ``status`` and ``n_intervals``.
    """
    import pandas as pd

    rows = run_cases(
        cases(t_finals_min, scenarios, strategies, gammas), jobs, scheduler, cache_dir, progress
    )
    table = pd.DataFrame(rows)
    if csv is not None:
        _atomic(os.fspath(csv), lambda tmp: table.to_csv(tmp, index=False))
    return table


@dataclass(frozen=True, eq=False)
class ChargeView:
    """A finished case's time series, with the names the plotting functions read.

    (``plot_estimates`` and ``plot_current_profiles`` take it like a ChargeResult.)
    """

    case: Case
    series: dict

    @property
    def label(self) -> str:
        """Legend text."""
        if self.case.strategy == "closed-loop":
            own = ", paper's filter" if self.case.observer == "paper" else ""
            return f"closed loop, gamma = {self.case.gamma:g}{own}"
        return self.case.strategy

    @property
    def trajectory(self):
        """The DFN's series as attributes (``time``, ``current``, ...)."""
        from types import SimpleNamespace

        return SimpleNamespace(**self.series)

    @property
    def time(self):
        return self.series["time"]

    @property
    def soc_true(self):
        return self.series["soc"]

    @property
    def voltage_true(self):
        return self.series["voltage"]

    @property
    def soc_est(self):
        return self.series["soc_est"]

    @property
    def voltage_est(self):
        return self.series["voltage_est"]

    @property
    def soc_rmse(self) -> float:
        return rmse(self.soc_est, self.soc_true)

    @property
    def voltage_rmse(self) -> float:
        return rmse(self.voltage_est, self.voltage_true)


def view(case: Case, cache_dir=None) -> ChargeView:
    """The :class:`ChargeView` of a finished case."""
    return ChargeView(case, load_series(case, cache_dir))
