"""The thermal plant's step compiled with numba (imports numba): ``thermal_step``.

The same arithmetic as the numpy path of a thermal step (``stepping.advance`` on
``DFN(thermal=...)``: ``DFN.set_temperature``, the isothermal step, ``HeatBalance.heat_step``)
in one compiled call: the parameters at the step's temperature (``cell_at_temperature``'s
Arrhenius factors, ``F / RT``), the particles' implicit-Euler matrices for that
temperature's diffusivities (``DFNEquations.particle_step``), ``kernel_loops.step``, the
heat sources of its solution (``HeatBalance.heat_sources``) and the lumped balance
(``LumpedThermal.advance``). The two agree to rounding (tests/test_thermal_plant.py).
"""

import numpy as np

from agecharge_edu.config import numba_cache
from agecharge_edu.constants import F, R
from agecharge_edu.plant.kernel_loops import (
    J2,
    N_SCALARS,
    conductivity,
    graphite_ocp,
    jit,
    nmc_ocp,
    step,
    unpack,
)

numba_cache()

#: ``thermal_step``'s ``coefficients``: the reference cell's temperature-dependent values.
COEFFICIENTS = (
    "alpha_c2",
    "i02",
    "rate_n",
    "rate_p",
    "diffusivity_n",
    "diffusivity_p",
    "one_tp",
    "reference_K",
)
#: ... and their activation energies [J/mol], in this order (``ageing.ACTIVATION_J_MOL``).
ENERGIES = (
    "negative_rate",
    "positive_rate",
    "negative_diffusivity",
    "positive_diffusivity",
    "electrolyte_diffusivity",
    "electrolyte_conductivity",
    "sei_rate",
)


@jit
def _arrhenius(energy, T, T_ref):
    return np.exp(energy / R * (1.0 / T_ref - 1.0 / T))


@jit
def parameters_at(p_ref, T, coef, energies, n, nn, ne):
    """The parameter vector (``CompiledResidual._pack``'s) at ``T``: ``cell_at_temperature``'s
    factors and ``FusedResidual._temperature_coefficients``' arithmetic."""
    T_ref = coef[7]
    a = np.empty(7)
    for k in range(7):
        a[k] = _arrhenius(energies[k], T, T_ref)
    f = F / (R * T)
    p = p_ref.copy()
    p[0] = 0.5 * f
    p[1] = 2.0 * coef[6] / f  # 2RT/F (1 - t+)
    p[3] = -(coef[1] * a[6])
    p[4] = -2.0 * coef[0] * f
    p[7] = a[4]
    p[8] = a[5]
    p[9] = f
    o = N_SCALARS + 2 * n - 1 + 3 * ne  # the k2 block (kernel_loops.unpack)
    kn, kp = 2.0 * (coef[2] * a[0]), 2.0 * (coef[3] * a[1])
    for k in range(ne):
        p[o + k] = kn if k < nn else kp
    return p, coef[4] * a[2], coef[5] * a[3]


@jit
def particle_step(n_r, radius, diffusivity, dt):
    """``DFNEquations.particle_step`` of one electrode: ``(G_T, g, p, q)``, eq. (1).

    ``M = V / dt - K`` is tridiagonal: its solves are the Thomas algorithm's (one
    elimination, ``n_r + 1`` right-hand sides) where the numpy path calls LAPACK.
    """
    dr = radius / n_r
    diag, off = np.empty(n_r), np.empty(n_r - 1)  # M's diagonal and (symmetric) off-diagonal
    rhs = np.zeros((n_r, n_r + 1))
    for j in range(n_r):
        v = (((j + 1) * dr) ** 3 - (j * dr) ** 3) / 3.0
        diag[j] = v / dt
        rhs[j, j] = v / dt
    for j in range(n_r - 1):  # interior faces: -K
        k = diffusivity * ((j + 1) * dr) ** 2 / dr
        diag[j] += k
        diag[j + 1] += k
        off[j] = -k
    rhs[n_r - 1, n_r] = -(radius**2)
    for j in range(1, n_r):  # forward elimination
        w = off[j - 1] / diag[j - 1]
        diag[j] -= w * off[j - 1]
        for c in range(n_r + 1):
            rhs[j, c] -= w * rhs[j - 1, c]
    X = np.empty((n_r, n_r + 1))
    for c in range(n_r + 1):  # back substitution
        X[n_r - 1, c] = rhs[n_r - 1, c] / diag[n_r - 1]
        for j in range(n_r - 2, -1, -1):
            X[j, c] = (rhs[j, c] - off[j] * X[j + 1, c]) / diag[j]
    G_T = np.empty((n_r, n_r))
    for i in range(n_r):
        for j in range(n_r):
            G_T[i, j] = X[j, i]
    g = X[:, n_r] / F
    p = X[n_r - 1, :n_r].copy()
    q = g[n_r - 1] - 0.5 * dr / (F * diffusivity)
    return G_T, g, p, q


