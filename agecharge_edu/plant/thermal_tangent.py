"""The temperature derivatives of the thermal plant's step: its exact sensitivities' parts.

A step of ``DFN(thermal=LumpedThermal(...))`` from ``T_k`` holds the cell's parameters at
``cell_at_temperature(T_k)``: ``F / RT`` (the Butler-Volmer argument, the side reaction's
``beta_2 = 2 alpha_c2 F / RT``, eq. (4)'s ``chi = 2RT/F (1 - t+)``) and the Arrhenius
factors ``k(T) = k_ref exp(E/R (1/T_ref - 1/T))``, so ``d ln k / dT = E / (R T^2)``
(``ageing.ACTIVATION_J_MOL``: both rate constants, the SEI's ``i_02``, the particle
and electrolyte diffusivities, the conductivity). Its heat ``Q`` (``DFN.heat_sources``)
advances ``T`` (``LumpedThermal.advance``). Here, all analytic:

- :func:`particle_step_slopes`: ``d/dT`` of eq. (1)'s implicit-Euler matrices. With
  ``M = V/dt - K(D)``, ``G = M^-1 V/dt`` and ``dM = -K dlnD`` one has
  ``M^-1 K = G - I``, so ``dG = dlnD (G - I) G`` and ``dg = dlnD (G - I) g``;
- :func:`temperature_slopes`: ``dR/dT`` of the Newton residual and ``d i_2/dT`` at fixed
  unknowns and fixed step context;
- :func:`heat_gradient`: the gradient of the heat sources (each term's, written out
  below beside the source it differentiates) with respect to every argument of
  ``DFN.heat_sources``.

``agecharge_edu.plant.sensitivity.step_tangent`` chains them (the step context's own
temperature dependence through ``sn_old = c @ p(T)`` and ``q(T)``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from agecharge_edu.constants import F, R
from agecharge_edu.plant.ageing import ACTIVATION_J_MOL

if TYPE_CHECKING:  # pragma: no cover
    from agecharge_edu.plant.dfn import DFN
    from agecharge_edu.plant.stepping import StepContext

__all__ = ["HeatGradient", "heat_gradient", "particle_step_slopes", "temperature_slopes"]

#: The heat sources :func:`heat_gradient` differentiates (``HeatSources``' fields).
_TERMS = ("ohmic_solid", "ohmic_electrolyte", "reaction", "reversible", "mixing")


class HeatGradient(NamedTuple):
    """The gradient of a sum of heat sources [W per unit of each argument].

    With respect to the arguments of ``DFN.heat_sources(z, ctx, c_s_n, c_s_p, i_cell)``:
    the Newton unknowns ``z``, the step context's ``sn_old``, ``sp_old``
    (``surface_n``, ``surface_p``) and ``qn``, ``qp`` (``gain_n``, ``gain_p``), the
    shells after the step, the cell current density, and the temperature the cell's
    parameters are held at (``temperature``, with ``z`` and the context fixed).
    """

    z: np.ndarray
    surface_n: np.ndarray
    surface_p: np.ndarray
    gain_n: float
    gain_p: float
    c_s_n: np.ndarray
    c_s_p: np.ndarray
    i_cell: float
    temperature: float


def _log_slope(name: str, temperature_K: float) -> float:
    """``d ln k / dT = E / (R T^2)`` of the Arrhenius factor ``name`` [1/K]."""
    return ACTIVATION_J_MOL[name] / (R * temperature_K * temperature_K)


def _harmonic_partials(v):
    """Harmonic means ``2ab / (a + b)`` of neighbours and their partials in ``a`` and ``b``."""
    a, b = v[:-1], v[1:]
    s = a + b
    return 2.0 * a * b / s, 2.0 * b * b / (s * s), 2.0 * a * a / (s * s)


def _diff_transpose(g):
    """``D^T g`` along the last axis, ``D`` the forward difference (``np.diff``)."""
    pad = np.zeros(g.shape[:-1] + (1,))
    return np.concatenate([pad, g], axis=-1) - np.concatenate([g, pad], axis=-1)


def _divergence(faces):
    """``out[k] = f[k] - f[k-1]`` of interior face values, no flux at both ends."""
    full = np.concatenate([[0.0], faces, [0.0]])
    return full[1:] - full[:-1]


def particle_step_slopes(model: DFN, dt: float):
    """``d/dT`` of ``model.particle_step(dt)`` at the temperature ``model`` holds.

    Parameters
    ----------
    model : DFN
    dt : float
        Step [s].

    Returns
    -------
    tuple of ParticleStep
        Negative, positive: ``(dG_T, dg, dp, dq)`` per kelvin.
    """
    T = float(model.cell.temperature_K)
    out = []
    for step, el, name in (
        (model.particle_step(dt)[0], model.cell.negative, "negative_diffusivity"),
        (model.particle_step(dt)[1], model.cell.positive, "positive_diffusivity"),
    ):
        k = _log_slope(name, T)
        G = step.G_T.T
        MK = G - np.eye(G.shape[0])  # M^-1 K
        dG = k * MK @ G
        dg = k * MK @ step.g
        dr = el.particle_radius_m / G.shape[0]
        # q = g[-1] - dr / (2 F D): the half shell to the surface
        dq = dg[-1] + 0.5 * dr / (F * el.diffusivity_m2_s) * k
        out.append(type(step)(dG.T, dg, dG[-1], float(dq)))
    return tuple(out)


def _side_reaction_slope_T(model: DFN, rx, T: float):
    """``d i_2 / dT`` at fixed ``dphi_n``: the SEI's Arrhenius ``i_02`` and ``beta_2 = 2 alpha F/RT``."""
    side = model.cell.side_reaction
    beta2 = 2.0 * side.alpha_c2 * F / (R * T)
    eta2 = model.side_reaction_overpotential(rx.dphi_n)  # eq. (6)
    return rx.i2 * (_log_slope("sei_rate", T) + beta2 * eta2 / T)


