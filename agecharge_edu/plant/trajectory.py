"""What the plant hands out: its state, its outputs, a trajectory, and its error (SI units;
the applied current is positive when charging)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from agecharge_edu.storage import atomic_write

__all__ = [
    "OUTPUT_NAMES",
    "PlantError",
    "PlantOutputs",
    "PlantState",
    "PlantTrajectory",
]

#: The surrogate's output vector, in the paper's order (§3.1, eq. (24)).
OUTPUT_NAMES = ("voltage", "eta2", "sn_surf", "sp_surf", "ce0", "ceL")


class PlantError(RuntimeError):
    """The plant cannot take the requested step.

    Attributes
    ----------
    time_s : float
        Time at the start of the failed step [s].
    quantity : str
        The quantity that went wrong (e.g. ``"negative surface stoichiometry"``).
    """

    def __init__(self, message: str, time_s: float, quantity: str):
        super().__init__(f"t = {time_s:.1f} s: {message}")
        self.message = message
        self.time_s = time_s
        self.quantity = quantity

    def __reduce__(self):  # picklable (a worker process raises it to its parent)
        return (type(self), (self.message, self.time_s, self.quantity))


@dataclass(frozen=True, eq=False)
class PlantState:
    """Everything the plant needs to take the next step.

    Attributes
    ----------
    time_s : float
        Time [s].
    current_A : float
        Current of the step that ended here [A] (0 at an initial rest state).
    c_s_n, c_s_p : ndarray
        Particle concentrations, one row per electrode cell, one column per
        radial shell from the centre outwards [mol/m^3].
    z : ndarray
        Newton unknowns of the last step.
    q_loss_Ah : float
        Cumulative capacity lost to the side reaction [A h], eq. (7).
    soc : float
        State of charge from the negative electrode's lithium content.
    warm_start : object or None
        Where the solver left off (opaque); None at a state the plant did not step to.
    temperature_K : float or None
        The cell's temperature [K] on a thermal plant (``DFN(thermal=...)``); None on
        an isothermal one (the cell's own).
    """

    time_s: float
    current_A: float
    c_s_n: np.ndarray
    c_s_p: np.ndarray
    z: np.ndarray
    q_loss_Ah: float
    soc: float
    warm_start: object | None = field(default=None, repr=False)
    temperature_K: float | None = None


@dataclass(frozen=True)
class PlantOutputs:
    """Measured and virtual outputs after one step (SI units).

    ``eta2``, ``sn_surf``, ``j2`` at ``x = delta_n``, ``sp_surf`` at ``L - delta_p``;
    ``ce0``, ``ceL`` at the collectors over the mean concentration; ``temperature_K``
    the cell's temperature (constant on an isothermal plant).
    """

    time_s: float
    current_A: float
    voltage: float
    eta2: float
    sn_surf: float
    sp_surf: float
    ce0: float
    ceL: float
    j2: float
    soc: float
    q_loss_Ah: float
    temperature_K: float

    @property
    def vector(self) -> np.ndarray:
        """The six outputs ``[voltage, eta2, sn_surf, sp_surf, ce0, ceL]``."""
        return np.array([getattr(self, name) for name in OUTPUT_NAMES])


@dataclass(frozen=True, eq=False)
class PlantTrajectory:
    """A simulated charge: arrays of length N+1; ``current[k]`` is held over ``(time[k-1], time[k]]``.

    Attributes
    ----------
    time, current, voltage, soc, eta2, sn_surf, sp_surf, ce0, ceL, j2, q_loss : ndarray
        Time [s], current [A, + charging], terminal voltage [V], SOC [-],
        side-reaction overpotential at ``delta_n`` [V], surface stoichiometries [-],
        normalised electrolyte concentrations [-], side-reaction flux at
        ``delta_n`` [mol/(m^2 s)] and cumulative capacity loss [A h].
    temperature_K : ndarray or None
        The measured cell temperature [K] (None where not recorded).
    final_state : PlantState or None
        The state at ``time[-1]`` (None for a trajectory read back from a file).
    """

    time: np.ndarray
    current: np.ndarray
    voltage: np.ndarray
    soc: np.ndarray
    eta2: np.ndarray
    sn_surf: np.ndarray
    sp_surf: np.ndarray
    ce0: np.ndarray
    ceL: np.ndarray
    j2: np.ndarray
    q_loss: np.ndarray
    temperature_K: np.ndarray | None = None
    final_state: PlantState | None = field(default=None, repr=False)

    @property
    def outputs(self) -> np.ndarray:
        """(N+1) x 6 array ``[voltage, eta2, sn_surf, sp_surf, ce0, ceL]``."""
        return np.column_stack([getattr(self, name) for name in OUTPUT_NAMES])

    def __len__(self) -> int:
        return len(self.time)

    @classmethod
    def from_outputs(cls, outputs: list[PlantOutputs], final_state: PlantState):
        """Stack a list of :class:`PlantOutputs` into a trajectory."""
        names = ("time_s", "current_A", *OUTPUT_NAMES, "j2", "soc", "q_loss_Ah", "temperature_K")
        cols = {name: np.array([getattr(o, name) for o in outputs]) for name in names}
        return cls.from_columns(cols, final_state)

    @classmethod
    def from_columns(cls, columns: dict, final_state: PlantState):
        """A trajectory from one array per :class:`PlantOutputs` field (``time_s`` ...).

        Parameters
        ----------
        columns : dict
            ``{field: (N+1,)}`` for every field of :class:`PlantOutputs`.
        final_state : PlantState
        """
        cols = dict(columns)
        return cls(
            time=cols.pop("time_s"),
            current=cols.pop("current_A"),
            q_loss=cols.pop("q_loss_Ah"),
            final_state=final_state,
            **cols,
        )

    def to_csv(self, path) -> None:
        """Write the trajectory as CSV, atomically (last column ``temperature_K`` if present)."""
        names = ("time", "current", "soc", *OUTPUT_NAMES, "j2", "q_loss")
        columns = ["time_s", "current_A", "soc", "voltage_V", "eta2_V", "sn_surf", "sp_surf"]
        columns += ["ce0", "ceL", "j2_mol_m2_s", "q_loss_Ah"]
        if self.temperature_K is not None:
            names += ("temperature_K",)
            columns.append("temperature_K")
        header = ",".join(columns)
        data = np.column_stack([getattr(self, n) for n in names])

        def write(tmp):
            np.savetxt(tmp, data, delimiter=",", header=header, comments="", fmt="%.10g")

        atomic_write(path, write)
