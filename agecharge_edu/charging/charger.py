"""The closed loop of the paper's Fig. 2, as a charger composed of named steps.

A :class:`Charger` (the controller and its estimator) runs against a plant read through
:class:`Sensors`: :meth:`~Charger.rest`, :meth:`~Charger.start`, then per interval
:meth:`~Charger.margins`, :meth:`~Charger.plan`, the plant step and :meth:`~Charger.observe`.
:func:`closed_loop` builds a charger from keyword settings and runs it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields, replace
from typing import TYPE_CHECKING

import numpy as np

from agecharge_edu.charging.margins import MarginPolicy, MarginSettings, intersample_dip
from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.result import ChargeResult
from agecharge_edu.config import deterministic
from agecharge_edu.plant.trajectory import PlantTrajectory

if TYPE_CHECKING:  # pragma: no cover - annotations only
    from agecharge_edu.charging.mpc import ShrinkingHorizonMPC
    from agecharge_edu.plant.dfn import DFN

__all__ = [
    "AdaptivePlanner",
    "Charger",
    "ChargerSettings",
    "RestReading",
    "Sensors",
    "closed_loop",
    "fresh_models",
    "fresh_surrogate",
]


def fresh_surrogate(surrogate, observer=None):
    """The surrogate a strategy plans on: the one given, or the fresh cell's of that kind."""
    from agecharge_edu.surrogate.model import SURROGATE_KINDS, Surrogate

    if isinstance(surrogate, Surrogate):
        return surrogate
    if surrogate is None:
        from agecharge_edu.estimation.designs import design_of

        surrogate = design_of(observer).surrogate_kind
    if surrogate not in SURROGATE_KINDS:
        raise ValueError(
            f"surrogate must be a Surrogate or one of {SURROGATE_KINDS}, got {surrogate!r}"
        )
    from agecharge_edu.plant.dfn import DFN
    from agecharge_edu.surrogate.identification import identify

    return identify(DFN(), kind=surrogate)


def fresh_models(observer):
    """The models a default closed loop plans on: thermal surrogates, or the paper's ARX."""
    from agecharge_edu.estimation.designs import design_of

    if design_of(observer).surrogate_kind != "scheduled":
        return fresh_surrogate(None, observer)
    from agecharge_edu.surrogate.thermal import thermal_surrogate

    return thermal_surrogate()


@dataclass(frozen=True, eq=False)
class RestReading:
    """What the charger measures while the cell rests before a charge.

    Attributes
    ----------
    temperature_K : float
    voltage : ndarray
        The rest's voltage readings, one a second [V].
    current : ndarray
        The current sensor's readings at zero current [A] (bias and noise).
    learned : agecharge_edu.estimation.drift.DriftEstimate
        The current-sensor bias and the capacity after learning from this rest.
    """

    temperature_K: float
    voltage: np.ndarray
    current: np.ndarray
    learned: object


class AdaptivePlanner:
    """The planner of a default closed loop, built on what the charger measured at rest.

    Parameters
    ----------
    models : ThermalSurrogate or Surrogate
        The fresh cell's models (:func:`fresh_models`).
    problem : ChargingProblem
    settings : MPCSettings, optional
    heat_model : HeatModel, optional
        The surrogate's heat model, for a bound on ``temperature_K``
        (:mod:`agecharge_edu.surrogate.heat_model`).
    heat_error : dict, optional
        Its validation error range (``{"temperature_K": (over, under)}``): the bound's
        back-off (:class:`~agecharge_edu.charging.margins.MarginPolicy`).
    """

    def __init__(
        self, models, problem: ChargingProblem, settings=None, heat_model=None, heat_error=None
    ):
        self.models, self.problem, self.settings = models, problem, settings
        self.heat_model, self.heat_error = heat_model, heat_error

    @property
    def capacity_Ah(self) -> float:
        """The models' (fresh) capacity: the prior of the learned one."""
        return float(self.models.capacity_Ah)

    @property
    def cell(self):
        """The fresh cell the models were identified on (its rest map ages)."""
        from agecharge_edu.plant.cells import chen2020

        return getattr(self.models, "cell", None) or chen2020()

    @property
    def follows_temperature(self) -> bool:
        """Whether its models blend at any temperature (a ``ThermalSurrogate``'s scheduled ones)."""
        from agecharge_edu.surrogate.model import Surrogate

        return not isinstance(self.models, Surrogate) and self.models.kind == "scheduled"

    def surrogate_at(self, rest: RestReading, temperature_K: float):
        """The surrogate for a cell at ``temperature_K``, adapted to what ``rest`` learned.

        Parameters
        ----------
        rest : RestReading
        temperature_K : float
            The measured cell temperature [K].

        Returns
        -------
        Surrogate
        """
        from agecharge_edu.surrogate.adapt import with_ageing, with_capacity
        from agecharge_edu.surrogate.model import Surrogate

        models, learned = self.models, rest.learned
        if isinstance(models, Surrogate):
            surrogate = models
        else:  # the blend at the measured temperature, validated as its neighbours were
            surrogate = models.at(temperature_K)
            surrogate = replace(surrogate, error_range=models.error_range(temperature_K))
        if learned.lithium_loss_Ah > 0:  # the aged cell's rest map and capacity
            return with_ageing(surrogate, self.cell, learned.lithium_loss_Ah)
        return with_capacity(surrogate, learned.capacity_Ah)

    def __call__(self, rest: RestReading) -> ShrinkingHorizonMPC:
        """The planner for the charge that follows ``rest``."""
        from agecharge_edu.charging.mpc import ShrinkingHorizonMPC

        surrogate = self.surrogate_at(rest, rest.temperature_K)
        return ShrinkingHorizonMPC(
            surrogate, self.problem, self.settings, heat_model=self.heat_model
        )


