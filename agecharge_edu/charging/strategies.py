"""Charging the DFN plant: the strategies, one entry point, and one result type.

:func:`charge` runs any strategy of :data:`STRATEGIES` on a plant for a
:class:`~agecharge_edu.charging.problem.ChargingProblem` and returns a :class:`ChargeResult`;
the CLI, the sweep, the explorer and the lifetime projection all call it. The
strategies (Fig. 4's legend order):

* ``"cccv"``, ``"mscc"``: CC-CV and multi-stage CC of the same duration
  (:func:`protocol_charge`);
* ``"offline-surrogate"``: one plan at ``t = 0`` on the surrogate, applied open loop
  (Khalik et al. 2021; :func:`offline_surrogate`);
* ``"closed-loop"``: the paper's Fig. 2 (:func:`closed_loop`): the DFN steps at
  1 s, the EKF updates every second on the measured voltage, and the MPC re-plans
  every ``t_f / n`` from the estimate over the remaining intervals;
* ``"offline-dfn"``, ``"offline-dfn-star"``: the optimum on the DFN itself
  (:mod:`agecharge_edu.charging.offline_dfn`), DFN* started from the closed loop's profile.

The list is :data:`STRATEGIES` and nowhere else: each entry's :attr:`Strategy.kind`
(``"protocol"``, ``"surrogate"`` or ``"dfn"``) says which of the three groups above it
is in, :func:`strategies_of` names the strategies of a kind and
:func:`interactive_strategies` those that take seconds, and :attr:`Strategy.options`
are read off the signatures of the functions that run it.

Each result's capacity loss, final SOC and bound violations are the DFN's own.
The solvers (cvxpy, the observer) are imported when a surrogate strategy runs, so
importing this module is cheap.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from agecharge_edu.charging.charger import (
    AdaptivePlanner,
    closed_loop,
    fresh_models,
    fresh_surrogate,
)
from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.result import ChargeResult
from agecharge_edu.config import deterministic

if TYPE_CHECKING:  # pragma: no cover - annotations only
    from agecharge_edu.charging.mpc import ShrinkingHorizonMPC
    from agecharge_edu.plant.dfn import DFN
    from agecharge_edu.surrogate.model import Surrogate

__all__ = [
    "STRATEGIES",
    "STRATEGY_KINDS",
    "Strategy",
    "charge",
    "charge_table",
    "closed_loop",
    "current_profiles",
    "interactive_strategies",
    "offline_surrogate",
    "protocol_charge",
    "strategies_of",
]


#: The kinds of :class:`Strategy`: a standard protocol, a plan on the surrogate, or an
#: optimisation on the DFN itself (minutes, not seconds).
STRATEGY_KINDS = ("protocol", "surrogate", "dfn")


@dataclass(frozen=True)
class Strategy:
    """A way to charge, as :func:`charge` runs it.

    Attributes
    ----------
    name : str
        The key in :data:`STRATEGIES` (what the CLI, the sweep and ``pareto.csv`` call it).
    description : str
        One line for help texts.
    kind : str
        One of :data:`STRATEGY_KINDS`: ``"protocol"`` (CC-CV, MSCC), ``"surrogate"``
        (the MPC strategies, which plan on the surrogate) or ``"dfn"`` (the offline
        optimisations on the DFN itself).
    run : callable
        ``run(plant, problem, **options)``: the charge.
    forwards : callable, optional
        Where ``run`` passes the keyword options it does not name itself
        (``run``'s ``**options``), e.g. :func:`closed_loop`.
    """

    name: str
    description: str
    kind: str
    run: Callable = field(repr=False)
    forwards: Callable | None = field(default=None, repr=False)

    def __post_init__(self):
        if self.kind not in STRATEGY_KINDS:
            raise ValueError(f"kind must be one of {STRATEGY_KINDS}, got {self.kind!r}")

    @property
    def options(self) -> frozenset:
        """The keyword options of :func:`charge` it takes besides the plant and the problem:
        the keywords of :attr:`run`'s signature, and of :attr:`forwards`'s where ``run``
        passes its ``**options`` on (so an option added to either cannot be missed)."""
        return _keywords(self.run, self.forwards)

    @property
    def interactive(self) -> bool:
        """Whether a charge takes seconds (the CLI's ``charge``, the explorer, the lifetime
        projection offer it) rather than minutes (the offline DFN optimisations)."""
        return self.kind != "dfn"

    @property
    def needs_surrogate(self) -> bool:
        """Whether the strategy plans on the surrogate (the surrogate strategies, and
        DFN*, which starts from a closed loop's profile)."""
        return "surrogate" in self.options


def _keywords(run, forwards=None) -> frozenset:
    """The keyword parameters (those with a default) of ``run``, and of ``forwards`` if
    ``run`` takes ``**options``."""
    import inspect

    named, rest = set(), False
    for p in inspect.signature(run).parameters.values():
        if p.kind is p.VAR_KEYWORD:
            rest = True
        elif p.default is not p.empty and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY):
            named.add(p.name)
    named -= {"problem"}  # charge's own argument, never an option
    if rest:
        if forwards is None:
            raise ValueError(f"{run.__name__} takes **options: name where they go (forwards)")
        named |= _keywords(forwards)
    return frozenset(named)


def _run_protocol(name):
    def run(plant, problem):
        return protocol_charge(plant, problem, name)

    return run


def _run_offline_surrogate(plant, problem, surrogate=None, soc0_guess=None, planner_options=None):
    from agecharge_edu.charging.mpc import MPCSettings, ShrinkingHorizonMPC

    settings = MPCSettings.of(planner_options)
    mpc = ShrinkingHorizonMPC(fresh_surrogate(surrogate), problem, settings)
    return offline_surrogate(plant, mpc, soc0_guess=soc0_guess)


def _run_closed_loop(plant, problem, surrogate=None, planner_options=None, **options):
    from agecharge_edu.charging.mpc import MPCSettings, ShrinkingHorizonMPC
    from agecharge_edu.estimation.designs import design_of

    observer = options.get("observer")
    settings = MPCSettings.of(planner_options)
    if surrogate is None or (
        isinstance(surrogate, str) and surrogate == design_of(observer).surrogate_kind
    ):  # the charger's own models, chosen on what it measures at rest
        make = AdaptivePlanner(fresh_models(observer), problem, settings)
        return closed_loop(plant, make, problem=problem, **options)
    mpc = ShrinkingHorizonMPC(fresh_surrogate(surrogate, observer), problem, settings)
    return closed_loop(plant, mpc, **options)


def _closed_loop_keywords(
    plant, mpc, learned=None, progress=None, observer=None, gamma=1.0, soc0_guess=None,
    soc_std=0.02, rest_s=60, fade_s=600.0, plating_margin=0.4, intersample=None,
    voltage_noise_V=0.0, current_bias_A=0.0, seed=0,
):  # fmt: skip  # placeholder until the options are declared
    pass


def _run_offline_dfn(plant, problem):
    from agecharge_edu.charging.offline_dfn import offline_dfn

    return offline_dfn(plant, problem)


def _run_offline_dfn_star(plant, problem, initial_currents=None, surrogate=None):
    from agecharge_edu.charging.offline_dfn import offline_dfn_star

    if initial_currents is None:  # DFN* starts from the closed loop at gamma = 0.995
        start = _run_closed_loop(plant, problem, surrogate=surrogate, gamma=0.995)
        initial_currents = start.trajectory.current[1:]
    return offline_dfn_star(plant, problem, initial_currents)


@deterministic
def charge(strategy: str, plant: DFN, problem: ChargingProblem, **options) -> ChargeResult:
    """Charge ``plant`` with one strategy: the entry point of the CLI, the sweep, the
    explorer and the lifetime projection.

    Parameters
    ----------
    strategy : str
        A key of :data:`STRATEGIES`.
    plant : DFN
        The plant to charge (the "real" battery).
    problem : ChargingProblem
        What to deliver; checked first (:meth:`ChargingProblem.check`).
    **options
        The strategy's own options (:attr:`Strategy.options`), e.g. ``surrogate``
        (a :class:`~agecharge_edu.surrogate.model.Surrogate`, or a kind of
        :data:`~agecharge_edu.surrogate.model.SURROGATE_KINDS`; default the fresh cell's
        SOC-scheduled one, the paper's for ``observer="paper"``, identified once and
        cached; the closed loop with its default kind plans on what its charger
        measured at rest: the scheduled surrogates of several temperatures blended on
        the measured temperature, counting with what it learnt of the cell, see
        :func:`~agecharge_edu.charging.charger.closed_loop`; a Surrogate object is
        planned on as it is), ``gamma`` and
        ``observer`` for the closed loop, ``soc0_guess``, the sensor perturbations
        and ``learned`` (what an earlier charge learnt) of :func:`closed_loop`,
        ``initial_currents`` for DFN*, and for the two
        surrogate planners ``planner_options``: settings of
        :class:`agecharge_edu.charging.mpc.ShrinkingHorizonMPC` (e.g. ``{"loss_model":
        "quadratic"}``, a faster subproblem, or ``{"real_time": True}``; default its
        exact SCP). An option the strategy does not take is an error, not ignored.

    Returns
    -------
    ChargeResult

    Raises
    ------
    ValueError
        An unknown strategy or an option it does not take.
    InfeasibleProblemError
        ``problem.soc_final`` cannot be reached at its current cap.

    Examples
    --------
    >>> from agecharge_edu.plant.dfn import DFN
    >>> plant = DFN()
    >>> problem = ChargingProblem.from_minutes(30, soc0=0.6)  # a short charge: quick
    >>> result = charge("cccv", plant, problem)
    >>> result.status, round(result.final_soc, 2)
    ('ok', 0.9)
    """
    if strategy not in STRATEGIES:
        raise ValueError(f"strategy must be one of {tuple(STRATEGIES)}, got {strategy!r}")
    entry = STRATEGIES[strategy]
    unknown = sorted(set(options) - entry.options)
    if unknown:
        takes = ", ".join(sorted(entry.options)) or "no options"
        raise ValueError(f"strategy {strategy!r} does not take {unknown}; it takes {takes}")
    if not isinstance(problem, ChargingProblem):
        raise ValueError(f"problem must be a ChargingProblem, got {type(problem).__name__}")
    problem.check(plant.capacity_Ah)
    return entry.run(plant, problem, **options)


def offline_surrogate(
    plant: DFN, mpc: ShrinkingHorizonMPC, soc0_guess: float | None = None, margins=None
) -> ChargeResult:
    """One plan at ``t = 0`` on the surrogate, applied open loop to the DFN.

    Parameters
    ----------
    plant : DFN
    mpc : ShrinkingHorizonMPC
        The planner; the plan backs off the bounds by its surrogate's validation error
        (:class:`~agecharge_edu.charging.margins.MarginPolicy` without an observer).
    soc0_guess : float, optional
        The SOC the plan starts from (default the true ``problem.soc0``): a wrong
        one is never corrected.
    margins : Margins, optional
        The plan's margins (default: :class:`~agecharge_edu.charging.margins.MarginPolicy`'s
        for an open-loop plan, the validation back-off).

    Returns
    -------
    ChargeResult
        With the surrogate's open-loop SOC and voltage as the "estimates".
    """
    from agecharge_edu.charging.margins import MarginPolicy

    start = time.perf_counter()
    surrogate, problem = mpc.surrogate, mpc.problem
    x0 = surrogate.rest_state(problem.soc0 if soc0_guess is None else float(soc0_guess))
    if margins is None:
        margins = MarginPolicy(surrogate, problem).margins()
    plan = mpc.plan(x0, 0, margins=margins)
    profile = np.repeat(plan.currents, mpc.steps)
    traj = plant.simulate(profile, dt=problem.dt, soc0=problem.soc0)
    return ChargeResult(
        strategy="offline-surrogate",
        gamma=None,
        problem=problem,
        trajectory=traj,
        soc_est=plan.predicted.soc,
        voltage_est=plan.predicted.voltage,
        charge_time_s=float(traj.time[-1]),
        wall_time_s=time.perf_counter() - start,
        plan_times_s=np.array([plan.solve_time_s]),
        fallbacks=0 if plan.ok else 1,
        first_plan=plan,
    )


def protocol_charge(plant: DFN, problem: ChargingProblem, protocol: str = "cccv") -> ChargeResult:
    """A CC-CV or MSCC charge lasting ``problem.t_final_s`` (to ``soc_final``).

    Parameters
    ----------
    plant : DFN
    problem : ChargingProblem
        Its ``t_final_s``, ``soc0``, ``soc_final`` and ``i_max_A`` (the largest CC
        current searched) are used.
    protocol : str
        A strategy of kind ``"protocol"`` (:func:`strategies_of`): ``"cccv"`` or ``"mscc"``.

    Returns
    -------
    ChargeResult
        Its :attr:`~ChargeResult.status` says whether the DFN reached ``soc_final``.
    """
    from agecharge_edu.charging.protocols import TIME_SOLVERS

    protocols = strategies_of("protocol")
    if protocol not in protocols:
        raise ValueError(f"protocol must be one of {protocols}, got {protocol!r}")
    start = time.perf_counter()
    helper = TIME_SOLVERS[protocol]
    kwargs = {} if problem.i_max_A is None else {"i_max_A": problem.i_max_A}
    run = helper(
        plant, problem.t_final_s, soc0=problem.soc0, soc_target=problem.soc_final, **kwargs
    )
    traj = run.trajectory
    return ChargeResult(
        strategy=protocol,
        gamma=None,
        problem=problem,
        trajectory=traj,
        soc_est=None,
        voltage_est=None,
        charge_time_s=float(run.charge_time_s),
        wall_time_s=time.perf_counter() - start,
    )


#: Every charging strategy, in Fig. 4's legend order.
STRATEGIES = {
    s.name: s
    for s in (
        Strategy("cccv", "CC-CV of the same duration", "protocol", _run_protocol("cccv")),
        Strategy("mscc", "multi-stage CC of the same duration", "protocol", _run_protocol("mscc")),
        Strategy(
            "offline-surrogate",
            "one plan on the surrogate at t = 0, applied open loop",
            "surrogate",
            _run_offline_surrogate,
        ),
        Strategy(
            "closed-loop",
            "the paper's MPC with the observer in the loop (Fig. 2)",
            "surrogate",
            _run_closed_loop,
            forwards=_closed_loop_keywords,
        ),
        Strategy("offline-dfn", "the optimum on the DFN itself (minutes)", "dfn", _run_offline_dfn),
        Strategy(
            "offline-dfn-star",
            "the DFN optimum started from the closed loop at gamma = 0.995 (minutes)",
            "dfn",
            _run_offline_dfn_star,
        ),
    )
}


def strategies_of(*kinds: str) -> tuple:
    """The names of the strategies of some kinds, in :data:`STRATEGIES`' order.

    Parameters
    ----------
    *kinds : str
        Of :data:`STRATEGY_KINDS`, e.g. ``"protocol"``.

    Returns
    -------
    tuple of str
        E.g. CC-CV and MSCC for ``"protocol"``.
    """
    unknown = [k for k in kinds if k not in STRATEGY_KINDS]
    if unknown:
        raise ValueError(f"kinds must be of {STRATEGY_KINDS}, got {unknown}")
    return tuple(name for name, s in STRATEGIES.items() if s.kind in kinds)


def interactive_strategies() -> tuple:
    """The strategies that take seconds, not minutes (:attr:`Strategy.interactive`): what
    the CLI's ``charge``, the explorer and the lifetime projection offer.

    Returns
    -------
    tuple of str
        In :data:`STRATEGIES`' order.
    """
    return tuple(name for name, s in STRATEGIES.items() if s.interactive)


def charge_table(results, capacity_Ah: float):
    """One row per charge: DFN ``Q_l``, final SOC, its status and the largest bound
    violations.

    Parameters
    ----------
    results : sequence of ChargeResult
    capacity_Ah : float
        For ``Q_l`` in % of capacity.

    Returns
    -------
    pandas.DataFrame
        Columns ``strategy``, ``t_final_min``, ``i_max_A``, ``Q_l [mAh]``,
        ``Q_l [%]``, ``final SOC``, ``status`` (:attr:`ChargeResult.status`: ``ok``
        or why the target SOC was missed), one ``max <output> violation`` per
        bounded output, and ``wall [s]``.
    """
    import pandas as pd

    rows = []
    for res in results:
        row = {
            "strategy": res.label,
            "t_final_min": res.charge_time_s / 60.0,
            "i_max_A": None if res.problem is None else res.problem.i_max_A,
            "Q_l [mAh]": 1e3 * res.q_loss_Ah,
            "Q_l [%]": 100.0 * res.q_loss_Ah / capacity_Ah,
            "final SOC": res.final_soc,
            "status": res.status,
        }
        for name, value in res.max_violation.items():
            row[f"max {name} violation"] = value
        row["wall [s]"] = res.wall_time_s
        rows.append(row)
    return pd.DataFrame(rows)


def current_profiles(
    plant: DFN,
    surrogate: Surrogate,
    t_final_s: float = 67 * 60.0,
    i_max_A: float | None = None,
    gammas=(0.995, 0.999, 1.0),
    n_intervals: int = 100,
) -> list:
    """The charges of Figs. 7 and 8: the offline surrogate plan and the closed loops.

    Parameters
    ----------
    plant, surrogate
    t_final_s : float
        Charge time [s] (the paper's 67 min).
    i_max_A : float, optional
        Current cap (Fig. 8 uses 1C); default none (Fig. 7).
    gammas : sequence of float
        Forgetting factors of the closed loops.
    n_intervals : int

    Returns
    -------
    list of ChargeResult
        The offline surrogate charge first, then one closed loop per ``gamma``, each
        with its own planner (as in the sweep, so the numbers agree).
    """
    problem = ChargingProblem(t_final_s, n_intervals=n_intervals, i_max_A=i_max_A)
    # a fresh planner per charge (charge builds one): the solver's cached state must not
    # couple the charges (with gamma = 0.995 the loop is sensitive to the last bits of a
    # solve)
    results = [charge("offline-surrogate", plant, problem, surrogate=surrogate)]
    results += [charge("closed-loop", plant, problem, surrogate=surrogate, gamma=g) for g in gammas]
    return results
