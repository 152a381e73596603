"""Lifetime projection: repeated charges of a cell that ages by its own side reaction.

Each cycle charges the DFN from SOC 0.2 towards 0.9 with one strategy, lets it rest
(``rest_after_min``, 30 min by default: a parked car), then discharges it at a constant
current back to SOC 0.2. The lithium the side reaction consumed (both
half cycles) leaves the cyclable inventory and thickens the SEI film
(:func:`agecharge_edu.plant.ageing.aged_cell`), so the next cycle runs on an older cell.
The surrogate (for the MPC strategies) stays the one identified on the fresh cell.

**One stopping rule for every strategy, one a charger can apply.** A charger measures
the voltage and the current, not the SOC. Every charge therefore runs through
:class:`VoltageCutoff`: once a step ends with the measured voltage at or above the
cut-off (default the problem's voltage bound, 4.2 V), the charger opens the circuit,
and the cell rests at zero current for what is left of the strategy's charge window.
The strategies themselves are untouched (CC-CV, MSCC, the offline plan and the closed
loop all meet the same wrapper), and the voltage can overshoot the cut-off by no more
than its rise within one step (1 s). The rest is part of the charge: its side reaction
counts in the charge's loss, and every surrogate strategy's charge lasts its window.

The protocols cannot time-match on the aged cell (that search ends at the true SOC).
They are tuned **once, on the fresh cell**: the CC current (MSCC: the stage currents)
is the one whose charge reaches SOC 0.9 in the charge time
(:func:`agecharge_edu.charging.protocols.cccv_for_time`). On every cycle the protocol
then runs CC to the cut-off voltage and CV at it until the current falls to the
current cut-off (``cv_cutoff_c``; by default the current at which the fresh cell's
time-matched charge reached SOC 0.9, so the fresh cell's charge is the time-matched
one; ``cv_cutoff_c=0.05`` is a C/20 charger, which charges further and for longer).
MSCC's stage breaks still read the DFN's SOC: its stages are not a charger's rule.

**Judged per ampere-hour.** A strategy that stops early loses less lithium per cycle
because it delivers less, so the results report the charge each cycle delivered
(:attr:`LifetimeResult.delivered_Ah`) and the loss per ampere-hour: of the charge
(lithium lost during the charge / the charge it delivered) and of the cycle (lithium
lost in charge and discharge / the charge the discharge took out).

A charge loses about 0.01 % of the capacity, so simulating every cycle to end of
life would take thousands of charges. The projection simulates one cycle per block
of ``block_cycles`` and applies its loss to the whole block ("cycle jumping"): the
ageing rate is assumed constant within a block.

Assumptions, stated once: this extrapolates **one** side reaction (the paper's
eq. 5, with its constant kinetics), with the lost lithium spread uniformly over the
negative particles. It has no other ageing mechanism (no lithium plating, particle
cracking, loss of active material or electrolyte decomposition), a constant
temperature and no rest periods beyond the one after each charge and the charger's
open circuit inside the charge window. The discharge is the test bench's, not a charger's: it ends at the DFN's SOC
0.2. It ranks strategies; it does not predict a cell's life.
"""

from __future__ import annotations

import math
import time
import weakref
from dataclasses import dataclass, replace

import numpy as np

from agecharge_edu.plant.ageing import aged_cell
from agecharge_edu.plant.cells import Cell, chen2020
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.stepping import check_profile
from agecharge_edu.plant.trajectory import PlantError, PlantState, PlantTrajectory

__all__ = [
    "LIFETIME_STRATEGIES",
    "LifetimeResult",
    "VoltageCutoff",
    "delivered_Ah",
    "learn_from_rests",
    "project_lifetime",
    "rest_after",
]

#: The strategies lecture 08 compares (any of
#: :func:`agecharge_edu.charging.strategies.interactive_strategies` can be projected).
LIFETIME_STRATEGIES = ("closed-loop", "offline-surrogate", "cccv")

#: The projection's SOC window: every charge starts at rest at SOC 0.2, aims at 0.9.
SOC_START, SOC_TARGET = 0.2, 0.9


