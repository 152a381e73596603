"""A surrogate adapted to what a filter has learned about the cell it charges.

:func:`with_capacity` counts the SOC with a learned capacity (eq. 9); :func:`with_ageing`
reads an aged cell's rest map ``h(s)``, recomputed from the fresh electrodes' potentials
after a loss of lithium inventory (degradation-mode analysis: Birkl et al. 2017; Dubarry
et al. 2012). The local models and their validation error range stay the fresh cell's.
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
        ``surrogate`` itself if the capacity is its own.
    """
    if not (
        isinstance(capacity_Ah, (int, float, np.floating))
        and math.isfinite(capacity_Ah)
        and capacity_Ah > 0
    ):
        raise ValueError(f"capacity_Ah must be a positive number of A h, got {capacity_Ah!r}")
    capacity_Ah = float(capacity_Ah)
    if capacity_Ah == surrogate.capacity_Ah:
        return surrogate
    return replace(
        surrogate,
        capacity_Ah=capacity_Ah,
        description=f"{surrogate.description}; counting {capacity_Ah:.4f} A h",
        error_range=validation_error(surrogate),
    )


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

    Its rest map and capacity are the aged cell's (``aged_rest_map``).

    Parameters
    ----------
    surrogate : Surrogate
        Identified on ``cell`` (at any temperature).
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
    return replace(
        surrogate,
        h_grid=np.array(rows),
        capacity_Ah=capacity,
        description=f"{surrogate.description}; aged by {1e3 * lithium_loss_Ah:.1f} mAh of lithium",
        error_range=validation_error(surrogate),
    )