@dataclass(frozen=True)
class Sensors:
    """The charger's sensors on the simulated plant.

    Attributes
    ----------
    voltage_noise_V : float
        Standard deviation of white noise on the measured voltage, in [0, 0.1) V.
    current_bias_A : float
        Offset of the current sensor: it reads ``I + current_bias_A``.
    seed : int
        Seed of the voltage noise.
    """

    voltage_noise_V: float = 0.0
    current_bias_A: float = 0.0
    seed: int = 0

    def __post_init__(self):
        noise, bias = self.voltage_noise_V, self.current_bias_A
        if not (isinstance(noise, (int, float)) and 0.0 <= noise < 0.1):
            raise ValueError(f"voltage_noise_V must lie in [0, 0.1) V, got {noise!r}")
        if not (isinstance(bias, (int, float)) and math.isfinite(bias)):
            raise ValueError(f"current_bias_A must be a finite current [A], got {bias!r}")
        if not (isinstance(self.seed, (int, np.integer)) and not isinstance(self.seed, bool)):
            raise ValueError(f"seed must be a whole number, got {self.seed!r}")

    def rng(self) -> np.random.Generator:
        """The voltage noise's generator, seeded."""
        return np.random.default_rng(self.seed)


@dataclass(frozen=True)
class ChargerSettings:
    """The settings of a :class:`Charger`.

    Attributes
    ----------
    observer : str, optional
        The observer design; None: the default design.
    gamma : float
        The observer's forgetting factor.
    soc0_guess : float, optional
        The observer's initial SOC (default the true ``problem.soc0``).
    soc_std : float
        The observer's prior SOC standard deviation.
    rest_s : int
        Seconds of rest measured before the charge (>= 1).
    margins : MarginSettings
        How the plans' margins follow the observer.
    observer_kernel : {"auto", "numba", "numpy"}
        The observer step's code (``ObserverSettings.kernel``; ``"numpy"`` the reference).
    follow_temperature_K : float or None
        With models that blend on temperature (the default loop's), the observer and the
        planner move to the blend at the measured cell temperature, measured every
        second, before a plan when it has moved this far [K] from the last blend's.
        None: the blend at the rest's temperature for the whole charge. On a cell whose
        temperature does not move (an isothermal plant) the two are the same charge.
    """

    observer: str | None = None
    gamma: float = 1.0
    soc0_guess: float | None = None
    soc_std: float = 0.02
    rest_s: int = 60
    margins: MarginSettings = field(default_factory=MarginSettings)
    observer_kernel: str = "auto"
    follow_temperature_K: float | None = 0.25

    def __post_init__(self):
        from agecharge_edu.estimation.compiled import KERNELS
        from agecharge_edu.estimation.designs import DEFAULT_OBSERVER, design_of

        if self.observer_kernel not in KERNELS:
            raise ValueError(
                f"observer_kernel must be one of {KERNELS}, got {self.observer_kernel!r}"
            )

        design_of(self.observer)  # a known design
        if self.observer is None:
            object.__setattr__(self, "observer", DEFAULT_OBSERVER)
        if not (isinstance(self.gamma, (int, float)) and 0.0 < self.gamma <= 1.0):
            raise ValueError(f"gamma must lie in (0, 1], got {self.gamma!r}")
        guess = self.soc0_guess
        if guess is not None and not (isinstance(guess, (int, float)) and 0.0 <= guess <= 1.0):
            raise ValueError(f"soc0_guess must lie in [0, 1] or be None, got {guess!r}")
        if not (isinstance(self.soc_std, (int, float)) and 0.0 < self.soc_std < 1.0):
            raise ValueError(f"soc_std must lie in (0, 1), got {self.soc_std!r}")
        if not isinstance(self.margins, MarginSettings):
            raise ValueError(f"margins must be a MarginSettings, got {self.margins!r}")
        follow = self.follow_temperature_K
        if follow is not None and not (
            isinstance(follow, (int, float)) and math.isfinite(follow) and follow > 0
        ):
            raise ValueError(
                f"follow_temperature_K must be a temperature step > 0 K or None, got {follow!r}"
            )
        if not (isinstance(self.rest_s, (int, np.integer)) and self.rest_s >= 1):
            raise ValueError(
                f"rest_s must be a positive whole number of seconds, got {self.rest_s!r}"
            )

    @property
    def design(self):
        """The observer's :class:`~agecharge_edu.estimation.designs.ObserverDesign`."""
        from agecharge_edu.estimation.designs import DESIGNS

        return DESIGNS[self.observer]