class VoltageCutoff:
    """A charger's voltage cut-off around a plant: the circuit opens at ``cutoff_V``.

    Once a step ends with the measured voltage at or above ``cutoff_V``, every later
    step from that state (and from the states it leads to) applies zero current,
    whatever current the strategy asks for: the charger has opened the circuit, and
    the cell rests for what is left of the charge. It never closes again. Which states
    are open is kept per state, so a strategy that tries a step and discards it (the
    protocols do, at the switch to CV) is not latched by the discarded step.

    A voltage-controlled step (a protocol's CV phase) holds at most ``cutoff_V``, and
    is not opened by it: the CV phase ends at its current cut-off
    (:class:`agecharge_edu.charging.protocols.CCCV`'s ``i_cut_A``).

    The outputs of every step report the current the plant actually took
    (``outputs.current_A``, 0 once open), which is what an observer should be fed.
    Everything else (``cell``, ``capacity_Ah``, ``initial_state``, ``rest_outputs``,
    ...) is the wrapped plant's.

    Parameters
    ----------
    plant : DFN
        The plant to charge.
    cutoff_V : float
        The cut-off voltage [V], in (0, 10).
    """

    def __init__(self, plant: DFN, cutoff_V: float):
        if not (isinstance(cutoff_V, (int, float)) and 0.0 < cutoff_V < 10.0):
            raise ValueError(f"cutoff_V must be a number of volts in (0, 10), got {cutoff_V!r}")
        self.plant = plant
        self.cutoff_V = float(cutoff_V)
        self._open = weakref.WeakSet()

    def __getattr__(self, name):
        if name in ("plant", "_open"):  # not yet set (e.g. while unpickling)
            raise AttributeError(name)
        return getattr(self.plant, name)

    def is_open(self, state: PlantState) -> bool:
        """Whether the charger has opened the circuit at ``state``.

        Parameters
        ----------
        state : PlantState
            A state this wrapper stepped to (any other state is closed).

        Returns
        -------
        bool
        """
        return state in self._open

    def step(self, state: PlantState, current: float, dt: float = 1.0):
        """Advance ``dt`` seconds at ``current``, or at zero current once open.

        Parameters
        ----------
        state : PlantState
        current : float
            The current the strategy asks for [A], positive = charging.
        dt : float, optional
            Step length [s].

        Returns
        -------
        state : PlantState
        outputs : PlantOutputs
            Their ``current_A`` is the current applied (0 once open).
        """
        if self.is_open(state):
            new, out = self.plant.step(state, 0.0, dt)
            self._open.add(new)
            return new, out
        new, out = self.plant.step(state, current, dt)
        if out.voltage >= self.cutoff_V:
            self._open.add(new)
        return new, out

    def step_voltage(self, state: PlantState, voltage: float, dt: float = 1.0):
        """Advance ``dt`` seconds holding ``min(voltage, cutoff_V)``; zero current once open.

        Parameters
        ----------
        state : PlantState
        voltage : float
            The voltage the strategy asks to hold [V].
        dt : float, optional
            Step length [s].

        Returns
        -------
        state, outputs
            As :meth:`step`.
        """
        if self.is_open(state):
            return self.step(state, 0.0, dt)
        return self.plant.step_voltage(state, min(float(voltage), self.cutoff_V), dt)

    def simulate(
        self, current, dt: float = 1.0, soc0: float = 0.2, state: PlantState | None = None
    ):
        """Run a current profile through the cut-off (as :meth:`DFN.simulate`).

        Parameters
        ----------
        current : array_like
            One current per step [A], positive = charging.
        dt : float, optional
            Step length [s].
        soc0 : float, optional
            Initial SOC of the rest state (ignored when ``state`` is given).
        state : PlantState, optional
            Start from this state instead of rest at ``soc0``.

        Returns
        -------
        PlantTrajectory
            Its ``current`` is the applied current (0 after the cut-off).
        """
        current = check_profile(current)
        if state is None:
            state = self.plant.initial_state(soc0)
        outputs = [self.plant.rest_outputs(state)]
        for value in current:
            state, out = self.step(state, float(value), dt)
            outputs.append(out)
        return PlantTrajectory.from_outputs(outputs, state)


def delivered_Ah(trajectory: PlantTrajectory) -> float:
    """The charge a trajectory's current delivered to the cell [A h].

    ``current[k]`` is held over ``(time[k-1], time[k]]``, so the integral is exact:
    ``sum(current[1:] * diff(time)) / 3600``.

    Parameters
    ----------
    trajectory : PlantTrajectory

    Returns
    -------
    float
        Positive for a charge.
    """
    current, t = np.asarray(trajectory.current), np.asarray(trajectory.time)
    return float(np.sum(current[1:] * np.diff(t)) / 3600.0)


