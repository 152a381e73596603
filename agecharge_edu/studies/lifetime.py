"""Lifetime projection: repeated charges of a cell that ages by its own side reaction.

Each simulated cycle charges the DFN from SOC 0.2 towards 0.9 with one strategy behind a
charger's voltage cut-off (:class:`~agecharge_edu.plant.bench.VoltageCutoff`), rests
(``rest_after_min``) and discharges at a constant current back to SOC 0.2; the lithium
lost ages the cell (:func:`agecharge_edu.plant.ageing.aged_cell`) for the next cycle. One
simulated cycle stands for a block of ``block_cycles`` ("cycle jumping"). The protocols
are tuned once, on the fresh cell, then run CC-CV to the cut-offs (:class:`Cutoffs`).
One side reaction (eq. 5) only: the projection ranks strategies, it does not predict a
cell's life.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from agecharge_edu.plant.ageing import aged_cell
from agecharge_edu.plant.cells import Cell, chen2020
from agecharge_edu.plant.dfn import DFN

__all__ = [
    "LIFETIME_STRATEGIES",
    "Cutoffs",
    "Cycling",
    "LifetimeResult",
    "project_lifetime",
]

#: The strategies lecture 08 compares.
LIFETIME_STRATEGIES = ("closed-loop", "offline-surrogate", "cccv")

#: The projection's SOC window: every charge starts at rest at SOC 0.2, aims at 0.9.
SOC_START, SOC_TARGET = 0.2, 0.9


@dataclass(frozen=True, eq=False, kw_only=True)
class LifetimeResult:
    """The capacity of a cell cycled with one strategy, and what each cycle delivered.

    Attributes
    ----------
    strategy : str
    t_final_min : float
        Charge time of every charge [min].
    cycles : ndarray, (n_blocks + 1,)
        Cycle number at the start of each block and after the last.
    capacity_Ah, retention : ndarray
        The cell's SOC-window capacity at those cycles, and its fraction of the first.
    loss_per_cycle_Ah, charge_loss_Ah : ndarray, (n_blocks,)
        Lithium lost in each block's simulated cycle, and during its charge.
    final_soc : ndarray, (n_blocks,)
        The DFN's SOC at the end of each simulated charge.
    eol_retention : float
    cycles_to_eol : float
        Cycles until ``retention`` falls to ``eol_retention`` (interpolated, or
        extrapolated at the last block's rate).
    extrapolated : bool
        True if ``cycles_to_eol`` lies beyond the simulated blocks.
    status : tuple of str
        Each simulated charge's :attr:`~agecharge_edu.charging.result.ChargeResult.status`.
    delivered_Ah, discharged_Ah : ndarray, (n_blocks,)
        The charge each charge delivered and each discharge took out [A h].
    charge_loss_per_Ah, loss_per_Ah : ndarray, (n_blocks,)
        ``charge_loss_Ah / delivered_Ah`` and ``loss_per_cycle_Ah / discharged_Ah``.
    charge_time_s : ndarray, (n_blocks,)
        How long each charge lasted [s].
    max_voltage_V : ndarray, (n_blocks,)
        The DFN's highest terminal voltage in each charge [V].
    cutoff_V, cv_cutoff_A : float
        The voltage cut-off [V] and the protocols' current cut-off [A] (else None).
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
    status: tuple
    delivered_Ah: np.ndarray
    discharged_Ah: np.ndarray
    charge_loss_per_Ah: np.ndarray
    loss_per_Ah: np.ndarray
    charge_time_s: np.ndarray
    max_voltage_V: np.ndarray
    cutoff_V: float
    cv_cutoff_A: float | None

    @property
    def missed(self) -> int:
        """How many of the simulated charges missed their target SOC (not ``"ok"``)."""
        return sum(s != "ok" for s in self.status)


def _protocol_charger(strategy, fresh, t_final_s, cutoff_V, cv_cutoff_c):
    """The protocol tuned on the fresh cell, run to the cut-offs with no SOC target."""
    from agecharge_edu.charging.protocols import TIME_SOLVERS

    tuned = TIME_SOLVERS[strategy](
        DFN(fresh), t_final_s, soc0=SOC_START, soc_target=SOC_TARGET, v_max_V=cutoff_V
    )
    if cv_cutoff_c is None:  # the current at which the fresh cell reached SOC 0.9
        i_cut = float(tuned.trajectory.current[-1])
    else:
        i_cut = cv_cutoff_c * fresh.nominal_capacity_Ah
    return replace(tuned.protocol, soc_target=None, i_cut_A=i_cut)


def _charge_once(strategy, plant, problem, protocol, options):
    """One charge of ``plant`` (a :class:`~agecharge_edu.plant.bench.VoltageCutoff`)."""
    from agecharge_edu.charging.strategies import charge, protocol_result

    if protocol is None:
        return charge(strategy, plant, problem, **options)
    start = time.perf_counter()
    run = protocol.run(plant, SOC_START, problem.dt, 4.0 * problem.t_final_s + 3600.0)
    return protocol_result(strategy, problem, run, time.perf_counter() - start, protocol=protocol)


def _learn(fresh: Cell, result, v_rest, rest_s: int, history: list):
    """What a learning charger knows after a charge and its rest, for the next block."""
    from agecharge_edu.estimation.drift import DriftEstimate, learn_from_rests

    learned = result.learned
    if not isinstance(learned, DriftEstimate) or v_rest is None:
        return learned, history  # nothing a rest can add to
    learned = learn_from_rests(learned, fresh, result.trajectory, v_rest, rest_s)
    history = [*history, learned.lithium_loss_Ah]
    if len(history) >= 2:  # the loss of the block to come, at the last block's rate
        ahead = learned.lithium_loss_Ah + (history[-1] - history[-2])
        learned = replace(learned, lithium_loss_Ah=max(ahead, 0.0))
    return learned, history


@dataclass(frozen=True)
class Cycling:
    """How the projection cycles the cell: the test bench between two charges.

    Attributes
    ----------
    block_cycles : int
        Cycles each simulated cycle stands for (>= 1).
    n_blocks : int
        Simulated cycles (>= 1); the projection stops early at end of life.
    discharge_c : float
        Discharge current as a C-rate of the nominal capacity, in (0, 3].
    rest_after_min : float
        The rest after every charge, before its discharge [min], in [0, 600].
    eol_retention : float
        End of life: this fraction of the fresh capacity, in (0, 1).
    """

    block_cycles: int = 250
    n_blocks: int = 8
    discharge_c: float = 1.0
    rest_after_min: float = 30.0
    eol_retention: float = 0.8

    def __post_init__(self):
        for name in ("block_cycles", "n_blocks"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 1):
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        if not 0.0 < self.discharge_c <= 3.0:
            raise ValueError(f"discharge_c must lie in (0, 3] (C-rate), got {self.discharge_c!r}")
        if not 0.0 < self.eol_retention < 1.0:
            raise ValueError(f"eol_retention must lie in (0, 1), got {self.eol_retention!r}")
        rest = self.rest_after_min
        if not (isinstance(rest, (int, float)) and 0.0 <= rest <= 600.0):
            raise ValueError(f"rest_after_min must lie in [0, 600] min, got {rest!r}")

    @property
    def rest_after_s(self) -> int:
        """The rest after every charge [s]."""
        return int(round(60.0 * self.rest_after_min))


@dataclass(frozen=True)
class Cutoffs:
    """The charger's stopping rule.

    Attributes
    ----------
    cutoff_V : float, optional
        Voltage cut-off [V] (default the problem's voltage bound); the protocols' CV.
    cv_cutoff_c : float, optional
        The protocols' current cut-off as a C-rate, in (0, 1]; default the current at
        which the fresh cell's time-matched charge reached SOC 0.9.
    """

    cutoff_V: float | None = None
    cv_cutoff_c: float | None = None

    def __post_init__(self):
        c = self.cv_cutoff_c
        if c is not None and not (isinstance(c, (int, float)) and 0.0 < c <= 1.0):
            raise ValueError(f"cv_cutoff_c must be None or lie in (0, 1] (C-rate), got {c!r}")

    def voltage(self, fresh: Cell, problem) -> float:
        """The voltage cut-off [V], checked against the cell."""
        cutoff_V = self.cutoff_V
        if cutoff_V is None:
            bound = problem.output_bounds.get("voltage", (None, None))[1]
            cutoff_V = fresh.v_max_V if bound is None else bound
        plant = DFN(fresh)
        rest_V = plant.rest_outputs(plant.initial_state(SOC_START)).voltage
        if not (
            isinstance(cutoff_V, (int, float))
            and math.isfinite(cutoff_V)
            and rest_V < cutoff_V <= fresh.v_max_V
        ):
            raise ValueError(
                f"cutoff_V must lie in ({rest_V:.3f}, {fresh.v_max_V:g}] V (above the rest "
                f"voltage at SOC {SOC_START}, at most the cell's v_max_V), got {cutoff_V!r}"
            )
        return float(cutoff_V)


class _Projection:
    """What stays fixed over the cycles of :func:`project_lifetime`, and one cycle."""

    def __init__(self, strategy, fresh, problem, cycling, cutoffs, options):
        from agecharge_edu.charging.strategies import STRATEGIES

        self.strategy, self.fresh, self.problem, self.cycling = strategy, fresh, problem, cycling
        self.cutoff_V = cutoffs.voltage(fresh, problem)
        entry = STRATEGIES[strategy]
        self.carries = "learned" in entry.options  # the closed loop's carry-over
        self.options = {k: v for k, v in options.items() if not (k == "surrogate" and v is None)}
        unknown = sorted(set(self.options) - entry.options)
        if unknown:
            raise ValueError(f"{strategy} takes no option {unknown}")
        surrogate = self.options.get("surrogate")
        if entry.needs_surrogate and (surrogate is not None or not self.carries):
            if surrogate is None:
                from agecharge_edu.surrogate.identification import identify

                surrogate = identify(DFN(fresh))
            self.options["surrogate"] = surrogate
        if "gamma" in entry.options:
            self.options.setdefault("gamma", 0.999)
        self.protocol = None
        if entry.kind == "protocol":
            self.protocol = _protocol_charger(
                strategy, fresh, problem.t_final_s, self.cutoff_V, cutoffs.cv_cutoff_c
            )

    def cycle(self, lost, learned, history):
        """One simulated cycle: its row, status and what the charger learnt."""
        from agecharge_edu.plant.bench import VoltageCutoff, delivered_Ah, discharge, rest_after

        plant = DFN(aged_cell(self.fresh, lithium_loss_Ah=lost))
        if self.carries:
            self.options["learned"] = learned
        charger = VoltageCutoff(plant, self.cutoff_V)
        result = _charge_once(self.strategy, charger, self.problem, self.protocol, self.options)
        q_charge, q_in = result.q_loss_Ah, delivered_Ah(result.trajectory)
        if not q_in > 0.0:
            raise ValueError(
                f"the charge delivered {q_in:.3g} A h: nothing to judge it by "
                f"(cutoff_V = {self.cutoff_V} V stops it at once?)"
            )
        rest_s = self.cycling.rest_after_s
        state, q_rest, v_rest = rest_after(plant, result.trajectory.final_state, rest_s)
        if self.carries:
            learned, history = _learn(self.fresh, result, v_rest, rest_s, history)
        current = self.cycling.discharge_c * self.fresh.nominal_capacity_Ah
        q_dis, q_out = discharge(plant, state, current, 0.2)
        q_dis += q_rest
        v_max = float(np.max(result.trajectory.voltage))
        row = (
            q_charge + q_dis,
            q_charge,
            result.final_soc,
            q_in,
            q_out,
            result.charge_time_s,
            v_max,
        )
        return row, result.status, learned, history


def project_lifetime(
    strategy: str,
    t_final_min: float = 90.0,
    n_intervals: int = 50,
    cycling: Cycling = Cycling(),
    cutoffs: Cutoffs = Cutoffs(),
    cell: Cell | None = None,
    progress=None,
    **options,
) -> LifetimeResult:
    """Cycle a cell with ``strategy`` behind one charger cut-off and project its capacity.

    Parameters
    ----------
    strategy : str
        One of :func:`agecharge_edu.charging.strategies.interactive_strategies`.
    t_final_min : float
        Charge time [min] of every charge.
    n_intervals : int
    cycling : Cycling
    cutoffs : Cutoffs
    cell : Cell, optional
        The fresh cell (default ``chen2020()``).
    progress : callable, optional
        Called with 1 after each block.
    **options
        The strategy's options (``gamma`` default 0.999; ``surrogate`` default the
        fresh cell's).

    Returns
    -------
    LifetimeResult

    Raises
    ------
    ValueError
        An argument outside its range, a ``block_cycles`` so coarse that one jump
        loses half the capacity, or a charge that delivered nothing.
    """
    from agecharge_edu.charging.problem import ChargingProblem
    from agecharge_edu.charging.strategies import interactive_strategies

    interactive = interactive_strategies()
    if strategy not in interactive:
        raise ValueError(f"strategy must be one of {interactive}, got {strategy!r}")
    for name, value, kind in (("cycling", cycling, Cycling), ("cutoffs", cutoffs, Cutoffs)):
        if not isinstance(value, kind):
            raise ValueError(f"{name} must be a {kind.__name__}, got {type(value).__name__}")
    fresh = cell if cell is not None else chen2020()
    problem = ChargingProblem.from_minutes(
        t_final_min, soc0=SOC_START, soc_final=SOC_TARGET, n_intervals=n_intervals
    )
    run = _Projection(strategy, fresh, problem, cycling, cutoffs, options)
    lost, cycles, caps = 0.0, [0], [fresh.window.capacity_Ah]
    rows, statuses, learned, history = [], [], None, []
    for _ in range(cycling.n_blocks):
        row, status, learned, history = run.cycle(lost, learned, history)
        rows.append(row)
        statuses.append(status)
        lost += cycling.block_cycles * row[0]
        if lost >= 0.5 * caps[0]:
            raise ValueError(
                f"block_cycles = {cycling.block_cycles} is too coarse: after "
                f"{cycles[-1] + cycling.block_cycles} cycles the cell would have lost "
                f"{lost:.2f} A h, half its capacity, in one jump"
            )
        cycles.append(cycles[-1] + cycling.block_cycles)
        caps.append(aged_cell(fresh, lithium_loss_Ah=lost).window.capacity_Ah)
        if progress is not None:
            progress(1)
        if caps[-1] <= cycling.eol_retention * caps[0]:
            break  # end of life: the projection stops there
    return _result(run, rows, statuses, cycles, caps, float(t_final_min))


def _result(run, rows, statuses, cycles, caps, t_final_min):
    """The :class:`LifetimeResult` of the simulated cycles."""
    per_cycle, charge_loss, socs, q_ins, q_outs, times, v_top = np.array(rows, dtype=float).T
    caps = np.array(caps)
    retention = caps / caps[0]
    cycles = np.array(cycles, dtype=float)
    eol_retention = run.cycling.eol_retention
    eol, extrapolated = _end_of_life(retention, cycles, eol_retention)
    return LifetimeResult(
        strategy=run.strategy,
        t_final_min=t_final_min,
        cycles=cycles,
        capacity_Ah=caps,
        retention=retention,
        loss_per_cycle_Ah=per_cycle,
        charge_loss_Ah=charge_loss,
        final_soc=socs,
        eol_retention=float(eol_retention),
        cycles_to_eol=eol,
        extrapolated=extrapolated,
        status=tuple(statuses),
        delivered_Ah=q_ins,
        discharged_Ah=q_outs,
        charge_loss_per_Ah=charge_loss / q_ins,
        loss_per_Ah=per_cycle / q_outs,
        charge_time_s=times,
        max_voltage_V=v_top,
        cutoff_V=run.cutoff_V,
        cv_cutoff_A=None if run.protocol is None else float(run.protocol.i_cut_A),
    )


def _end_of_life(retention, cycles, eol_retention):
    """Cycles to ``eol_retention`` (``math.inf`` if never) and whether extrapolated."""
    below = np.flatnonzero(retention <= eol_retention)
    if below.size:
        k = below[0]
        eol = float(
            np.interp(eol_retention, retention[k - 1 : k + 1][::-1], cycles[k - 1 : k + 1][::-1])
        )
        return eol, False
    slope = (retention[-1] - retention[-2]) / (cycles[-1] - cycles[-2])
    return (
        float(cycles[-1] + (eol_retention - retention[-1]) / slope) if slope < 0 else math.inf
    ), True
