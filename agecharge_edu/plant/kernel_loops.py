"""The numba-compiled loops of :mod:`agecharge_edu.plant.kernel` (imports numba).

Imported by the kernel on first use; numba's cache is the package's cache folder
(:func:`agecharge_edu.config.numba_cache`), however it is imported.
"""

import dataclasses
import functools

import numba
import numpy as np
from numba.core import types
from numba.np.linalg import ensure_lapack

from agecharge_edu.config import numba_cache
from agecharge_edu.constants import F
from agecharge_edu.plant.trajectory import PlantOutputs

#: The rows of ``step``'s output table: PlantOutputs' fields, in order.
OUTPUT_ROWS = tuple(field.name for field in dataclasses.fields(PlantOutputs))
J2 = OUTPUT_ROWS.index("j2")  # the row step leaves to the caller (numpy's exp, not libm's)
#: ``step``'s warm-start flags: the same input held (``stepping.WarmStart.hold``),
#: its rates and curvature known, factors for this step length and control.
SAME_HOLD, RATES, CURVATURE, FACTORS = 1, 2, 4, 8

#: The scalars at the head of the parameter vector (CompiledResidual._pack).
N_SCALARS = 12

numba_cache()  # before the decorators: the cache in the package's cache folder
jit = functools.partial(numba.njit, cache=True, error_model="numpy", nogil=True)
# inlined into its callers in numba's IR: one copy of the optimised code, not one per
# level of calls (a callee's library is optimised again inside every caller's)
inlined = functools.partial(jit, inline="always")


@jit
def graphite_ocp(sto):
    t = (
        np.tanh(29.8538 * (sto - 0.1234)) * -0.0909
        + np.tanh(14.9159 * (sto - 0.2769)) * -0.04478
        + np.tanh(30.4444 * (sto - 0.6103)) * -0.0205
    )
    return 1.9793 * np.exp(-39.3631 * sto) + 0.2482 + t


@jit
def sech2(x):
    return 1.0 - np.tanh(x) ** 2


@jit
def graphite_docp(sto):
    return (
        -1.9793 * 39.3631 * np.exp(-39.3631 * sto)
        - 0.0909 * 29.8538 * sech2(29.8538 * (sto - 0.1234))
        - 0.04478 * 14.9159 * sech2(14.9159 * (sto - 0.2769))
        - 0.0205 * 30.4444 * sech2(30.4444 * (sto - 0.6103))
    )


@jit
def nmc_ocp(sto):
    t = (
        np.tanh(18.5138 * (sto - 0.5542)) * -0.0428
        + np.tanh(15.7890 * (sto - 0.3117)) * -17.7326
        + np.tanh(15.9308 * (sto - 0.3120)) * 17.5842
    )
    return -0.8090 * sto + 4.4875 + t


@jit
def nmc_docp(sto):
    return (
        -0.8090
        - 0.0428 * 18.5138 * sech2(18.5138 * (sto - 0.5542))
        - 17.7326 * 15.7890 * sech2(15.7890 * (sto - 0.3117))
        + 17.5842 * 15.9308 * sech2(15.9308 * (sto - 0.3120))
    )


@jit
def diffusivity(c_e):
    c = c_e / 1000.0
    return (8.794e-11 * c - 3.972e-10) * c + 4.862e-10


@jit
def ddiffusivity(c_e):
    c = c_e / 1000.0
    return (2 * 8.794e-11 * c - 3.972e-10) / 1000.0


@jit
def conductivity(c_e):
    c = c_e / 1000.0
    return c * (0.1297 * c * c - 2.51 * np.sqrt(c) + 3.329)


@jit
def dconductivity(c_e):
    c = c_e / 1000.0
    return (3 * 0.1297 * c**2 - 1.5 * 2.51 * np.sqrt(c) + 3.329) / 1000.0


