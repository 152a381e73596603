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

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.result import ChargeResult
from agecharge_edu.plant.trajectory import PlantTrajectory

if TYPE_CHECKING:  # pragma: no cover - annotations only
    from agecharge_edu.charging.mpc import ShrinkingHorizonMPC
    from agecharge_edu.plant.dfn import DFN
    from agecharge_edu.surrogate.model import Surrogate

__all__ = [
    "STRATEGIES",
    "STRATEGY_KINDS",
    "RestReading",
    "Strategy",
    "charge",
    "charge_table",
    "closed_loop",
    "current_profiles",
    "interactive_strategies",
    "offline_surrogate",
    "planner",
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
    if rest:
        if forwards is None:
            raise ValueError(f"{run.__name__} takes **options: name where they go (forwards)")
        named |= _keywords(forwards)
    return frozenset(named)


def _fresh_surrogate(surrogate, observer=None):
    """The surrogate a strategy plans on: the one given, or the fresh cell's of the kind
    named (identified once, then cached on disk), by default the SOC-scheduled one, and
    the paper's for the paper's own filter (``observer="paper"``). The strategies plan
    on the fresh cell's model whatever the plant, since the mismatch is the point of the
    robustness studies."""
    from agecharge_edu.surrogate.model import SURROGATE_KINDS, Surrogate

    if isinstance(surrogate, Surrogate):
        return surrogate
    if surrogate is None:
        from agecharge_edu.estimation.designs import default_surrogate_kind

        surrogate = default_surrogate_kind(observer)
    if surrogate not in SURROGATE_KINDS:
        raise ValueError(
            f"surrogate must be a Surrogate or one of {SURROGATE_KINDS}, got {surrogate!r}"
        )
    from agecharge_edu.plant.dfn import DFN
    from agecharge_edu.surrogate.identification import identify

    return identify(DFN(), kind=surrogate)


def _run_protocol(name):
    def run(plant, problem):
        return protocol_charge(plant, problem, name)

    return run


def _planner_options(options) -> dict:
    """``planner_options`` checked: settings of :class:`~agecharge_edu.charging.mpc.ShrinkingHorizonMPC`."""
    if options is None:
        return {}
    import inspect

    from agecharge_edu.charging.mpc import ShrinkingHorizonMPC

    settable = set(inspect.signature(ShrinkingHorizonMPC).parameters) - {
        "surrogate",
        "problem",
        "backoff",  # the planner's own (planner)
    }
    if not isinstance(options, dict):
        raise ValueError(f"planner_options must be a dict, got {options!r}")
    unknown = sorted(set(options) - settable)
    if unknown:
        raise ValueError(
            f"planner_options: {unknown} is not a planner setting; use {sorted(settable)}"
        )
    return dict(options)


def _run_offline_surrogate(plant, problem, surrogate=None, soc0_guess=None, planner_options=None):
    options = _planner_options(planner_options)
    mpc = planner(_fresh_surrogate(surrogate), problem, **options)  # open loop: no observer
    return offline_surrogate(plant, mpc, soc0_guess=soc0_guess)


def _run_closed_loop(
    plant, problem, surrogate=None, gamma=1.0, observer=None, planner_options=None, **options
):
    from agecharge_edu.estimation.designs import DEFAULT_OBSERVER

    observer = DEFAULT_OBSERVER if observer is None else observer
    settings = _planner_options(planner_options)
    if surrogate is None:  # the charger's own models, chosen on what it measures at rest
        make = _AdaptedPlanner(_fresh_models(observer), problem, observer, settings)
        return closed_loop(plant, make, gamma=gamma, observer=observer, problem=problem, **options)
    mpc = planner(_fresh_surrogate(surrogate, observer), problem, observer, **settings)
    return closed_loop(plant, mpc, gamma=gamma, observer=observer, **options)


def _fresh_models(observer):
    """The models a default closed loop chooses from: the fresh cell's surrogates at
    several temperatures (:class:`agecharge_edu.surrogate.thermal.ThermalSurrogate`),
    blended on the measured temperature, for the scheduled surrogate; the paper's ARX
    (one temperature: its states differ between identifications, so it does not
    blend) for the paper's designs."""
    from agecharge_edu.estimation.designs import default_surrogate_kind

    if default_surrogate_kind(observer) != "scheduled":
        return _fresh_surrogate(None, observer)
    from agecharge_edu.surrogate.thermal import thermal_surrogate

    return thermal_surrogate()


class _AdaptedPlanner:
    """The planner of a default closed loop, built on what the charger measured at rest
    (:class:`RestReading`): the temperature blend of ``models`` at the measured
    temperature, counting with the learned capacity."""

    def __init__(self, models, problem, observer, settings):
        self.models, self.problem, self.observer, self.settings = (
            models,
            problem,
            observer,
            settings,
        )

    @property
    def capacity_Ah(self) -> float:
        """The models' (fresh) capacity: the prior of the learned one."""
        return float(self.models.capacity_Ah)

    @property
    def cell(self):
        """The fresh cell the models were identified on (its rest map ages)."""
        from agecharge_edu.plant.cells import chen2020

        return getattr(self.models, "cell", None) or chen2020()

    def __call__(self, rest: RestReading) -> ShrinkingHorizonMPC:
        from agecharge_edu.surrogate.adapt import with_ageing, with_capacity
        from agecharge_edu.surrogate.model import Surrogate

        models, learned = self.models, rest.learned
        surrogate = models if isinstance(models, Surrogate) else models.at(rest.temperature_K)
        if learned.lithium_loss_Ah > 0:  # the aged cell's rest map and capacity
            surrogate = with_ageing(surrogate, self.cell, learned.lithium_loss_Ah)
        else:
            surrogate = with_capacity(surrogate, learned.capacity_Ah)
        return planner(surrogate, self.problem, self.observer, **self.settings)


def _run_offline_dfn(plant, problem):
    from agecharge_edu.charging.offline_dfn import offline_dfn

    return offline_dfn(plant, problem)


def _run_offline_dfn_star(plant, problem, initial_currents=None, surrogate=None):
    from agecharge_edu.charging.offline_dfn import offline_dfn_star

    if initial_currents is None:  # DFN* starts from the closed loop at gamma = 0.995
        start = _run_closed_loop(plant, problem, surrogate=surrogate, gamma=0.995)
        initial_currents = start.trajectory.current[1:]
    return offline_dfn_star(plant, problem, initial_currents)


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
        cached), ``gamma`` and
        ``observer`` for the closed loop, ``soc0_guess``, the sensor perturbations
        of :func:`closed_loop`, ``initial_currents`` for DFN*, and for the two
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


