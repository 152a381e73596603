"""MIMO ARX models: least-squares identification and exact state-space form (eqs. 10-12).

The model, with order matrices as MATLAB's ``arx`` takes them::

    y_i(k) + sum_j sum_{l=1}^{na[i,j]} a_ijl y_j(k-l)
           = sum_m sum_{l=0}^{nb[i,m]-1} b_iml u_m(k - nk[i,m] - l) + e_i(k)

``na`` is ny x ny (the leading 1 of ``A_ii`` not counted), ``nb`` and ``nk`` ny x nu;
``nk = 0`` is direct feed-through. Each output row is its own least-squares problem, eq. (11).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import control
import numpy as np

__all__ = ["ARXModel", "UnstableModelWarning", "fit_arx", "lsim"]


class UnstableModelWarning(UserWarning):
    """An identified ARX model has poles on or outside the unit circle."""


def lsim(A, B, C, D, u, x0=None, block: int = 64):
    """Simulate ``x(k+1) = A x(k) + B u(k)``, ``y(k) = C x(k) + D u(k)`` quickly.

    In blocks of ``block`` steps (block Toeplitz matrix of Markov parameters); equal to
    the step-by-step loop to rounding.

    Parameters
    ----------
    A, B, C, D : array_like
        Discrete-time state-space matrices.
    u : array_like, shape (N, nu)
    x0 : array_like, optional
        Initial state (default zero).
    block : int
        Steps per block.

    Returns
    -------
    y : ndarray, shape (N, ny)
    x_end : ndarray, shape (nx,)
        The state after the last step.
    """
    A, B, C, D = (np.atleast_2d(np.asarray(M, dtype=float)) for M in (A, B, C, D))
    u = np.asarray(u, dtype=float)
    N, nu = u.shape
    nx, ny = A.shape[0], C.shape[0]
    x = np.zeros(nx) if x0 is None else np.asarray(x0, dtype=float).copy()
    L = max(1, min(int(block), N))
    powers = np.empty((L + 1, nx, nx))  # A^j
    powers[0] = np.eye(nx)
    for j in range(L):
        powers[j + 1] = A @ powers[j]
    CA = np.einsum("ik,jkl->jil", C, powers[:L])  # C A^j, (L, ny, nx)
    markov = np.zeros((L, ny, nu))  # H_0 = D, H_m = C A^(m-1) B
    markov[0] = D
    markov[1:] = np.einsum("jik,kl->jil", CA[: L - 1], B)
    toeplitz = np.zeros((L, ny, L, nu))  # y_j = sum_l T[j, :, l, :] u_l
    for j in range(L):
        toeplitz[j, :, : j + 1, :] = markov[j::-1].transpose(1, 0, 2)
    to_end = np.einsum("lik,km->lim", powers[L - 1 :: -1], B)  # A^(L-1-l) B
    y = np.empty((N, ny))
    for start in range(0, N, L):
        stop = min(start + L, N)
        m = stop - start
        ub = u[start:stop]
        y[start:stop] = CA[:m] @ x + np.einsum("jilm,lm->ji", toeplitz[:m, :, :m], ub)
        if m == L:
            x = powers[L] @ x + np.einsum("lim,lm->i", to_end, ub)
        else:
            for k in range(m):
                x = A @ x + B @ ub[k]
    return y, x


def _as_experiments(data, name, width=None):
    """A list of 2-D float arrays (samples x channels) from one array or a list."""
    exps = data if isinstance(data, (list, tuple)) else [data]
    out = []
    for k, e in enumerate(np.asarray(d, dtype=float) for d in exps):
        if e.ndim == 1:
            e = e[:, None]
        if e.ndim != 2:
            raise ValueError(f"{name}: experiment {k} must be 1-D or 2-D, got shape {e.shape}")
        if not np.all(np.isfinite(e)):
            raise ValueError(f"{name}: experiment {k} contains NaN or inf")
        if width is not None and e.shape[1] != width:
            raise ValueError(f"{name}: experiment {k} has {e.shape[1]} channels, expected {width}")
        out.append(e)
    return out


def _order_matrix(value, shape, name, minimum=0):
    arr = np.asarray(value)
    if arr.ndim == 1 and shape[1] == 1 and arr.shape[0] == shape[0]:
        arr = arr[:, None]
    if arr.ndim == 0:
        arr = np.full(shape, arr)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.equal(np.mod(arr, 1), 0)) or np.any(arr < minimum):
        raise ValueError(f"{name} must hold integers >= {minimum}, got {arr.tolist()}")
    return arr.astype(int)


@dataclass(frozen=True, eq=False)
class ARXModel:
    """An identified MIMO ARX model.

    Attributes
    ----------
    na, nb, nk : ndarray of int
        Order matrices (ny x ny, ny x nu, ny x nu).
    a : ndarray, shape (ny, ny, max na)
        ``a[i, j, l-1]`` multiplies ``y_j(k-l)`` in row ``i`` (zero-padded).
    b : ndarray, shape (ny, nu, max nb)
        ``b[i, m, l]`` multiplies ``u_m(k - nk[i, m] - l)`` (zero-padded).
    residual_std : ndarray, shape (ny,)
        Standard deviation of each row's one-step-ahead residual on the data.
    n_samples : int
        Number of regression rows used per output.
    output_names, input_names : tuple of str
    """

    na: np.ndarray
    nb: np.ndarray
    nk: np.ndarray
    a: np.ndarray
    b: np.ndarray
    residual_std: np.ndarray
    n_samples: int
    output_names: tuple = ()
    input_names: tuple = ()
    residuals: list = field(default_factory=list, repr=False)

    @property
    def ny(self) -> int:
        """Number of outputs."""
        return self.na.shape[0]

    @property
    def nu(self) -> int:
        """Number of inputs."""
        return self.nb.shape[1]

    @property
    def n_parameters(self) -> int:
        """Number of estimated coefficients."""
        return int(self.na.sum() + self.nb.sum())

    @property
    def unstable(self) -> bool:
        """True when a pole of the model lies on or outside the unit circle."""
        poles = np.linalg.eigvals(self._realization()[0]) if self._lags()[2] else np.array([])
        return bool(np.any(np.abs(poles) >= 1.0))

    def _lags(self):
        ylag = self.na.max(axis=0) if self.na.size else np.zeros(0, int)  # per output j
        ulag = np.max(np.where(self.nb > 0, self.nk + self.nb - 1, 0), axis=0)  # per input m
        return ylag, ulag, int(ylag.sum() + ulag.sum())

    def _names(self):
        ys = self.output_names or tuple(f"y{i + 1}" for i in range(self.ny))
        us = self.input_names or tuple(f"u{m + 1}" for m in range(self.nu))
        return ys, us

    def equations(self, precision: int = 4) -> str:
        """The difference equations as text, one line per output."""
        ys, us = self._names()
        lines = []
        for i in range(self.ny):
            lhs = [f"{ys[i]}(k)"]
            for j in range(self.ny):
                for lag in range(1, self.na[i, j] + 1):
                    c = self.a[i, j, lag - 1]
                    lhs.append(f"{'+' if c >= 0 else '-'} {abs(c):.{precision}g} {ys[j]}(k-{lag})")
            rhs = []
            for m in range(self.nu):
                for lag in range(self.nb[i, m]):
                    c = self.b[i, m, lag]
                    d = self.nk[i, m] + lag
                    arg = f"{us[m]}(k)" if d == 0 else f"{us[m]}(k-{d})"
                    rhs.append(f"{'+' if c >= 0 else '-'} {abs(c):.{precision}g} {arg}")
            right = " ".join(rhs).lstrip("+ ") if rhs else "0"
            if rhs and rhs[0].startswith("-"):
                right = "-" + right.lstrip("- ")
            lines.append(" ".join(lhs) + " = " + right)
        return "\n".join(lines)

    def __str__(self) -> str:
        ys, _ = self._names()
        head = (
            f"MIMO ARX model: {self.ny} outputs, {self.nu} input(s), "
            f"{self.n_parameters} parameters, {self._lags()[2]} states"
        )
        fit = ", ".join(f"{n} {s:.3g}" for n, s in zip(ys, self.residual_std, strict=True))
        flag = "\nWARNING: unstable (a pole on or outside the unit circle)" if self.unstable else ""
        return f"{head}\n{self.equations()}\none-step residual std: {fit}{flag}"

    def coefficients(self, output: int | str) -> dict:
        """The coefficients of one output row, per channel.

        Returns
        -------
        dict
            ``{"A": {name_j: array}, "B": {name_m: array}}``, lags ascending.
        """
        ys, us = self._names()
        i = ys.index(output) if isinstance(output, str) else int(output)
        return {
            "A": {ys[j]: self.a[i, j, : self.na[i, j]].copy() for j in range(self.ny)},
            "B": {us[m]: self.b[i, m, : self.nb[i, m]].copy() for m in range(self.nu)},
        }

    def _u(self, u):
        u = np.asarray(u, dtype=float)
        if u.ndim == 1:
            u = u[:, None]
        if u.ndim != 2 or u.shape[1] != self.nu:
            raise ValueError(f"u must have {self.nu} column(s), got shape {u.shape}")
        if not np.all(np.isfinite(u)):
            raise ValueError("u contains NaN or inf")
        return u

    def predict(self, u, y) -> np.ndarray:
        """One-step-ahead prediction ``y_hat(k)`` from measured past outputs (from rest), eq. (10).

        Parameters
        ----------
        u : array_like, shape (N,) or (N, nu)
        y : array_like, shape (N, ny)

        Returns
        -------
        ndarray, shape (N, ny)
        """
        u = self._u(u)
        y = np.asarray(y, dtype=float)
        if y.shape != (u.shape[0], self.ny):
            raise ValueError(f"y must have shape {(u.shape[0], self.ny)}, got {y.shape}")
        n = u.shape[0]
        ylag, ulag, _ = self._lags()
        pad = int(max(ylag.max(initial=0), ulag.max(initial=0)))
        yp = np.vstack([np.zeros((pad, self.ny)), y])
        up = np.vstack([np.zeros((pad, self.nu)), u])
        out = np.zeros((n, self.ny))
        for i in range(self.ny):
            for j in range(self.ny):
                for lag in range(1, self.na[i, j] + 1):
                    out[:, i] -= self.a[i, j, lag - 1] * yp[pad - lag : pad - lag + n, j]
            for m in range(self.nu):
                for lag in range(self.nb[i, m]):
                    d = self.nk[i, m] + lag
                    out[:, i] += self.b[i, m, lag] * up[pad - d : pad - d + n, m]
        return out

    def simulate(self, u) -> np.ndarray:
        """Free-run simulation from rest (past outputs are the model's own).

        Parameters
        ----------
        u : array_like, shape (N,) or (N, nu)

        Returns
        -------
        ndarray, shape (N, ny)
        """
        u = self._u(u)
        return lsim(*self._realization(), u)[0]

    def _realization(self):
        """Shift-register realisation: the state holds past outputs and inputs."""
        ylag, ulag, n = self._lags()
        ny, nu = self.ny, self.nu
        ypos = np.concatenate([[0], np.cumsum(ylag)])[:-1]
        upos = int(ylag.sum()) + np.concatenate([[0], np.cumsum(ulag)])[:-1]
        C = np.zeros((ny, n))
        D = np.zeros((ny, nu))
        for i in range(ny):
            for j in range(ny):
                for lag in range(1, self.na[i, j] + 1):
                    C[i, ypos[j] + lag - 1] -= self.a[i, j, lag - 1]
            for m in range(nu):
                for lag in range(self.nb[i, m]):
                    d = self.nk[i, m] + lag
                    if d == 0:
                        D[i, m] += self.b[i, m, lag]
                    else:
                        C[i, upos[m] + d - 1] += self.b[i, m, lag]
        A = np.zeros((n, n))
        B = np.zeros((n, nu))
        for j in range(ny):
            if ylag[j] == 0:
                continue
            p = ypos[j]
            A[p] = C[j]  # y_j(k) becomes the newest stored output
            B[p] = D[j]
            for lag in range(1, ylag[j]):
                A[p + lag, p + lag - 1] = 1.0
        for m in range(nu):
            if ulag[m] == 0:
                continue
            p = upos[m]
            B[p, m] = 1.0
            for lag in range(1, ulag[m]):
                A[p + lag, p + lag - 1] = 1.0
        return A, B, C, D

    def innovation_gain(self) -> np.ndarray:
        """``K`` of the innovation form ``x_{k+1} = A x_k + B u_k + K e_k``, ``y_k = C x_k + D u_k + e_k``.

        A 1 in the slot that stores ``y_j(k)``, zeros elsewhere.

        Returns
        -------
        ndarray, (n_states, ny)
        """
        ylag, _, n = self._lags()
        K = np.zeros((n, self.ny))
        pos = 0
        for j in range(self.ny):
            if ylag[j]:
                K[pos, j] = 1.0
            pos += ylag[j]
        return K

    def residual_covariance(self) -> np.ndarray:
        """Covariance of the one-step-ahead residuals on the identification data (ny x ny)."""
        if not self.residuals:
            raise ValueError("this model carries no residuals (it was not fitted)")
        return np.atleast_2d(np.cov(np.vstack(self.residuals)))

    def to_statespace(self, dt: float = 1.0, minimal: bool = False) -> control.StateSpace:
        """The model as a discrete ``control.StateSpace`` (exact, no slycot needed).

        Parameters
        ----------
        dt : float
            Sampling time [s].
        minimal : bool
            Remove uncontrollable and unobservable states.

        Returns
        -------
        control.StateSpace
        """
        if not dt > 0:
            raise ValueError(f"dt must be > 0, got {dt!r}")
        A, B, C, D = self._realization()
        if minimal:
            A, B, C, D = _minimal_realization(A, B, C, D)
        ys, us = self._names()
        return control.ss(A, B, C, D, dt, outputs=list(ys), inputs=list(us))


def _minimal_realization(A, B, C, D, tol: float = 1e-10):
    """Drop the uncontrollable, then the unobservable, part of ``(A, B, C, D)`` (SVD,
    relative tolerance ``tol``): ``control.minreal`` without slycot."""
    A, B, C, D = (np.atleast_2d(np.asarray(M, dtype=float)) for M in (A, B, C, D))
    n = A.shape[0]
    if n == 0:
        return A, B, C, D

    def basis(M):
        U, s, _ = np.linalg.svd(M, full_matrices=False)
        r = int(np.sum(s > tol * max(s[0], 1e-300))) if s.size else 0
        return U[:, :r]

    ctrb = np.hstack([np.linalg.matrix_power(A, k) @ B for k in range(n)])
    T = basis(ctrb)
    A, B, C = T.T @ A @ T, T.T @ B, C @ T
    n = A.shape[0]
    if n == 0:
        return A, B, C, D
    obsv = np.vstack([C @ np.linalg.matrix_power(A, k) for k in range(n)])
    T = basis(obsv.T)
    return T.T @ A @ T, T.T @ B, C @ T, D


def fit_arx(u, y, na, nb, nk=0, output_names=(), input_names=()) -> ARXModel:
    """Least-squares MIMO ARX identification, one problem per output row (eq. 11).

    Parameters
    ----------
    u : array_like or list of array_like
        Inputs, (N,) or (N, nu) per experiment.
    y : array_like or list of array_like
        Outputs, (N, ny) per experiment (same experiments and lengths as ``u``).
    na : array_like of int, ny x ny
        ``na[i, j]`` coefficients of ``A_ij`` at lags 1..na[i, j].
    nb : array_like of int, ny x nu (or length ny when nu = 1)
        ``nb[i, m]`` coefficients of ``B_im`` at lags nk..nk+nb-1.
    nk : int or array_like of int, ny x nu
        Input delays; 0 is direct feed-through.
    output_names, input_names : sequence of str, optional

    Returns
    -------
    ARXModel

    Raises
    ------
    ValueError
        Bad order matrices, ``u`` and ``y`` of different lengths, NaN, too few samples.

    Warns
    -----
    UnstableModelWarning
        When the identified model has a pole on or outside the unit circle.
    """
    ys = _as_experiments(y, "y")
    ny = ys[0].shape[1]
    ys = _as_experiments(y, "y", ny)
    us = _as_experiments(u, "u")
    nu = us[0].shape[1]
    us = _as_experiments(u, "u", nu)
    if len(us) != len(ys):
        raise ValueError(f"u has {len(us)} experiment(s) but y has {len(ys)}")
    for k, (ue, ye) in enumerate(zip(us, ys, strict=True)):
        if ue.shape[0] != ye.shape[0]:
            raise ValueError(
                f"u and y must have the same length: experiment {k} has {ue.shape[0]} "
                f"inputs and {ye.shape[0]} outputs"
            )
    na = _order_matrix(na, (ny, ny), "na")
    nb = _order_matrix(nb, (ny, nu), "nb")
    nk = _order_matrix(nk, (ny, nu), "nk")
    start = int(max(na.max(initial=0), np.max(np.where(nb > 0, nk + nb - 1, 0), initial=0)))
    a = np.zeros((ny, ny, max(1, int(na.max(initial=0)))))
    b = np.zeros((ny, nu, max(1, int(nb.max(initial=0)))))
    std = np.zeros(ny)
    rows_total = sum(max(0, ye.shape[0] - start) for ye in ys)
    residuals = []
    for i in range(ny):
        n_par = int(na[i].sum() + nb[i].sum())
        if rows_total < max(n_par, 1) + 1:
            raise ValueError(
                f"too few samples: output {i} needs more than {n_par} regression rows "
                f"after the first {start} samples of each experiment, got {rows_total}"
            )
        blocks, targets = [], []
        for ue, ye in zip(us, ys, strict=True):
            n = ye.shape[0]
            if n <= start:
                continue
            cols = []
            for j in range(ny):
                for lag in range(1, na[i, j] + 1):
                    cols.append(-ye[start - lag : n - lag, j])
            for m in range(nu):
                for lag in range(nb[i, m]):
                    d = nk[i, m] + lag
                    cols.append(ue[start - d : n - d, m])
            blocks.append(np.column_stack(cols) if cols else np.zeros((n - start, 0)))
            targets.append(ye[start:, i])
        Phi = np.vstack(blocks)
        target = np.concatenate(targets)
        theta = np.linalg.lstsq(Phi, target, rcond=None)[0] if n_par else np.zeros(0)
        res = target - Phi @ theta
        residuals.append(res)
        std[i] = float(np.std(res))
        pos = 0
        for j in range(ny):
            a[i, j, : na[i, j]] = theta[pos : pos + na[i, j]]
            pos += na[i, j]
        for m in range(nu):
            b[i, m, : nb[i, m]] = theta[pos : pos + nb[i, m]]
            pos += nb[i, m]
    model = ARXModel(
        na, nb, nk, a, b, std, rows_total, tuple(output_names), tuple(input_names), residuals
    )
    if model.unstable:
        warnings.warn(
            "the identified ARX model has a pole on or outside the unit circle",
            UnstableModelWarning,
            stacklevel=2,
        )
    return model
