"""Cells that are not the fresh 25 °C cell the surrogate was identified on.

:func:`aged_cell` loses cyclable lithium to a thicker SEI film; :func:`cell_at_temperature`
is the same cell at another uniform temperature (``F / RT`` and Arrhenius factors).
Both return a new :class:`~agecharge_edu.plant.cells.Cell`. SEI properties: PyBaMM's
``Chen2020``; activation energies: PyBaMM's ``OKane2022`` (O'Kane et al. 2022; the
negative diffusivity after Ecker et al. 2015).
"""

from __future__ import annotations

import math
from dataclasses import replace

from agecharge_edu.constants import F, R
from agecharge_edu.plant.cells import Cell, chen2020

__all__ = [
    "ACTIVATION_J_MOL",
    "PLANT_CELLS",
    "aged_cell",
    "cell_at_temperature",
    "film_growth_Ohm_m2",
    "function_name",
    "scaled_parts",
]

#: SEI film properties (PyBaMM ``Chen2020``).
_SEI = {"li_per_sei": 2.0, "molar_volume_m3_mol": 9.585e-5, "resistivity_Ohm_m": 2.0e5}

#: Activation energies [J/mol] (PyBaMM ``OKane2022``, LG M50).
ACTIVATION_J_MOL = {
    "negative_diffusivity": 3.03e4,
    "negative_rate": 3.5e4,
    "positive_diffusivity": 2.5e4,
    "positive_rate": 1.78e4,
    "electrolyte_diffusivity": 1.7e4,
    "electrolyte_conductivity": 1.7e4,
    "sei_rate": 3.8e4,
}
_T_REF = 298.15


def film_growth_Ohm_m2(cell: Cell, lithium_loss_Ah: float) -> float:
    """The film resistance ``dR_f = rho_SEI V_SEI n_Li / (2 a_n delta_n A)`` of a lithium loss.

    Parameters
    ----------
    cell : Cell
    lithium_loss_Ah : float
        Lithium lost to the film [A h], >= 0.

    Returns
    -------
    float
        The added film resistance [Ohm m^2].
    """
    if not (math.isfinite(lithium_loss_Ah) and lithium_loss_Ah >= 0):
        raise ValueError(f"lithium_loss_Ah must be >= 0, got {lithium_loss_Ah!r}")
    neg = cell.negative
    surface_m2 = neg.surface_area_m2_m3 * neg.thickness_m * cell.electrode_area_m2
    sei_mol_m2 = lithium_loss_Ah * 3600.0 / F / _SEI["li_per_sei"] / surface_m2
    return _SEI["resistivity_Ohm_m"] * _SEI["molar_volume_m3_mol"] * sei_mol_m2


def aged_cell(
    cell: Cell | None = None,
    lithium_loss_Ah: float = 0.25,
    extra_film_Ohm_m2: float | None = None,
) -> Cell:
    """The cell after losing ``lithium_loss_Ah`` of cyclable lithium to the SEI.

    Parameters
    ----------
    cell : Cell, optional
        Default the fresh ``chen2020()``.
    lithium_loss_Ah : float
        Lithium lost [A h], in [0, 0.5 x the fresh window capacity).
    extra_film_Ohm_m2 : float, optional
        Film resistance added [Ohm m^2]; default :func:`film_growth_Ohm_m2` of the loss.

    Returns
    -------
    Cell
    """
    cell = cell if cell is not None else chen2020()
    cap = cell.window.capacity_Ah
    if not (math.isfinite(lithium_loss_Ah) and 0.0 <= lithium_loss_Ah < 0.5 * cap):
        raise ValueError(
            f"lithium_loss_Ah must lie in [0, {0.5 * cap:.3f}) A h (half the window), "
            f"got {lithium_loss_Ah!r}"
        )
    dR = (
        film_growth_Ohm_m2(cell, lithium_loss_Ah)
        if extra_film_Ohm_m2 is None
        else extra_film_Ohm_m2
    )
    if not (math.isfinite(dR) and dR >= 0):
        raise ValueError(f"extra_film_Ohm_m2 must be >= 0, got {extra_film_Ohm_m2!r}")
    neg = cell.negative
    dc = lithium_loss_Ah / cell.electrode_capacity_Ah(neg) * neg.c_max_mol_m3
    side = replace(cell.side_reaction, R_f_Ohm_m2=cell.side_reaction.R_f_Ohm_m2 + dR)
    return replace(
        cell,
        negative=replace(neg, c_init_mol_m3=neg.c_init_mol_m3 - dc),
        side_reaction=side,
        name=f"{cell.name}, aged by {1e3 * lithium_loss_Ah:.0f} mAh",
    )


