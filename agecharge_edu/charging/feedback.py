"""The closed loop (the paper's Fig. 2) and the planners of the surrogate strategies.

* :func:`planner`: the shrinking-horizon MPC of a surrogate strategy, with its
  constraint back-off;
* :func:`closed_loop`: the charge with the observer in the loop. It starts with a rest
  the charger measures (:class:`RestReading`: the temperature, the rest voltage and
  the current sensor at zero current); :class:`AdaptivePlanner` then builds the plan
  on what it measured: the surrogates of several temperatures blended on the measured
  one (:mod:`agecharge_edu.surrogate.thermal`), counting with what the charger has
  learnt of the cell (:mod:`agecharge_edu.estimation.drift`,
  :mod:`agecharge_edu.surrogate.adapt`);
* :func:`fresh_surrogate`, :func:`fresh_models`: the models a strategy plans on by
  default, identified on the fresh cell (once, then cached).

:func:`agecharge_edu.charging.strategies.charge` is the entry point that runs them.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.result import ChargeResult
from agecharge_edu.config import deterministic
from agecharge_edu.plant.trajectory import PlantTrajectory

if TYPE_CHECKING:  # pragma: no cover - annotations only
    from agecharge_edu.charging.mpc import ShrinkingHorizonMPC
    from agecharge_edu.plant.dfn import DFN
    from agecharge_edu.surrogate.model import Surrogate

__all__ = [
    "PLATING_MARGIN",
    "AdaptivePlanner",
    "RestReading",
    "closed_loop",
    "fresh_models",
    "fresh_surrogate",
    "intersample_dip",
    "planner",
]


def fresh_surrogate(surrogate, observer=None):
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


def fresh_models(observer):
    """The models a default closed loop chooses from: the fresh cell's surrogates at
    several temperatures (:class:`agecharge_edu.surrogate.thermal.ThermalSurrogate`),
    blended on the measured temperature, for the scheduled surrogate; the paper's ARX
    (one temperature: its states differ between identifications, so it does not
    blend) for the paper's designs."""
    from agecharge_edu.estimation.designs import default_surrogate_kind

    if default_surrogate_kind(observer) != "scheduled":
        return fresh_surrogate(None, observer)
    from agecharge_edu.surrogate.thermal import thermal_surrogate

    return thermal_surrogate()


class AdaptivePlanner:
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
        from agecharge_edu.surrogate.validation import remember_error_range

        models, learned = self.models, rest.learned
        if isinstance(models, Surrogate):
            surrogate = models
        else:  # the blend at the measured temperature, validated as its neighbours were
            surrogate = models.at(rest.temperature_K)
            remember_error_range(surrogate, models.error_range(rest.temperature_K))
        if learned.lithium_loss_Ah > 0:  # the aged cell's rest map and capacity
            surrogate = with_ageing(surrogate, self.cell, learned.lithium_loss_Ah)
        else:
            surrogate = with_capacity(surrogate, learned.capacity_Ah)
        return planner(surrogate, self.problem, self.observer, **self.settings)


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


#: The closed loop's plating margin per volt of measured voltage disturbance
#: (:func:`closed_loop`'s ``plating_margin``): tuned on the cell at 20 °C only
#: (:data:`agecharge_edu.studies.robustness.TUNING_CASES`), as the 90th percentile of
#: ``-e_eta2 / e_V`` over the seconds of its 60-min closed loop within 10 mV of the
#: plating bound with ``e_V > 1 mV`` (the surrogate's errors in ``eta2`` and in the
#: voltage); lecture 08 reports the cases held out.
PLATING_MARGIN = 0.4


def intersample_dip(plan, problem: ChargingProblem, name: str = "eta2") -> np.ndarray:
    """How far a plan's 1-s prediction of a lower-bounded output falls between its samples.

    The planner bounds its outputs at the quadrature samples of each interval
    (:func:`agecharge_edu.charging.problem.quadrature`); its 1-s prediction
    (:attr:`agecharge_edu.charging.mpc.Plan.predicted`) shows where the output goes in
    between. Per interval, the dip is the 1-s minimum less the samples' minimum (0 if
    the samples see the minimum).

    Parameters
    ----------
    plan : agecharge_edu.charging.mpc.Plan
    problem : ChargingProblem
        The plan's problem.
    name : str
        The output (default ``"eta2"``, the plating bound).

    Returns
    -------
    ndarray
        One value per second from the start of interval ``plan.k`` (<= 0): the
        interval's dip, the same for each of its seconds.
    """
    from agecharge_edu.charging.problem import quadrature

    interval, offset, _ = quadrature(problem)
    steps = problem.interval_steps()
    start = np.concatenate([[0], np.cumsum(steps)]) - np.sum(steps[: plan.k])
    y = np.asarray(getattr(plan.predicted, name), dtype=float)
    out = np.zeros(int(steps[plan.k :].sum()))
    for i in range(plan.k, steps.size):
        a, b = int(start[i]), int(start[i + 1])
        sampled = y[a + offset[interval == i] + 1]
        out[a:b] = min(float(np.min(y[a + 1 : b + 1]) - np.min(sampled)), 0.0)
    return out


