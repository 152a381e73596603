"""The numba-compiled step of :mod:`agecharge_edu.estimation.compiled` (imports numba).

Imported by :func:`agecharge_edu.config.compiled_module` on first use; numba's cache is
the package's cache folder (:func:`agecharge_edu.config.numba_cache`), however it is
imported. Every function here is the numpy code it
names, operation for operation, written as loops over the few states of the filter.
"""

import functools
import math

import numba
import numpy as np

from agecharge_edu.config import numba_cache
from agecharge_edu.estimation.filters import cubic_and_slope

numba_cache()  # before the decorators: the cache in the package's cache folder
jit = functools.partial(numba.njit, cache=True, error_model="numpy", nogil=True)
cubic = jit(cubic_and_slope)  # VoltageMap's arithmetic, compiled


@jit
def inputs(u, scales):
    """``phi(I) = [I, asinh(I / a_1), ...]`` (``scheduled.input_features`` of one current)."""
    phi = np.empty(1 + scales.size)
    phi[0] = u
    for k in range(scales.size):
        phi[1 + k] = math.asinh(u / scales[k])
    return phi


@jit
def blend(raw, grid, polys, order):
    """The blend weights (order 0) or their slope (order 1) at ``raw`` (``scheduled._hermite``)."""
    G = grid.size
    lo, hi = grid[0], grid[G - 1]
    out = np.zeros(G)
    if order and not (lo <= raw <= hi):
        return out  # clamped: flat outside the grid
    s = min(max(raw, lo), hi)
    j = 0
    while j < G - 2 and grid[j + 1] <= s:  # bisect_right - 1, clipped to [0, G - 2]
        j += 1
    width = grid[j + 1] - grid[j]
    t = (s - grid[j]) / width
    if order == 0:
        p0, p1, p2, p3 = 1.0, t, t * t, t * t * t
    else:
        p0, p1, p2, p3 = 0.0, 1.0 / width, 2.0 * t / width, 3.0 * t * t / width
    for c in range(G):
        out[c] = (
            p0 * polys[j, 0, c] + p1 * polys[j, 1, c] + p2 * polys[j, 2, c] + p3 * polys[j, 3, c]
        )
    return out


@jit
def rest_voltage(s, breaks, coef):
    """``(h_V(s), dh_V/ds(s))``: ``filters.VoltageMap._both``, term by term."""
    if math.isnan(s):
        return math.nan, math.nan
    last = breaks.size - 2
    i = 0
    while i < last and breaks[i + 1] <= s:  # bisect_right - 1, clipped to [0, last]
        i += 1
    return cubic(coef[i, 0], coef[i, 1], coef[i, 2], coef[i, 3], s - breaks[i])


@jit
def voltage(x, phi, W, Cg, Dg, breaks, coef):
    """The filter's voltage ``h_V(s) + W (C_V x_V + D_V phi) + d`` and the local ``C_V x + D_V phi``."""
    G, n = Cg.shape
    local = np.empty(G)
    for g in range(G):
        acc = 0.0
        for i in range(n):
            acc += Cg[g, i] * x[1 + i]
        for q in range(phi.size):
            acc += Dg[g, q] * phi[q]
        local[g] = acc
    h, dh = rest_voltage(x[0], breaks, coef)
    blended = 0.0
    for g in range(G):
        blended += W[g] * local[g]
    return x[x.size - 1] + (h + blended), dh, local


@jit
def ekf_step(x, P, full, u, y, consts):
    """One ``KalmanFilter.update`` of the ``"disturbance"`` design's filter, and the
    observer's full state (``SurrogateEKF.update``).

    ``consts`` is the tuple :class:`~agecharge_edu.estimation.compiled.CompiledObserver`
    packs. Returns ``x_post, P_post, L, innovation, Sigma, x_prior, P_prior, full`` and
    the voltage at ``x_post`` (``SurrogateEKF.voltage``).
    """
    scales, grid, polys, breaks, coef = consts[:5]
    Cg, Dg, Af, Bf, carried = consts[11:16]
    phi = inputs(u, scales)
    x_post, P_post, L, innovation, Sigma = measure(x, P, phi, y, consts)
    Wp = blend(x_post[0], grid, polys, 0)
    x_prior, P_prior = time_update(x_post, P_post, u, phi, Wp, consts)
    new = carry(full, phi, Wp, Af, Bf, carried, x_prior)
    v_post, _, _ = voltage(x_post, phi, Wp, Cg, Dg, breaks, coef)
    return x_post, P_post, L, innovation, Sigma, x_prior, P_prior, new, v_post