def _validation_backoff(surrogate, bounds, exclude=()) -> dict:
    """The back-off of ``bounds`` for ``surrogate``: its worst validation error in each
    bound's unsafe direction (:func:`agecharge_edu.surrogate.validation.backoff_from`), on
    the validation run cached on disk; :func:`planner`'s and the closed loop's prior."""
    from agecharge_edu.surrogate.validation import backoff_from, cached_error_range

    return backoff_from(cached_error_range(surrogate), bounds, exclude)


def planner(
    surrogate: Surrogate, problem: ChargingProblem, observer: str | None = None, **kwargs
) -> ShrinkingHorizonMPC:
    """The shrinking-horizon MPC of a surrogate strategy, with its constraint back-off.

    The surrogate errs, so a plan that only just keeps the surrogate's outputs inside
    the bounds takes the DFN's outside them: the offline plan at 60 min takes the
    DFN 12 mV over 4.2 V. A bounded output is therefore kept inside its bound by the
    surrogate's worst error on the validation profile
    (:func:`agecharge_edu.surrogate.validation.backoff_from` of
    :func:`~agecharge_edu.surrogate.validation.cached_error_range`, Fig. 3, on the nominal
    ``DFN()``: 20 mV for the voltage), with two exceptions:

    * where the observer measures the error instead: with the ``"disturbance"``
      observer (a design whose
      :attr:`~agecharge_edu.estimation.designs.ObserverDesign.disturbance` is set) the
      voltage prediction is corrected by the estimated disturbance (offset-free MPC),
      so the voltage gets no back-off;
    * the plating bound on ``eta2``: its worst validation error (31 mV, the
      surrogate's ``eta2`` too high) arises at low SOC and high current, far from
      where the bound binds, and a back-off of that size leaves the closed loop at
      SOC 0.853 at 60 min (``python benchmarks/observers.py``), while without it the
      DFN's ``eta2`` comes within 1.3 mV of the bound at worst over the whole sweep
      (``pareto.csv`` reports it for every charge).

    The paper's planner has no back-off (``observer="paper"``), so its charges
    reproduce the paper's. The DFN's own worst violation is reported for every
    charge (:attr:`ChargeResult.max_violation`).

    Parameters
    ----------
    surrogate : Surrogate
    problem : ChargingProblem
    observer : str, optional
        The closed loop's observer design (:data:`agecharge_edu.estimation.designs.OBSERVER_DESIGNS`);
        None for the open-loop (offline) plan.
    **kwargs
        Passed to :class:`agecharge_edu.charging.mpc.ShrinkingHorizonMPC`.

    Returns
    -------
    ShrinkingHorizonMPC
    """
    from agecharge_edu.charging.mpc import ShrinkingHorizonMPC
    from agecharge_edu.estimation.designs import DESIGNS, OBSERVER_DESIGNS

    if observer is not None and observer not in OBSERVER_DESIGNS:
        raise ValueError(f"observer must be one of {OBSERVER_DESIGNS} or None, got {observer!r}")
    if observer == "paper":
        backoff = {}
    else:
        offset_free = observer is not None and DESIGNS[observer].disturbance
        exclude = ("eta2", "voltage") if offset_free else ("eta2",)
        backoff = _validation_backoff(surrogate, problem.output_bounds, exclude)
    return ShrinkingHorizonMPC(surrogate, problem, backoff=backoff, **kwargs)