def temperature_slopes(model: DFN, z, ctx: StepContext):
    """``dR/dT`` of the Newton residual and ``d i_2/dT``, at fixed ``z`` and ``ctx``.

    Parameters
    ----------
    model : DFN
        Holding the step's temperature (``set_temperature``).
    z : ndarray
        Newton unknowns (current control).
    ctx : StepContext

    Returns
    -------
    d_residual : ndarray, (newton_size,)
        [A/(m^2 K)], the residual rows of ``DFN.residual``.
    d_i2 : ndarray, (negative nodes,)
        [A/(m^2 K)].
    """
    cell, g = model.cell, model.fused.geometry
    el, T = cell.electrolyte, float(cell.temperature_K)
    f = F / (R * T)
    chi = 2.0 * (1.0 - el.transference_number) / f
    u = model.unknowns(z)
    rx = model.reactions(u, ctx)
    out = np.zeros(model.newton_size)
    rows = model.unknowns(out)
    # eq. (2): -F d/dx(D_eff dc/dx), D_eff proportional to its Arrhenius factor
    D = g.tor * el.diffusivity(u.ce)
    flux = _harmonic_partials(D)[0] * np.diff(u.ce) / g.d
    rows.ce[:] = -F * _log_slope("electrolyte_diffusivity", T) * _divergence(flux)
    # eq. (4): i_e = kappa_eff (chi d ln c_e - d phi_e) / dx; kappa Arrhenius, chi = 2RT/F (1-t+)
    kappa_f = _harmonic_partials(g.tor * el.conductivity(u.ce))[0]
    dlc = np.diff(np.log(u.ce))
    drive = chi * dlc - np.diff(u.pe)
    d_ie = kappa_f * (_log_slope("electrolyte_conductivity", T) * drive + chi / T * dlc) / g.d
    rows.pe[:] = _divergence(d_ie)
    # Butler-Volmer r = i_1 - 2 j_0 sinh(f eta / 2): j_0's rate constant, f = F/RT, and i_2
    # (i_1 = i_n - i_2, c_ss = sn_old + qn i_1)
    d_i2 = _side_reaction_slope_T(model, rx, T)
    slope_n, _ = model.butler_volmer_surface_slopes(u, rx)
    for row, elec, dphi, css, ce, name in (
        (rows.i_n, cell.negative, rx.dphi_n, rx.css_n, u.ce[: g.nn], "negative_rate"),
        (rows.i_p, cell.positive, rx.dphi_p, rx.css_p, u.ce[-g.np_ :], "positive_rate"),
    ):
        j0 = elec.rate_constant * np.sqrt(ce * css * (elec.c_max_mol_m3 - css))
        eta = dphi - elec.ocp(css / elec.c_max_mol_m3)
        half = 0.5 * f * eta
        row[:] = -2.0 * np.sinh(half) * j0 * _log_slope(name, T) + j0 * np.cosh(half) * eta * f / T
    rows.i_n[:] += -d_i2 + slope_n * ctx.qn * (-d_i2)
    return out, d_i2


