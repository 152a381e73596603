"""The surrogate's Kalman filters: the noise model, the voltage map and the filter builders.

:func:`paper_filter` is the paper's observer (§3.2), tuned by :func:`noise_model`;
:func:`scheduled_filter` the offset-free filter of an SOC-scheduled surrogate.
"""

from __future__ import annotations

import math
from bisect import bisect_right

import control
import numpy as np

from agecharge_edu.estimation.kalman import KalmanFilter, OutputMap, TransitionMap
from agecharge_edu.surrogate.model import Surrogate

__all__ = [
    "cubic_and_slope",
    "noise_model",
    "paper_filter",
    "scheduled_filter",
    "voltage_output_map",
]


def _check_std(name: str, value) -> None:
    if not (isinstance(value, (int, float)) and 0.0 < value < 1.0):
        raise ValueError(f"{name} must lie in (0, 1), got {value!r}")


def noise_model(surrogate: Surrogate, current_std_A: float = 0.01):
    """The voltage-only EKF's ``Q, R, S``, from the surrogate's identification residuals.

    The ARX model in innovation form has ``w = K e``, ``v = e`` (``e`` of covariance
    ``R6``, the residuals'); with ``K_a = [0; K]`` (no innovation in the SOC row)::

        Q = K_a R6 K_a^T,    R = R6[V, V],    S = K_a R6[:, V],

    plus the current sensor's noise in the SOC row of eq. (9), ``Q[0, 0] = (dt
    current_std_A / (3600 C_b))^2``.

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


def cubic_and_slope(c0: float, c1: float, c2: float, c3: float, d: float) -> tuple:
    """A spline segment's ``c0 d^3 + c1 d^2 + c2 d + c3`` and its slope, as scipy sums them.

    scipy's ``evaluate_poly1``: the sum of ``c[k] * z * prefactor`` with ``z = d^j`` built
    up, term by term (the same numbers to the last bit); the compiled observer step
    compiles this function itself.

    Parameters
    ----------
    c0, c1, c2, c3 : float
        The segment's coefficients, highest power first.
    d : float
        The distance from the segment's break point.

    Returns
    -------
    tuple of float
        ``(value, slope)``.
    """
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


class VoltageMap:
    """The surrogate's rest voltage ``h_V(s)`` and its slope, in one float evaluation.

    The voltage column of the surrogate's spline with scipy's arithmetic, term by term
    (the same numbers to the last bit, checked at construction; else ``h`` and ``dh``).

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
        return cubic_and_slope(c0, c1, c2, c3, s - self._breaks[i])

    @property
    def breaks(self) -> np.ndarray:
        """The spline's break points (its ``x``)."""
        return np.array(self._breaks)

    @property
    def coefficients(self) -> np.ndarray:
        """Each segment's cubic ``c0 d^3 + c1 d^2 + c2 d + c3``, ``d = s - break``, (segments, 4)."""
        return np.array(self._coef)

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


def voltage_output_map(surrogate: Surrogate, n: int, p: int) -> OutputMap:
    """The output map of a filter that measures the voltage first: ``g(x) = [h_V(s), 0,
    ...]`` (``p`` outputs) and its Jacobian on ``n`` states (the SOC first)."""
    voltage = VoltageMap(surrogate)

    def both(x):
        h, dh = voltage(x[0])
        g, J = np.zeros(p), np.zeros((p, n))
        g[0], J[0, 0] = h, dh
        return g, J

    return OutputMap(lambda x: both(x)[0], lambda x: both(x)[1], both)


def paper_filter(
    surrogate: Surrogate,
    gamma: float = 1.0,
    soc0: float = 0.2,
    soc_std: float = 0.1,
    current_std_A: float = 0.01,
) -> KalmanFilter:
    """The paper's observer (§3.2, Figs. 5-6): an EKF on ``[s; x_bar]`` that measures the voltage.

    The surrogate's eq. (12) with the voltage, ``V_k = h_V(s_k) + C_V x_bar_k + D_V
    I_k``, as the only measurement, tuned by :func:`noise_model`; its prior is ``[soc0;
    0]`` with covariance ``Q`` but for the SOC's variance, ``soc_std^2``.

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
    output_map = voltage_output_map(surrogate, m.nstates, 1)
    kf = KalmanFilter(sys, Q, R, S, gamma=gamma, output_map=output_map)
    P0 = Q.copy()
    P0[0, 0] = soc_std**2
    kf.reset(x0, P0)
    return kf


def scheduled_filter(
    surrogate, states, gamma, soc0, soc_std, current_std_A, voltage_std_V, disturbance_std_V
) -> KalmanFilter:
    """The ``"disturbance"`` design's EKF for an SOC-scheduled surrogate.

    State ``[s; x_V; d]``: the SOC (eq. 9), the states that move the voltage
    (``states``, indices into ``[s; x]``) and the voltage disturbance, a random walk of
    ``disturbance_std_V`` per step forgotten at ``gamma`` (the other states have no
    process noise: an output-error model's). The transition ``B(s) phi(I)`` and the
    voltage ``h_V(s) + C_V(s) x + D_V(s) phi(I) + d`` are linearised every step.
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
