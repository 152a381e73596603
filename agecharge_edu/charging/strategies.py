"""Charging the DFN plant: the strategies, one entry point, and one result type.

:func:`charge` runs any strategy of :data:`STRATEGIES` on a plant for a ``ChargingProblem``;
the CLI, the sweep, the explorer and the lifetime projection all call it. This module
registers the built-ins (Fig. 4's legend order): ``"cccv"``, ``"mscc"``,
``"offline-surrogate"`` (Khalik et al. 2021), ``"closed-loop"`` (Fig. 2), ``"offline-dfn"``
and ``"offline-dfn-star"``; a new one is one :func:`register` call.
"""

from __future__ import annotations

import time
from dataclasses import fields, replace
from typing import TYPE_CHECKING

import numpy as np

from agecharge_edu.charging.charger import (
    AdaptivePlanner,
    ChargerSettings,
    Sensors,
    closed_loop,
    fresh_models,
    fresh_surrogate,
)
from agecharge_edu.charging.margins import MarginSettings
from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.registry import (
    DEFAULT_STRATEGY,
    STRATEGIES,
    STRATEGY_KINDS,
    Strategy,
    Variant,
    interactive_strategies,
    reference_strategy,
    register,
    strategies_of,
)
from agecharge_edu.charging.result import ChargeResult
from agecharge_edu.config import deterministic

if TYPE_CHECKING:  # pragma: no cover - annotations only
    from agecharge_edu.charging.mpc import ShrinkingHorizonMPC
    from agecharge_edu.plant.dfn import DFN
    from agecharge_edu.surrogate.model import Surrogate

__all__ = [
    "DEFAULT_STRATEGY",
    "GAMMAS",
    "STRATEGIES",
    "STRATEGY_KINDS",
    "Strategy",
    "reference_strategy",
    "register",
    "charge",
    "charge_table",
    "closed_loop",
    "current_profiles",
    "interactive_strategies",
    "offline_surrogate",
    "protocol_charge",
    "protocol_result",
    "strategies_of",
]


#: The paper's forgetting factors of the closed loop (Figs. 4-7).
GAMMAS = (1.0, 0.999, 0.995)
#: Them in Fig. 7's order.
_FIG7_GAMMAS = tuple(sorted(GAMMAS))
#: The forgetting factor of the closed loop DFN* starts from.
DFN_STAR_START_GAMMA = 0.995


def _run_protocol(name):
    def run(plant, problem):  # protocol_charge looked up at each charge
        return protocol_charge(plant, problem, name)

    return run


def _run_offline_surrogate(plant, problem, surrogate=None, soc0_guess=None, planner_options=None):
    from agecharge_edu.charging.mpc import MPCSettings, ShrinkingHorizonMPC

    settings = MPCSettings.of(planner_options)
    mpc = ShrinkingHorizonMPC(fresh_surrogate(surrogate), problem, settings)
    return offline_surrogate(plant, mpc, soc0_guess=soc0_guess)


def _heat_model(plant, problem, heat_model):
    """``(heat model, its error range)`` of a problem with a temperature bound, else Nones.

    Default: identified on the plant's own cooling (``plant.thermal``) and validated there.
    """
    if "temperature_K" not in problem.output_bounds:
        return None, None
    from agecharge_edu.surrogate.heat_model import cached_heat_error_range, identify_heat_model

    thermal = getattr(plant, "thermal", None)
    if thermal is None:
        raise ValueError(
            "problem: a bound on temperature_K needs a thermal plant (DFN(thermal=...)), "
            "whose temperature the charger measures"
        )
    model = identify_heat_model(thermal) if heat_model is None else heat_model
    return model, cached_heat_error_range(model, thermal)


def _run_closed_loop(
    plant, problem, surrogate=None, planner_options=None, heat_model=None, **options
):
    from agecharge_edu.charging.mpc import MPCSettings, ShrinkingHorizonMPC
    from agecharge_edu.estimation.designs import design_of

    observer = options.get("observer")
    settings = MPCSettings.of(planner_options)
    heat, heat_error = _heat_model(plant, problem, heat_model)
    if surrogate is None or (
        isinstance(surrogate, str) and surrogate == design_of(observer).surrogate_kind
    ):  # the charger's own models, chosen on what it measures at rest
        make = AdaptivePlanner(fresh_models(observer), problem, settings, heat, heat_error)
        return closed_loop(plant, make, problem=problem, **options)
    surrogate = fresh_surrogate(surrogate, observer)
    mpc = ShrinkingHorizonMPC(surrogate, problem, settings, heat_model=heat)
    return closed_loop(plant, mpc, **options)


