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


#: The course's symbols, in the order the lectures meet them.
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
        r"j_1,\ j_2",
        "j_1, j_2",
        "molar fluxes of the main and the side reaction, positive for lithium leaving "
        "the particle (the code uses i = F j)",
        "mol m⁻² s⁻¹",
        "i1, i2 (A m⁻²)",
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
        r"U_2", "U_2", "side reaction's equilibrium potential (0.4 V)", "V", "side_reaction.U2_V"
    ),
    _Symbol(
        r"\bar s_n,\ \bar s_p",
        "s̄_n, s̄_p",
        "surface stoichiometries next to the separator (negative) and the positive collector",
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
        r"\bar{\mathbf y}",
        "ȳ",
        "the outputs' dynamic part, y - h(s), the ARX model's output (eq. 10)",
        "V, -",
        "ybar",
    ),
    _Symbol(
        r"\alpha_1,\ \alpha_2",
        "α₁, α₂",
        "constants of the surrogate's loss model, Q_l = Σ α₁ exp(α₂ η̄₂) (eq. 13)",
        "C per step, V⁻¹",
        "alpha1, alpha2",
    ),
    _Symbol(
        r"Q,\ R,\ S",
        "Q, R, S",
        "process, measurement and cross covariances of the observer (eq. 17)",
        "-",
        "noise_model",
    ),
    _Symbol(r"\gamma", "γ", "forgetting factor, 0 < γ ≤ 1 (eqs. 19-21)", "-", "gamma"),
    _Symbol(
        r"d",
        "d",
        "the observer's voltage disturbance: what the surrogate gets wrong, measured",
        "V",
        'observer="disturbance"',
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