@jit
def unpack(p, n, nn, ne):
    """Views of the parameter vector (see CompiledResidual._pack)."""
    o = N_SCALARS
    tor = p[o : o + n]
    d = p[o + n : o + 2 * n - 1]
    o += 2 * n - 1
    srcw, rf, cmax, k2 = (
        p[o : o + ne],
        p[o + ne : o + 2 * ne],
        p[o + 2 * ne : o + 3 * ne],
        p[o + 3 * ne : o + 4 * ne],
    )
    kface = p[o + 4 * ne : o + 5 * ne - 1]
    return tor, d, srcw, rf, cmax, k2, kface


@jit
def residual(z, i_cell, capacity, ce_old, surface_old, gain, p, n, nn, out):
    """FusedResidual.residual, loop by loop."""
    ne = surface_old.shape[0]
    tor, d, srcw, rf, cmax, k2, kface = unpack(p, n, nn, ne)
    half_f, chi, one_tp, neg_i02, neg_beta2, u2, k0 = p[0], p[1], p[2], p[3], p[4], p[5], p[6]
    fd, fk = p[7], p[8]
    o2, o4 = 2 * n, 2 * n + ne
    src = np.zeros(n)
    for k in range(ne):  # Butler-Volmer, the side reaction, eqs. (5)-(6), inside i_n
        node = k if k < nn else n - ne + k
        i_el = z[o4 + k]
        dphi = z[o2 + k] - z[n + node] - rf[k] * i_el
        i1 = i_el
        if k < nn:
            i1 = i_el - neg_i02 * np.exp(neg_beta2 * (dphi - u2))
        css = surface_old[k] + gain[k] * i1  # eq. (1): surface value after the step
        sto = css / cmax[k]
        ocp = graphite_ocp(sto) if k < nn else nmc_ocp(sto)
        j0 = k2[k] * np.sqrt(z[node] * css * (cmax[k] - css))  # 2 j_0
        out[o4 + k] = i1 - j0 * np.sinh(half_f * (dphi - ocp))
        src[node] = srcw[k] * i_el
    # eq. (3): solid-phase charge in both electrodes
    left = k0 * z[o2]
    for k in range(ne):
        right = kface[k] * (z[o2 + k + 1] - z[o2 + k]) if k < ne - 1 else i_cell
        out[o2 + k] = right - left + src[k if k < nn else n - ne + k]
        left = right
    # eqs. (2) and (4): the electrolyte's flux and current
    flux_l = cur_l = 0.0  # no flux through x = 0 and x = L
    dl, kl, log_l = fd * diffusivity(z[0]) * tor[0], fk * conductivity(z[0]) * tor[0], np.log(z[0])
    for i in range(n):
        if i < n - 1:
            dr, kr = (
                fd * diffusivity(z[i + 1]) * tor[i + 1],
                fk * conductivity(z[i + 1]) * tor[i + 1],
            )
            log_r = np.log(z[i + 1])
            flux_r = 2.0 * dl * dr / (dl + dr) * (z[i + 1] - z[i]) / d[i]
            drive = chi * (log_r - log_l) - (z[n + i + 1] - z[n + i])
            cur_r = 2.0 * kl * kr / (kl + kr) * drive / d[i]
            dl, kl, log_l = dr, kr, log_r
        else:
            flux_r = cur_r = 0.0
        accumulation = capacity[i] * (z[i] - ce_old[i])
        out[i] = accumulation - F * (flux_r - flux_l) - one_tp * src[i]  # eq. (2)
        out[n + i] = (cur_r - cur_l) - src[i]  # eq. (4)
        flux_l, cur_l = flux_r, cur_r
    return out


