"""What drifts in a cell and its sensors: a current-sensor bias and the capacity.

The SOC row of every observer counts the *measured* current, eq. (9): ``s_{k+1} = s_k +
dt I_meas,k / (3600 C)``. A sensor bias ``b`` (it reads ``I + b``) and a capacity ``C``
that is not the fresh cell's both make that count drift. At rest only the bias drifts
it, so a rest's current readings measure the bias, and with the bias known the SOC
change between two rests against the charge counted between them measures the capacity
(Plett 2004, Part 3; the bias as a filter state: Zhao, Duncan & Howey 2017).

:class:`DriftFilter` is that parameter filter, a two-state EKF on ``theta = [b, C]``
beside the state observer (dual estimation), whose :class:`DriftEstimate` carries over
from one charge to the next; between measurements the parameters are random walks.
:func:`learn_ageing` learns the lithium lost from two rest voltages.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

__all__ = ["AgeingFit", "DriftEstimate", "DriftFilter", "learn_ageing", "learn_from_rests"]


def _finite(name, value, positive=False, nonneg=False):
    ok = isinstance(value, (int, float, np.floating)) and math.isfinite(value)
    if ok and positive:
        ok = value > 0
    if ok and nonneg:
        ok = value >= 0
    if not ok:
        what = "a positive" if positive else "a non-negative" if nonneg else "a finite"
        raise ValueError(f"{name} must be {what} number, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class DriftEstimate:
    """An estimate of the current-sensor bias and the capacity, with its uncertainty.

    Attributes
    ----------
    current_bias_A : float
        The sensor reads ``I + current_bias_A`` [A].
    capacity_Ah : float
        The cell's capacity ``C`` of eq. (9) [A h].
    covariance : tuple of tuple
        2 x 2 covariance of ``(current_bias_A, capacity_Ah)`` [A^2, A Ah, Ah^2].
    rests : int
        How many rests it has learned from.
    lithium_loss_Ah : float
        Cyclable lithium lost to the SEI [A h], if learned (:func:`learn_ageing`).
    lithium_loss_std_Ah : float
        Its standard deviation [A h].
    """

    current_bias_A: float
    capacity_Ah: float
    covariance: tuple
    rests: int = 0
    lithium_loss_Ah: float = 0.0
    lithium_loss_std_Ah: float = 0.25

    def __post_init__(self):
        _finite("current_bias_A", self.current_bias_A)
        _finite("capacity_Ah", self.capacity_Ah, positive=True)
        P = np.asarray(self.covariance, dtype=float)
        if P.shape != (2, 2) or not np.all(np.isfinite(P)) or not np.allclose(P, P.T):
            raise ValueError(
                f"covariance must be a symmetric finite 2 x 2, got {self.covariance!r}"
            )
        if np.any(np.linalg.eigvalsh(P) < -1e-15 * max(1.0, float(np.max(np.abs(P))))):
            raise ValueError("covariance must be positive semidefinite")
        _finite("lithium_loss_Ah", self.lithium_loss_Ah, nonneg=True)
        _finite("lithium_loss_std_Ah", self.lithium_loss_std_Ah, positive=True)

    @classmethod
    def prior(
        cls, capacity_Ah: float, capacity_std_Ah: float | None = None, bias_std_A: float = 0.1
    ) -> DriftEstimate:
        """What is known before any rest: no bias, the nominal capacity.

        Parameters
        ----------
        capacity_Ah : float
            The nominal (fresh) capacity [A h].
        capacity_std_Ah : float, optional
            Its standard deviation; default 10 % of it.
        bias_std_A : float
            The bias's standard deviation [A] (a sensor's datasheet offset).

        Returns
        -------
        DriftEstimate
        """
        capacity_Ah = _finite("capacity_Ah", capacity_Ah, positive=True)
        std_c = 0.1 * capacity_Ah if capacity_std_Ah is None else capacity_std_Ah
        std_c = _finite("capacity_std_Ah", std_c, positive=True)
        std_b = _finite("bias_std_A", bias_std_A, positive=True)
        return cls(0.0, capacity_Ah, ((std_b**2, 0.0), (0.0, std_c**2)))

    @property
    def current_bias_std_A(self) -> float:
        """Standard deviation of the bias [A]."""
        return math.sqrt(max(self.covariance[0][0], 0.0))

    @property
    def capacity_std_Ah(self) -> float:
        """Standard deviation of the capacity [A h]."""
        return math.sqrt(max(self.covariance[1][1], 0.0))


class DriftFilter:
    """The dual parameter filter on ``[current bias, capacity]`` (module docstring).

    Parameters
    ----------
    estimate : DriftEstimate
        The prior (e.g. :meth:`DriftEstimate.prior`, or the last charge's estimate).
    current_std_A : float
        White noise of one current reading [A] (> 0).
    drift_std_A : float
        Random-walk standard deviation of the bias between two updates [A].
    drift_std_Ah : float
        Random-walk standard deviation of the capacity between two updates [A h].

    Examples
    --------
    A sensor reading 50 mA at rest, 60 readings of 10 mA noise:

    >>> import numpy as np
    >>> f = DriftFilter(DriftEstimate.prior(5.0))
    >>> readings = 0.05 + 0.01 * np.random.default_rng(0).standard_normal(60)
    >>> est = f.at_rest(readings)
    >>> round(est.current_bias_A, 3), round(est.current_bias_std_A, 4)
    (0.051, 0.0013)
    """

    def __init__(
        self,
        estimate: DriftEstimate,
        current_std_A: float = 0.01,
        drift_std_A: float = 0.0,
        drift_std_Ah: float = 0.0,
    ):
        if not isinstance(estimate, DriftEstimate):
            raise ValueError(f"estimate must be a DriftEstimate, got {type(estimate).__name__}")
        self.current_std_A = _finite("current_std_A", current_std_A, positive=True)
        self.drift_std_A = _finite("drift_std_A", drift_std_A, nonneg=True)
        self.drift_std_Ah = _finite("drift_std_Ah", drift_std_Ah, nonneg=True)
        self.estimate = estimate

    def _state(self):
        est = self.estimate
        x = np.array([est.current_bias_A, est.capacity_Ah])
        P = np.array(est.covariance, dtype=float) + np.diag(
            [self.drift_std_A**2, self.drift_std_Ah**2]
        )
        return x, P

    def _store(self, x, P):
        P = 0.5 * (P + P.T)
        capacity = max(float(x[1]), 1e-6)  # a capacity stays positive
        self.estimate = replace(
            self.estimate,
            current_bias_A=float(x[0]),
            capacity_Ah=capacity,
            covariance=tuple(tuple(float(v) for v in row) for row in P),
            rests=self.estimate.rests + 1,
        )
        return self.estimate

    def at_rest(self, current_readings) -> DriftEstimate:
        """Learn the bias from the current sensor's readings while the cell rests.

        Each reading is ``b + v`` (white ``v``): a Kalman update with their mean.

        Parameters
        ----------
        current_readings : array_like
            The sensor's readings during the rest [A], at least one.

        Returns
        -------
        DriftEstimate
            The updated estimate (also :attr:`estimate`).
        """
        y = np.atleast_1d(np.asarray(current_readings, dtype=float))
        if y.size == 0 or not np.all(np.isfinite(y)):
            raise ValueError(f"current_readings must be finite currents, got {current_readings!r}")
        x, P = self._state()
        H = np.array([[1.0, 0.0]])
        r = self.current_std_A**2 / y.size
        return self._store(*_update(x, P, H, r, float(np.mean(y)) - x[0]))

    def between_rests(
        self,
        soc_before: float,
        soc_after: float,
        soc_std: float,
        charge_As: float,
        duration_s: float,
        iterations: int = 10,
    ) -> DriftEstimate:
        """Learn the capacity from the SOC change between two rests.

        ``s_after - s_before = (charge_As - b duration_s) / (3600 C)``, an iterated
        EKF update on ``[b, C]`` (Gauss-Newton on the ``1/C``).

        Parameters
        ----------
        soc_before, soc_after : float
            The SOCs at the two rests, each in [0, 1].
        soc_std : float
            Standard deviation of each (> 0).
        charge_As : float
            The charge the current sensor counted between them [A s].
        duration_s : float
            The time between them [s] (> 0).
        iterations : int
            Gauss-Newton iterations of the update (>= 1).

        Returns
        -------
        DriftEstimate
        """
        for name, v in (("soc_before", soc_before), ("soc_after", soc_after)):
            if not (isinstance(v, (int, float, np.floating)) and 0.0 <= v <= 1.0):
                raise ValueError(f"{name} must lie in [0, 1], got {v!r}")
        soc_std = _finite("soc_std", soc_std, positive=True)
        charge_As = _finite("charge_As", charge_As)
        duration_s = _finite("duration_s", duration_s, positive=True)
        if not (isinstance(iterations, int) and iterations >= 1):
            raise ValueError(f"iterations must be a positive integer, got {iterations!r}")
        x, P = self._state()
        r = 2.0 * soc_std**2
        x_lin = x
        for _ in range(iterations):  # iterated EKF: Gauss-Newton on the 1/C nonlinearity
            b, c = x_lin
            net = charge_As - b * duration_s
            predicted = net / (3600.0 * c)
            H = np.array([[-duration_s / (3600.0 * c), -net / (3600.0 * c * c)]])
            innovation = (soc_after - soc_before) - predicted - float((H @ (x - x_lin))[0])
            x_new, P_new = _update(x, P, H, r, innovation)
            x_lin = np.array([x_new[0], max(x_new[1], 1e-6)])
        return self._store(x_new, P_new)


def _update(x, P, H, r, innovation):
    """A Kalman measurement update of a scalar measurement (Joseph form)."""
    S = float((H @ P @ H.T)[0, 0]) + r
    K = (P @ H.T) / S
    x = x + K[:, 0] * innovation
    IKH = np.eye(x.size) - K @ H
    P = IKH @ P @ IKH.T + r * (K @ K.T)
    return x, P


@lru_cache(maxsize=256)
def _aged(cell, lithium_loss_Ah):
    from agecharge_edu.plant.ageing import aged_cell

    return aged_cell(cell, lithium_loss_Ah=lithium_loss_Ah)


@dataclass(frozen=True)
class AgeingFit:
    """How :func:`learn_ageing` weighs its two rest voltages and how long it iterates.

    Attributes
    ----------
    voltage_std_V : float
        Accuracy of each rest voltage [V] (sensor and incomplete relaxation), > 0.
    soc_std : float
        Prior standard deviation of the SOC at the first rest, > 0.
    iterations : int
        Gauss-Newton iterations (>= 1).
    """

    voltage_std_V: float = 1e-3
    soc_std: float = 0.1
    iterations: int = 10

    def __post_init__(self):
        _finite("voltage_std_V", self.voltage_std_V, positive=True)
        _finite("soc_std", self.soc_std, positive=True)
        if not (isinstance(self.iterations, int) and self.iterations >= 1):
            raise ValueError(f"iterations must be a positive integer, got {self.iterations!r}")


def learn_ageing(
    estimate: DriftEstimate,
    cell,
    voltage_before: float,
    voltage_after: float,
    charge_As: float,
    duration_s: float,
    fit: AgeingFit = AgeingFit(),
) -> DriftEstimate:
    """Learn the lithium lost from the voltages of two rests and the charge between them.

    An iterated EKF update of the SOC at the first rest ``s_1`` and the loss ``L``, of
    open-circuit voltage ``OCV_L`` and capacity ``C(L)``
    (:func:`~agecharge_edu.plant.ageing.aged_cell`)::

        V_1 = OCV_L(s_1),    V_2 = OCV_L(s_1 + (Q - b t) / (3600 C(L)))

    Parameters
    ----------
    estimate : DriftEstimate
        The prior (its bias corrects the counted charge).
    cell : Cell
        The fresh cell (at its reference temperature).
    voltage_before, voltage_after : float
        The relaxed rest voltages [V].
    charge_As : float
        The charge the sensor counted between the rests [A s].
    duration_s : float
        The time between them [s] (> 0).
    fit : AgeingFit
        The voltages' accuracy, the SOC prior and the iterations.

    Returns
    -------
    DriftEstimate
        With ``lithium_loss_Ah``, its standard deviation, and ``capacity_Ah = C(L)``.
    """
    from scipy.optimize import brentq

    if not isinstance(estimate, DriftEstimate):
        raise ValueError(f"estimate must be a DriftEstimate, got {type(estimate).__name__}")
    if not isinstance(fit, AgeingFit):
        raise ValueError(f"fit must be an AgeingFit, got {type(fit).__name__}")
    v1 = _finite("voltage_before", voltage_before)
    v2 = _finite("voltage_after", voltage_after)
    charge_As = _finite("charge_As", charge_As)
    duration_s = _finite("duration_s", duration_s, positive=True)
    sv, soc_std, iterations = float(fit.voltage_std_V), float(fit.soc_std), fit.iterations
    lo_v, hi_v = float(cell.ocv(0.0)), float(cell.ocv(1.0))
    for name, v in (("voltage_before", v1), ("voltage_after", v2)):
        if not lo_v <= v <= hi_v:
            raise ValueError(
                f"{name} must lie in the rest-voltage range [{lo_v:.3f}, {hi_v:.3f}] V"
            )
    l_max = 0.45 * cell.window.capacity_Ah
    net = charge_As - estimate.current_bias_A * duration_s

    def predict(x):
        s1, loss = x
        aged = _aged(cell, float(min(max(loss, 0.0), l_max)))
        s2 = s1 + net / (3600.0 * aged.window.capacity_Ah)
        return np.array([float(aged.ocv(s1)), float(aged.ocv(s2))])

    s1_fresh = brentq(lambda s: float(cell.ocv(s)) - v1, 0.0, 1.0, xtol=1e-10)
    x_prior = np.array([s1_fresh, estimate.lithium_loss_Ah])
    P = np.diag([soc_std**2, estimate.lithium_loss_std_Ah**2])
    R = np.eye(2) * sv**2
    y = np.array([v1, v2])
    x_lin = x_prior.copy()
    steps = np.array([1e-6, 1e-5])
    for _ in range(iterations):
        g = predict(x_lin)
        H = np.column_stack(
            [(predict(x_lin + np.eye(2)[j] * steps[j]) - g) / steps[j] for j in range(2)]
        )
        S = H @ P @ H.T + R
        K = np.linalg.solve(S, H @ P).T
        x_new = x_prior + K @ (y - g - H @ (x_prior - x_lin))
        x_new[1] = min(max(x_new[1], 0.0), l_max)
        x_lin = x_new
    IKH = np.eye(2) - K @ H
    P_post = IKH @ P @ IKH.T + K @ R @ K.T
    loss, loss_std = float(x_lin[1]), math.sqrt(max(P_post[1, 1], 1e-12))
    capacity = _aged(cell, loss).window.capacity_Ah
    dC = (_aged(cell, min(loss + 1e-4, l_max)).window.capacity_Ah - capacity) / 1e-4
    cov = np.array(estimate.covariance, dtype=float)
    cov[1, 1], cov[0, 1], cov[1, 0] = (dC * loss_std) ** 2, 0.0, 0.0
    return replace(
        estimate,
        capacity_Ah=float(capacity),
        covariance=tuple(tuple(float(v) for v in row) for row in cov),
        rests=estimate.rests + 1,
        lithium_loss_Ah=loss,
        lithium_loss_std_Ah=loss_std,
    )


def learn_from_rests(learned, fresh, trajectory, v_rest: float, rest_s: int, bias_A=0.0):
    """:func:`learn_ageing` from a charge (which starts from rest) and the rest after it.

    Parameters
    ----------
    learned : DriftEstimate
        The charge's own estimate, the prior.
    fresh : Cell
        The fresh cell.
    trajectory : PlantTrajectory
        The charge, from rest.
    v_rest : float
        The voltage at the end of the rest after it [V].
    rest_s : int
        The rest's length [s].
    bias_A : float
        The current sensor's bias [A].

    Returns
    -------
    DriftEstimate
    """
    traj = trajectory
    counted = float(np.sum((traj.current[1:] + bias_A) * np.diff(traj.time)))
    return learn_ageing(
        learned, fresh, float(traj.voltage[0]), v_rest, counted, float(traj.time[-1]) + rest_s
    )
