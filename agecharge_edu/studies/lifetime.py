"""Lifetime projection: repeated charges of a cell that ages by its own side reaction.

Each cycle charges the DFN from SOC 0.2 to 0.9 with one strategy, then discharges it
at a constant current back to SOC 0.2. The lithium the side reaction consumed (both
half cycles) leaves the cyclable inventory and thickens the SEI film
(:func:`agecharge_edu.plant.ageing.aged_cell`), so the next cycle runs on an older cell.
The surrogate (for the MPC strategies) stays the one identified on the fresh cell.

A charge loses about 0.01 % of the capacity, so simulating every cycle to end of
life would take thousands of charges. The projection simulates one cycle per block
of ``block_cycles`` and applies its loss to the whole block ("cycle jumping"): the
ageing rate is assumed constant within a block.

Assumptions, stated once: this extrapolates **one** side reaction (the paper's
eq. 5, with its constant kinetics), with the lost lithium spread uniformly over the
negative particles. It has no other ageing mechanism (no lithium plating, particle
cracking, loss of active material or electrolyte decomposition), a constant
temperature and no rest periods. It ranks strategies; it does not predict a cell's
life.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agecharge_edu.plant.ageing import aged_cell
from agecharge_edu.plant.cells import Cell, chen2020
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.trajectory import PlantError

__all__ = ["LIFETIME_STRATEGIES", "LifetimeResult", "project_lifetime"]

#: The strategies lecture 08 compares (any of
#: :func:`agecharge_edu.charging.strategies.interactive_strategies` can be projected).
LIFETIME_STRATEGIES = ("closed-loop", "offline-surrogate", "cccv")


@dataclass(frozen=True, eq=False)
class LifetimeResult:
    """The capacity of a cell cycled with one strategy.

    Attributes
    ----------
    strategy : str
    t_final_min : float
        Charge time of every charge [min].
    cycles : ndarray, (n_blocks + 1,)
        Cycle number at the start of each block (0 first) and after the last.
    capacity_Ah : ndarray
        The cell's SOC-window capacity at those cycles.
    retention : ndarray
        ``capacity_Ah / capacity_Ah[0]``.
    loss_per_cycle_Ah : ndarray, (n_blocks,)
        Lithium lost in the simulated cycle of each block (charge + discharge).
    charge_loss_Ah : ndarray, (n_blocks,)
        Of which during the charge.
    final_soc : ndarray, (n_blocks,)
        The DFN's SOC at the end of each simulated charge.
    eol_retention : float
    cycles_to_eol : float
        Cycles until ``retention`` falls to ``eol_retention``, interpolated; beyond
        the last block, extrapolated at the last block's rate.
    extrapolated : bool
        True if ``cycles_to_eol`` lies beyond the simulated blocks.
    status : tuple of str
        :attr:`agecharge_edu.charging.result.ChargeResult.status` of each simulated
        charge: ``"ok"``, or how the charge missed its target SOC on the aged cell.
    """

    strategy: str
    t_final_min: float
    cycles: np.ndarray
    capacity_Ah: np.ndarray
    retention: np.ndarray
    loss_per_cycle_Ah: np.ndarray
    charge_loss_Ah: np.ndarray
    final_soc: np.ndarray
    eol_retention: float
    cycles_to_eol: float
    extrapolated: bool
    status: tuple = ()

    @property
    def missed(self) -> int:
        """How many of the simulated charges missed their target SOC (not ``"ok"``)."""
        return sum(s != "ok" for s in self.status)


def _charge_once(strategy, plant, surrogate, t_final_min, gamma, n_intervals):
    from agecharge_edu.charging.problem import ChargingProblem
    from agecharge_edu.charging.strategies import STRATEGIES, charge

    options = {}
    if STRATEGIES[strategy].needs_surrogate:
        options["surrogate"] = surrogate
    if "gamma" in STRATEGIES[strategy].options:
        options["gamma"] = gamma
    problem = ChargingProblem.from_minutes(t_final_min, n_intervals=n_intervals)
    return charge(strategy, plant, problem, **options)


def _discharge(plant: DFN, state, current_A: float, soc_end: float, max_s: float = 36000.0):
    """Constant-current discharge from ``state`` until the SOC falls to ``soc_end``."""
    q0 = state.q_loss_Ah
    while state.soc > soc_end:
        if state.time_s > max_s:
            raise PlantError(f"the discharge did not reach SOC {soc_end}", state.time_s, "soc")
        state, _ = plant.step(state, -current_A, 1.0)
    return state.q_loss_Ah - q0


def project_lifetime(
    strategy: str,
    t_final_min: float = 90.0,
    block_cycles: int = 250,
    n_blocks: int = 8,
    gamma: float = 0.999,
    n_intervals: int = 50,
    discharge_c: float = 1.0,
    eol_retention: float = 0.8,
    surrogate=None,
    cell: Cell | None = None,
    progress=None,
) -> LifetimeResult:
    """Cycle a cell with ``strategy`` and project its capacity (module docstring).

    Parameters
    ----------
    strategy : str
        One of :func:`agecharge_edu.charging.strategies.interactive_strategies`
        (lecture 08 compares :data:`LIFETIME_STRATEGIES`).
    t_final_min : float
        Charge time [min] of every charge.
    block_cycles : int
        Cycles each simulated cycle stands for (>= 1).
    n_blocks : int
        Simulated cycles (>= 1); the projection stops early at end of life.
    gamma : float
        Forgetting factor (closed loop).
    n_intervals : int
        Plan intervals of the MPC strategies.
    discharge_c : float
        Discharge current as a C-rate of the nominal capacity, in (0, 3].
    eol_retention : float
        End of life: this fraction of the fresh capacity, in (0, 1).
    surrogate : Surrogate, optional
        Default the one identified on the fresh cell.
    cell : Cell, optional
        The fresh cell (default ``chen2020()``).
    progress : callable, optional
        Called with 1 after each block.

    Returns
    -------
    LifetimeResult
    """
    from agecharge_edu.charging.strategies import STRATEGIES, interactive_strategies

    interactive = interactive_strategies()
    if strategy not in interactive:
        raise ValueError(f"strategy must be one of {interactive}, got {strategy!r}")
    for name, value in (("block_cycles", block_cycles), ("n_blocks", n_blocks)):
        if not (isinstance(value, int) and value >= 1):
            raise ValueError(f"{name} must be a positive integer, got {value!r}")
    if not 0.0 < discharge_c <= 3.0:
        raise ValueError(f"discharge_c must lie in (0, 3] (C-rate), got {discharge_c!r}")
    if not 0.0 < eol_retention < 1.0:
        raise ValueError(f"eol_retention must lie in (0, 1), got {eol_retention!r}")
    fresh = cell if cell is not None else chen2020()
    if surrogate is None and STRATEGIES[strategy].needs_surrogate:
        from agecharge_edu.surrogate.identification import identify

        surrogate = identify(DFN(fresh))
    lost, cycles, caps = 0.0, [0], [fresh.window.capacity_Ah]
    per_cycle, charge_loss, socs, statuses = [], [], [], []
    for _ in range(n_blocks):
        plant = DFN(aged_cell(fresh, lithium_loss_Ah=lost))
        result = _charge_once(strategy, plant, surrogate, t_final_min, gamma, n_intervals)
        q_charge = result.q_loss_Ah
        q_dis = _discharge(
            plant, result.trajectory.final_state, discharge_c * fresh.nominal_capacity_Ah, 0.2
        )
        per_cycle.append(q_charge + q_dis)
        charge_loss.append(q_charge)
        socs.append(result.final_soc)
        statuses.append(result.status)
        lost += block_cycles * per_cycle[-1]
        if lost >= 0.5 * caps[0]:
            raise ValueError(
                f"block_cycles = {block_cycles} is too coarse: after {cycles[-1] + block_cycles} "
                f"cycles the cell would have lost {lost:.2f} A h, half its capacity, in one jump"
            )
        cycles.append(cycles[-1] + block_cycles)
        caps.append(aged_cell(fresh, lithium_loss_Ah=lost).window.capacity_Ah)
        if progress is not None:
            progress(1)
        if caps[-1] <= eol_retention * caps[0]:
            break  # end of life: the projection stops there
    caps = np.array(caps)
    retention = caps / caps[0]
    cycles = np.array(cycles, dtype=float)
    below = np.flatnonzero(retention <= eol_retention)
    if below.size:
        k = below[0]
        eol = float(
            np.interp(eol_retention, retention[k - 1 : k + 1][::-1], cycles[k - 1 : k + 1][::-1])
        )
        extrapolated = False
    else:
        slope = (retention[-1] - retention[-2]) / (cycles[-1] - cycles[-2])
        eol = float(cycles[-1] + (eol_retention - retention[-1]) / slope) if slope < 0 else math.inf
        extrapolated = True
    return LifetimeResult(
        strategy=strategy,
        t_final_min=float(t_final_min),
        cycles=cycles,
        capacity_Ah=caps,
        retention=retention,
        loss_per_cycle_Ah=np.array(per_cycle),
        charge_loss_Ah=np.array(charge_loss),
        final_soc=np.array(socs),
        eol_retention=float(eol_retention),
        cycles_to_eol=eol,
        extrapolated=extrapolated,
        status=tuple(statuses),
    )
