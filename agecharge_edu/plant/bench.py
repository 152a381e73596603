"""What a test bench and a charger do with the plant: a voltage cut-off, a rest, a discharge."""

from __future__ import annotations

import weakref

import numpy as np

from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.stepping import SteppedPlant
from agecharge_edu.plant.trajectory import PlantError, PlantState, PlantTrajectory

__all__ = ["VoltageCutoff", "delivered_Ah", "discharge", "rest_after"]


class VoltageCutoff(SteppedPlant):
    """A charger's voltage cut-off around a plant: the circuit opens at ``cutoff_V``.

    Once a step ends at or above ``cutoff_V``, every later step from that state
    applies zero current (kept per state, so a discarded trial step does not latch).
    A voltage-controlled step holds at most ``cutoff_V``. ``outputs.current_A`` is the
    current applied; every other attribute is the wrapped plant's.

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
        """Whether the charger has opened the circuit at ``state``."""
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


def delivered_Ah(trajectory: PlantTrajectory) -> float:
    """The charge a trajectory's current delivered to the cell [A h] (exact for zero-order hold).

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


def discharge(plant: DFN, state, current_A: float, soc_end: float, max_s: float = 36000.0):
    """A constant-current discharge from ``state`` until the SOC falls to ``soc_end``.

    Parameters
    ----------
    plant : DFN
    state : PlantState
        Where it starts.
    current_A : float
        The discharge current [A], positive (1-s steps).
    soc_end : float
        The SOC it ends at.
    max_s : float
        The longest it may take [s].

    Returns
    -------
    q_loss_Ah : float
        The lithium the side reaction took during it.
    discharged_Ah : float
        The charge it took out.

    Raises
    ------
    PlantError
        The SOC did not reach ``soc_end`` within ``max_s``.
    """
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