@jit
def jacobian(z, capacity, surface_old, gain, p, n, nn, J):
    """DFNEquations.jacobian's bands added to its constant template ``J``."""
    ne = surface_old.shape[0]
    tor, d, srcw, rf, cmax, k2, kface = unpack(p, n, nn, ne)
    half_f, chi, neg_i02, neg_beta2, u2 = p[0], p[1], p[3], p[4], p[5]
    fd, fk, f = p[7], p[8], p[9]
    o2, o4 = 2 * n, 2 * n + ne
    for i in range(n):
        J[i, i] += capacity[i]
    for i in range(n - 1):  # eqs. (2) and (4), each interior face
        a, b = z[i], z[i + 1]
        Da, Db = tor[i] * (fd * diffusivity(a)), tor[i + 1] * (fd * diffusivity(b))
        dDa, dDb = tor[i] * (fd * ddiffusivity(a)), tor[i + 1] * (fd * ddiffusivity(b))
        s = Da + Db
        Df, hL, hR = 2.0 * Da * Db / s, 2.0 * Db * Db / (s * s), 2.0 * Da * Da / (s * s)
        aL = (-Df + hL * dDa * (b - a)) / d[i]
        aR = (Df + hR * dDb * (b - a)) / d[i]
        J[i, i] += -F * aL
        J[i + 1, i + 1] += F * aR
        J[i, i + 1] += -F * aR
        J[i + 1, i] += F * aL
        Ka, Kb = tor[i] * (fk * conductivity(a)), tor[i + 1] * (fk * conductivity(b))
        dKa, dKb = tor[i] * (fk * dconductivity(a)), tor[i + 1] * (fk * dconductivity(b))
        s = Ka + Kb
        Kf, gL, gR = 2.0 * Ka * Kb / s, 2.0 * Kb * Kb / (s * s), 2.0 * Ka * Ka / (s * s)
        G = chi * (np.log(b) - np.log(a)) - (z[n + i + 1] - z[n + i])
        bL = (gL * dKa * G - Kf * chi / a) / d[i]
        bR = (gR * dKb * G + Kf * chi / b) / d[i]
        kd = Kf / d[i]
        r = n + i
        J[r, i] += bL
        J[r + 1, i + 1] += -bR
        J[r, i + 1] += bR
        J[r + 1, i] += -bL
        J[r, n + i] += kd
        J[r + 1, n + i + 1] += kd
        J[r, n + i + 1] += -kd
        J[r + 1, n + i] += -kd
    for k in range(ne):  # eqs. (5)-(6) and Butler-Volmer
        node = k if k < nn else n - ne + k
        r = o4 + k
        i_el = z[o4 + k]
        dphi = z[o2 + k] - z[n + node] - rf[k] * i_el
        g2, i1 = 0.0, i_el
        if k < nn:
            i2 = neg_i02 * np.exp(neg_beta2 * (dphi - u2))
            i1 = i_el - i2
            g2 = neg_beta2 * i2  # d i2 / d dphi
        q, c_max = gain[k], cmax[k]
        css = surface_old[k] + q * i1
        ce = z[node]
        j0 = 0.5 * k2[k] * np.sqrt(ce * css * (c_max - css))
        dj0_dcss = 0.5 * j0 * (1.0 / css - 1.0 / (c_max - css))
        if k < nn:
            eta = dphi - graphite_ocp(css / c_max)
            dU_dcss = graphite_docp(css / c_max) / c_max
        else:
            eta = dphi - nmc_ocp(css / c_max)
            dU_dcss = nmc_docp(css / c_max) / c_max
        sh, ch = np.sinh(half_f * eta), np.cosh(half_f * eta) * j0 * f
        # d/d phi_s, phi_e, i, c_e: di1 = di1_direct - g2 ddphi, dcss = q di1
        for col, ddphi, di1_direct, dj0_direct in (
            (o2 + k, 1.0, 0.0, 0.0),
            (n + node, -1.0, 0.0, 0.0),
            (o4 + k, -rf[k], 1.0, 0.0),
            (node, 0.0, 0.0, 0.5 * j0 / ce),
        ):
            di1 = di1_direct - g2 * ddphi
            dcss = q * di1
            J[r, col] += (
                di1 - 2.0 * sh * (dj0_dcss * dcss + dj0_direct) - ch * (ddphi - dU_dcss * dcss)
            )
    return J