@jit
def measure(x, P, phi, y, consts):
    """The measurement update (``KalmanFilter._measure``), ``C_k = C + dg/dx``, ``C = e_d``."""
    grid, polys, breaks, coef = consts[1:5]
    R, W2 = consts[8:10]
    Cg, Dg = consts[11:13]
    cons = consts[16]
    N = x.size
    n = N - 2
    W = blend(x[0], grid, polys, 0)
    dW = blend(x[0], grid, polys, 1)
    y_hat, dh, local = voltage(x, phi, W, Cg, Dg, breaks, coef)
    C = np.zeros(N)
    slope = 0.0
    for g in range(W.size):
        slope += dW[g] * local[g]
    C[0] = dh + slope
    for i in range(n):
        acc = 0.0
        for g in range(W.size):
            acc += W[g] * Cg[g, i]
        C[1 + i] = acc
    C[N - 1] = 1.0
    innovation = y - y_hat
    Pw = np.empty((N, N))  # per-state forgetting: inflate, then gamma = 1
    for i in range(N):
        for j in range(N):
            Pw[i, j] = P[i, j] * W2[i, j]
    _symmetrise(Pw)
    CP = np.zeros(N)
    for j in range(N):
        acc = 0.0
        for i in range(N):
            acc += C[i] * Pw[i, j]
        CP[j] = acc
    Sigma = R  # eq. (19)
    for j in range(N):
        Sigma += CP[j] * C[j]
    chol = math.sqrt(Sigma)
    L = np.empty(N)
    for i in range(N):
        L[i] = CP[i] / chol / chol
    if cons:
        L[0] = 0.0  # the SOC is counted, never corrected
    x_post = np.empty(N)
    for i in range(N):
        x_post[i] = x[i] + L[i] * innovation
    I_LC = np.empty((N, N))
    for i in range(N):
        for j in range(N):
            I_LC[i, j] = (1.0 if i == j else 0.0) - L[i] * C[j]
    P_post = _sandwich(I_LC, Pw)
    for i in range(N):
        for j in range(N):
            P_post[i, j] += L[i] * R * L[j]
    _symmetrise(P_post)
    return x_post, P_post, L, innovation, Sigma


@jit
def time_update(x_post, P_post, u, phi, Wp, consts):
    """The time update with the transition map (``KalmanFilter._time_update``)."""
    grid, polys = consts[1:3]
    A, kappa, Q = consts[5:8]
    Bg = consts[10]
    dWp = blend(x_post[0], grid, polys, 1)
    N = x_post.size
    n = N - 2
    AF = A.copy()
    x_prior = np.empty(N)
    for i in range(N):
        acc = 0.0
        for j in range(N):
            acc += A[i, j] * x_post[j]
        x_prior[i] = acc
    x_prior[0] += kappa * u  # eq. (9)
    for i in range(n):
        f = 0.0
        df = 0.0
        for g in range(Wp.size):
            Bphi = 0.0
            for q in range(phi.size):
                Bphi += Bg[g, i, q] * phi[q]
            f += Wp[g] * Bphi
            df += dWp[g] * Bphi
        x_prior[1 + i] += f
        AF[1 + i, 0] += df
    P_prior = _sandwich(AF, P_post)
    for i in range(N):
        for j in range(N):
            P_prior[i, j] += Q[i, j]
    _symmetrise(P_prior)
    return x_prior, P_prior


@jit
def carry(full, phi, Wp, Af, Bf, carried, x_prior):
    """The surrogate's full state a step on, the filter's states from ``x_prior``."""
    m = full.size - 1
    new = np.empty(full.size)
    new[0] = full[0]
    for i in range(m):
        acc = 0.0
        for j in range(m):
            acc += Af[i, j] * full[1 + j]
        for q in range(phi.size):
            b = 0.0
            for g in range(Wp.size):
                b += Wp[g] * Bf[g, i, q]
            acc += b * phi[q]
        new[1 + i] = acc
    for i in range(carried.size):
        new[carried[i]] = x_prior[i]
    return new


@jit
def _sandwich(M, P):
    """``M P M^T``."""
    N = P.shape[0]
    MP = np.zeros((N, N))
    for i in range(N):
        for k in range(N):
            a = M[i, k]
            if a != 0.0:
                for j in range(N):
                    MP[i, j] += a * P[k, j]
    out = np.zeros((N, N))
    for i in range(N):
        for j in range(N):
            acc = 0.0
            for k in range(N):
                acc += MP[i, k] * M[j, k]
            out[i, j] = acc
    return out


@jit
def _symmetrise(P):
    """``P = (P + P^T) / 2`` in place."""
    N = P.shape[0]
    for i in range(N):
        for j in range(i + 1, N):
            v = 0.5 * (P[i, j] + P[j, i])
            P[i, j] = v
            P[j, i] = v