@jit
def _tanh(x):
    """``tanh(x)`` through one ``exp`` (the mixing heat's many OCP values)."""
    if x > 20.0:
        return 1.0
    if x < -20.0:
        return -1.0
    e = np.exp(2.0 * x)
    return (e - 1.0) / (e + 1.0)


@jit
def _graphite_ocp(sto):
    """``kernel_loops.graphite_ocp`` with :func:`_tanh`."""
    t = (
        _tanh(29.8538 * (sto - 0.1234)) * -0.0909
        + _tanh(14.9159 * (sto - 0.2769)) * -0.04478
        + _tanh(30.4444 * (sto - 0.6103)) * -0.0205
    )
    return 1.9793 * np.exp(-39.3631 * sto) + 0.2482 + t


@jit
def _nmc_ocp(sto):
    """``kernel_loops.nmc_ocp`` with :func:`_tanh`."""
    t = (
        _tanh(18.5138 * (sto - 0.5542)) * -0.0428
        + _tanh(15.7890 * (sto - 0.3117)) * -17.7326
        + _tanh(15.9308 * (sto - 0.3120)) * 17.5842
    )
    return -0.8090 * sto + 4.4875 + t


@jit
def _mixing(c, css, i1, first, cmax, radius, diffusivity, a_s, thickness, negative):
    """``HeatBalance._mixing_heat``: ``(a F / R^2) int N dU/dr r^2 dr`` [W/m^2], one electrode."""
    m, n_r = c.shape
    dr = radius / n_r
    total = 0.0
    for i in range(m):
        u_prev = _graphite_ocp(c[i, 0] / cmax) if negative else _nmc_ocp(c[i, 0] / cmax)
        inner = 0.0
        for j in range(n_r - 1):
            u = _graphite_ocp(c[i, j + 1] / cmax) if negative else _nmc_ocp(c[i, j + 1] / cmax)
            flux = -diffusivity * (c[i, j + 1] - c[i, j]) / dr
            inner += flux * (u - u_prev) * ((j + 1) * dr) ** 2
            u_prev = u
        s = css[first + i] / cmax
        u_s = _graphite_ocp(s) if negative else _nmc_ocp(s)
        outer = i1[first + i] / F * (u_s - u_prev) * radius**2
        total += a_s * F / radius**2 * (inner + outer)
    return total * thickness / m


