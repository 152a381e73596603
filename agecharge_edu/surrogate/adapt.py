"""A surrogate adapted to what a filter has learned about the cell it charges.

The surrogate is identified on the fresh cell. Two things a battery management system
learns change what it should count and read (:mod:`agecharge_edu.estimation.drift`):

* the **capacity** of eq. (9), :func:`with_capacity`;
* the **rest map** ``h(s)`` of an aged cell, :func:`with_ageing`. The ageing this
  toolkit models is loss of cyclable lithium to the SEI
  (:func:`agecharge_edu.plant.ageing.aged_cell`): the negative electrode holds less
  lithium, so the SOC window (defined by the open-circuit-voltage limits) shrinks
  and shifts against the electrodes' stoichiometries, and the open-circuit voltage
  at a given SOC changes (at SOC 0.2 the cell aged by 0.25 Ah rests 14 mV below the
  fresh one's, which the fresh map reads as SOC 0.2185). Given the lithium lost,
  the aged cell's equilibrium map follows from the fresh cell's electrode
  open-circuit potentials: the surrogate's phase 1 (the rest map) is recomputed for
  it, and the capacity is its window's. This is degradation-mode analysis with one
  mode, loss of lithium inventory (Birkl, Roberts, McTurk, Bruce & Howey, J. Power
  Sources 341 (2017) 373; Dubarry, Truchot & Liaw, J. Power Sources 219 (2012) 204).

The dynamic part (the local models) stays the fresh cell's, and so does its validation
error range, which the derived surrogate carries
(:attr:`~agecharge_edu.surrogate.model.Surrogate.error_range`).
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import lru_cache

import numpy as np

from agecharge_edu.plant.ageing import aged_cell
from agecharge_edu.plant.cells import Cell
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.surrogate.model import Surrogate
from agecharge_edu.surrogate.validation import validation_error

__all__ = ["with_ageing", "with_capacity"]


def _check_capacity(capacity_Ah):
    if not (
        isinstance(capacity_Ah, (int, float, np.floating))
        and math.isfinite(capacity_Ah)
        and capacity_Ah > 0
    ):
        raise ValueError(f"capacity_Ah must be a positive number of A h, got {capacity_Ah!r}")
    return float(capacity_Ah)


def with_capacity(surrogate: Surrogate, capacity_Ah: float) -> Surrogate:
    """The surrogate counting the SOC with another capacity (eq. 9's ``C_b``).

    Parameters
    ----------
    surrogate : Surrogate
    capacity_Ah : float
        The capacity [A h], > 0.

    Returns
    -------
    Surrogate
        ``surrogate`` itself if the capacity is its own (so that nothing downstream
        changes by a bit).
    """
    capacity_Ah = _check_capacity(capacity_Ah)
    if capacity_Ah == surrogate.capacity_Ah:
        return surrogate
    counted = replace(
        surrogate,
        capacity_Ah=capacity_Ah,
        description=f"{surrogate.description}; counting {capacity_Ah:.4f} A h",
        error_range=validation_error(surrogate),
    )
    return counted


@lru_cache(maxsize=64)
def _rest_map(cell: Cell, lithium_loss_Ah: float, n: int):
    from agecharge_edu.surrogate.identification import equilibrium_map

    aged = aged_cell(cell, lithium_loss_Ah=lithium_loss_Ah)
    soc, rows = equilibrium_map(DFN(aged), n)
    soc.setflags(write=False)
    rows.setflags(write=False)
    return soc, rows, aged.window.capacity_Ah


def aged_rest_map(cell: Cell, lithium_loss_Ah: float, n: int = 201):
    """The equilibrium map of ``cell`` after losing ``lithium_loss_Ah`` of lithium.

    Parameters
    ----------
    cell : Cell
        The fresh cell at its reference temperature.
    lithium_loss_Ah : float
        Lithium lost [A h] (:func:`agecharge_edu.plant.ageing.aged_cell`'s range).
    n : int
        SOC points, 0 to 1.

    Returns
    -------
    soc : ndarray, (n,)
    rows : ndarray, (n, 6)
        The six outputs at rest (read-only).
    capacity_Ah : float
        The aged window's capacity.
    """
    if not isinstance(cell, Cell):
        raise ValueError(f"cell must be a Cell, got {type(cell).__name__}")
    return _rest_map(cell, float(lithium_loss_Ah), int(n))


def with_ageing(surrogate: Surrogate, cell: Cell, lithium_loss_Ah: float) -> Surrogate:
    """The surrogate of ``cell`` after the loss of ``lithium_loss_Ah`` of cyclable lithium.

    Its rest map ``h`` is the aged cell's (:func:`aged_rest_map`) and it counts with the
    aged window's capacity; the local models are the fresh ones (module docstring).

    Parameters
    ----------
    surrogate : Surrogate
        Identified on ``cell`` (or on ``cell`` at another temperature: the rest map
        has no temperature dependence here, the open-circuit potentials having no
        entropic term).
    cell : Cell
        The fresh cell, at its reference temperature.
    lithium_loss_Ah : float
        >= 0; 0 returns ``surrogate`` itself.

    Returns
    -------
    Surrogate
    """
    if not (isinstance(lithium_loss_Ah, (int, float, np.floating)) and lithium_loss_Ah >= 0):
        raise ValueError(f"lithium_loss_Ah must be >= 0 A h, got {lithium_loss_Ah!r}")
    if lithium_loss_Ah == 0:
        return surrogate
    soc, rows, capacity = aged_rest_map(cell, lithium_loss_Ah, len(surrogate.soc_grid))
    if not np.allclose(soc, surrogate.soc_grid, rtol=0, atol=1e-12):
        raise ValueError("the surrogate's rest map is not on an even SOC grid from 0 to 1")
    aged = replace(
        surrogate,
        h_grid=np.array(rows),
        capacity_Ah=capacity,
        description=f"{surrogate.description}; aged by {1e3 * lithium_loss_Ah:.1f} mAh of lithium",
        error_range=validation_error(surrogate),
    )
    return aged