@dataclass
class _Record:
    """What a charge records, second by second."""

    outputs: list
    soc_est: list = field(default_factory=list)
    voltage_est: list = field(default_factory=list)
    plan_times: list = field(default_factory=list)
    fallbacks: list = field(default_factory=list)
    blends: list = field(default_factory=list)
    first: object = None


class Charger:
    """The closed loop's controller and estimator, step by step.

    Parameters
    ----------
    planner : ShrinkingHorizonMPC or callable
        The MPC, or a callable that builds it from the :class:`RestReading`.
    problem : ChargingProblem, optional
        The charge's problem: required for a callable planner.
    settings : ChargerSettings, optional
    learned : agecharge_edu.estimation.drift.DriftEstimate, optional
        What earlier charges learned; default no bias and the planner's capacity.
    """

    def __init__(self, planner, problem=None, settings=None, learned=None):
        from agecharge_edu.charging.mpc import ShrinkingHorizonMPC
        from agecharge_edu.estimation.drift import DriftEstimate

        self.settings = ChargerSettings() if settings is None else settings
        if isinstance(planner, ShrinkingHorizonMPC):
            problem, capacity = planner.problem, planner.surrogate.capacity_Ah
        elif callable(planner):
            if not isinstance(problem, ChargingProblem):
                raise ValueError(
                    "problem must be given (a ChargingProblem) when the planner is a callable"
                )
            capacity = getattr(planner, "capacity_Ah", None)
        else:
            raise ValueError(
                f"planner must be a ShrinkingHorizonMPC or a callable, got {planner!r}"
            )
        if learned is None:
            if capacity is None:
                raise ValueError(
                    "a callable planner must have capacity_Ah (the prior), or give learned"
                )
            learned = DriftEstimate.prior(capacity)
        if not isinstance(learned, DriftEstimate):
            raise ValueError(f"learned must be a DriftEstimate or None, got {learned!r}")
        self.planner, self.problem, self.learned = planner, problem, learned
        self.mpc = self.observer = self.policy = None

    def rest(
        self, reading_V: np.ndarray, reading_A: np.ndarray, temperature_K: float
    ) -> RestReading:
        """Step 1: read the rest before the charge and learn the current sensor's bias.

        Parameters
        ----------
        reading_V : ndarray
            The rest's voltage readings, one a second [V].
        reading_A : ndarray
            The current sensor's readings at zero current [A].
        temperature_K : float

        Returns
        -------
        RestReading
        """
        from agecharge_edu.estimation.drift import DriftFilter

        learned = DriftFilter(self.learned).at_rest(reading_A)
        return RestReading(temperature_K, reading_V, reading_A, learned)

    def start(self, rest: RestReading) -> None:
        """Build the planner, the observer (from the rest voltage) and the margin policy."""
        from agecharge_edu.charging.mpc import ShrinkingHorizonMPC
        from agecharge_edu.estimation.designs import SurrogateEKF

        mpc = self.planner
        if not isinstance(mpc, ShrinkingHorizonMPC):
            mpc = mpc(rest)
            if not isinstance(mpc, ShrinkingHorizonMPC) or mpc.problem is not self.problem:
                raise ValueError(
                    "the callable planner must return a ShrinkingHorizonMPC for problem"
                )
        s, problem = self.settings, mpc.problem
        guess = problem.soc0 if s.soc0_guess is None else float(s.soc0_guess)
        self.observer = SurrogateEKF(
            mpc.surrogate, s.observer, gamma=s.gamma, soc0=guess, soc_std=s.soc_std,
            kernel=s.observer_kernel,
        )  # fmt: skip
        self.observer.start(rest.voltage)
        self.heat_error = getattr(self.planner, "heat_error", None)
        self.policy = MarginPolicy(mpc.surrogate, problem, s.design, s.margins, self.heat_error)
        self.mpc, self.rest_reading, self.bias = mpc, rest, rest.learned.current_bias_A
        self._blend_K = float(rest.temperature_K)  # the temperature the models are at
        self.currents, self._dip = mpc.initial_guess(self.observer.soc), None

    def margins(self, i: int):
        """Step 2: the margins of the plan at interval ``i``."""
        remaining = int(self.mpc.steps[i:].sum())
        return self.policy.margins(remaining, self.observer.voltage_offset, self._dip)

    def follow(self, temperature_K: float, record: _Record) -> None:
        """Move the observer and the planner to the blend at the measured temperature.

        Where the models blend on temperature and it has moved at least
        ``settings.follow_temperature_K`` from the last blend's (else nothing).
        """
        step, planner = self.settings.follow_temperature_K, self.planner
        if step is None or not getattr(planner, "follows_temperature", False):
            return
        if abs(temperature_K - self._blend_K) < step:
            return
        surrogate = planner.surrogate_at(self.rest_reading, temperature_K)
        self.mpc.retarget(surrogate)
        self.observer.retarget(surrogate)
        s = self.settings
        self.policy = MarginPolicy(
            surrogate, self.mpc.problem, s.design, s.margins, self.heat_error
        )
        self._blend_K = float(temperature_K)
        record.blends.append(self._blend_K)

    def heat(self, record: _Record):
        """``(T, E)`` for a plan with a temperature bound: the temperature measured last
        and the heat model's store of the currents so far; None without one."""
        model = self.mpc.heat_model
        if model is None:
            return None
        currents = np.array([out.current_A for out in record.outputs[1:]])
        stored = float(model.storage(currents)[-1]) if currents.size else 0.0
        return float(record.outputs[-1].temperature_K), stored

    def plan(self, i: int, record: _Record) -> float:
        """Step 3: re-plan at interval ``i`` (a failed plan keeps the last); its current."""
        self.follow(record.outputs[-1].temperature_K, record)
        mpc, state, heat = self.mpc, self.observer.state, self.heat(record)
        margins = self.margins(i)
        plan = mpc.plan(state, i, warm=self.currents, margins=margins, heat=heat)
        if self.policy.intersample and plan.ok:
            if self._dip is None:  # the first plan: measure its dip, then plan again
                again = margins.tightened("eta2", intersample_dip(plan, mpc.problem))
                plan = mpc.plan(state, i, warm=plan.currents, margins=again, heat=heat)
            self._dip = intersample_dip(plan, mpc.problem) if plan.ok else self._dip
        record.plan_times.append(plan.solve_time_s)
        record.first = plan if record.first is None else record.first
        if plan.ok:
            self.currents = plan.currents
        else:
            record.fallbacks.append(f"interval {i}: {plan.status}")
        return float(self.currents[i])

    def observe(self, current_A: float, voltage_V: float) -> None:
        """Step 5: the observer's update on one second's readings, the bias removed."""
        self.observer.update(current_A - self.bias, voltage_V)

    def run(self, plant: DFN, sensors: Sensors | None = None, progress=None) -> ChargeResult:
        """Charge ``plant`` through the steps, one interval after another.

        Parameters
        ----------
        plant : DFN
        sensors : Sensors, optional
            Default perfect sensors.
        progress : callable, optional
            Called with the number of intervals done (e.g. a tqdm ``update``).

        Returns
        -------
        ChargeResult
        """
        start = time.perf_counter()
        sensors = Sensors() if sensors is None else sensors
        rng, noise, bias = sensors.rng(), sensors.voltage_noise_V, sensors.current_bias_A
        problem = self.problem if self.problem is not None else self.planner.problem
        state = plant.initial_state(problem.soc0)
        record = _Record([plant.rest_outputs(state)])
        rest_v = np.full(self.settings.rest_s, record.outputs[0].voltage)
        if noise > 0:
            rest_v = rest_v + rng.normal(0.0, noise, rest_v.size)
        rest_i = np.full(self.settings.rest_s, 0.0 + bias)
        self.start(self.rest(rest_v, rest_i, record.outputs[0].temperature_K))
        ekf = self.observer
        record.soc_est.append(ekf.soc)
        record.voltage_est.append(float(self.mpc.surrogate.h(ekf.soc)[0]) + ekf.voltage_offset)
        for i, steps in enumerate(self.mpc.steps):
            current = self.plan(i, record)
            for _ in range(int(steps)):  # step 4: the plant, 1 s at the planned current
                state, out = plant.step(state, current, problem.dt)
                measured = out.current_A + bias
                v_noise = rng.normal(0.0, noise) if noise > 0 else 0.0
                self.observe(measured, out.voltage + v_noise)
                record.outputs.append(out)
                record.soc_est.append(ekf.soc)
                record.voltage_est.append(ekf.voltage(measured - self.bias))
            if progress is not None:
                progress(1)
        return self._result(record, state, time.perf_counter() - start)

    def _result(self, record: _Record, state, wall_time_s: float) -> ChargeResult:
        traj = PlantTrajectory.from_outputs(record.outputs, state)
        return ChargeResult(
            strategy="closed-loop",
            gamma=float(self.settings.gamma),
            problem=self.mpc.problem,
            trajectory=traj,
            soc_est=np.array(record.soc_est),
            voltage_est=np.array(record.voltage_est),
            charge_time_s=float(traj.time[-1]),
            wall_time_s=wall_time_s,
            plan_times_s=np.array(record.plan_times),
            fallbacks=len(record.fallbacks),
            first_plan=record.first,
            info=dict(
                observer=self.settings.observer,
                backoff=dict(self.policy.backoff),
                temperature_K=float(self.rest_reading.temperature_K),
                surrogate=self.mpc.surrogate.description,
                fallback_reasons=tuple(record.fallbacks),
                blends_K=tuple(record.blends),
            ),
            learned=self.rest_reading.learned,
        )