@jit
def lu_solve(lu, piv, b):
    """``x = A^-1 b`` from ``scipy.linalg.lu_factor(A)``'s ``(lu, piv)`` (column-oriented)."""
    m = b.shape[0]
    x = b.copy()
    for i in range(m):  # the row interchanges, in order
        k = piv[i]
        if k != i:
            x[i], x[k] = x[k], x[i]
    for j in range(m):  # L y = x, unit diagonal
        xj = x[j]
        for i in range(j + 1, m):
            x[i] -= lu[i, j] * xj
    for j in range(m - 1, -1, -1):  # U x = y
        x[j] /= lu[j, j]
        xj = x[j]
        for i in range(j):
            x[i] -= lu[i, j] * xj
    return x


@jit
def newton_residual(z, i_cell, target_v, capacity, ce_old, surface_old, gain, p, n, nn, out):
    """The Newton residual, with the terminal-voltage row in voltage control (NaN target: none)."""
    if np.isnan(target_v):
        return residual(z, i_cell, capacity, ce_old, surface_old, gain, p, n, nn, out)
    ic = z[z.shape[0] - 1]
    residual(z, ic, capacity, ce_old, surface_old, gain, p, n, nn, out)
    o4 = 2 * n + surface_old.shape[0]
    out[out.shape[0] - 1] = z[o4 - 1] - p[10] * ic - target_v
    return out


@jit
def _error_left(err, err_prev):
    rho = err / err_prev
    return err if not 0.0 < rho < 0.5 else err * rho / (1.0 - rho)


@jit
def _scaled_max(dz, scale, lam):
    err = 0.0
    for k in range(dz.shape[0]):
        v = abs(lam * dz[k]) / scale[k] if lam != 1.0 else abs(dz[k]) / scale[k]
        if v > err or v != v:
            err = v
            if v != v:
                break
    return err


@jit
def _finite(r):
    for v in r:
        if not np.isfinite(v):
            return False
    return True


@jit
def chord(
    lu, piv, z, r, it, err_prev, refreshed, scale, tol, i_cell, target_v, ctx_arrays, p, n, nn
):
    """stepping.newton's chord iteration from iteration ``it``, until it needs new factors.

    Returns ``(code, z, r, it, err_prev)``: code 0 converged, 1 converged slowly (new
    factors for the next step), 2 refactor at ``z`` and go on from ``it``, 3 no Newton
    step stays in the physical range, 4 no convergence in 40 iterations.
    """
    capacity, ce_old, surface_old, gain = ctx_arrays
    while it < 40:
        dz = lu_solve(lu, piv, -r)
        lam = 1.0
        err = _scaled_max(dz, scale, 1.0)
        if err < 1e-6 and _error_left(err, err_prev) < tol:
            z_new, r_new = z + dz, r  # converged: no line search
        else:
            while True:
                z_new = z + dz if lam == 1.0 else z + lam * dz
                r_new = newton_residual(
                    z_new,
                    i_cell,
                    target_v,
                    capacity,
                    ce_old,
                    surface_old,
                    gain,
                    p,
                    n,
                    nn,
                    np.empty(z.shape[0]),
                )
                if _finite(r_new) or lam < 1e-6:
                    break
                lam *= 0.5
            if lam < 1e-6:
                if refreshed:
                    return 3, z, r, it, err_prev
                return 2, z, r, it + 1, err_prev
        if lam != 1.0:
            err = _scaled_max(dz, scale, lam)
        z, r = z_new, r_new
        if _error_left(err, err_prev) < tol:
            return (1 if it >= 3 and not refreshed else 0), z, r, it, err_prev
        refreshed = False
        if err > 1e-3 or err > 0.3 * err_prev or lam < 1.0:
            return 2, z, r, it + 1, err_prev
        err_prev = err
        it += 1
    return 4, z, r, it, err_prev