@jit
def heat(z, css, c_n, c_p, i_cell, p, n, nn, ne, geo, T, D_n, D_p):
    """``HeatBalance.heat_sources``' five terms [W] (ohmic s, ohmic e, reaction, reversible, mixing).

    ``geo``: ``(sig_n / dxn, sig_p / dxp, area, U2, dU/dT_n, dU/dT_p, R_n, R_p, a_n, a_p,
    thickness_n, thickness_p, heat_of_mixing)``.
    """
    tor, d, srcw, rf, cmax, k2, kface = unpack(p, n, nn, ne)
    chi, fk, u2, r_half = p[1], p[8], p[5], p[10]
    o2, o4 = 2 * n, 2 * n + ne
    # Q_ohm,s: sigma (dphi_s/dx)^2 across the faces, phi_s(0) = 0 half a cell away
    s_n = 2.0 * z[o2] ** 2
    for k in range(nn - 1):
        s_n += (z[o2 + k + 1] - z[o2 + k]) ** 2
    s_p = 0.0
    for k in range(nn, ne - 1):
        s_p += (z[o2 + k + 1] - z[o2 + k]) ** 2
    q_s = geo[0] * s_n + geo[1] * s_p + r_half * i_cell**2
    # Q_ohm,e: -i_e dphi_e/dx across the interior faces
    q_e = 0.0
    for i in range(n - 1):
        ka, kb = fk * conductivity(z[i]) * tor[i], fk * conductivity(z[i + 1]) * tor[i + 1]
        dpe = z[n + i + 1] - z[n + i]
        i_e = 2.0 * ka * kb / (ka + kb) * (chi * (np.log(z[i + 1]) - np.log(z[i])) - dpe) / d[i]
        q_e -= i_e * dpe
    # Q_rxn (the film's drop inside phi_s - phi_e) and Q_rev
    q_rn = q_rp = rev_n = rev_p = 0.0
    i1 = np.empty(ne)
    for k in range(ne):
        node = k if k < nn else n - ne + k
        i_el = z[o4 + k]
        drop = z[o2 + k] - z[n + node]  # phi_s - phi_e
        if k < nn:
            i2 = p[3] * np.exp(p[4] * (drop - rf[k] * i_el - u2))
            i1[k] = i_el - i2
            q_rn += i1[k] * (drop - graphite_ocp(css[k] / cmax[k])) + i2 * (drop - u2)
            rev_n += i1[k]
        else:
            i1[k] = i_el
            q_rp += i_el * (drop - nmc_ocp(css[k] / cmax[k]))
            rev_p += i_el
    q_rxn = srcw[0] * q_rn + srcw[ne - 1] * q_rp
    q_rev = T * (srcw[0] * geo[4] * rev_n + srcw[ne - 1] * geo[5] * rev_p)
    q_mix = 0.0
    if geo[12] != 0.0:
        q_mix = _mixing(c_n, css, i1, 0, cmax[0], geo[6], D_n, geo[8], geo[10], True)
        q_mix += _mixing(c_p, css, i1, nn, cmax[ne - 1], geo[7], D_p, geo[9], geo[11], False)
    A = geo[2]
    return A * q_s, A * q_e, A * q_rxn, A * q_rev, A * q_mix


@jit
def thermal_step(state, drive, warm, per_dt, plant, out, col, thermal):
    """``kernel_loops.step`` at the state's temperature, then the temperature's own step.

    ``thermal``: ``(T, p_ref, coefficients, energies, n_r_n, n_r_p, geo, balance)`` with
    ``balance = (C_th [J/K], hA [W/K], T_amb [K])``; ``per_dt`` is ``(capacity,)`` (the
    particles' matrices are this temperature's, made here); ``state`` has no
    ``surface_old`` (made here). Returns ``kernel_loops.step``'s tuple, the heat sources
    and the temperature after the step (``out[:, col]`` with it and ``j2``).
    """
    T, p_ref, coef, energies, n_r_n, n_r_p, geo, balance = thermal
    z_old, c_n, c_p, i_old, t_old, q_old = state
    dt = drive[0]
    nn, ne = c_n.shape[0], c_n.shape[0] + c_p.shape[0]
    n = plant[1]
    p, D_n, D_p = parameters_at(p_ref, T, coef, energies, n, nn, ne)
    G_n, g_n, p_n, q_n = particle_step(n_r_n, geo[6], D_n, dt)
    G_p, g_p, p_p, q_p = particle_step(n_r_p, geo[7], D_p, dt)
    gain = np.empty(ne)
    surface = np.empty(ne)
    for k in range(ne):
        gain[k] = q_n if k < nn else q_p
        s = 0.0
        if k < nn:
            for j in range(n_r_n):
                s += c_n[k, j] * p_n[j]
        else:
            for j in range(n_r_p):
                s += c_p[k - nn, j] * p_p[j]
        surface[k] = s
    plant_T = (p, *plant[1:])
    res = step(
        (z_old, c_n, c_p, surface, i_old, t_old, q_old),
        drive,
        warm,
        (per_dt[0], gain, G_n, g_n, G_p, g_p),
        plant_T,
        out,
        col,
    )
    if res[0] != 0:
        return res, (0.0, 0.0, 0.0, 0.0, 0.0), T
    z, c_n_new, c_p_new, css = res[1], res[9], res[10], res[11]
    area = plant[3][0]
    i_cell = -out[1, col] / area
    sources = heat(z, css, c_n_new, c_p_new, i_cell, p, n, nn, ne, geo, T, D_n, D_p)
    q = sources[0] + sources[1] + sources[2] + sources[3] + sources[4]
    c, g = balance[0] / dt, balance[1]
    T_new = (c * T + q + g * balance[2]) / (c + g)  # LumpedThermal.advance
    out[11, col] = T_new
    out[J2, col] = p[3] * np.exp(p[4] * out[3, col]) / F  # eq. (5) at delta_n
    return res, sources, T_new