@dataclass(frozen=True, eq=False)
class RestReading:
    """What the charger measures while the cell rests before a charge.

    Attributes
    ----------
    temperature_K : float
        The cell temperature (:attr:`agecharge_edu.plant.trajectory.PlantOutputs.temperature_K`).
    voltage : ndarray
        The voltage readings of the rest, one a second [V].
    current : ndarray
        The current sensor's readings of the rest [A]: the true current is zero, so
        they are its bias and noise.
    learned : agecharge_edu.estimation.drift.DriftEstimate
        The current-sensor bias and the capacity after learning from this rest
        (:meth:`agecharge_edu.estimation.drift.DriftFilter.at_rest`).
    """

    temperature_K: float
    voltage: np.ndarray
    current: np.ndarray
    learned: object


def closed_loop(
    plant: DFN,
    mpc,
    gamma: float = 1.0,
    soc0_guess: float | None = None,
    soc_std: float = 0.02,
    progress=None,
    voltage_noise_V: float = 0.0,
    current_bias_A: float = 0.0,
    seed: int = 0,
    observer: str | None = None,
    fade_s: float = 600.0,
    learned=None,
    learn: bool = True,
    rest_s: int = 60,
    problem: ChargingProblem | None = None,
) -> ChargeResult:
    """Charge the DFN with the shrinking-horizon MPC and the EKF in the loop (Fig. 2).

    The charge starts with a rest of ``rest_s`` seconds, which the charger measures:
    the cell temperature, the rest voltage (the observer's SOC at the start,
    :meth:`agecharge_edu.estimation.designs.SurrogateEKF.start`) and the current
    sensor's readings at zero current, which measure its bias
    (:class:`agecharge_edu.estimation.drift.DriftFilter`): from then on the bias
    is subtracted from every reading. The rest is the one excitation that tells a
    sensor bias from a capacity error (:mod:`agecharge_edu.estimation.drift`); it is
    the existing pause before a charge, not part of ``t_f``.

    Parameters
    ----------
    plant : DFN
    mpc : ShrinkingHorizonMPC or callable
        The planner: its surrogate and problem are the charge's (build it with
        :func:`planner` for ``observer``, or use :func:`charge`, which does). A
        callable is called with the :class:`RestReading` and returns the planner:
        :func:`charge` passes one that blends the surrogates of several temperatures
        on the measured temperature and counts with the learned capacity; then
        ``problem`` is required.
    gamma : float
        Forgetting factor of the EKF.
    soc0_guess : float, optional
        The observer's initial SOC (default the true ``problem.soc0``).
    soc_std : float
        The observer's prior SOC standard deviation.
    progress : callable, optional
        Called with the number of intervals done (e.g. a tqdm ``update``).
    voltage_noise_V : float
        Standard deviation of white Gaussian noise on the voltage the EKF measures
        (the robustness study; 0 = a perfect sensor).
    current_bias_A : float
        Offset of the current sensor: it reads ``I + current_bias_A`` while the
        plant receives ``I`` (at rest too).
    seed : int
        Seed of the voltage noise.
    observer : str, optional
        The observer design (:class:`agecharge_edu.estimation.designs.SurrogateEKF`):
        default the offset-free ``"disturbance"`` filter, which starts from the
        rest voltage and corrects the MPC's voltage prediction with its estimated
        disturbance (:data:`agecharge_edu.estimation.designs.DEFAULT_OBSERVER`, also for
        None); ``"paper"`` is the paper's filter, as in its Figs. 5-6.
    fade_s : float
        With the ``"disturbance"`` observer: how long the estimated voltage
        disturbance is trusted ahead [s]. The MPC's voltage prediction ``tau``
        seconds ahead is corrected by ``b + (d - b) exp(-tau / fade_s)``: the
        measured ``d`` now, fading into the offline plan's back-off ``b`` (the
        surrogate's worst validation error) for the far future, since the
        surrogate's error changes along a charge (validation: -20 to +6 mV).
    learned : agecharge_edu.estimation.drift.DriftEstimate, optional
        What earlier charges learned (a previous result's ``info["learned"]``): the
        prior of the bias and the capacity. Default: no bias (100 mA standard
        deviation) and the surrogate's capacity.
    learn : bool
        Learn the bias at the rest (default). False: take the readings as they are
        (the loop of version 0.8).
    rest_s : int
        Seconds of rest measured before the charge (>= 1).
    problem : ChargingProblem, optional
        The charge's problem, when ``mpc`` is a callable.

    Returns
    -------
    ChargeResult
        Its ``info`` holds the ``observer``, the planner's ``backoff``, the
        ``temperature_K`` measured, the surrogate planned on (``surrogate``) and
        ``learned``, the :class:`~agecharge_edu.estimation.drift.DriftEstimate` to
        pass to the next charge.

    Notes
    -----
    If a plan fails, the previous plan (or the constant-current guess) is applied
    and counted in ``fallbacks``; only a failure of the plant itself
    (:class:`agecharge_edu.plant.trajectory.PlantError`) leaves the loop. The default planner is
    :func:`planner` for ``observer``.
    """
    start = time.perf_counter()
    if not (isinstance(voltage_noise_V, (int, float)) and 0.0 <= voltage_noise_V < 0.1):
        raise ValueError(f"voltage_noise_V must lie in [0, 0.1) V, got {voltage_noise_V!r}")
    if not (isinstance(current_bias_A, (int, float)) and math.isfinite(current_bias_A)):
        raise ValueError(f"current_bias_A must be a finite current [A], got {current_bias_A!r}")
    if not (isinstance(fade_s, (int, float)) and fade_s > 0):
        raise ValueError(f"fade_s must be a positive number of seconds, got {fade_s!r}")
    if not (isinstance(rest_s, (int, np.integer)) and rest_s >= 1):
        raise ValueError(f"rest_s must be a positive whole number of seconds, got {rest_s!r}")
    if not isinstance(learn, (bool, np.bool_)):
        raise ValueError(f"learn must be True or False, got {learn!r}")
    from agecharge_edu.charging.mpc import ShrinkingHorizonMPC
    from agecharge_edu.estimation.designs import (
        DEFAULT_OBSERVER,
        DESIGNS,
        OBSERVER_DESIGNS,
        SurrogateEKF,
    )
    from agecharge_edu.estimation.drift import DriftEstimate, DriftFilter

    observer = DEFAULT_OBSERVER if observer is None else observer
    if observer not in OBSERVER_DESIGNS:
        raise ValueError(f"observer must be one of {OBSERVER_DESIGNS}, got {observer!r}")
    if isinstance(mpc, ShrinkingHorizonMPC):
        problem, capacity = mpc.problem, mpc.surrogate.capacity_Ah
    elif callable(mpc):
        if not isinstance(problem, ChargingProblem):
            raise ValueError("problem must be given (a ChargingProblem) when mpc is a callable")
        capacity = getattr(mpc, "capacity_Ah", None)
    else:
        raise ValueError(f"mpc must be a ShrinkingHorizonMPC or a callable, got {mpc!r}")
    if learned is not None and not isinstance(learned, DriftEstimate):
        raise ValueError(f"learned must be a DriftEstimate or None, got {learned!r}")
    rng = np.random.default_rng(seed)
    guess = problem.soc0 if soc0_guess is None else float(soc0_guess)
    state = plant.initial_state(problem.soc0)
    outputs = [plant.rest_outputs(state)]
    # the rest, read once a second before the charge starts: voltage, temperature and
    # the current sensor at zero current
    rest_v = np.full(rest_s, outputs[0].voltage)
    if voltage_noise_V > 0:
        rest_v = rest_v + rng.normal(0.0, voltage_noise_V, rest_v.size)
    rest_i = np.full(rest_s, 0.0 + current_bias_A)
    if learned is None:
        if capacity is None:
            raise ValueError("a callable mpc must have capacity_Ah (the prior), or give learned")
        learned = DriftEstimate.prior(capacity)
    if learn:
        learned = DriftFilter(learned).at_rest(rest_i)
    bias = learned.current_bias_A if learn else 0.0
    rest = RestReading(
        getattr(outputs[0], "temperature_K", 298.15), rest_v, rest_i, learned
    )  # TEMP
    if not isinstance(mpc, ShrinkingHorizonMPC):
        mpc = mpc(rest)
        if not isinstance(mpc, ShrinkingHorizonMPC) or mpc.problem is not problem:
            raise ValueError("the callable mpc must return a ShrinkingHorizonMPC for problem")
    surrogate = mpc.surrogate
    ekf = SurrogateEKF(surrogate, observer, gamma=gamma, soc0=guess, soc_std=soc_std)
    ekf.start(rest_v)
    soc_est = [ekf.soc]
    volt_est = [float(surrogate.h(ekf.soc)[0]) + ekf.voltage_offset]
    currents = mpc.initial_guess(ekf.soc)
    plan_times, fallbacks, first = [], 0, None
    fade = DESIGNS[observer].disturbance and "voltage" in problem.output_bounds
    if fade:
        bound = {"voltage": problem.output_bounds["voltage"]}
        prior = _validation_backoff(surrogate, bound)
        tau = np.arange(int(mpc.steps.sum())) * problem.dt
        decay = np.exp(-tau / fade_s)
    for i, steps in enumerate(mpc.steps):
        offset = None
        if fade:  # eq. (12) + d: the disturbance now, fading into the validation prior
            b = prior["voltage"]
            offset = {"voltage": b + (ekf.voltage_offset - b) * decay[: int(mpc.steps[i:].sum())]}
        try:
            plan = mpc.plan(ekf.state, i, warm=currents, output_offset=offset)
        except Exception:  # noqa: BLE001 - any planner failure falls back (and is counted)
            plan = None
        if plan is not None:
            plan_times.append(plan.solve_time_s)
            first = plan if first is None else first
        if plan is None or not plan.ok:
            fallbacks += 1  # keep the previous plan (already shifted: indices are absolute)
        else:
            currents = plan.currents
        current = float(currents[i])
        for _ in range(int(steps)):
            state, out = plant.step(state, current, problem.dt)
            measured = out.current_A + current_bias_A - bias  # the sensor, bias removed
            noise = rng.normal(0.0, voltage_noise_V) if voltage_noise_V > 0 else 0.0
            ekf.update(measured, out.voltage + noise)
            outputs.append(out)
            soc_est.append(ekf.soc)
            volt_est.append(ekf.voltage(measured))
        if progress is not None:
            progress(1)
    traj = PlantTrajectory.from_outputs(outputs, state)
    return ChargeResult(
        strategy="closed-loop",
        gamma=float(gamma),
        problem=problem,
        trajectory=traj,
        soc_est=np.array(soc_est),
        voltage_est=np.array(volt_est),
        charge_time_s=float(traj.time[-1]),
        wall_time_s=time.perf_counter() - start,
        plan_times_s=np.array(plan_times),
        fallbacks=fallbacks,
        first_plan=first,
        info=dict(
            observer=observer,
            backoff=dict(mpc.backoff),
            temperature_K=float(rest.temperature_K),
            surrogate=surrogate.description,
            learned=learned,
        ),
    )


def offline_surrogate(
    plant: DFN, mpc: ShrinkingHorizonMPC, soc0_guess: float | None = None
) -> ChargeResult:
    """One plan at ``t = 0`` on the surrogate, applied open loop to the DFN.

    Parameters
    ----------
    plant, mpc
        As :func:`closed_loop` (build ``mpc`` with :func:`planner` and no observer).
    soc0_guess : float, optional
        The SOC the plan starts from (default the true ``problem.soc0``): a wrong
        one is never corrected.

    Returns
    -------
    ChargeResult
        With the surrogate's open-loop SOC and voltage as the "estimates".
    """
    start = time.perf_counter()
    surrogate, problem = mpc.surrogate, mpc.problem
    x0 = surrogate.rest_state(problem.soc0 if soc0_guess is None else float(soc0_guess))
    plan = mpc.plan(x0, 0)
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
            forwards=closed_loop,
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
