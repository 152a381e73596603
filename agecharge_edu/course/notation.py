"""The course's notation: one table of symbols, units and signs, shown by lecture 01
(:func:`notation_markdown`) and the site's index (:func:`notation_html`)."""

from __future__ import annotations

import html
from dataclasses import dataclass

__all__ = ["notation_html", "notation_markdown"]


@dataclass(frozen=True)
class _Symbol:
    """One row of the notation table: TeX and Unicode symbol, meaning, SI unit, code name."""

    tex: str
    text: str
    meaning: str
    unit: str
    code: str


#: The course's symbols, in the order the lectures meet them: the signals first, then
#: the DFN's parameters (lecture 01's parameter table gives their values), then the
#: surrogate, the observer and the planner.
_NOTATION = (
    _Symbol("I", "I", "cell current, positive when charging (eq. 9)", "A", "current, currents"),
    _Symbol("V", "V", "terminal voltage", "V", "voltage"),
    _Symbol(
        "s",
        "s",
        "state of charge on the cell's OCV window (0 at 2.5 V, 1 at 4.2 V at rest)",
        "-",
        "soc",
    ),
    _Symbol(
        r"C_b",
        "C_b",
        "the window's capacity (5.153 Ah for the LG M50, not the nominal 5 Ah); "
        "1C is the nominal 5 A",
        "A h",
        "capacity_Ah",
    ),
    _Symbol(r"\delta_t", "δ_t", "sampling time of the surrogate and the observer", "s", "dt"),
    _Symbol(r"t_f", "t_f", "charge time asked for", "s", "t_final_s"),
    _Symbol(r"s_f", "s_f", "target SOC at t_f (0.9 from 0.2)", "-", "soc_final"),
    _Symbol(
        r"n", "n", "number of piecewise-constant current intervals of a plan", "-", "n_intervals"
    ),
    _Symbol(
        r"x,\ r",
        "x, r",
        "position through the cell (0 at the negative collector, L at the positive one) "
        "and radius inside a particle",
        "m",
        "mesh",
    ),
    _Symbol(
        r"c_s,\ c_e",
        "c_s, c_e",
        "lithium concentration in the particles (solid) and in the electrolyte",
        "mol m⁻³",
        "css_n, css_p, ce",
    ),
    _Symbol(
        r"\phi_s,\ \phi_e",
        "φ_s, φ_e",
        "electric potential of the solid and of the electrolyte (eqs. 3-4)",
        "V",
        "phi_s, phi_e",
    ),
    _Symbol(
        r"j_1,\ j_2,\ j_n",
        "j_1, j_2, j_n",
        "molar fluxes of the main and the side reaction across the particles' surface, "
        "positive for lithium leaving the particle; j_n = j_1 + j_2 (the code uses i = F j)",
        "mol m⁻² s⁻¹",
        "i1, i2, i_n (A m⁻²)",
    ),
    _Symbol(
        r"U_n,\ U_p",
        "U_n, U_p",
        "open-circuit potential of each electrode, a function of its surface stoichiometry",
        "V",
        "Electrode.ocp",
    ),
    _Symbol(
        r"\delta_n,\ \delta_s,\ \delta_p,\ L",
        "δ_n, δ_s, δ_p, L",
        "thicknesses of the negative electrode, the separator, the positive electrode; "
        "L = δ_n + δ_s + δ_p",
        "m",
        "thickness_m",
    ),
    _Symbol(
        r"A_{\rm surf}",
        "A_surf",
        "electrode area (the paper's eq. 7): the cell is L thick and A_surf wide",
        "m²",
        "electrode_area_m2",
    ),
    _Symbol(
        r"\epsilon_e,\ \epsilon_s",
        "ε_e, ε_s",
        "volume fractions of electrolyte (porosity) and of active material",
        "-",
        "porosity, active_fraction",
    ),
    _Symbol(
        r"a_s",
        "a_s",
        "particle surface area per unit electrode volume, 3 ε_s / R_s. The paper writes "
        "α_s; the course writes a_s because α₁, α₂ (eq. 13) and α_c,2 (eq. 5) are other "
        "quantities",
        "m⁻¹",
        "surface_area_m2_m3",
    ),
    _Symbol(r"R_s", "R_s", "particle radius", "m", "particle_radius_m"),
    _Symbol(
        r"D_s",
        "D_s",
        "diffusivity of lithium in the particles (eq. 1)",
        "m² s⁻¹",
        "diffusivity_m2_s",
    ),
    _Symbol(
        r"c_{s,\max}",
        "c_s,max",
        "the particles' lithium concentration when full; the stoichiometry is c_s / c_s,max",
        "mol m⁻³",
        "c_max_mol_m3",
    ),
    _Symbol(
        r"t_+^0",
        "t₊⁰",
        "transference number: the share of the electrolyte's current the lithium ions carry",
        "-",
        "transference_number",
    ),
    _Symbol(
        r"D_e(c_e),\ \kappa(c_e)",
        "D_e, κ",
        "the electrolyte's salt diffusivity and ionic conductivity (functions of c_e); "
        "the effective values are times ε_e^b_e (Bruggeman)",
        "m² s⁻¹, S m⁻¹",
        "Electrolyte.diffusivity, Electrolyte.conductivity",
    ),
    _Symbol(
        r"b_e,\ b_s",
        "b_e, b_s",
        "Bruggeman exponents: effective transport is ε_e^b_e (electrolyte), ε_s^b_s (solid) "
        "times the bulk value",
        "-",
        "bruggeman_electrolyte, bruggeman_electrode",
    ),
    _Symbol(
        r"\sigma",
        "σ",
        "electronic conductivity of the solid (σ_eff in eq. 3)",
        "S m⁻¹",
        "conductivity_S_m",
    ),
    _Symbol(
        r"i_0",
        "i_0",
        "exchange current density of the main reaction: how fast it runs both ways at "
        "equilibrium, m_ref (c_e c_s (c_s,max - c_s))^½ at the surface",
        "A m⁻²",
        "rate_constant (m_ref)",
    ),
    _Symbol(
        r"i_{0,2},\ \alpha_{c,2}",
        "i_0,2, α_c,2",
        "exchange current density and cathodic transfer coefficient of the side reaction (eq. 5)",
        "A m⁻², -",
        "side_reaction.i02_A_m2, side_reaction.alpha_c2",
    ),
    _Symbol(
        r"U_2", "U_2", "side reaction's equilibrium potential (0.4 V)", "V", "side_reaction.U2_V"
    ),
    _Symbol(
        r"R_f",
        "R_f",
        "film resistance of the negative particles' surface layer (eq. 6, and the main "
        "reaction's overpotential)",
        "Ω m²",
        "side_reaction.R_f_Ohm_m2",
    ),
    _Symbol(
        r"T,\ F,\ R",
        "T, F, R",
        "temperature, Faraday and gas constants",
        "K, C mol⁻¹, J mol⁻¹ K⁻¹",
        "temperature_K, constants.F, constants.R",
    ),
    _Symbol(
        r"\bar\eta_2",
        "η̄₂",
        "side-reaction overpotential at the negative electrode / separator boundary; "
        "lithium plates below -U_2 (eq. 6)",
        "V",
        "eta2",
    ),
    _Symbol(
        r"\bar s_n,\ \bar s_p",
        "s̄_n, s̄_p",
        "surface stoichiometries of each electrode at its boundary with the separator "
        "(x = δ_n and x = L - δ_p)",
        "-",
        "sn_surf, sp_surf",
    ),
    _Symbol(
        r"\bar c_{e,0},\ \bar c_{e,L}",
        "c̄_e,0, c̄_e,L",
        "electrolyte concentration at each current collector over its average",
        "-",
        "ce0, ceL",
    ),
    _Symbol(r"Q_l", "Q_l", "capacity lost to the side reaction (eq. 7)", "A h", "q_loss_Ah"),
    _Symbol(
        r"\mathbf h(s)",
        "h(s)",
        "the surrogate's static map: every output at rest at SOC s (eq. 8)",
        "V, -",
        "Surrogate.h",
    ),
    _Symbol(
        r"\tilde{\mathbf y}",
        "ỹ",
        "the outputs' dynamic part, y - h(s), the ARX model's output (eq. 10; the paper writes ȳ)",
        "V, -",
        "residual_outputs",
    ),
    _Symbol(
        r"\mathbf A,\ \mathbf B,\ \mathbf C,\ \mathbf D",
        "A, B, C, D",
        "the surrogate's state-space matrices (eq. 12); A_ARX(q), B_ARX(q) are the ARX "
        "model's polynomial matrices (eq. 10)",
        "-",
        "Surrogate.model, ARXModel.to_statespace",
    ),
    _Symbol(
        r"\mathbf e_k",
        "e_k",
        "innovation: the ARX model's one-step-ahead prediction error, white by assumption",
        "V, -",
        "ARXModel.residuals",
    ),
    _Symbol(
        r"\mathbf K",
        "K",
        "the ARX model's innovation-form gain, x_{k+1} = A x_k + B I_k + K e_k "
        "(lecture 03); used for no other gain",
        "-",
        "ARXModel.innovation_gain()",
    ),
    _Symbol(
        r"\alpha_1,\ \alpha_2",
        "α₁, α₂",
        "constants of the surrogate's loss model, Q_l = Σ α₁ exp(α₂ η̄₂) (eq. 13)",
        "C per step, V⁻¹",
        "alpha1, alpha2",
    ),
    _Symbol(
        r"c_0,\ c_I,\ c_{\rm soc}",
        "c_0, c_I, c_soc",
        "the corrected loss model's constants: eq. (13) times exp(c_0 + c_I I + c_soc s)",
        "-, A⁻¹, -",
        "loss_correction",
    ),
    _Symbol(
        r"Q,\ R,\ S",
        "Q, R, S",
        "process, measurement and cross covariances of the observer (eq. 17): "
        "Q = K R_e K^T, S = K R_e with R_e the innovations' covariance",
        "-",
        "noise_model",
    ),
    _Symbol(
        r"\mathbf L_k",
        "L_k",
        "the Kalman filter's measurement-update gain at step k (lecture 04)",
        "-",
        "kf.L",
    ),
    _Symbol(r"\gamma", "γ", "forgetting factor, 0 < γ ≤ 1 (eqs. 19-21)", "-", "gamma"),
    _Symbol(
        r"d",
        "d",
        "the observer's voltage disturbance: what the surrogate gets wrong, measured",
        "V",
        'observer="disturbance"',
    ),
    _Symbol(
        r"y^{\min},\ y^{\max}",
        "y^min, y^max",
        "bounds on an output (eq. 15)",
        "V, -",
        "output_bounds",
    ),
    _Symbol(
        r"\beta",
        "β",
        "the planner's back-off on an output's bound (per output): the surrogate's "
        "error it allows for",
        "V, -",
        "MarginPolicy.backoff",
    ),
    _Symbol(
        r"b_I",
        "b_I",
        "the current sensor's bias: it reads I + b_I (lecture 08)",
        "A",
        "current_bias_A",
    ),
    _Symbol(
        r"b",
        "b",
        "the voltage sensor's bias: it reads V + b (lecture 08)",
        "V",
        "bias_V (exercise 08.2)",
    ),
)


def notation_markdown() -> str:
    """The notation table as Markdown, with TeX symbols (lecture 01 displays it)."""
    lines = ["| symbol | meaning | unit | in the code |", "| --- | --- | --- | --- |"]
    for sym in _NOTATION:
        code = ", ".join(f"`{c.strip()}`" for c in sym.code.split(","))
        lines.append(f"| ${sym.tex}$ | {sym.meaning} | {sym.unit} | {code} |")
    return "\n".join(lines) + "\n"


def notation_html() -> str:
    """The notation table as an HTML table, with Unicode symbols (the course index)."""
    rows = "\n".join(
        f"<tr><td>{html.escape(s.text)}</td><td>{html.escape(s.meaning)}</td>"
        f"<td>{html.escape(s.unit)}</td><td><code>{html.escape(s.code)}</code></td></tr>"
        for s in _NOTATION
    )
    return (
        "<table class='course-notation'>\n"
        "<tr><th>symbol</th><th>meaning</th><th>unit</th><th>in the code</th></tr>\n"
        f"{rows}\n</table>\n"
    )
