"""Kalman filter with forgetting factor and cross-correlated noise (paper §3.2).

The Kalman filter with forgetting factor of Beelen et al. (2020), used as an EKF on the
surrogate. The paper's eqs. (19)-(23) are garbled; this is the corrected filter, in the
form :func:`update`, :func:`predict` and :meth:`KalmanFilter.update` implement.

The model is eq. (17), with ``w``, ``v`` white and correlated within a step::

    x_{k+1} = A x_k + B u_k + w_k,        y_k = C x_k + D u_k + g(x_k) + v_k,
    E[w_k w_k^T] = Q,    E[v_k v_k^T] = R,    E[w_k v_k^T] = S,

``g`` an optional output nonlinearity (:class:`OutputMap`, making the filter an EKF).
``u_k`` is held over step ``k`` and ``y_k`` measured at its end (eq. (12)); *prior*
quantities (``x_prior``, ``P_prior``) are before ``y_k``, *posterior* ones after.
``S`` follows the innovation form of an ARX model, ``w_k = K e_k``, ``v_k = e_k``
(Ljung 1999), so it enters the time update, not the gain (unlike Simon 2006, §7.1).

Measurement update, forgetting factor ``0 < gamma <= 1`` (eqs. (19)-(21))::

    C_k     = C + dg/dx(x_prior)
    e_k     = y_k - C x_prior - D u_k - g(x_prior)            (the innovation)
    Sigma_k = C_k P_prior C_k^T + gamma R
    L_k     = P_prior C_k^T Sigma_k^-1
    x_post  = x_prior + L_k e_k
    P_post  = (1/gamma) (I - L_k C_k) P_prior                  (in Joseph form)

Forgetting inflates the prior by ``1/gamma`` (Simon 2006, §7.4, with ``alpha^2 =
1/gamma``); a vector ``gamma`` inflates ``W P_prior W``, ``W = diag(gamma)^(-1/2)``.

Time update with the same-step correlation (eqs. (22)-(23))::

    C_k^+        = C + dg/dx(x_post)
    r_k          = y_k - C x_post - D u_k - g(x_post)          (the residual)
    x_prior_next = A x_post + B u_k + S R^-1 r_k
    P_prior_next = (A - S R^-1 C_k^+) P_post (A - S R^-1 C_k^+)^T + Q - S R^-1 S^T

Without ``S`` (or with a missing, NaN or inf, measurement, which also skips the
measurement update) it is ``A x_post + B u_k``, ``A P_post A^T + Q``. A
:class:`TransitionMap` adds ``f(x, u)`` to the transition (propagated with ``A +
df/dx``), and an output map may read the input (``g(x, u)``).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import control
import numpy as np
from scipy.linalg import cho_factor, cho_solve
from scipy.linalg.lapack import dpotrf, dpotrs

__all__ = [
    "KalmanFilter",
    "MissingMeasurementWarning",
    "OutputMap",
    "TransitionMap",
    "predict",
    "update",
]


class MissingMeasurementWarning(UserWarning):
    """A NaN or inf measurement was skipped (prediction only)."""


@dataclass(frozen=True)
class OutputMap:
    """An additive output nonlinearity ``g(x)`` and its Jacobian ``dg/dx``.

    Parameters
    ----------
    value : callable
        ``g(x) -> (p,)``.
    jacobian : callable
        ``dg/dx (x) -> (p, n)``.
    value_and_jacobian : callable, optional
        ``x -> (g(x), dg/dx (x))`` in one call, the same numbers as ``value`` and
        ``jacobian``; used when given.
    uses_input : bool
        The map is ``g(x, u)``.
    """

    value: Callable[[np.ndarray], np.ndarray]
    jacobian: Callable[[np.ndarray], np.ndarray]
    value_and_jacobian: Callable[[np.ndarray], tuple] | None = None
    uses_input: bool = False

    def both(self, x, u=None):
        """The output nonlinearity and its Jacobian at ``x``, in one call.

        Parameters
        ----------
        x : ndarray, (n,)
            State.
        u : ndarray, optional
            The input, passed on when the map ``uses_input``.

        Returns
        -------
        tuple
            ``(g(x), dg/dx (x))``.
        """
        args = (x, u) if self.uses_input else (x,)
        if self.value_and_jacobian is not None:
            return self.value_and_jacobian(*args)
        return self.value(*args), self.jacobian(*args)


@dataclass(frozen=True)
class TransitionMap:
    """An additive state-transition nonlinearity ``f(x, u)`` and its Jacobian ``df/dx``.

    The model becomes ``x_{k+1} = A x_k + B u_k + f(x_k, u_k) + w_k``.

    Parameters
    ----------
    value_and_jacobian : callable
        ``(x, u) -> (f(x, u), df/dx (x, u))``.
    """

    value_and_jacobian: Callable[[np.ndarray, np.ndarray], tuple]


def _sym(P):
    return 0.5 * (P + P.T)


def update(x_prior, P_prior, C_k, R, innovation, gamma=1.0):
    """Measurement update with forgetting factor (Joseph form).

    Parameters
    ----------
    x_prior : ndarray, (n,)
    P_prior : ndarray, (n, n)
    C_k : ndarray, (p, n)
        Output matrix, linearised at ``x_prior`` for an EKF.
    R : ndarray, (p, p)
    innovation : ndarray, (p,)
        ``y_k - y_hat(x_prior)``.
    gamma : float or ndarray, (n,)
        Forgetting factor, one for the whole state or one per state (module docstring).

    Returns
    -------
    x_post, P_post, L, Sigma : ndarray
    """
    if np.ndim(gamma):  # per-state forgetting: inflate the prior, then an ordinary update
        w = 1.0 / np.sqrt(np.asarray(gamma, dtype=float))
        return update(x_prior, _sym(P_prior * np.outer(w, w)), C_k, R, innovation, 1.0)
    Sigma = _sym(C_k @ P_prior @ C_k.T + gamma * R)  # eq. (19)
    chol = cho_factor(Sigma)
    L = cho_solve(chol, C_k @ P_prior).T  # P C^T Sigma^-1 without an inverse
    x_post = x_prior + L @ innovation
    I_LC = np.eye(len(x_prior)) - L @ C_k
    # Joseph form of (1/gamma)(I - L C) P: equal at this gain, and symmetric PSD
    P_post = _sym(I_LC @ P_prior @ I_LC.T / gamma + L @ R @ L.T)
    return x_post, P_post, L, Sigma


def predict(x_post, P_post, A, B, u, Q, S=None, R_chol=None, C_k=None, residual=None):
    """Time update with same-step cross-correlation ``S`` (none when ``S`` is None).

    Parameters
    ----------
    x_post, P_post : ndarray
    A, B : ndarray
    u : ndarray, (m,)
    Q : ndarray, (n, n)
    S : ndarray, (n, p), optional
    R_chol : tuple, optional
        ``scipy.linalg.cho_factor(R)``, needed with ``S``.
    C_k : ndarray, optional
        Output matrix, needed with ``S``.
    residual : ndarray, optional
        ``y_k - y_hat(x_post)``, needed with ``S``; None skips the correction.

    Returns
    -------
    x_prior, P_prior : ndarray
    """
    if S is None or residual is None:
        return A @ x_post + B @ u, _sym(A @ P_post @ A.T + Q)
    SRinv = cho_solve(R_chol, S.T).T  # S R^-1
    Abar = A - SRinv @ C_k
    x_prior = A @ x_post + B @ u + SRinv @ residual
    P_prior = _sym(Abar @ P_post @ Abar.T + Q - SRinv @ S.T)
    return x_prior, P_prior


def _check_psd(M, name, definite):
    M = np.atleast_2d(np.asarray(M, dtype=float))
    if M.shape[0] != M.shape[1]:
        raise ValueError(f"{name} must be square, got shape {M.shape}")
    if not np.all(np.isfinite(M)) or not np.allclose(M, M.T, rtol=1e-10, atol=1e-14):
        raise ValueError(f"{name} must be symmetric and finite")
    eig = np.linalg.eigvalsh(M)
    tol = 1e-12 * max(1.0, float(np.max(np.abs(eig))))
    if definite and eig.min() <= 0:
        raise ValueError(f"{name} must be positive definite (smallest eigenvalue {eig.min():.3g})")
    if not definite and eig.min() < -tol:
        raise ValueError(
            f"{name} must be positive semidefinite (smallest eigenvalue {eig.min():.3g})"
        )
    return M


class KalmanFilter:
    """Kalman filter (EKF with ``output_map``) with forgetting and same-step correlation.

    Parameters
    ----------
    sys : control.StateSpace
        Discrete-time model, n states, m inputs, p measured outputs.
    Q : array_like, (n, n)
        Process-noise covariance, symmetric positive semidefinite.
    R : array_like, (p, p)
        Measurement-noise covariance, symmetric positive definite.
    S : array_like, (n, p), optional
        ``E[w_k v_k^T]``; ``[[Q, S], [S^T, R]]`` must be positive semidefinite.
    gamma : float or array_like, optional
        Forgetting factor in (0, 1]; 1 is the ordinary Kalman filter. An array of
        ``n`` factors forgets each state at its own rate (see :func:`update`).
    output_map : OutputMap, optional
        Additive output nonlinearity ``g(x)`` (or ``g(x, u)``); makes the filter an EKF.
    transition_map : TransitionMap, optional
        Additive transition nonlinearity ``f(x, u)``; not with ``S``.

    Attributes
    ----------
    x_prior, P_prior : ndarray
        Prediction for the next step.
    x_post, P_post : ndarray
        Estimate after the last measurement.
    L : ndarray
        The last measurement-update gain ``L_k`` of eq. (20), (n, p).
    K : ndarray
        The same gain, the same array as ``L`` (its older name; the course keeps ``K``
        for the ARX's innovation-form gain).
    innovation : ndarray
        The last ``y_k - y_hat(x_prior)``.
    Sigma : ndarray
        Its predicted covariance ``C P C^T + gamma R``.
    consider : tuple of int
        States the measurement update does not correct (Schmidt-Kalman consider
        states: zero rows of the gain); empty by default, settable between updates.

    Notes
    -----
    ``Q``, ``R``, ``S``, ``gamma`` and the model are fixed at construction.
    """

    def __init__(
        self,
        sys,
        Q,
        R,
        S=None,
        gamma: float = 1.0,
        output_map: OutputMap | None = None,
        transition_map: TransitionMap | None = None,
    ):
        if not isinstance(sys, control.StateSpace) or not sys.isdtime(strict=True):
            raise ValueError("sys must be a discrete-time control.StateSpace")
        n, m, p = sys.nstates, sys.ninputs, sys.noutputs
        if np.ndim(gamma):
            g = np.asarray(gamma, dtype=float)
            if g.shape != (n,) or not np.all((g > 0.0) & (g <= 1.0)):
                raise ValueError(
                    f"gamma must be a number in (0, 1] or {n} such numbers (one per state), "
                    f"got {gamma!r}"
                )
            gamma = g.copy()
        elif not (isinstance(gamma, (int, float)) and 0.0 < gamma <= 1.0):
            raise ValueError(f"gamma must lie in (0, 1], got {gamma!r}")
        self.A, self.B = np.asarray(sys.A, float), np.asarray(sys.B, float)
        self.C, self.D = np.asarray(sys.C, float), np.asarray(sys.D, float)
        self.Q = _check_psd(Q, "Q", definite=False)
        self.R = _check_psd(R, "R", definite=True)
        if self.Q.shape != (n, n):
            raise ValueError(f"Q must be {n} x {n} (the number of states), got {self.Q.shape}")
        if self.R.shape != (p, p):
            raise ValueError(f"R must be {p} x {p} (the number of outputs), got {self.R.shape}")
        if S is not None:
            S = np.asarray(S, dtype=float).reshape(n, -1) if np.size(S) == n * p else np.asarray(S)
            if S.shape != (n, p):
                raise ValueError(f"S must be {n} x {p} (states x outputs), got {np.shape(S)}")
            joint = np.block([[self.Q, S], [S.T, self.R]])
            _check_psd(joint, "[[Q, S], [S^T, R]]", definite=False)
        if transition_map is not None and S is not None:
            raise ValueError("transition_map cannot be combined with S (same-step correlation)")
        self.S = S
        self.gamma = gamma if np.ndim(gamma) else float(gamma)
        self.output_map = output_map
        self.transition_map = transition_map
        self.consider = ()
        self.n, self.m, self.p = n, m, p
        self._R_chol = cho_factor(self.R)
        # constant for the life of the filter: computed once, as predict() would
        self._eye = np.eye(n)
        self._W2 = None
        self._gamma_R = (1.0 if np.ndim(self.gamma) else self.gamma) * self.R
        if np.ndim(self.gamma):
            w = 1.0 / np.sqrt(self.gamma)
            self._W2 = np.outer(w, w)  # per-state forgetting: P_prior * W2 (update())
        self._SRinv = self._SRS = None
        if S is not None:
            self._SRinv = cho_solve(self._R_chol, S.T).T  # S R^-1
            self._SRS = self._SRinv @ S.T
        self.reset(np.zeros(n), np.eye(n))

    def reset(self, x0, P0) -> None:
        """Start again from the prior ``x0`` with covariance ``P0``.

        Parameters
        ----------
        x0 : array_like, (n,)
        P0 : array_like, (n, n)
            Symmetric positive semidefinite.
        """
        x0 = np.asarray(x0, dtype=float).reshape(-1)
        if x0.shape != (self.n,) or not np.all(np.isfinite(x0)):
            raise ValueError(f"x0 must be {self.n} finite numbers, got shape {x0.shape}")
        P0 = _check_psd(P0, "P0", definite=False)
        if P0.shape != (self.n, self.n):
            raise ValueError(f"P0 must be {self.n} x {self.n}, got {P0.shape}")
        self.x_prior, self.P_prior = x0.copy(), P0.copy()
        self.x_post, self.P_post = x0.copy(), P0.copy()
        self.K = np.zeros((self.n, self.p))
        self.innovation = np.zeros(self.p)
        self.Sigma = np.zeros((self.p, self.p))

    @property
    def L(self) -> np.ndarray:
        """The last measurement-update gain ``L_k = P_prior C_k^T Sigma_k^-1`` (eq. (20)).

        Zero before the first update and after a skipped (missing) measurement; the
        rows of :attr:`consider` states are zero. The same array as ``K``.

        Returns
        -------
        ndarray
            (n, p).
        """
        return self.K

    def output(self, x, u) -> np.ndarray:
        """The model's output ``C x + D u + g(x)`` at state ``x`` and input ``u``."""
        u = np.atleast_1d(np.asarray(u, dtype=float))
        y = self.C @ x + self.D @ u
        if self.output_map is None:
            return y
        return y + self.output_map.both(x, u)[0]

    def output_jacobian(self, x, u) -> np.ndarray:
        """The output matrix linearised at ``x`` and ``u``: ``C + dg/dx``."""
        if self.output_map is None:
            return self.C
        return self.C + self.output_map.both(x, np.atleast_1d(np.asarray(u, dtype=float)))[1]

    def _vector(self, value, size):
        """``value`` as ``size`` floats, or None if it has another shape."""
        if size == 1 and isinstance(value, (float, int, np.number)) and not isinstance(value, bool):
            return np.array([float(value)])  # a plain number: without numpy's conversions
        vec = np.atleast_1d(np.asarray(value, dtype=float))
        return vec if vec.shape == (size,) else None

    def update(self, u_k, y_k) -> None:
        """Process the measurement ``y_k`` taken with input ``u_k``, then predict.

        :func:`update` then :func:`predict`, operation for operation (the same
        numbers to the last bit); leaves ``x_post, P_post`` and ``x_prior, P_prior``.

        Parameters
        ----------
        u_k : array_like, (m,)
        y_k : array_like, (p,)

        Warns
        -----
        MissingMeasurementWarning
            ``y_k`` holds a NaN or inf: the step is a prediction only.
        """
        u = self._vector(u_k, self.m)
        if u is None or not all(map(math.isfinite, u.tolist())):
            raise ValueError(f"u_k must be {self.m} finite number(s), got {u_k!r}")
        y = self._vector(y_k, self.p)
        if y is None:
            shape = np.shape(np.atleast_1d(np.asarray(y_k, dtype=float)))
            raise ValueError(f"y_k must have {self.p} entries, got shape {shape}")
        if not all(map(math.isfinite, y.tolist())):
            warnings.warn(
                "measurement is NaN or inf: update skipped (prediction only)",
                MissingMeasurementWarning,
                stacklevel=2,
            )
            self._skip(u)
            return
        x_post, P_post = self._measure(u, y)
        self._time_update(x_post, P_post, u, y)

    def _skip(self, u) -> None:
        """A missing measurement: the prior stands, then the time update."""
        self.x_post, self.P_post = self.x_prior.copy(), self.P_prior.copy()
        self.K = np.zeros((self.n, self.p))
        self.innovation = np.full(self.p, np.nan)
        self._time_update(self.x_post, self.P_post, u, None)

    def _linearised(self, x, u):
        """The output matrix at ``x`` and the predicted output: ``C_k`` and ``y_hat``."""
        Du = self.D @ u
        if self.output_map is None:
            return self.C, self.C @ x + Du
        g, J = self.output_map.both(x, u)
        return self.C + J, self.C @ x + Du + g

    def _measure(self, u, y):
        """The measurement update, :func:`update` operation for operation."""
        R = self.R
        x, P = self.x_prior, self.P_prior
        C_k, y_hat = self._linearised(x, u)
        self.innovation = innovation = y - y_hat
        gamma, gamma_R = self.gamma, self._gamma_R
        if self._W2 is not None:  # per-state forgetting: inflate, then gamma = 1
            P = P * self._W2
            P = P + P.T
            P *= 0.5
            gamma = 1.0
        CP = C_k @ P
        Sigma = CP @ C_k.T + gamma_R  # eq. (19)
        if self.p > 1:  # (a 1 x 1 Sigma is symmetric)
            Sigma = Sigma + Sigma.T
            Sigma *= 0.5
        chol, info = dpotrf(Sigma, lower=0, clean=0)
        if info != 0:
            raise np.linalg.LinAlgError(f"Sigma_k is not positive definite (potrf info {info})")
        LT, info = dpotrs(chol, CP, lower=0)
        L = LT.T
        if self.consider:  # states counted, never corrected (Schmidt-Kalman)
            L[list(self.consider)] = 0.0
        x_post = x + L @ innovation
        I_LC = self._eye - L @ C_k
        P_post = I_LC @ P @ I_LC.T
        if gamma != 1.0:
            P_post /= gamma
        P_post += L @ R @ L.T
        P_post = P_post + P_post.T
        P_post *= 0.5
        self.x_post, self.P_post, self.K, self.Sigma = x_post, P_post, L, Sigma
        return x_post, P_post

    def _time_update(self, x_post, P_post, u, y) -> None:
        """The time update, :func:`predict` operation for operation (``y`` None: no correction)."""
        A, SRinv = self.A, self._SRinv
        if self.transition_map is not None:  # the EKF's time update
            f, F = self.transition_map.value_and_jacobian(x_post, u)
            AF = A + F
            x_prior = A @ x_post + self.B @ u + f
            P_prior = AF @ P_post @ AF.T
            P_prior += self.Q
        elif SRinv is None or y is None:
            x_prior = A @ x_post + self.B @ u
            P_prior = A @ P_post @ A.T
            P_prior += self.Q
        else:
            C_post, y_post = self._linearised(x_post, u)
            Abar = A - SRinv @ C_post
            x_prior = A @ x_post + self.B @ u + SRinv @ (y - y_post)
            P_prior = Abar @ P_post @ Abar.T
            P_prior += self.Q
            P_prior -= self._SRS
        P_prior = P_prior + P_prior.T
        P_prior *= 0.5
        self.x_prior, self.P_prior = x_prior, P_prior