def _mixing_gradient(c, css, i1, el, n_r, k_D):
    """Partials of one electrode's heat of mixing per plate area (``HeatBalance``'s form).

    ``Q = (a F / R^2) (L / n) sum_k [sum_f N_f dU_f r_f^2 + i_1/F (U(c_ss) - U(c_last)) R^2]``
    with ``N_f = -D dc_f / dr``. Returns ``(d/dc, d/dc_ss, d/di_1, d/dT)``.
    """
    radius, dr, cmax = el.particle_radius_m, el.particle_radius_m / n_r, el.c_max_mol_m3
    w = el.surface_area_m2_m3 * F / radius**2 * el.thickness_m / len(c)
    U = el.ocp(c / cmax)
    dU = el.docp(c / cmax) / cmax
    r2 = (np.arange(1, n_r) * dr) ** 2
    flux = -el.diffusivity_m2_s * np.diff(c, axis=1) / dr
    # d/dc: N_f's -D/dr (c_{f+1} - c_f) times dU_f r_f^2, and dU_f's U' times N_f r_f^2
    g_c = _diff_transpose(-el.diffusivity_m2_s / dr * np.diff(U, axis=1) * r2)
    g_c += dU * _diff_transpose(flux * r2)
    g_c[:, -1] -= i1 / F * dU[:, -1] * radius**2
    u_ss = el.ocp(css / cmax)
    g_css = i1 / F * el.docp(css / cmax) / cmax * radius**2
    g_i1 = (u_ss - U[:, -1]) * radius**2 / F
    inner = float(np.sum((flux * np.diff(U, axis=1)) @ r2))
    return w * g_c, w * g_css, w * g_i1, w * k_D * inner


def _electrolyte_ohmic_gradient(g, el, u, T: float, gu) -> float:
    """Add the partials of ``Q_ohm,e = -sum_f w_f (chi d ln c - d phi_e)_f d phi_e,f`` to ``gu``.

    ``w_f`` the face's harmonic-mean conductivity over its width; returns ``d/dT`` (the
    conductivity's Arrhenius factor and ``chi = 2RT/F (1 - t+)``), per plate area.
    """
    chi = 2.0 * (1.0 - el.transference_number) * R * T / F
    kf, hl, hr = _harmonic_partials(g.tor * el.conductivity(u.ce))
    dkappa = g.tor * el.dconductivity(u.ce)
    w = kf / g.d
    dlc, dpe = np.diff(np.log(u.ce)), np.diff(u.pe)
    drive = chi * dlc - dpe
    gu.pe[:] += _diff_transpose(-w * (drive - dpe))
    s, t = -drive * dpe, -w * chi * dpe  # d/dw_f, d/d(d ln c)_f
    gu.ce[:-1] += s * hl * dkappa[:-1] / g.d - t / u.ce[:-1]
    gu.ce[1:] += s * hr * dkappa[1:] / g.d + t / u.ce[1:]
    q_e = -float(w @ (drive * dpe))
    return _log_slope("electrolyte_conductivity", T) * q_e - chi / T * float(w @ (dlc * dpe))