@jit
def _shells(c, G, g, i1, first, c_max):
    """eq. (1): ``c @ G + outer(i1[first:], g)``, and whether every shell is in (0, c_max)."""
    m, r = c.shape
    new = np.empty((m, r))
    ok = True
    for i in range(m):
        for j in range(r):
            s = 0.0
            for k in range(r):
                s += c[i, k] * G[k, j]
            v = s + i1[first + i] * g[j]
            new[i, j] = v
            if not (0.0 < v < c_max):
                ok = False
    return new, ok


@jit
def finish(z, surface_old, gain, p, n, nn, c_n, c_p, G_n, g_n, G_p, g_p, weights):
    """stepping._finish_step's arithmetic: reactions, shells (eq. 1), range test, eq. (7)'s sum.

    Returns ``(c_n, c_p, i2, css, inside, loss_sum, x_sum)``: the shells after the
    step, ``F j_2`` and the surface concentrations, whether every concentration is
    inside its range, ``sum(a dx i2)`` over the negative nodes, and the sum of the
    negative shells' means with the shell ``weights``.
    """
    ne = surface_old.shape[0]
    tor, d, srcw, rf, cmax, k2, kface = unpack(p, n, nn, ne)
    neg_i02, neg_beta2, u2 = p[3], p[4], p[5]
    o2, o4 = 2 * n, 2 * n + ne
    i2 = np.empty(nn)
    i1 = np.empty(ne)
    css = np.empty(ne)
    inside = True
    for k in range(ne):  # eqs. (5)-(6) and eq. (1)'s surface value
        node = k if k < nn else n - ne + k
        i_el = z[o4 + k]
        dphi = z[o2 + k] - z[n + node] - rf[k] * i_el
        i1[k] = i_el
        if k < nn:
            i2[k] = neg_i02 * np.exp(neg_beta2 * (dphi - u2))
            i1[k] = i_el - i2[k]
        css[k] = surface_old[k] + gain[k] * i1[k]
        if not (0.0 < css[k] and css[k] - cmax[k] < 0.0):
            inside = False
    for i in range(n):
        if not z[i] > 0.0:
            inside = False
    new_n, ok_n = _shells(c_n, G_n, g_n, i1, np.int64(0), cmax[0])  # (int64: one _shells)
    new_p, ok_p = _shells(c_p, G_p, g_p, i1, nn, cmax[ne - 1])
    loss_sum = 0.0
    for k in range(nn):
        loss_sum += srcw[k] * i2[k]  # a dx (srcw) times F j_2, eq. (7)
    x_sum = 0.0
    for i in range(nn):
        for j in range(new_n.shape[1]):
            x_sum += new_n[i, j] * weights[j]
    return new_n, new_p, i2, css, inside and ok_n and ok_p, loss_sum, x_sum


# LAPACK's getrf as numba's own np.linalg calls it: scipy's (scipy.linalg.cython_lapack),
# the routine scipy.linalg.lu_factor calls, so the factors are lu_factor's bit for bit.
ensure_lapack()
_GETRF = types.ExternalFunction(
    "numba_xxgetrf",
    types.intc(
        types.char,  # kind
        types.intp,  # m
        types.intp,  # n
        types.CPointer(types.float64),  # a (Fortran order), overwritten by its factors
        types.intp,  # lda
        types.CPointer(types.int32),  # ipiv (1-based)
    ),
)
_DOUBLE = ord("d")