def _split(options: dict) -> tuple:
    """``closed_loop``'s keyword settings, sorted into the records they belong to."""
    own = {f.name for f in fields(ChargerSettings)} - {"margins"}
    margin = {f.name for f in fields(MarginSettings)}
    sensor = {f.name for f in fields(Sensors)}
    unknown = sorted(set(options) - own - margin - sensor)
    if unknown:
        takes = sorted(own | margin | sensor)
        raise ValueError(f"closed_loop does not take {unknown}; it takes {takes}")
    pick = lambda names: {k: v for k, v in options.items() if k in names}  # noqa: E731
    margins = MarginSettings(**pick(margin))
    return ChargerSettings(**pick(own), margins=margins), Sensors(**pick(sensor))


@deterministic
def closed_loop(
    plant: DFN, mpc, problem=None, learned=None, progress=None, **settings
) -> ChargeResult:
    """Charge the DFN with the shrinking-horizon MPC and the EKF in the loop (Fig. 2).

    Parameters
    ----------
    plant : DFN
    mpc : ShrinkingHorizonMPC or callable
        The planner, or a callable that builds it from the :class:`RestReading`.
    problem : ChargingProblem, optional
        The charge's problem, when ``mpc`` is a callable.
    learned : agecharge_edu.estimation.drift.DriftEstimate, optional
        What earlier charges learned.
    progress : callable, optional
        Called with the number of intervals done.
    **settings
        Fields of :class:`ChargerSettings`, :class:`~agecharge_edu.charging.margins.MarginSettings`
        and :class:`Sensors`.

    Returns
    -------
    ChargeResult
        ``info``: observer, backoff, temperature_K (at rest), surrogate, fallback_reasons,
        blends_K (the temperatures the models moved to during the charge); ``learned``: the
        :class:`~agecharge_edu.estimation.drift.DriftEstimate` to pass to the next charge.
    """
    charger_settings, sensors = _split(settings)
    charger = Charger(mpc, problem, charger_settings, learned)
    return charger.run(plant, sensors, progress)