def heat_gradient(
    model: DFN, z, ctx: StepContext, c_s_n, c_s_p, i_cell, entropic=(0.0, 0.0), terms=None
):
    """The gradient of the heat sources ``DFN.heat_sources(z, ctx, c_s_n, c_s_p, i_cell)``.

    Parameters
    ----------
    model : DFN
        Holding the step's temperature.
    z, ctx, c_s_n, c_s_p, i_cell, entropic
        As ``DFN.heat_sources``.
    terms : sequence of str, optional
        The sources to sum (``HeatSources``' field names); default all five.

    Returns
    -------
    HeatGradient
        Of the sum of ``terms`` [W per unit].
    """
    terms = _TERMS if terms is None else tuple(terms)
    unknown = set(terms) - set(_TERMS)
    if unknown:
        raise ValueError(f"terms must be names among {_TERMS}, got {sorted(unknown)}")
    cell, g = model.cell, model.fused.geometry
    neg, pos, el, side = cell.negative, cell.positive, cell.electrolyte, cell.side_reaction
    T = float(cell.temperature_K)
    nn, np_ = g.nn, g.np_
    u = model.unknowns(z)
    rx = model.reactions(u, ctx)
    gz = np.zeros(model.newton_size)
    gu = model.unknowns(gz)  # the direct partials, i_1, i_2 and c_ss held
    g_i1, g_i2 = np.zeros(nn), np.zeros(nn)
    g_sn, g_sp = np.zeros(nn), np.zeros(np_)
    g_cn, g_cp = np.zeros_like(c_s_n, dtype=float), np.zeros_like(c_s_p, dtype=float)
    g_ic = g_T = 0.0
    w_n, w_p = float(g.dx[0] * g.a[0]), float(g.dx[-1] * g.a[-1])
    if "ohmic_solid" in terms:  # sigma/dx (sum d phi_s^2 + 2 phi_s(0)^2) + R_half i_cell^2
        k_n, k_p = g.sig_n / g.dxn, g.sig_p / g.dxp
        gu.psn[:] += 2.0 * k_n * _diff_transpose(np.diff(u.psn))
        gu.psn[0] += 4.0 * k_n * u.psn[0]
        gu.psp[:] += 2.0 * k_p * _diff_transpose(np.diff(u.psp))
        g_ic += 2.0 * (0.5 * g.dxp / g.sig_p) * i_cell
    if "ohmic_electrolyte" in terms:
        g_T += _electrolyte_ohmic_gradient(g, el, u, T, gu)
    if "reaction" in terms:  # a [i_1 (dphi - U) + i_2 (dphi - U_2)], dphi = phi_s - phi_e
        drop_n, drop_p = u.psn - u.pe[:nn], u.psp - u.pe[-np_:]
        i_n = rx.i1 + rx.i2
        gu.psn[:] += w_n * i_n
        gu.pe[:nn] -= w_n * i_n
        g_i1 += w_n * (drop_n - neg.ocp(rx.css_n / neg.c_max_mol_m3))
        g_i2 += w_n * (drop_n - side.U2_V)
        g_sn -= w_n * rx.i1 * neg.docp(rx.css_n / neg.c_max_mol_m3) / neg.c_max_mol_m3
        gu.psp[:] += w_p * u.i_p
        gu.pe[-np_:] -= w_p * u.i_p
        gu.i_p[:] += w_p * (drop_p - pos.ocp(rx.css_p / pos.c_max_mol_m3))
        g_sp -= w_p * u.i_p * pos.docp(rx.css_p / pos.c_max_mol_m3) / pos.c_max_mol_m3
    if "reversible" in terms:  # T a i_1 dU/dT
        g_i1 += T * w_n * entropic[0]
        gu.i_p[:] += T * w_p * entropic[1]
        g_T += w_n * entropic[0] * float(np.sum(rx.i1)) + w_p * entropic[1] * float(np.sum(u.i_p))
    if "mixing" in terms:
        mesh = model.mesh
        for c, css, i1, elec, n_r, name, g_c, g_s, g_i in (
            (c_s_n, rx.css_n, rx.i1, neg, mesh.particle_negative, "negative", g_cn, g_sn, g_i1),
            (c_s_p, rx.css_p, u.i_p, pos, mesh.particle_positive, "positive", g_cp, g_sp, gu.i_p),
        ):
            k_D = _log_slope(f"{name}_diffusivity", T)
            dc, dcss, di1, dT = _mixing_gradient(c, css, i1, elec, n_r, k_D)
            g_c += dc
            g_s += dcss
            g_i += di1
            g_T += dT
    # i_1 = i_n - i_2(z, T) and c_ss = s_old + q i_1 (eq. 1): the chain to z and the context
    a_n = g_i1 + ctx.qn * g_sn  # per unit i_1
    via_i2 = g_i2 - a_n  # per unit i_2
    c2 = via_i2 * model.side_reaction_slope(rx.i2)  # per unit dphi_n
    gu.i_n[:] += a_n - side.R_f_Ohm_m2 * c2
    gu.psn[:] += c2
    gu.pe[:nn] -= c2
    gu.i_p[:] += ctx.qp * g_sp
    g_T += float(via_i2 @ _side_reaction_slope_T(model, rx, T))
    A = cell.electrode_area_m2
    return HeatGradient(
        z=A * gz,
        surface_n=A * g_sn,
        surface_p=A * g_sp,
        gain_n=A * float(g_sn @ rx.i1),
        gain_p=A * float(g_sp @ u.i_p),
        c_s_n=A * g_cn,
        c_s_p=A * g_cp,
        i_cell=A * g_ic,
        temperature=A * g_T,
    )