def function_name(fn) -> str:
    """A name of a property function, the same in every process: ``module.qualname`` or ``repr``.

    Parameters
    ----------
    fn : callable
        A function, or a callable object with a stable ``repr``.

    Returns
    -------
    str
    """
    qualname = getattr(fn, "__qualname__", None)
    if isinstance(qualname, str):
        return f"{fn.__module__}.{qualname}"
    return repr(fn)


class _Scaled:
    """``factor * fn(c)``: a picklable scaled property function with a stable ``repr``."""

    def __init__(self, fn, factor: float):
        self.fn, self.factor = fn, float(factor)

    def __call__(self, c):
        return self.factor * self.fn(c)

    def __repr__(self) -> str:
        return f"_Scaled({function_name(self.fn)}, {self.factor!r})"


def scaled_parts(fn):
    """``(base, factor)`` of a property function :func:`cell_at_temperature` scaled.

    Parameters
    ----------
    fn : callable
        A property function of a cell (an OCP, a transport property, a derivative).

    Returns
    -------
    tuple
        ``(base, factor)`` with ``fn(c) == factor * base(c)`` when ``fn`` is a scaled
        function of :func:`cell_at_temperature`, else ``(fn, 1.0)``.
    """
    if isinstance(fn, _Scaled):
        return fn.fn, fn.factor
    return fn, 1.0


def _arrhenius(energy: float, temperature_K: float) -> float:
    return math.exp(energy / R * (1.0 / _T_REF - 1.0 / temperature_K))


def cell_at_temperature(temperature_K: float, cell: Cell | None = None) -> Cell:
    """The cell at ``temperature_K`` (uniform and constant), from its 25 °C values.

    Parameters
    ----------
    temperature_K : float
        In [263.15, 333.15] K (-10 to 60 °C).
    cell : Cell, optional
        Default ``chen2020()`` (whose values are at 298.15 K).

    Returns
    -------
    Cell
        Transport and kinetic constants scaled by ``exp(E/R (1/298.15 - 1/T))``; OCPs unchanged.
    """
    if not (isinstance(temperature_K, (int, float)) and 263.15 <= temperature_K <= 333.15):
        raise ValueError(f"temperature_K must lie in [263.15, 333.15] K, got {temperature_K!r}")
    cell = cell if cell is not None else chen2020()
    if cell.temperature_K != _T_REF:
        raise ValueError(
            f"cell must be at {_T_REF} K (its reference values), got {cell.temperature_K}"
        )
    T = float(temperature_K)
    a = {k: _arrhenius(e, T) for k, e in ACTIVATION_J_MOL.items()}
    el = cell.electrolyte
    ad, ak = a["electrolyte_diffusivity"], a["electrolyte_conductivity"]
    electrolyte = replace(
        el,
        diffusivity=_Scaled(el.diffusivity, ad),
        ddiffusivity=_Scaled(el.ddiffusivity, ad),
        conductivity=_Scaled(el.conductivity, ak),
        dconductivity=_Scaled(el.dconductivity, ak),
    )
    neg, pos = cell.negative, cell.positive
    return replace(
        cell,
        negative=replace(
            neg,
            diffusivity_m2_s=neg.diffusivity_m2_s * a["negative_diffusivity"],
            rate_constant=neg.rate_constant * a["negative_rate"],
        ),
        positive=replace(
            pos,
            diffusivity_m2_s=pos.diffusivity_m2_s * a["positive_diffusivity"],
            rate_constant=pos.rate_constant * a["positive_rate"],
        ),
        electrolyte=electrolyte,
        side_reaction=replace(
            cell.side_reaction, i02_A_m2=cell.side_reaction.i02_A_m2 * a["sei_rate"]
        ),
        temperature_K=T,
        name=f"{cell.name} at {T - 273.15:.0f} °C",
    )


def _aged() -> Cell:
    return aged_cell(lithium_loss_Ah=0.25)


def _hot() -> Cell:
    return cell_at_temperature(308.15)


def _cold() -> Cell:
    return cell_at_temperature(283.15)


#: The plants of the mismatch study: fresh, aged by 250 mAh, at 35 °C and at 10 °C.
PLANT_CELLS = {"fresh": chen2020, "aged": _aged, "hot": _hot, "cold": _cold}