def _with_dip(offset: dict, dip: np.ndarray) -> dict:
    """``offset`` with the plating bound tightened by ``dip`` (per remaining second)."""
    return {**offset, "eta2": offset.get("eta2", 0.0) + dip}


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


@deterministic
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
    plating_margin: float = PLATING_MARGIN,
    intersample: bool | None = None,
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
        :func:`planner` for ``observer``, or use :func:`~agecharge_edu.charging.strategies.charge`, which does). A
        callable is called with the :class:`RestReading` and returns the planner:
        :func:`~agecharge_edu.charging.strategies.charge` passes one that blends the surrogates of several temperatures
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
    plating_margin : float
        With the ``"disturbance"`` observer: the plating bound's margin per volt of
        estimated voltage disturbance, ``m = plating_margin * max(d, 0)``, fading
        ahead as the voltage correction does. A cell whose voltage runs above the
        surrogate's (``d > 0``: more overpotential than the model has) runs its
        negative electrode's ``eta2`` below the model's too, so the plan keeps ``eta2``
        ``m`` above its bound. Default :data:`PLATING_MARGIN`; 0 leaves the bound as
        it is.
    intersample : bool, optional
        Keep the plating bound between the planner's samples too (default for every
        observer but the paper's, whose loop stays the paper's): each
        plan's ``eta2`` bound is tightened at its samples by how far the previous
        plan's own 1-s prediction dipped below them within each interval
        (:func:`intersample_dip`; the first plan measures its own and plans again).
        Under a constant current ``eta2`` falls through an interval, so its minimum
        is at the interval's end, between the samples.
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
    if not (isinstance(plating_margin, (int, float)) and 0.0 <= plating_margin <= 10.0):
        raise ValueError(f"plating_margin must lie in [0, 10] V/V, got {plating_margin!r}")
    if not (isinstance(rest_s, (int, np.integer)) and rest_s >= 1):
        raise ValueError(f"rest_s must be a positive whole number of seconds, got {rest_s!r}")
    for name, flag in (("learn", learn), ("intersample", intersample)):
        if not (isinstance(flag, (bool, np.bool_)) or (name == "intersample" and flag is None)):
            raise ValueError(f"{name} must be True or False, got {flag!r}")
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
    rest = RestReading(outputs[0].temperature_K, rest_v, rest_i, learned)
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
    plating = plating_margin > 0 and "eta2" in problem.output_bounds
    if intersample is None:
        intersample = observer != "paper"
    dips = intersample and "eta2" in problem.output_bounds
    if fade:
        bound = {"voltage": problem.output_bounds["voltage"]}
        prior = _validation_backoff(surrogate, bound)
        tau = np.arange(int(mpc.steps.sum())) * problem.dt
        decay = np.exp(-tau / fade_s)
    dip = None  # the last plan's own inter-sample dip of eta2, per second from its start
    for i, steps in enumerate(mpc.steps):
        remaining = int(mpc.steps[i:].sum())
        offset = {}
        if fade:  # eq. (12) + d: the disturbance now, fading into the validation prior
            b, d = prior["voltage"], ekf.voltage_offset
            ahead = decay[:remaining]
            offset["voltage"] = b + (d - b) * ahead
            if plating and d > 0:  # the plating margin follows the measured error
                offset["eta2"] = -plating_margin * d * ahead
        try:
            if dips and dip is not None:  # the last plan's dip, where this plan starts
                offset = _with_dip(offset, dip[-remaining:])
            plan = mpc.plan(ekf.state, i, warm=currents, output_offset=offset or None)
            if dips and plan.ok:
                if dip is None:  # the first plan: measure its dip, then plan again
                    again = _with_dip(offset, intersample_dip(plan, problem))
                    plan = mpc.plan(ekf.state, i, warm=plan.currents, output_offset=again)
                dip = intersample_dip(plan, problem) if plan.ok else dip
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