@dataclass(frozen=True, eq=False, kw_only=True)
class LifetimeResult:
    """The capacity of a cell cycled with one strategy, and what each cycle delivered.

    The per-block arrays describe the one simulated cycle of each block; all charges
    ran through the same charger cut-offs (module docstring).

    Attributes
    ----------
    strategy : str
    t_final_min : float
        Charge time of every charge [min] (a surrogate strategy's window; the
        protocols' CC current is tuned to it on the fresh cell).
    cycles : ndarray, (n_blocks + 1,)
        Cycle number at the start of each block (0 first) and after the last.
    capacity_Ah : ndarray
        The cell's SOC-window capacity at those cycles.
    retention : ndarray
        ``capacity_Ah / capacity_Ah[0]``.
    loss_per_cycle_Ah : ndarray, (n_blocks,)
        Lithium lost in the simulated cycle of each block (charge + discharge).
    charge_loss_Ah : ndarray, (n_blocks,)
        Of which during the charge (including any open-circuit rest after the voltage
        cut-off, inside the charge window).
    final_soc : ndarray, (n_blocks,)
        The DFN's SOC at the end of each simulated charge.
    eol_retention : float
    cycles_to_eol : float
        Cycles until ``retention`` falls to ``eol_retention``, interpolated; beyond
        the last block, extrapolated at the last block's rate. A count of cycles,
        not of charge: a strategy that delivers less per cycle lasts more cycles;
        compare :attr:`loss_per_Ah` for the cost per ampere-hour.
    extrapolated : bool
        True if ``cycles_to_eol`` lies beyond the simulated blocks.
    status : tuple of str
        :attr:`agecharge_edu.charging.result.ChargeResult.status` of each simulated
        charge: ``"ok"``, or how the charge missed its target SOC on the aged cell.
    delivered_Ah : ndarray, (n_blocks,)
        The charge each simulated charge delivered [A h] (:func:`delivered_Ah` of the
        DFN's trajectory).
    discharged_Ah : ndarray, (n_blocks,)
        The charge the discharge back to SOC 0.2 took out [A h].
    charge_loss_per_Ah : ndarray, (n_blocks,)
        ``charge_loss_Ah / delivered_Ah``: lithium lost per ampere-hour charged [-].
    loss_per_Ah : ndarray, (n_blocks,)
        ``loss_per_cycle_Ah / discharged_Ah``: lithium lost in the cycle per
        ampere-hour it delivered to the load [-].
    charge_time_s : ndarray, (n_blocks,)
        How long each charge lasted [s]: the window for the surrogate strategies,
        until the current cut-off for the protocols.
    max_voltage_V : ndarray, (n_blocks,)
        The DFN's highest terminal voltage in each charge [V]: at most ``cutoff_V``
        plus the rise of the one step that reached it.
    cutoff_V : float
        The charger's voltage cut-off [V].
    cv_cutoff_A : float or None
        The protocols' current cut-off [A] (None for the other strategies).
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
    """The protocol tuned on the fresh cell, as a charger runs it: its time-matched
    CC current(s), CV at ``cutoff_V`` until the current cut-off, no SOC target."""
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
    """One charge of ``plant`` (a :class:`VoltageCutoff`): the protocol as a charger
    runs it, or the strategy through :func:`agecharge_edu.charging.strategies.charge`."""
    from agecharge_edu.charging.result import ChargeResult
    from agecharge_edu.charging.strategies import charge

    if protocol is None:
        return charge(strategy, plant, problem, **options)
    start = time.perf_counter()
    run = protocol.run(plant, SOC_START, problem.dt, 4.0 * problem.t_final_s + 3600.0)
    return ChargeResult(
        strategy=strategy,
        gamma=None,
        problem=problem,
        trajectory=run.trajectory,
        soc_est=None,
        voltage_est=None,
        charge_time_s=float(run.charge_time_s),
        wall_time_s=time.perf_counter() - start,
        info={"protocol": protocol},
    )


def _discharge(plant: DFN, state, current_A: float, soc_end: float, max_s: float = 36000.0):
    """Constant-current discharge from ``state`` until the SOC falls to ``soc_end``:
    the lithium lost and the charge taken out [A h]."""
    q0, t0 = state.q_loss_Ah, state.time_s
    while state.soc > soc_end:
        if state.time_s - t0 > max_s:
            raise PlantError(f"the discharge did not reach SOC {soc_end}", state.time_s, "soc")
        state, _ = plant.step(state, -current_A, 1.0)
    return state.q_loss_Ah - q0, current_A * (state.time_s - t0) / 3600.0


def rest_after(plant: DFN, state, seconds: int):
    """Let the cell rest (zero current) after a charge.

    Parameters
    ----------
    plant : DFN
    state : PlantState
        Where the charge ended.
    seconds : int
        The rest's length [s] (1-s steps; 0: no rest).

    Returns
    -------
    state : PlantState
        After the rest.
    q_loss_Ah : float
        The lithium the side reaction took during it.
    voltage : float or None
        The last voltage of the rest (None without one).
    """
    q0, voltage = state.q_loss_Ah, None
    for _ in range(int(seconds)):
        state, out = plant.step(state, 0.0, 1.0)
        voltage = out.voltage
    return state, state.q_loss_Ah - q0, voltage


def learn_from_rests(learned, fresh: Cell, trajectory, v_rest: float, rest_s: int, bias_A=0.0):
    """What a charge and the rest after it teach a charger of the lithium lost.

    The rest voltage before the charge (the trajectory's first), the last voltage of
    the rest after it and the charge the sensor counted between them
    (:func:`agecharge_edu.estimation.drift.learn_ageing`).

    Parameters
    ----------
    learned : agecharge_edu.estimation.drift.DriftEstimate
        The charge's own estimate (its ``info["learned"]``): the prior.
    fresh : Cell
        The fresh cell.
    trajectory : PlantTrajectory
        The charge, from rest.
    v_rest : float
        The voltage at the end of the rest after it [V].
    rest_s : int
        The rest's length [s].
    bias_A : float
        The current sensor's bias: what it counted on top of the true current [A].

    Returns
    -------
    agecharge_edu.estimation.drift.DriftEstimate
    """
    from agecharge_edu.estimation.drift import learn_ageing

    traj = trajectory
    counted = float(np.sum((traj.current[1:] + bias_A) * np.diff(traj.time)))
    return learn_ageing(
        learned, fresh, float(traj.voltage[0]), v_rest, counted, float(traj.time[-1]) + rest_s
    )


def _learn(fresh: Cell, result, v_rest, rest_s: int, history: list):
    """What a learning charger knows after a charge and its rest: the result's estimate
    (the bias of the rest before it) with the lithium loss learnt from the two rests,
    extrapolated to the next block (:func:`project_lifetime`'s Notes)."""
    from agecharge_edu.estimation.drift import DriftEstimate

    learned = result.info.get("learned")
    if not isinstance(learned, DriftEstimate) or v_rest is None:
        return learned, history  # nothing a rest can add to
    learned = learn_from_rests(learned, fresh, result.trajectory, v_rest, rest_s)
    history = [*history, learned.lithium_loss_Ah]
    if len(history) >= 2:  # the loss of the block to come, at the last block's rate
        ahead = learned.lithium_loss_Ah + (history[-1] - history[-2])
        learned = replace(learned, lithium_loss_Ah=max(ahead, 0.0))
    return learned, history


def _check_cutoffs(fresh, problem, cutoff_V, cv_cutoff_c):
    """The charger's voltage cut-off [V] (default the problem's voltage bound, else the
    cell's ``v_max_V``), checked, and ``cv_cutoff_c`` checked."""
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
    if cv_cutoff_c is not None and not (
        isinstance(cv_cutoff_c, (int, float)) and 0.0 < cv_cutoff_c <= 1.0
    ):
        raise ValueError(f"cv_cutoff_c must be None or lie in (0, 1] (C-rate), got {cv_cutoff_c!r}")
    return float(cutoff_V)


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
    cutoff_V: float | None = None,
    cv_cutoff_c: float | None = None,
    rest_after_min: float = 30.0,
) -> LifetimeResult:
    """Cycle a cell with ``strategy`` behind one charger cut-off and project its capacity.

    The charger's rules, the protocols' tuning and the assumptions are in the module
    docstring.

    Parameters
    ----------
    strategy : str
        One of :func:`agecharge_edu.charging.strategies.interactive_strategies`
        (lecture 08 compares :data:`LIFETIME_STRATEGIES`).
    t_final_min : float
        Charge time [min] of every charge: the surrogate strategies' window, and the
        time the protocols are tuned to on the fresh cell.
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
    cutoff_V : float, optional
        The charger's voltage cut-off [V], above the rest voltage at SOC 0.2 and at
        most the cell's ``v_max_V``; default the problem's voltage bound (4.2 V).
        The protocols hold their CV phase at it.
    cv_cutoff_c : float, optional
        The protocols' current cut-off, a C-rate of the nominal capacity in (0, 1]
        (e.g. 0.05 for C/20); default the current at which the fresh cell's
        time-matched charge reached SOC 0.9. The other strategies have no CV phase.
    rest_after_min : float
        The rest after every charge, before its discharge [min], >= 0 (a parked
        car): the same for every strategy, its loss counted in the cycle's. Its last
        voltage is what a learning closed loop reads the lithium loss from (Notes).

    Returns
    -------
    LifetimeResult

    Raises
    ------
    ValueError
        An argument outside its range (the message names it), a ``block_cycles``
        so coarse that one jump loses half the capacity, or a charge that delivered
        no charge.

    Notes
    -----
    A strategy that takes a ``learned`` option (:attr:`Strategy.options
    <agecharge_edu.charging.strategies.Strategy.options>`) is handed what its charger
    learnt (None before the first charge), so that it carries over from one
    simulated cycle to the next: the current-sensor bias of the rest before each
    charge (its ``info["learned"]``) and the lithium lost, from the voltages at the
    end of the rest before the charge and of the rest after it, with the charge
    counted between them (:func:`agecharge_edu.estimation.drift.learn_ageing`). Each
    simulated cycle stands for ``block_cycles`` cycles, over which a real charger
    would have learnt every time, so the projection extrapolates the learnt loss to
    the next block linearly, by the change between the last two estimates (none
    before the second block: the first aged block is charged with what the fresh
    cell taught, an estimate one block old). Without a surrogate given, the closed
    loop plans on its default models (the temperature blend, aged by what it learnt).
    """
    from agecharge_edu.charging.problem import ChargingProblem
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
    problem = ChargingProblem.from_minutes(
        t_final_min, soc0=SOC_START, soc_final=SOC_TARGET, n_intervals=n_intervals
    )
    cutoff_V = _check_cutoffs(fresh, problem, cutoff_V, cv_cutoff_c)
    if not (isinstance(rest_after_min, (int, float)) and 0.0 <= rest_after_min <= 600.0):
        raise ValueError(f"rest_after_min must lie in [0, 600] min, got {rest_after_min!r}")
    rest_after_s = int(round(60.0 * rest_after_min))
    entry = STRATEGIES[strategy]
    options = {}
    carries = "learned" in entry.options  # the closed loop's carry-over
    if entry.needs_surrogate and (surrogate is not None or not carries):
        if surrogate is None:
            from agecharge_edu.surrogate.identification import identify

            surrogate = identify(DFN(fresh))
        options["surrogate"] = surrogate
    if "gamma" in entry.options:
        options["gamma"] = gamma
    protocol = None
    if entry.kind == "protocol":
        protocol = _protocol_charger(strategy, fresh, problem.t_final_s, cutoff_V, cv_cutoff_c)

    lost, cycles, caps = 0.0, [0], [fresh.window.capacity_Ah]
    rows, statuses, learned, history = [], [], None, []
    for _ in range(n_blocks):
        plant = DFN(aged_cell(fresh, lithium_loss_Ah=lost))
        if carries:
            options["learned"] = learned
        result = _charge_once(strategy, VoltageCutoff(plant, cutoff_V), problem, protocol, options)
        q_charge, q_in = result.q_loss_Ah, delivered_Ah(result.trajectory)
        if not q_in > 0.0:
            raise ValueError(
                f"the charge after {cycles[-1]} cycles delivered {q_in:.3g} A h: nothing "
                f"to judge it by (cutoff_V = {cutoff_V} V stops it at once?)"
            )
        state, q_rest, v_rest = rest_after(plant, result.trajectory.final_state, rest_after_s)
        if carries:
            learned, history = _learn(fresh, result, v_rest, rest_after_s, history)
        q_dis, q_out = _discharge(plant, state, discharge_c * fresh.nominal_capacity_Ah, 0.2)
        q_dis += q_rest
        v_max = float(np.max(result.trajectory.voltage))
        rows.append(
            (q_charge + q_dis, q_charge, result.final_soc, q_in, q_out, result.charge_time_s, v_max)
        )
        statuses.append(result.status)
        lost += block_cycles * rows[-1][0]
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
    per_cycle, charge_loss, socs, q_ins, q_outs, times, v_top = np.array(rows, dtype=float).T
    caps = np.array(caps)
    retention = caps / caps[0]
    cycles = np.array(cycles, dtype=float)
    eol, extrapolated = _end_of_life(retention, cycles, eol_retention)
    return LifetimeResult(
        strategy=strategy,
        t_final_min=float(t_final_min),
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
        cutoff_V=cutoff_V,
        cv_cutoff_A=None if protocol is None else float(protocol.i_cut_A),
    )


def _end_of_life(retention, cycles, eol_retention):
    """Cycles to ``eol_retention``, interpolated, or extrapolated at the last block's
    rate (``math.inf`` if the last block lost nothing); and whether extrapolated."""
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
