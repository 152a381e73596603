"""State estimation with the surrogate: the observer designs and their runs on the DFN.

The paper's observer (§3.2, Figs. 5-6) is an EKF on the surrogate's state
``[s; x_bar]`` that measures only the terminal voltage, with a forgetting factor
applied to the whole state (:func:`paper_filter`, tuned by :func:`noise_model`; the
filter's equations are in :mod:`agecharge_edu.estimation.kalman`). Its SOC row is an
integrator of a *measured* current, so nothing but the initial-SOC uncertainty and
the current sensor's error should move it. In the paper's filter the voltage
innovation moves it too: the surrogate's own voltage error (10-20 mV on a charge) is
read as SOC, and forgetting (the prior inflated by ``1/gamma`` every second) lets
that error pull the SOC without limit.
On the DFN the closed loop then stops 0.01-0.06 short of its target while its
estimate says it arrived.

:class:`SurrogateEKF` builds four designs, compared side by side in lecture 04 and
in ``python benchmarks/observers.py``; :data:`DESIGNS` holds them, each an
:class:`ObserverDesign` record of what it changes in the paper's filter:

``"paper"``
    The paper's filter, exactly (scalar forgetting on every state, no start-up).
``"arx-forgetting"``
    The same, with forgetting restricted to the ARX states: the SOC's information
    is never discarded.
``"coulomb"``
    The paper's filter with Coulomb counting from the initial guess as a second,
    pseudo-measured output of standard deviation ``soc_std``.
``"disturbance"`` (the default)
    Offset-free estimation (Muske & Badgwell 2002; Pannocchia & Rawlings 2003): an
    integrating disturbance ``d`` on the measured voltage, ``V = h_V(s) + C_V x_bar
    + D_V I + d``, takes the surrogate's voltage error; forgetting acts on the
    disturbance only (forgetting the ARX states too lets them trade places with
    ``d``, and the MPC, which predicts with both, then mispredicts the voltage).
    With the voltage as the only measurement an output disturbance and the SOC
    integrator cannot be told apart: for the pair
    ``(s, d)`` the rank test ``rank [[I - A, -B_d], [C, C_d]] = n + n_d`` fails
    (the SOC row of ``I - A`` is zero, so the SOC column carries only ``dh_V/ds``,
    a multiple of the disturbance column). The design goes around it by giving the
    two states their information at different times: the charge starts from rest,
    where the surrogate is exact (``h`` is the rest map and ``x_bar = 0``), so one
    iterated update on the rest voltage, with the voltage sensor's noise, fixes the
    SOC (:meth:`SurrogateEKF.start`); during the charge the SOC has only the current
    sensor's noise and ``d`` takes what the surrogate gets wrong. The estimated
    ``d`` also corrects the MPC's voltage prediction (offset-free MPC).
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass

import control
import numpy as np
import pandas as pd

from agecharge_edu.estimation.kalman import KalmanFilter, OutputMap, TransitionMap, update
from agecharge_edu.metrics import EstimateErrors
from agecharge_edu.plant.trajectory import PlantTrajectory
from agecharge_edu.surrogate.model import Surrogate

__all__ = [
    "DEFAULT_OBSERVER",
    "DESIGNS",
    "OBSERVER_DESIGNS",
    "EstimationResult",
    "ObserverDesign",
    "SurrogateEKF",
    "VoltageMap",
    "default_surrogate_kind",
    "estimate",
    "estimation_table",
    "noise_model",
    "open_loop",
    "paper_filter",
]


@dataclass(frozen=True)
class ObserverDesign:
    """One design of :class:`SurrogateEKF`: what it changes in the paper's filter.

    Attributes
    ----------
    name : str
        The key in :data:`DESIGNS`.
    label : str
        How :func:`estimate` labels its estimate.
    forgets_soc : bool
        The paper's filter exactly: scalar forgetting on every state, the SOC's
        information included (:func:`paper_filter`). Otherwise the SOC is never forgotten.
    disturbance : bool
        An integrating disturbance on the measured voltage, forgotten alone, set at rest
        by :meth:`SurrogateEKF.start`; the closed loop corrects the MPC's voltage
        prediction with it (offset-free MPC).
    coulomb : bool
        Coulomb counting from the initial guess as a second, pseudo-measured output.
    scheduled : bool
        Whether it is built for an SOC-scheduled surrogate too, as the disturbance
        filter on the states that move the voltage (the other designs are tuned by the
        paper ARX's innovation model, :func:`noise_model`, which that surrogate lacks).
        It also chooses the surrogate a closed loop with this design plans on when none
        is given (:func:`default_surrogate_kind`).
    """

    name: str
    label: str
    forgets_soc: bool = False
    disturbance: bool = False
    coulomb: bool = False
    scheduled: bool = False

    def __post_init__(self):
        if sum((self.forgets_soc, self.disturbance, self.coulomb)) > 1:
            raise ValueError(
                f"design {self.name!r}: forgets_soc, disturbance and coulomb exclude each other"
            )
        if self.scheduled and not self.disturbance:
            raise ValueError(
                f"design {self.name!r}: the scheduled surrogate's filter is a disturbance design"
            )


#: The observer designs of :class:`SurrogateEKF`, by name (the module docstring says
#: what each does).
DESIGNS = {
    d.name: d
    for d in (
        ObserverDesign("paper", "EKF", forgets_soc=True),
        ObserverDesign("arx-forgetting", "EKF (arx-forgetting)"),
        ObserverDesign("coulomb", "EKF (coulomb)", coulomb=True),
        ObserverDesign("disturbance", "EKF (disturbance)", disturbance=True, scheduled=True),
    )
}
#: Their names, in order.
OBSERVER_DESIGNS = tuple(DESIGNS)
#: The closed loop's default (lecture 04 and ``benchmarks/observers.py`` give the numbers).
DEFAULT_OBSERVER = "disturbance"


def default_surrogate_kind(observer: str | None = None) -> str:
    """The surrogate kind a closed loop with ``observer`` plans on when it is given none.

    The SOC-scheduled surrogate for a design built for it (the default design's),
    else the paper's ARX, whose innovation model tunes the other designs (the paper's
    own filter among them).

    Parameters
    ----------
    observer : str, optional
        A name in :data:`OBSERVER_DESIGNS`; default :data:`DEFAULT_OBSERVER`.

    Returns
    -------
    str
        A kind of :data:`agecharge_edu.surrogate.model.SURROGATE_KINDS`.

    Examples
    --------
    >>> default_surrogate_kind(), default_surrogate_kind("paper")
    ('scheduled', 'paper')
    """
    name = DEFAULT_OBSERVER if observer is None else observer
    if name not in DESIGNS:
        raise ValueError(f"observer must be one of {OBSERVER_DESIGNS} or None, got {observer!r}")
    return "scheduled" if DESIGNS[name].scheduled else "paper"


def _check_std(name: str, value) -> None:
    if not (isinstance(value, (int, float)) and 0.0 < value < 1.0):
        raise ValueError(f"{name} must lie in (0, 1), got {value!r}")


def noise_model(surrogate: Surrogate, current_std_A: float = 0.01):
    """The voltage-only EKF's ``Q, R, S``, from the surrogate's identification residuals.

    The ARX model is in innovation form: ``x_bar_{k+1} = A x_bar_k + B I_k + K e_k``,
    ``y_k = C x_bar_k + D I_k + e_k``, with ``e`` its one-step prediction error of
    covariance ``R6`` (6 x 6, estimated from the residuals) and ``K`` its innovation
    gain; so ``w = K e`` and ``v = e``, and ``Q = K R6 K^T``, ``S = K R6``. Only the
    voltage is measured, and no innovation enters the SOC row, so with
    ``K_a = [0; K]``

        Q = K_a R6 K_a^T,    R = R6[V, V],    S = K_a R6[:, V].

    The SOC row is eq. (9), ``s_{k+1} = s_k + dt I_k / (3600 C_b)``, driven by the
    *measured* current: a current sensor of standard deviation ``current_std_A``
    (white, per sample) adds the process noise

        Q[0, 0] = (dt current_std_A / (3600 C_b))^2

    per step, uncorrelated with everything else: the rest of the SOC's row and column
    of ``Q``, and its row of ``S``, are zero.

    Parameters
    ----------
    surrogate : Surrogate
    current_std_A : float
        Standard deviation of the current sensor's noise [A].

    Returns
    -------
    Q, R, S : ndarray
        (n, n), 1 x 1 and (n, 1), ``n = surrogate.model.nstates``.
    """
    if not (isinstance(current_std_A, (int, float)) and 0.0 <= current_std_A < 1.0):
        raise ValueError(f"current_std_A must lie in [0, 1), got {current_std_A!r}")
    R6 = surrogate.arx.residual_covariance()
    K = np.vstack([np.zeros((1, R6.shape[0])), surrogate.arx.innovation_gain()])
    Q = K @ R6 @ K.T
    Q[0, 0] += (surrogate.dt * current_std_A / (surrogate.capacity_Ah * 3600.0)) ** 2
    return Q, R6[:1, :1].copy(), K @ R6[:, :1]


class VoltageMap:
    """The surrogate's rest voltage ``h_V(s)`` and its slope, in one float evaluation.

    The EKF needs ``h_V`` and ``dh_V/ds`` at two states per step; the surrogate's
    :meth:`~agecharge_edu.surrogate.model.Surrogate.h` and ``dh`` evaluate all six outputs
    through scipy, ~10 us a call. This evaluates the voltage column of the same cubic
    spline (``CubicSpline(soc_grid, h_grid, axis=0)``, extrapolated beyond the grid)
    with scipy's own arithmetic, term by term, so that the numbers are the same to
    the last bit; the constructor checks that against ``surrogate.h`` and
    ``surrogate.dh`` and otherwise (e.g. a subclass with another ``h``) calls them.

    Parameters
    ----------
    surrogate : Surrogate
    """

    def __init__(self, surrogate: Surrogate):
        self.surrogate = surrogate
        spline = surrogate.spline  # the one h and dh evaluate
        self._breaks = [float(b) for b in spline.x]
        self._coef = [tuple(float(c) for c in spline.c[:, i, 0]) for i in range(spline.c.shape[1])]
        self._last = len(self._breaks) - 2
        lo, hi = self._breaks[0], self._breaks[-1]
        probes = np.r_[lo - 0.05, np.linspace(lo, hi, 23), 0.5 * (lo + hi) + 1e-7, hi + 0.05]
        self.exact = all(
            (self._both(s) == (float(surrogate.h(s)[0]), float(surrogate.dh(s)[0]))) for s in probes
        )

    def _both(self, s):
        if math.isnan(s):
            return math.nan, math.nan
        i = min(max(bisect_right(self._breaks, s) - 1, 0), self._last)
        c0, c1, c2, c3 = self._coef[i]
        d = s - self._breaks[i]
        # scipy's evaluate_poly1: sum of c[k] * z * prefactor, z = d^j built up
        value = 0.0 + c3 * 1.0 * 1.0
        z = d
        value = value + c2 * z * 1.0
        z = z * d
        value = value + c1 * z * 1.0
        value = value + c0 * (z * d) * 1.0
        slope = 0.0 + c2 * 1.0 * 1.0
        slope = slope + c1 * d * 2.0
        slope = slope + c0 * (d * d) * 3.0
        return value, slope

    def __call__(self, s: float):
        """``(h_V(s), dh_V/ds(s))`` as floats.

        Parameters
        ----------
        s : float
            State of charge.

        Returns
        -------
        tuple of float
        """
        s = float(s)
        if self.exact:
            return self._both(s)
        return float(self.surrogate.h(s)[0]), float(self.surrogate.dh(s)[0])


def _output_map(surrogate: Surrogate, n: int, p: int) -> OutputMap:
    """``g(x) = [h_V(s), 0, ...]`` (p outputs) and its Jacobian on ``n`` states."""
    voltage = VoltageMap(surrogate)

    def value(x):
        g = np.zeros(p)
        g[0] = voltage(x[0])[0]
        return g

    def jacobian(x):
        J = np.zeros((p, n))
        J[0, 0] = voltage(x[0])[1]
        return J

    def both(x):
        h, dh = voltage(x[0])
        g, J = np.zeros(p), np.zeros((p, n))
        g[0], J[0, 0] = h, dh
        return g, J

    return OutputMap(value, jacobian, both)


def paper_filter(
    surrogate: Surrogate,
    gamma: float = 1.0,
    soc0: float = 0.2,
    soc_std: float = 0.1,
    current_std_A: float = 0.01,
) -> KalmanFilter:
    """The paper's observer (§3.2, Figs. 5-6): an EKF on ``[s; x_bar]`` that measures the voltage.

    The model is the surrogate's eq. (12) with its voltage row as the only
    measurement, ``V_k = h_V(s_k) + C_V x_bar_k + D_V I_k``: the
    :class:`~agecharge_edu.estimation.kalman.KalmanFilter` linearises ``h_V`` at each step
    (``C_k = [dh_V/ds, C_V]``) and forgets every state at the rate ``gamma`` (the
    paper's scalar forgetting factor). It is tuned by :func:`noise_model`, and its
    prior is ``[soc0; 0]`` (a start from rest) with covariance ``Q`` except for the
    SOC's variance, ``soc_std^2``: one step of innovation noise on the ARX states.
    :class:`SurrogateEKF` builds this filter for ``design="paper"``, and its other
    designs from the same tuning and prior.

    Parameters
    ----------
    surrogate : Surrogate
    gamma : float
        Forgetting factor in (0, 1] (1: the ordinary EKF).
    soc0 : float
        Prior SOC.
    soc_std : float
        Prior standard deviation of the SOC.
    current_std_A : float
        Current-sensor noise [A] (:func:`noise_model`).

    Returns
    -------
    agecharge_edu.estimation.kalman.KalmanFilter
        Its ``update(current, voltage)`` processes one step; ``x_prior[0]`` is the
        SOC predicted for the next one.
    """
    if not (isinstance(gamma, (int, float)) and 0.0 < gamma <= 1.0):
        raise ValueError(f"gamma must lie in (0, 1], got {gamma!r}")
    _check_std("soc_std", soc_std)
    _check_std("current_std_A", current_std_A)
    x0 = surrogate.rest_state(soc0)
    m = surrogate.model
    sys = control.ss(m.A, m.B, m.C[:1], m.D[:1], surrogate.dt)
    Q, R, S = noise_model(surrogate, current_std_A)
    output_map = _output_map(surrogate, m.nstates, 1)
    kf = KalmanFilter(sys, Q, R, S, gamma=gamma, output_map=output_map)
    P0 = Q.copy()
    P0[0, 0] = soc_std**2
    kf.reset(x0, P0)
    return kf


def _scheduled_filter(
    surrogate, states, gamma, soc0, soc_std, current_std_A, voltage_std_V, disturbance_std_V
) -> KalmanFilter:
    """The ``"disturbance"`` design's EKF for an SOC-scheduled surrogate.

    State ``[s; x_V; d]``: the SOC (Coulomb counting of the measured current, eq. 9),
    the surrogate's states that move the voltage (``states``, indices into ``[s;
    x]``, the SOC first) and the voltage disturbance. The states are an output-error
    model's, functions of the current history alone, so their process noise is zero,
    and the model's error is the disturbance's to take (a random walk of
    ``disturbance_std_V`` per step, forgotten at ``gamma``). The blend of the local
    models makes the transition ``x_{k+1} = A x_k + B(s_k) phi(I_k)`` and the voltage
    ``h_V(s) + C_V(s) x + D_V(s) phi(I) + d`` nonlinear in the SOC: a
    :class:`~agecharge_edu.estimation.kalman.TransitionMap` and an input-reading
    :class:`~agecharge_edu.estimation.kalman.OutputMap`, linearised every step. The voltage is
    measured with the sensor's noise ``voltage_std_V``. As the module docstring says,
    the SOC and ``d`` are not jointly detectable from the voltage during the charge, so
    the voltage informs the SOC only at rest (:meth:`SurrogateEKF.start`); after it the
    SOC is a consider state (``kf.consider``: counted, its covariance kept, never
    corrected), so that the surrogate's transients at the start of a charge go to
    ``d``, not to the SOC.
    """
    dyn = states[1:] - 1
    n = dyn.size
    N = n + 2  # s, x_V, d
    kappa = surrogate.dt / (3600.0 * surrogate.capacity_Ah)
    A = np.zeros((N, N))
    A[0, 0], A[1 : n + 1, 1 : n + 1], A[-1, -1] = 1.0, surrogate.A[np.ix_(dyn, dyn)], 1.0
    B = np.zeros((N, 1))
    B[0, 0] = kappa  # eq. (9)
    C = np.zeros((1, N))
    C[0, -1] = 1.0  # + d
    Bg = surrogate.B[:, dyn, :]
    Cg, Dg = surrogate.C[:, 0, dyn], surrogate.D[:, 0, :]  # the voltage row
    hv = VoltageMap(surrogate)

    def transition(x, u):
        phi = surrogate.inputs(u)[0]
        W, dW = surrogate.weights(x[0])[0], surrogate.weight_slopes(x[0])[0]
        Bphi = Bg @ phi  # (G, n)
        f, F = np.zeros(N), np.zeros((N, N))
        f[1 : n + 1] = W @ Bphi
        F[1 : n + 1, 0] = dW @ Bphi
        return f, F

    def voltage(x, u):
        s, phi = x[0], surrogate.inputs(u)[0]
        W, dW = surrogate.weights(s)[0], surrogate.weight_slopes(s)[0]
        Cx = Cg @ x[1 : n + 1] + Dg @ phi  # each local model's (G,)
        h, dh = hv(s)
        J = np.zeros((1, N))
        J[0, 0] = dh + dW @ Cx
        J[0, 1 : n + 1] = W @ Cg
        return np.array([h + W @ Cx]), J

    Q = np.zeros((N, N))
    Q[0, 0] = (kappa * current_std_A) ** 2
    Q[-1, -1] = disturbance_std_V**2
    kf = KalmanFilter(
        control.ss(A, B, C, np.zeros((1, 1)), surrogate.dt),
        Q,
        np.array([[voltage_std_V**2]]),
        gamma=np.r_[np.ones(n + 1), gamma],  # forget d only
        output_map=OutputMap(None, None, voltage, uses_input=True),
        transition_map=TransitionMap(transition),
    )
    P0 = np.zeros((N, N))
    P0[0, 0], P0[-1, -1] = soc_std**2, voltage_std_V**2  # at rest the surrogate is exact
    kf.reset(np.r_[soc0, np.zeros(n + 1)], P0)
    return kf


class SurrogateEKF:
    """The surrogate's EKF on the measured voltage, in one of :data:`OBSERVER_DESIGNS`.

    ``"paper"`` is :func:`paper_filter`; the other designs start from its model,
    tuning and prior and change what the module docstring lists.

    Parameters
    ----------
    surrogate : Surrogate
    design : str
        One of :data:`OBSERVER_DESIGNS`; default :data:`DEFAULT_OBSERVER`.
    gamma, soc0, soc_std, current_std_A : float
        Forgetting factor, prior SOC, its standard deviation and the current
        sensor's noise [A], as for :func:`paper_filter`; where the forgetting acts
        depends on the design.
    voltage_std_V : float
        Voltage-sensor accuracy [V]: the noise of the rest measurement of
        :meth:`start` (the ``"disturbance"`` design), which averaging does not remove.
    disturbance_std_V : float
        Random-walk standard deviation of the voltage disturbance per step [V]
        (``"disturbance"`` design).

    Attributes
    ----------
    kf : agecharge_edu.estimation.kalman.KalmanFilter
        The filter; its state is ``[s; x_bar]``, plus ``d`` last for the
        ``"disturbance"`` design. For an SOC-scheduled surrogate (``"disturbance"``
        only: the other designs are tuned by the paper ARX's innovation model) it is
        ``[s; x_V; d]``, the states that move the voltage; the others follow the
        current (:attr:`state` is the whole surrogate state).
    """

    def __init__(
        self,
        surrogate: Surrogate,
        design: str = DEFAULT_OBSERVER,
        gamma: float = 1.0,
        soc0: float = 0.2,
        soc_std: float = 0.1,
        current_std_A: float = 0.01,
        voltage_std_V: float = 1e-3,
        disturbance_std_V: float = 1e-3,
    ):
        if design not in OBSERVER_DESIGNS:
            raise ValueError(f"design must be one of {OBSERVER_DESIGNS}, got {design!r}")
        if not (isinstance(gamma, (int, float)) and 0.0 < gamma <= 1.0):
            raise ValueError(f"gamma must lie in (0, 1], got {gamma!r}")
        if not 0.0 <= soc0 <= 1.0:
            raise ValueError(f"soc0 must lie in [0, 1], got {soc0!r}")
        for name, value in (
            ("soc_std", soc_std),
            ("current_std_A", current_std_A),
            ("voltage_std_V", voltage_std_V),
            ("disturbance_std_V", disturbance_std_V),
        ):
            _check_std(name, value)
        self.surrogate, self.design, self.gamma = surrogate, design, float(gamma)
        self._spec = spec = DESIGNS[design]
        self.voltage_std_V = float(voltage_std_V)
        if surrogate.scheduled or surrogate.arx is None:
            if not spec.scheduled:
                usable = " or ".join(f"design={n!r}" for n, d in DESIGNS.items() if d.scheduled)
                raise ValueError(
                    f"design {design!r} is tuned by the paper ARX's innovation model "
                    f"(noise_model); an SOC-scheduled surrogate has none: use {usable}, "
                    "or identify(kind='paper') for the paper's designs"
                )
            # the filter carries the SOC, the voltage's states and d; the other outputs'
            # states follow the measured current and the estimated SOC (no noise: none)
            self._filtered = surrogate.relevant_states(("voltage",))
            self.nx = self._filtered.size
            self._full = surrogate.rest_state(soc0)
            self.kf = _scheduled_filter(
                surrogate,
                self._filtered,
                gamma,
                soc0,
                soc_std,
                current_std_A,
                voltage_std_V,
                disturbance_std_V,
            )
            self._soc_count = float(soc0)
            return
        self._filtered = None
        paper = paper_filter(surrogate, gamma, soc0, soc_std, current_std_A)
        nx = self.nx = paper.n
        if spec.forgets_soc:  # the paper's filter itself
            self.kf = paper
            return
        # the other designs: the paper's model, tuning and prior, changed as listed
        A, B, C, D = paper.A, paper.B, paper.C, paper.D
        Q, R, S = paper.Q, paper.R, paper.S
        x0, P0 = paper.x_prior, paper.P_prior
        forget = np.r_[1.0, np.full(nx - 1, gamma)]  # never forget the SOC's information
        if spec.disturbance:
            A = np.pad(A, ((0, 1), (0, 1)))
            A[nx, nx] = 1.0  # d is integrating
            B, C = np.vstack([B, [[0.0]]]), np.hstack([C, [[1.0]]])
            Q, S = np.pad(Q, ((0, 1), (0, 1))), np.vstack([S, [[0.0]]])
            Q[nx, nx] = disturbance_std_V**2
            P0 = np.pad(P0, ((0, 1), (0, 1)))
            P0[nx, nx] = voltage_std_V**2  # at rest the surrogate is exact
            forget, x0 = np.r_[np.ones(nx), gamma], np.r_[x0, 0.0]  # forget d only
        if spec.coulomb:  # a second output: the SOC itself, Coulomb-counted
            C, D = np.vstack([C, np.eye(1, nx)]), np.vstack([D, [[0.0]]])
            S = np.hstack([S, np.zeros((nx, 1))])
            R = np.diag([R[0, 0], soc_std**2])
        n = A.shape[0]
        sys = control.ss(A, B, C, D, surrogate.dt)
        output_map = _output_map(surrogate, n, 2 if spec.coulomb else 1)
        kf = KalmanFilter(sys, Q, R, S, gamma=forget, output_map=output_map)
        kf.reset(x0, P0)
        self.kf = kf
        self._soc_count = float(soc0)  # the "coulomb" design's pseudo-measurement

    def start(self, voltage_at_rest, iterations: int = 5) -> None:
        """Take the rest voltage before the charge (``"disturbance"`` design only).

        An iterated EKF update (Gauss-Newton on ``h_V``) on the mean of the rest
        samples, with the voltage sensor's accuracy ``voltage_std_V`` as its noise
        (averaging removes white noise, not a sensor's offset): at rest the
        surrogate's voltage is ``h_V(s)`` exactly, so this is an OCV look-up that
        fixes a wrong initial SOC. The other designs ignore it (the paper's filter
        starts with the first step of the charge).

        Parameters
        ----------
        voltage_at_rest : float or array_like
            The measured open-circuit voltage at ``t = 0`` [V], or several samples
            of it taken during the rest.
        iterations : int
            Gauss-Newton iterations of the update.
        """
        if not self._spec.disturbance:
            return
        samples = np.atleast_1d(np.asarray(voltage_at_rest, dtype=float))
        if samples.size == 0 or not np.all(np.isfinite(samples)):
            raise ValueError(f"voltage_at_rest must be finite voltages, got {voltage_at_rest!r}")
        voltage_at_rest = float(np.mean(samples))
        kf = self.kf
        x_lin, R = kf.x_prior.copy(), np.array([[self.voltage_std_V**2]])
        for _ in range(iterations):
            C = kf.output_jacobian(x_lin, 0.0)
            innovation = voltage_at_rest - kf.output(x_lin, 0.0) - C @ (kf.x_prior - x_lin)
            x_post, P_post, _, _ = update(kf.x_prior, kf.P_prior, C, R, innovation)
            x_lin = x_post
        x_post[0] = min(max(x_post[0], 0.0), 1.0)
        kf.x_prior, kf.P_prior = x_post, P_post
        self._soc_count = float(x_post[0])
        kf.consider = (0,)  # from now on the SOC is counted, not corrected (class docstring)
        if self._filtered is not None:
            self._full[0] = x_post[0]

    def update(self, current: float, voltage: float) -> None:
        """Process one step: the current held over it and the voltage at its end."""
        if self._spec.coulomb:
            self.kf.update(current, np.array([voltage, self._soc_count]))
            self._soc_count += self.surrogate.dt * current / (self.surrogate.capacity_Ah * 3600.0)
        else:
            self.kf.update(current, voltage)
        if self._filtered is not None:  # the states the filter does not carry
            sur, full = self.surrogate, self._full
            B = np.tensordot(sur.weights(self.kf.x_post[0])[0], sur.B, axes=1)
            full[1:] = sur.A @ full[1:] + B @ sur.inputs(current)[0]
            full[self._filtered] = self.kf.x_prior[: self.nx]

    @property
    def state(self) -> np.ndarray:
        """The surrogate state ``[s; x_bar]`` predicted for the next step (the MPC's)."""
        if self._filtered is not None:
            return self._full.copy()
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
        """The estimated voltage disturbance ``d`` [V] (0 without one)."""
        return float(self.kf.x_prior[self.nx]) if self._spec.disturbance else 0.0

    def voltage(self, current: float) -> float:
        """The model's voltage after the last measurement update [V]."""
        return float(self.kf.output(self.kf.x_post, current)[0])


@dataclass(frozen=True, eq=False)
class EstimationResult(EstimateErrors):
    """The DFN's SOC and voltage beside an observer's estimates.

    Arrays are aligned with the plant trajectory (length N+1): ``soc_est[k]`` is the
    estimate of the SOC at ``time[k]`` given the voltages up to ``time[k]``, and
    ``voltage_est[k]`` the model's voltage there after the last measurement update.
    ``soc_rmse`` and ``voltage_rmse`` are those of
    :class:`agecharge_edu.metrics.EstimateErrors`.

    Attributes
    ----------
    label : str
    gamma : float or None
        None for the open-loop surrogate.
    time, current, soc_true, soc_est, soc_std, voltage_true, voltage_est : ndarray
    """

    label: str
    gamma: float | None
    time: np.ndarray
    current: np.ndarray
    soc_true: np.ndarray
    soc_est: np.ndarray
    soc_std: np.ndarray
    voltage_true: np.ndarray
    voltage_est: np.ndarray

    @property
    def final_soc_error(self) -> float:
        """Estimated minus true SOC at the end."""
        return float(self.soc_est[-1] - self.soc_true[-1])


def estimate(
    surrogate: Surrogate,
    trajectory: PlantTrajectory,
    gamma: float = 1.0,
    soc0_guess: float | None = None,
    soc_std: float = 0.1,
    design: str = "paper",
) -> EstimationResult:
    """Run the surrogate's EKF on a plant trajectory's current and voltage.

    Parameters
    ----------
    surrogate : Surrogate
    trajectory : PlantTrajectory
        The measured current and voltage (the DFN's other fields are only used to
        score the estimate).
    gamma : float
        Forgetting factor in (0, 1].
    soc0_guess : float, optional
        The filter's initial SOC; default the true one.
    soc_std : float
        Prior SOC standard deviation.
    design : str
        One of :data:`OBSERVER_DESIGNS`; default the paper's filter (Figs. 5-6).

    Returns
    -------
    EstimationResult
    """
    soc0 = float(trajectory.soc[0]) if soc0_guess is None else float(soc0_guess)
    ekf = SurrogateEKF(surrogate, design, gamma=gamma, soc0=soc0, soc_std=soc_std)
    ekf.start(float(trajectory.voltage[0]))  # the trajectory starts from rest
    n = len(trajectory.time) - 1
    soc = np.empty(n + 1)
    std = np.empty(n + 1)
    volt = np.empty(n + 1)
    soc[0], std[0] = ekf.soc, ekf.soc_std
    volt[0] = surrogate.h(ekf.soc)[0] + ekf.voltage_offset
    for k in range(n):
        current = trajectory.current[k + 1]
        ekf.update(current, trajectory.voltage[k + 1])
        volt[k + 1] = ekf.voltage(current)
        soc[k + 1], std[k + 1] = ekf.soc, ekf.soc_std
    return EstimationResult(
        label=f"{DESIGNS[design].label}, gamma = {gamma:g}",
        gamma=float(gamma),
        time=trajectory.time,
        current=trajectory.current,
        soc_true=trajectory.soc,
        soc_est=soc,
        soc_std=std,
        voltage_true=trajectory.voltage,
        voltage_est=volt,
    )


def open_loop(surrogate: Surrogate, trajectory: PlantTrajectory, soc0: float | None = None):
    """The surrogate run open loop on the trajectory's current: no correction at all."""
    soc0 = float(trajectory.soc[0]) if soc0 is None else float(soc0)
    pred = surrogate.simulate(trajectory.current[1:], soc0)
    return EstimationResult(
        label="open-loop surrogate",
        gamma=None,
        time=trajectory.time,
        current=trajectory.current,
        soc_true=trajectory.soc,
        soc_est=pred.soc,
        soc_std=np.zeros_like(pred.soc),
        voltage_true=trajectory.voltage,
        voltage_est=pred.voltage,
    )


def estimation_table(results) -> pd.DataFrame:
    """SOC and voltage RMSE (and final SOC error) per result."""
    return pd.DataFrame(
        [
            dict(
                estimator=r.label,
                soc_rmse=r.soc_rmse,
                final_soc_error=r.final_soc_error,
                voltage_rmse_mV=1e3 * r.voltage_rmse,
            )
            for r in results
        ]
    ).set_index("estimator")