@inlined
def refactor(z, capacity, surface_old, gain, p, n, nn, template):
    """``stepping.factor(DFN.newton_jacobian(z))``: ``(lu, piv, regular)``.

    The Jacobian is :func:`jacobian`'s on a Fortran-ordered copy of ``template``,
    factored in place by LAPACK's getrf (scipy's, as ``scipy.linalg.lu_factor``
    calls it; ``piv`` 0-based as lu_factor's); ``regular`` is False where getrf
    finds an exactly zero pivot (lu_factor's LinAlgWarning).
    """
    J = jacobian(z, capacity, surface_old, gain, p, n, nn, template.T.copy().T)
    m = J.shape[0]
    piv = np.empty(m, np.int32)
    info = _GETRF(_DOUBLE, m, m, J.ctypes, m, piv.ctypes)
    for i in range(m):
        piv[i] -= 1
    return J, piv, info == 0


@jit
def numpy_sum(a):
    """``np.sum(a)`` of a contiguous 1-D float array of at most 128 entries (numpy sums such
    a span in one block of eight accumulators; longer ones it halves, not done here)."""
    return 0.0 + _pairwise_block(a, 0, a.shape[0])


@jit
def _pairwise_block(a, lo, m):
    """numpy's pairwise_sum of ``a[lo : lo + m]``, ``m <= 128``: eight accumulators."""
    if m < 8:
        s = 0.0
        for i in range(lo, lo + m):
            s += a[i]
        return s
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = lo + 8
    while i < lo + m - m % 8:
        r0, r1, r2, r3 = r0 + a[i], r1 + a[i + 1], r2 + a[i + 2], r3 + a[i + 3]
        r4, r5, r6, r7 = r4 + a[i + 4], r5 + a[i + 5], r6 + a[i + 6], r7 + a[i + 7]
        i += 8
    s = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < lo + m:
        s += a[i]
        i += 1
    return s


@jit
def _guess(z, current, area, size):
    """stepping.advance's guess at ``z``: ``z`` itself, or (voltage control, ``size`` one
    more) with ``i_cell = -current / area`` appended."""
    if size == z.shape[0]:
        return z
    out = np.empty(size)
    for j in range(z.shape[0]):
        out[j] = z[j]
    out[size - 1] = -current / area
    return out


@jit
def _ahead(z, h, rate):
    """``z + h * rate``, element by element as numpy's."""
    out = np.empty(z.shape[0])
    for j in range(z.shape[0]):
        out[j] = z[j] + h * rate[j]
    return out


@inlined
def _residual_at(z, i_cell, target_v, arrays, p, n, nn):
    """newton_residual into a new array (what the stepwise path's Newton evaluates)."""
    capacity, ce_old, surface_old, gain = arrays
    out = np.empty(z.shape[0])
    return newton_residual(z, i_cell, target_v, capacity, ce_old, surface_old, gain, p, n, nn, out)


_START, _AGAIN, _SLOW = 1, 2, 3  # why _newton factors: no factors yet, go on, hand on


