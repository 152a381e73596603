"""The observer designs: the surrogate's EKF on the measured voltage, four ways.

The paper's observer (§3.2, Figs. 5-6) lets the voltage innovation move the SOC, an
integrator of the measured current, so the surrogate's voltage error is read as SOC;
the other designs keep the SOC's information. :class:`SurrogateEKF` runs one design of
:data:`DESIGNS`, each an :class:`ObserverDesign` subclass registered with
:func:`register_observer` (compared in lecture 04).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import control
import numpy as np

from agecharge_edu.estimation.filters import paper_filter, scheduled_filter, voltage_output_map
from agecharge_edu.estimation.kalman import KalmanFilter, update
from agecharge_edu.surrogate.model import Surrogate

__all__ = [
    "DEFAULT_OBSERVER",
    "DESIGNS",
    "ObserverDesign",
    "ObserverSettings",
    "SurrogateEKF",
    "design_of",
    "register_observer",
]


@dataclass(frozen=True)
class ObserverSettings:
    """The settings of :class:`SurrogateEKF`.

    Attributes
    ----------
    gamma : float
        Forgetting factor in (0, 1] (1: the ordinary EKF).
    soc0 : float
        Prior SOC, in [0, 1].
    soc_std : float
        Prior standard deviation of the SOC, in (0, 1).
    current_std_A : float
        Current-sensor noise [A] (:func:`~agecharge_edu.estimation.filters.noise_model`).
    voltage_std_V : float
        Voltage-sensor accuracy [V], the noise of :meth:`SurrogateEKF.start`.
    disturbance_std_V : float
        Random-walk standard deviation of the voltage disturbance per step [V].
    kernel : {"auto", "numba", "numpy"}
        The step's code: ``"numpy"`` the reference filter
        (:class:`~agecharge_edu.estimation.kalman.KalmanFilter`); ``"numba"`` the compiled
        step (:class:`~agecharge_edu.estimation.compiled.CompiledObserver`, the
        ``"disturbance"`` design on an SOC-scheduled surrogate only); ``"auto"`` the
        compiled step where it exists. The two agree to rounding.
    """

    gamma: float = 1.0
    soc0: float = 0.2
    soc_std: float = 0.1
    current_std_A: float = 0.01
    voltage_std_V: float = 1e-3
    disturbance_std_V: float = 1e-3
    kernel: str = "auto"

    def __post_init__(self):
        if not (isinstance(self.gamma, (int, float)) and 0.0 < self.gamma <= 1.0):
            raise ValueError(f"gamma must lie in (0, 1], got {self.gamma!r}")
        if not (isinstance(self.soc0, (int, float)) and 0.0 <= self.soc0 <= 1.0):
            raise ValueError(f"soc0 must lie in [0, 1], got {self.soc0!r}")
        for name in ("soc_std", "current_std_A", "voltage_std_V", "disturbance_std_V"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and 0.0 < value < 1.0):
                raise ValueError(f"{name} must lie in (0, 1), got {value!r}")
        from agecharge_edu.estimation.compiled import KERNELS

        if self.kernel not in KERNELS:
            raise ValueError(f"kernel must be one of {KERNELS}, got {self.kernel!r}")

    @classmethod
    def of(cls, options: dict, **changes) -> ObserverSettings:
        """The defaults with ``options`` and ``changes`` (field names) set.

        Raises
        ------
        ValueError
            A name that is not a setting.
        """
        settable = {f.name for f in fields(cls)}
        unknown = sorted(set(options) - settable)
        if unknown:
            raise ValueError(f"{unknown} is not an observer setting; use {sorted(settable)}")
        return replace(cls(), **{**options, **changes})


class ObserverDesign:
    """One design of the surrogate's EKF: how it builds its filter and what it offers.

    A subclass sets :attr:`name` and :attr:`label` and overrides :meth:`build` (and
    :meth:`measurement`, :meth:`counted`, :meth:`start` where needed).

    Attributes
    ----------
    name : str
        The key in :data:`DESIGNS` (what ``charge(..., observer=name)`` takes).
    label : str
        How an estimate of this design is labelled.
    scheduled : bool
        It builds a filter for an SOC-scheduled surrogate too (and plans on one by
        default, :attr:`surrogate_kind`).
    offset_free : bool
        It estimates a voltage disturbance (:attr:`SurrogateEKF.voltage_offset`) that
        the planner adds to its voltage prediction, in place of the voltage's back-off.
    backs_off : bool
        The planner backs its outputs off the bounds by the surrogate's validation error.
    intersample : bool
        The closed loop keeps the plating bound between the planner's samples too.
    """

    name = ""
    label = ""
    scheduled = False
    offset_free = False
    backs_off = True
    intersample = True

    @property
    def surrogate_kind(self) -> str:
        """The surrogate kind a closed loop with this design plans on when given none."""
        return "scheduled" if self.scheduled else "paper"

    def build(self, surrogate: Surrogate, settings: ObserverSettings) -> KalmanFilter:
        """The filter on ``[s; x_bar]`` (and the design's own states after them)."""
        raise NotImplementedError

    def measurement(self, observer: SurrogateEKF, voltage: float):
        """What the filter measures at a step with the measured ``voltage``."""
        return voltage

    def counted(self, observer: SurrogateEKF, current: float) -> None:
        """After a step's update: the design's own bookkeeping of the step's ``current``."""

    def start(self, observer: SurrogateEKF, voltage_at_rest: float, iterations: int) -> None:
        """Take the mean rest voltage before the charge (default: ignore it)."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class PaperDesign(ObserverDesign):
    """The paper's filter, exactly (§3.2): scalar forgetting on every state, no start-up."""

    name, label = "paper", "EKF"
    backs_off = intersample = False

    def build(self, surrogate, settings):
        s = settings
        return paper_filter(surrogate, s.gamma, s.soc0, s.soc_std, s.current_std_A)


class ArxForgettingDesign(ObserverDesign):
    """The paper's filter with forgetting restricted to the ARX states: the SOC's
    information is never discarded."""

    name, label = "arx-forgetting", "EKF (arx-forgetting)"
    outputs = 1

    def build(self, surrogate, settings):
        paper = PaperDesign().build(surrogate, settings)
        nx = paper.n
        m = dict(
            A=paper.A, B=paper.B, C=paper.C, D=paper.D, Q=paper.Q, R=paper.R, S=paper.S,
            x0=paper.x_prior, P0=paper.P_prior,
            forget=np.r_[1.0, np.full(nx - 1, settings.gamma)],  # never forget the SOC's
        )  # fmt: skip
        self.change(m, nx, settings)
        sys = control.ss(m["A"], m["B"], m["C"], m["D"], surrogate.dt)
        output_map = voltage_output_map(surrogate, m["A"].shape[0], self.outputs)
        kf = KalmanFilter(sys, m["Q"], m["R"], m["S"], gamma=m["forget"], output_map=output_map)
        kf.reset(m["x0"], m["P0"])
        return kf

    def change(self, m: dict, nx: int, settings: ObserverSettings) -> None:
        """Change the paper's model, tuning and prior ``m`` (in place) into this design's."""


class CoulombDesign(ArxForgettingDesign):
    """The paper's filter with Coulomb counting from the initial guess as a second,
    pseudo-measured output of standard deviation ``soc_std``."""

    name, label = "coulomb", "EKF (coulomb)"
    outputs = 2

    def change(self, m, nx, settings):
        m["C"], m["D"] = np.vstack([m["C"], np.eye(1, nx)]), np.vstack([m["D"], [[0.0]]])
        m["S"] = np.hstack([m["S"], np.zeros((nx, 1))])
        m["R"] = np.diag([m["R"][0, 0], settings.soc_std**2])

    def measurement(self, observer, voltage):
        return np.array([voltage, observer.soc_count])

    def counted(self, observer, current):
        sur = observer.surrogate
        observer.soc_count += sur.dt * current / (sur.capacity_Ah * 3600.0)


class DisturbanceDesign(ArxForgettingDesign):
    """Offset-free estimation (Muske & Badgwell 2002; Pannocchia & Rawlings 2003).

    An integrating disturbance ``d`` on the measured voltage, ``V = h_V(s) + C_V x_bar +
    D_V I + d``, forgotten alone, takes the surrogate's voltage error. ``(s, d)`` are not
    detectable from the voltage, so the SOC is fixed at rest (:meth:`SurrogateEKF.start`),
    where the surrogate is exact, and then counted, never corrected.
    """

    name, label = "disturbance", "EKF (disturbance)"
    scheduled = offset_free = True

    def build(self, surrogate, settings):
        if surrogate.scheduled or surrogate.arx is None:
            s = settings
            states = surrogate.relevant_states(("voltage",))
            return scheduled_filter(
                surrogate, states, s.gamma, s.soc0, s.soc_std, s.current_std_A,
                s.voltage_std_V, s.disturbance_std_V,
            )  # fmt: skip
        return super().build(surrogate, settings)

    def change(self, m, nx, settings):
        A = np.pad(m["A"], ((0, 1), (0, 1)))
        A[nx, nx] = 1.0  # d is integrating
        m["A"], m["B"], m["C"] = A, np.vstack([m["B"], [[0.0]]]), np.hstack([m["C"], [[1.0]]])
        Q, m["S"] = np.pad(m["Q"], ((0, 1), (0, 1))), np.vstack([m["S"], [[0.0]]])
        Q[nx, nx] = settings.disturbance_std_V**2
        P0 = np.pad(m["P0"], ((0, 1), (0, 1)))
        P0[nx, nx] = settings.voltage_std_V**2  # at rest the surrogate is exact
        m["Q"], m["P0"] = Q, P0
        m["forget"], m["x0"] = np.r_[np.ones(nx), settings.gamma], np.r_[m["x0"], 0.0]

    def start(self, observer, voltage_at_rest, iterations):
        kf = observer.kf
        x_lin, R = kf.x_prior.copy(), np.array([[observer.settings.voltage_std_V**2]])
        for _ in range(iterations):
            C = kf.output_jacobian(x_lin, 0.0)
            innovation = voltage_at_rest - kf.output(x_lin, 0.0) - C @ (kf.x_prior - x_lin)
            x_post, P_post, _, _ = update(kf.x_prior, kf.P_prior, C, R, innovation)
            x_lin = x_post
        x_post[0] = min(max(x_post[0], 0.0), 1.0)
        kf.x_prior, kf.P_prior = x_post, P_post
        observer.soc_count = float(x_post[0])
        kf.consider = (0,)  # from now on the SOC is counted, not corrected
        if observer.carried is not None:
            observer.full[0] = x_post[0]


#: The observer designs by name, in lecture 04's order.
DESIGNS: dict = {}
#: The closed loop's default.
DEFAULT_OBSERVER = "disturbance"


def register_observer(design: ObserverDesign) -> ObserverDesign:
    """Add an observer design to :data:`DESIGNS`.

    Parameters
    ----------
    design : ObserverDesign
        An instance with a new :attr:`~ObserverDesign.name`.

    Returns
    -------
    ObserverDesign
        ``design``.
    """
    if not (isinstance(design, ObserverDesign) and isinstance(design.name, str) and design.name):
        raise ValueError(f"design must be an ObserverDesign with a name, got {design!r}")
    if design.name in DESIGNS:
        raise ValueError(f"an observer design named {design.name!r} is registered already")
    DESIGNS[design.name] = design
    return design


for _design in (PaperDesign(), ArxForgettingDesign(), CoulombDesign(), DisturbanceDesign()):
    register_observer(_design)


def design_of(observer: str | None = None) -> ObserverDesign:
    """The design named ``observer`` (a name in :data:`DESIGNS`; default :data:`DEFAULT_OBSERVER`).

    Returns
    -------
    ObserverDesign

    Examples
    --------
    >>> design_of().surrogate_kind, design_of("paper").surrogate_kind
    ('scheduled', 'paper')
    """
    name = DEFAULT_OBSERVER if observer is None else observer
    if not isinstance(name, str) or name not in DESIGNS:
        raise ValueError(f"observer must be one of {tuple(DESIGNS)} or None, got {observer!r}")
    return DESIGNS[name]


class SurrogateEKF:
    """The surrogate's EKF on the measured voltage, in one of the :data:`DESIGNS`.

    Parameters
    ----------
    surrogate : Surrogate
    design : str
        A name in :data:`DESIGNS`; default :data:`DEFAULT_OBSERVER`.
    settings : ObserverSettings, optional
    **options
        Fields of :class:`ObserverSettings` to change, e.g. ``gamma=0.995``.

    Attributes
    ----------
    kf : agecharge_edu.estimation.kalman.KalmanFilter
        The filter on ``[s; x_bar]`` plus the design's states (``d`` last); for an
        SOC-scheduled surrogate only the states ``carried``.
    settings : ObserverSettings
    spec : ObserverDesign
    """

    def __init__(self, surrogate, design=DEFAULT_OBSERVER, settings=None, **options):
        if design not in DESIGNS:
            raise ValueError(f"design must be one of {tuple(DESIGNS)}, got {design!r}")
        base = ObserverSettings() if settings is None else settings
        self.settings = replace(base, **options) if options else base
        self.surrogate, self.design, self.spec = surrogate, design, DESIGNS[design]
        self.gamma = float(self.settings.gamma)
        self.soc_count = float(self.settings.soc0)  # Coulomb counting, for designs that use it
        self.carried = None
        if surrogate.scheduled or surrogate.arx is None:
            if not self.spec.scheduled:
                usable = " or ".join(f"design={n!r}" for n, d in DESIGNS.items() if d.scheduled)
                raise ValueError(
                    f"design {design!r} is tuned by the paper ARX's innovation model "
                    f"(noise_model); an SOC-scheduled surrogate has none: use {usable}, "
                    "or identify(kind='paper') for the paper's designs"
                )
            # the filter carries the SOC, the voltage's states and d; the others follow
            self.carried = surrogate.relevant_states(("voltage",))
            self.nx = self.carried.size
            self.full = surrogate.rest_state(self.settings.soc0)
        else:
            self.nx = surrogate.model.nstates
        self.kf = self.spec.build(surrogate, self.settings)
        self.compiled, self._voltage = self._compiled(self.settings.kernel), None

    def retarget(self, surrogate) -> None:
        """Filter on ``surrogate`` from the next step on, the estimate kept.

        A closed loop that follows the measured temperature calls it with the blend of a
        :class:`~agecharge_edu.surrogate.thermal.ThermalSurrogate` at that temperature:
        the design's filter is built on ``surrogate`` and takes the running estimate
        (states, covariances, the last update's gain and innovation, the states it
        considers), the states it does not carry and the Coulomb count.

        Parameters
        ----------
        surrogate : Surrogate
            Of the same structure (an SOC-scheduled model with the same voltage states).
        """
        old = self.surrogate
        same = (
            surrogate.scheduled == old.scheduled
            and surrogate.nstates == old.nstates
            and np.array_equal(
                surrogate.relevant_states(("voltage",)), old.relevant_states(("voltage",))
            )
        )
        if not same:
            raise ValueError(
                "surrogate: a retarget needs a surrogate of the same structure (kind, states "
                "and the states that move the voltage)"
            )
        kf, prev = self.spec.build(surrogate, self.settings), self.kf
        for name in ("x_prior", "P_prior", "x_post", "P_post", "K", "innovation", "Sigma"):
            setattr(kf, name, np.array(getattr(prev, name), dtype=float, copy=True))
        kf.consider = prev.consider
        self.surrogate, self.kf, self._voltage = surrogate, kf, None
        self.compiled = self._compiled(self.settings.kernel)

    def _compiled(self, kernel):
        """The compiled step for ``kernel`` (None: the numpy filter's)."""
        from agecharge_edu.estimation.compiled import CompiledObserver, compiled_supported

        if kernel == "numpy" or (kernel == "auto" and compiled_supported(self) is not None):
            return None
        return CompiledObserver(self)  # kernel "numba": a ValueError where it does not exist

    @property
    def kernel(self) -> str:
        """The kernel chosen: ``"numba"`` or ``"numpy"``."""
        return "numpy" if self.compiled is None else "numba"

    def start(self, voltage_at_rest, iterations: int = 5) -> None:
        """Take the rest voltage before the charge.

        The offset-free design makes an iterated EKF update on the samples' mean
        with noise ``voltage_std_V`` (an OCV look-up); the others ignore it.

        Parameters
        ----------
        voltage_at_rest : float or array_like
            The open-circuit voltage at ``t = 0`` [V], or samples of the rest.
        iterations : int
            Gauss-Newton iterations of the update.
        """
        samples = np.atleast_1d(np.asarray(voltage_at_rest, dtype=float))
        if samples.size == 0 or not np.all(np.isfinite(samples)):
            raise ValueError(f"voltage_at_rest must be finite voltages, got {voltage_at_rest!r}")
        self.spec.start(self, float(np.mean(samples)), iterations)

    def update(self, current: float, voltage: float) -> None:
        """Process one step: the current held over it and the voltage at its end."""
        self._voltage = None
        if self.compiled is not None:
            if not (isinstance(current, (int, float, np.floating)) and math.isfinite(current)):
                raise ValueError(f"u_k must be 1 finite number(s), got {current!r}")
            if not isinstance(voltage, (int, float, np.floating)):
                raise ValueError(f"y_k must be one voltage [V], got {voltage!r}")
            v_post = self.compiled.step(current, voltage)
            if v_post is not None:  # the compiled step took it (else: the numpy filter)
                self._voltage = (self.kf.x_post, float(current), v_post)
                return
        self.kf.update(current, self.spec.measurement(self, voltage))
        self.spec.counted(self, current)
        if self.carried is not None:  # the states the filter does not carry
            sur, full = self.surrogate, self.full
            B = np.tensordot(sur.weights(self.kf.x_post[0])[0], sur.B, axes=1)
            full[1:] = sur.A @ full[1:] + B @ sur.inputs(current)[0]
            full[self.carried] = self.kf.x_prior[: self.nx]

    @property
    def state(self) -> np.ndarray:
        """The surrogate state ``[s; x_bar]`` predicted for the next step (the MPC's)."""
        if self.carried is not None:
            return self.full.copy()
        return self.kf.x_prior[: self.nx].copy()

    @property
    def soc(self) -> float:
        """The SOC predicted for the next step."""
        return float(self.kf.x_prior[0])

    @property
    def soc_std(self) -> float:
        """Its standard deviation."""
        return float(np.sqrt(max(self.kf.P_prior[0, 0], 0.0)))

    @property
    def voltage_offset(self) -> float:
        """The estimated voltage disturbance ``d`` [V] (0 for a design without one)."""
        return float(self.kf.x_prior[self.nx]) if self.spec.offset_free else 0.0

    def voltage(self, current: float) -> float:
        """The model's voltage after the last measurement update [V]."""
        last = self._voltage  # the compiled step's, at the same estimate and current
        if last is not None and last[0] is self.kf.x_post and last[1] == current:
            return float(last[2])
        return float(self.kf.output(self.kf.x_post, current)[0])