def _run_offline_dfn(plant, problem):
    from agecharge_edu.charging.offline_dfn import offline_dfn

    return offline_dfn(plant, problem)


def _run_offline_dfn_star(plant, problem, initial_currents=None, surrogate=None):
    from agecharge_edu.charging.offline_dfn import offline_dfn_star

    if initial_currents is None:  # DFN* starts from the closed loop
        start = _run_closed_loop(plant, problem, surrogate=surrogate, gamma=DFN_STAR_START_GAMMA)
        initial_currents = start.trajectory.current[1:]
    return offline_dfn_star(plant, problem, initial_currents)


@deterministic
def charge(strategy: str, plant: DFN, problem: ChargingProblem, **options) -> ChargeResult:
    """Charge ``plant`` with one strategy.

    Parameters
    ----------
    strategy : str
        A key of :data:`STRATEGIES`.
    plant : DFN
        The plant to charge.
    problem : ChargingProblem
        What to deliver (:class:`~agecharge_edu.charging.problem.ChargingProblem`);
        checked first.
    **options
        The strategy's own options (:attr:`Strategy.options`), e.g. ``surrogate``,
        ``gamma``, ``observer``, ``initial_currents``, ``planner_options``. An option
        the strategy does not take is an error.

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
    plant: DFN, mpc: ShrinkingHorizonMPC, soc0_guess: float | None = None
) -> ChargeResult:
    """One plan at ``t = 0`` on the surrogate, applied open loop to the DFN.

    The plan backs off the bounds by the surrogate's validation error.

    Parameters
    ----------
    plant : DFN
    mpc : ShrinkingHorizonMPC
    soc0_guess : float, optional
        The SOC the plan starts from (default the true ``problem.soc0``).

    Returns
    -------
    ChargeResult
        With the surrogate's open-loop SOC and voltage as the "estimates".
    """
    from agecharge_edu.charging.margins import MarginPolicy

    start = time.perf_counter()
    surrogate, problem = mpc.surrogate, mpc.problem
    x0 = surrogate.rest_state(problem.soc0 if soc0_guess is None else float(soc0_guess))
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
    protocol : str
        A strategy of kind ``"protocol"``: ``"cccv"`` or ``"mscc"``.

    Returns
    -------
    ChargeResult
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
    return protocol_result(protocol, problem, run, time.perf_counter() - start)


def protocol_result(strategy: str, problem: ChargingProblem, run, wall_time_s: float, **info):
    """The :class:`ChargeResult` of a protocol's run: its trajectory and charge time.

    Parameters
    ----------
    strategy : str
        The result's strategy.
    problem : ChargingProblem
    run : ProtocolCharge
        What the protocol ran.
    wall_time_s : float
    **info
        Kept in the result's ``info``.

    Returns
    -------
    ChargeResult
    """
    return ChargeResult(
        strategy=strategy,
        gamma=None,
        problem=problem,
        trajectory=run.trajectory,
        soc_est=None,
        voltage_est=None,
        charge_time_s=float(run.charge_time_s),
        wall_time_s=wall_time_s,
        info=info,
    )


def _dfn_star_start(case):
    """The sweep case DFN* starts from: the closed loop at :data:`DFN_STAR_START_GAMMA`."""
    return replace(case, strategy="closed-loop", gamma=DFN_STAR_START_GAMMA)


#: The closed loop's options: the fields of its settings, with the planner's.
_CLOSED_LOOP_OPTIONS = frozenset(
    {f.name for cls in (ChargerSettings, MarginSettings, Sensors) for f in fields(cls)}
    - {"margins"}
    | {"learned", "planner_options", "progress", "surrogate", "heat_model"}
)
#: The paper's own filter and planner (lecture 06), beside the fair observer.
_PAPER = "paper"

for _entry in (  # the built-in strategies, in Fig. 4's legend order
    Strategy(
        "cccv",
        "CC-CV of the same duration",
        "protocol",
        _run_protocol("cccv"),
        style=dict(color="k", ls="--", marker="s"),
        figures=True,
        cost=0.7,
    ),
    Strategy(
        "mscc",
        "multi-stage CC of the same duration",
        "protocol",
        _run_protocol("mscc"),
        style=dict(color="0.45", ls="--", marker="D"),
        figures=True,
        cost=1.2,
    ),
    Strategy(
        "offline-surrogate",
        "one plan on the surrogate at t = 0, applied open loop",
        "surrogate",
        _run_offline_surrogate,
        options=frozenset({"planner_options", "soc0_guess", "surrogate"}),
        needs_surrogate=True,
        case_fields=frozenset({"soc0_guess", "surrogate"}),
        style=dict(color="tab:orange", marker="^"),
        figures=True,
        cost=0.5,
    ),
    Strategy(
        "closed-loop",
        "the paper's MPC with the observer in the loop (Fig. 2)",
        "surrogate",
        _run_closed_loop,
        options=_CLOSED_LOOP_OPTIONS,
        needs_surrogate=True,
        case_fields=frozenset(
            {
                "gamma",
                "soc0_guess",
                "voltage_noise_V",
                "current_bias_A",
                "seed",
                "observer",
                "surrogate",
            }
        ),
        label="closed loop",
        style=dict(marker="o"),
        gamma_colors={1.0: "tab:blue", 0.999: "tab:green", 0.995: "tab:red"},
        variants={_PAPER: Variant(", paper's filter", dict(ls="--", marker="s"))},
        figures=True,
        cost=1.5,
    ),
    Strategy(
        "offline-dfn",
        "the optimum on the DFN itself (minutes)",
        "dfn",
        _run_offline_dfn,
        style=dict(color="tab:purple", marker="v"),
        reference=True,
        cost=3.0,
    ),
    Strategy(
        "offline-dfn-star",
        "the DFN optimum started from the closed loop at gamma = 0.995 (minutes)",
        "dfn",
        _run_offline_dfn_star,
        options=frozenset({"initial_currents", "surrogate"}),
        needs_surrogate=True,
        starts_from=_dfn_star_start,
        style=dict(color="tab:pink", ls=":", marker="*"),
        variants={  # DFN* as the paper ran it: from the paper's own closed loop
            _PAPER: Variant("-paper", dict(color="tab:brown", ls="-.", marker="P"), True)
        },
        cost=4.0,
    ),
):
    register(_entry)


def charge_table(results, capacity_Ah: float):
    """One row per charge: DFN ``Q_l``, final SOC, status and the largest bound violations.

    Parameters
    ----------
    results : sequence of ChargeResult
    capacity_Ah : float
        For ``Q_l`` in % of capacity.

    Returns
    -------
    pandas.DataFrame
        Columns ``strategy``, ``t_final_min``, ``i_max_A``, ``Q_l [mAh]``, ``Q_l [%]``,
        ``final SOC``, ``status``, ``max <output> violation`` and ``wall [s]``.
    """
    import pandas as pd

    rows = []
    for res in results:
        summary = res.row(capacity_Ah)
        row = {
            "strategy": res.label,
            "t_final_min": summary["charge_time_min"],
            "i_max_A": None if res.problem is None else res.problem.i_max_A,
            "Q_l [mAh]": 1e3 * summary["q_loss_Ah"],
            "Q_l [%]": summary["q_loss_pct"],
            "final SOC": summary["final_soc"],
            "status": summary["status"],
        }
        for name in res.max_violation:
            row[f"max {name} violation"] = summary[f"max_violation_{name}"]
        row["wall [s]"] = summary["wall_time_s"]
        rows.append(row)
    return pd.DataFrame(rows)


def current_profiles(
    plant: DFN,
    surrogate: Surrogate,
    t_final_s: float = 67 * 60.0,
    i_max_A: float | None = None,
    gammas=None,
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
    gammas : sequence of float, optional
        Forgetting factors of the closed loops (default :data:`GAMMAS`, smallest first).
    n_intervals : int

    Returns
    -------
    list of ChargeResult
        The offline surrogate charge, then one closed loop per ``gamma``.
    """
    problem = ChargingProblem(t_final_s, n_intervals=n_intervals, i_max_A=i_max_A)
    # a fresh planner per charge: the solver's cached state must not couple the charges
    results = [charge("offline-surrogate", plant, problem, surrogate=surrogate)]
    gammas = _FIG7_GAMMAS if gammas is None else gammas
    results += [charge("closed-loop", plant, problem, surrogate=surrogate, gamma=g) for g in gammas]
    return results