@inlined
def _newton(
    guesses, n_guesses, lu, piv, has_lu, i_cell, target_v, scale, tol, arrays, p, n, nn, template
):
    """CompiledResidual.newton (stepping.start, then chord's iteration), the factoring in one place.

    Returns ``(code, z, lu, piv, has_lu)``: code 0 converged, else 1 guess outside the
    physical range, 2 singular Jacobian, 3 no step stays in the range, 4 no convergence
    (the reasons of stepping.newton).
    """
    capacity, ce_old, surface_old, gain = arrays
    for k in range(n_guesses):  # stepping.start: the guesses in turn, while outside
        z = guesses[k]
        r = _residual_at(z, i_cell, target_v, arrays, p, n, nn)
        if _finite(r):
            break
    if not _finite(r):
        return 1, z, lu, piv, False
    why = 0 if has_lu else _START
    it, err_prev, refreshed = 0, np.inf, False
    while True:
        if why:  # factor at z
            lu, piv, has_lu = refactor(z, capacity, surface_old, gain, p, n, nn, template)
            if why == _SLOW:  # slow chord convergence: hand the next step fresh factors
                return 0, z, lu, piv, has_lu
            if not has_lu:
                return 2, z, lu, piv, False
            if why == _AGAIN:
                err_prev, refreshed = np.inf, True
            why = 0
        if it >= 40:
            return 4, z, lu, piv, False
        # one chord iteration (kernel_loops.chord's)
        minus_r = np.empty(r.shape[0])
        for j in range(r.shape[0]):
            minus_r[j] = -r[j]
        dz = lu_solve(lu, piv, minus_r)
        lam = 1.0
        err = _scaled_max(dz, scale, 1.0)
        if err < 1e-6 and _error_left(err, err_prev) < tol:
            z_new, r_new = _ahead(z, 1.0, dz), r  # converged: no line search
        else:
            while True:
                z_new = _ahead(z, lam, dz)
                r_new = _residual_at(z_new, i_cell, target_v, arrays, p, n, nn)
                if _finite(r_new) or lam < 1e-6:
                    break
                lam *= 0.5
            if lam < 1e-6:
                if refreshed:
                    return 3, z, lu, piv, False
                it, why = it + 1, _AGAIN
                continue
        if lam != 1.0:
            err = _scaled_max(dz, scale, lam)
        z, r = z_new, r_new
        if _error_left(err, err_prev) < tol:
            if it >= 3 and not refreshed:
                why = _SLOW
                continue
            return 0, z, lu, piv, True
        refreshed = False
        if err > 1e-3 or err > 0.3 * err_prev or lam < 1.0:
            it, why = it + 1, _AGAIN
            continue
        err_prev = err
        it += 1


