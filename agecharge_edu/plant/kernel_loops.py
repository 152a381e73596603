"""The numba-compiled loops of :mod:`agecharge_edu.plant.kernel` (imports numba).

Imported by the kernel on first use, which points numba's cache at the package's
cache folder first.
"""

import functools

import numba
import numpy as np

from agecharge_edu.constants import F

#: The scalars at the head of the parameter vector (CompiledResidual._pack).
N_SCALARS = 12

jit = functools.partial(numba.njit, cache=True, error_model="numpy", nogil=True)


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
    new_n, ok_n = _shells(c_n, G_n, g_n, i1, 0, cmax[0])
    new_p, ok_p = _shells(c_p, G_p, g_p, i1, nn, cmax[ne - 1])
    loss_sum = 0.0
    for k in range(nn):
        loss_sum += srcw[k] * i2[k]  # a dx (srcw) times F j_2, eq. (7)
    x_sum = 0.0
    for i in range(nn):
        for j in range(new_n.shape[1]):
            x_sum += new_n[i, j] * weights[j]
    return new_n, new_p, i2, css, inside and ok_n and ok_p, loss_sum, x_sum