@jit
def step(state, drive, warm, per_dt, plant, out, col):
    """stepping.advance's step in one call: guess, chord Newton, particles, loss, outputs.

    The same operations in the same order as the stepwise path (``stepping._advance``
    with this kernel's ``newton`` and ``finish``), which stays the reference.

    Parameters
    ----------
    state : tuple
        ``(z, c_s_n, c_s_p, surface_old, current, time, q_loss)`` of the state stepped
        from; ``surface_old`` its shells' ``c @ p`` (numpy's, by the caller).
    drive : tuple
        ``(dt, value, voltage_mode, newton_tol)``: the amperes or volts held.
    warm : tuple
        ``(flags, rate_z, rate_i, curv_z, curv_i, warm_dt, lu, piv)``: the warm start,
        ``flags`` of SAME_HOLD, RATES, CURVATURE and FACTORS (what is unset is unused).
    per_dt : tuple
        ``(capacity, gain, G_n, g_n, G_p, g_p)`` for ``dt``.
    plant : tuple
        ``(p, n, nn, k, template, template_v, scale, scale_v, ce_weights, shell_weights)``;
        ``k`` = ``(area, x0, x100, electrolyte volume, temperature)``.
    out : ndarray, (len(OUTPUT_ROWS), m)
        Column ``col`` gets the outputs after the step, in OUTPUT_ROWS' order (PlantOutputs'
        fields), all but j2 (NaN: the caller's, with numpy's exp).

    Returns
    -------
    tuple
        ``(code, z, lu, piv, has_lu, rate_z, rate_i, curv_z, curv_i, c_s_n, c_s_p,
        css, inside)``: code 0, or _newton's failure (then the rest is unset); the
        Newton unknowns, the factors for the next step, the rates and curvature (as
        the flags say), the shells, the surface concentrations and whether every
        concentration is inside its range.
    """
    z_old, c_n, c_p, surface, i_old, t_old, q_old = state
    dt, value, voltage_mode, tol = drive
    flags, rate_z, rate_i, curv_z, curv_i, warm_dt, lu, piv = warm
    capacity, gain, G_n, g_n, G_p, g_p = per_dt
    p, n, nn, k, template, template_v, scale, scale_v, ce_w, shell_w = plant
    area, nz, ne = k[0], z_old.shape[0], surface.shape[0]
    size = nz + 1 if voltage_mode else nz
    arrays = (capacity, z_old[:n], surface, gain)
    # same input: extrapolate (quadratic or line); fall back to the line, then the state
    z, n_fallback = _guess(z_old, i_old, area, size), 0
    first = second = z
    if flags & SAME_HOLD and flags & RATES:
        linear = _guess(_ahead(z_old, dt, rate_z), i_old + dt * rate_i, area, size)
        if flags & CURVATURE:
            ahead = dt + warm_dt
            rz, ri = _ahead(rate_z, ahead, curv_z), rate_i + ahead * curv_i
            first, second, n_fallback = linear, z, 2
            z = _guess(_ahead(z_old, dt, rz), i_old + dt * ri, area, size)
        else:
            first, n_fallback, z = z, 1, linear
    if voltage_mode:
        target_v, i_cell, tmpl, sc = value, 0.0, template_v, scale_v
    else:
        target_v, i_cell, tmpl, sc = np.nan, -value / area, template, scale
    code, z, lu, piv, has_lu = _newton(
        (z, first, second), n_fallback + 1, lu, piv, flags & FACTORS != 0,
        i_cell, target_v, sc, tol, arrays, p, n, nn, tmpl,
    )  # fmt: skip
    if code != 0:
        return code, z, lu, piv, False, rate_z, rate_i, curv_z, curv_i, c_n, c_p, surface, False
    current = -z[nz] * area if voltage_mode else value
    # rates across a change of input are jumps, not trends
    new_rz, new_ri, new_cz, new_ci = rate_z, rate_i, curv_z, curv_i
    if flags & SAME_HOLD:
        new_rz, new_ri = np.empty(nz), (current - i_old) / dt
        for j in range(nz):
            new_rz[j] = (z[j] - z_old[j]) / dt
        if flags & RATES:  # second divided differences of the last three states
            span = dt + warm_dt
            new_cz, new_ci = np.empty(nz), (new_ri - rate_i) / span
            for j in range(nz):
                new_cz[j] = (new_rz[j] - rate_z[j]) / span
    c_n, c_p, i2, css, inside, loss_sum, x_sum = finish(
        z, surface, gain, p, n, nn, c_n, c_p, G_n, g_n, G_p, g_p, shell_w
    )
    # the state and the outputs (stepping._finish_step, DFN.outputs)
    rf, cmax = unpack(p, n, nn, ne)[3:5]
    dq = -dt * area * loss_sum / 3600.0  # eq. (7)
    x_avg = x_sum / nn / cmax[0]
    o2, o4 = 2 * n, 2 * n + ne
    eta2_a = z[o2 + nn - 2] - z[n + nn - 2] - rf[0] * z[o4 + nn - 2] - p[5]  # eq. (6)
    eta2_b = z[o2 + nn - 1] - z[n + nn - 1] - rf[0] * z[o4 + nn - 1] - p[5]
    weighted = np.empty(n)
    for j in range(n):
        weighted[j] = ce_w[j] * z[j]
    c_avg = numpy_sum(weighted) / k[3]
    out[0, col] = t_old + dt
    out[1, col] = current
    out[2, col] = z[o4 - 1] - p[10] * (-current / area)  # DFN.terminal_voltage
    out[3, col] = 1.5 * eta2_b - 0.5 * eta2_a  # at delta_n
    out[4, col] = (1.5 * css[nn - 1] - 0.5 * css[nn - 2]) / cmax[0]
    out[5, col] = (1.5 * css[nn] - 0.5 * css[nn + 1]) / cmax[ne - 1]
    out[6, col] = z[0] / c_avg
    out[7, col] = z[n - 1] / c_avg
    out[J2, col] = np.nan
    out[9, col] = (x_avg - k[1]) / (k[2] - k[1])
    out[10, col] = q_old + dq
    out[11, col] = k[4]
    return 0, z, lu, piv, has_lu, new_rz, new_ri, new_cz, new_ci, c_n, c_p, css, inside
