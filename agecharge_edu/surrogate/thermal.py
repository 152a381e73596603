"""Surrogates identified at a few temperatures, blended on the measured temperature.

A :class:`ThermalSurrogate` holds the surrogates of the DFN at grid temperatures
(:func:`agecharge_edu.plant.ageing.cell_at_temperature`, Arrhenius-scaled);
:meth:`ThermalSurrogate.at` blends the two neighbours of a temperature with a weight
linear in ``1/T``,

.. math::

   w = \\frac{1/T - 1/T_{lo}}{1/T_{hi} - 1/T_{lo}},

the rate-like constants in their logarithms, the rest linearly. Only scheduled models,
which share their state basis (the prescribed poles), blend.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from itertools import pairwise
from numbers import Real

import numpy as np

from agecharge_edu.plant.ageing import cell_at_temperature
from agecharge_edu.plant.cells import Cell, chen2020
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.mesh import DEFAULT_MESH, Mesh
from agecharge_edu.plant.trajectory import OUTPUT_NAMES
from agecharge_edu.surrogate.identification import identify
from agecharge_edu.surrogate.model import SURROGATE_KINDS, Surrogate
from agecharge_edu.surrogate.validation import cached_error_range

__all__ = ["ThermalSurrogate", "thermal_surrogate"]

#: The grid of :func:`thermal_surrogate` [°C].
TEMPERATURES_C = (0.0, 10.0, 25.0, 40.0)
#: The temperature of the reference cell's values [K] (``chen2020()`` is at 25 °C).
REFERENCE_K = 298.15
#: The range :func:`~agecharge_edu.plant.ageing.cell_at_temperature` accepts [K].
_RANGE_K = (263.15, 333.15)

#: Arrays and numbers interpolated linearly in the blend weight, and in their logarithms.
_LINEAR = ("h_grid", "B", "C", "D", "residual_std")
_LINEAR_SCALARS = ("alpha2", "alpha2_fit", "capacity_Ah")
_LOG_SCALARS = ("alpha1", "alpha1_fit", "j2_scale")
#: What the two neighbours of a blend must share.
_SHARED = ("A", "soc_grid", "schedule", "input_scales_A", "kind", "design", "dt")


def _checked_temperature(temperature_K) -> float:
    """``temperature_K`` as a float, or a ValueError naming it and the range."""
    lo, hi = _RANGE_K
    if not (
        isinstance(temperature_K, Real)
        and not isinstance(temperature_K, bool)
        and math.isfinite(temperature_K)
        and lo <= temperature_K <= hi
    ):
        raise ValueError(
            f"temperature_K must be a finite kelvin in [{lo}, {hi}], got {temperature_K!r}"
        )
    return float(temperature_K)


def _celsius(temperature_K: float) -> str:
    return f"{temperature_K - 273.15:g} °C"


@dataclass(frozen=True, eq=False)
class ThermalSurrogate:
    """Surrogates identified at grid temperatures, blended on the measured one.

    Each local model is identified on first use (on :meth:`plant`) and kept.

    Attributes
    ----------
    cell, mesh : Cell, Mesh
        The reference cell (at ``REFERENCE_K``) and the plant's mesh.
    temperatures_K : tuple of float
        The grid [K]: at least two, increasing, each in [263.15, 333.15].
    kind : {"scheduled", "paper"}
        The local models' kind; ``"paper"`` models are served at grid temperatures only.
    seed, dt : int, float
        The identification's excitation seed; sampling time [s].
    models : dict
        Local models at hand, ``{T_K: Surrogate}`` at grid temperatures (copied).
    """

    cell: Cell
    mesh: Mesh
    temperatures_K: tuple
    kind: str = "scheduled"
    seed: int = 0
    dt: float = 1.0
    models: dict = field(default_factory=dict, repr=False, compare=False)
    _blends: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self):
        if not isinstance(self.cell, Cell) or self.cell.temperature_K != REFERENCE_K:
            got = getattr(self.cell, "temperature_K", type(self.cell).__name__)
            raise ValueError(f"cell must be a Cell at {REFERENCE_K} K, got {got!r}")
        if not isinstance(self.mesh, Mesh):
            raise ValueError(f"mesh must be a Mesh, got {type(self.mesh).__name__}")
        grid = tuple(self.temperatures_K)
        if len(grid) < 2:
            raise ValueError(f"temperatures_K must hold at least 2 temperatures, got {grid!r}")
        try:
            grid = tuple(_checked_temperature(T) for T in grid)
        except ValueError:
            raise ValueError(
                f"temperatures_K must hold finite kelvins in [{_RANGE_K[0]}, {_RANGE_K[1]}], "
                f"got {tuple(self.temperatures_K)!r}"
            ) from None
        if any(b <= a for a, b in pairwise(grid)):
            raise ValueError(f"temperatures_K must be strictly increasing, got {grid!r}")
        object.__setattr__(self, "temperatures_K", grid)
        if self.kind not in SURROGATE_KINDS:
            raise ValueError(f"kind must be one of {SURROGATE_KINDS}, got {self.kind!r}")
        if not (isinstance(self.seed, (int, np.integer)) and not isinstance(self.seed, bool)):
            raise ValueError(f"seed must be an integer, got {self.seed!r}")
        if not (isinstance(self.dt, Real) and math.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"dt must be a positive finite number of seconds, got {self.dt!r}")
        models = {}
        for T, model in dict(self.models).items():
            T = self._grid_point(T, "models")
            if not isinstance(model, Surrogate):
                raise ValueError(f"models[{T}] must be a Surrogate, got {type(model).__name__}")
            if model.kind != self.kind or model.dt != float(self.dt):
                raise ValueError(
                    f"models[{T}] must be of kind {self.kind!r} with dt {self.dt}, "
                    f"got {model.kind!r} with dt {model.dt}"
                )
            models[T] = model
        object.__setattr__(self, "models", models)

    @classmethod
    def from_models(
        cls, models: dict, cell: Cell | None = None, mesh: Mesh | None = None, seed: int = 0
    ) -> ThermalSurrogate:
        """A family of models you bring: their temperatures are the grid.

        Parameters
        ----------
        models : dict
            ``{T_K: Surrogate}``, at least two, all of one kind and one ``dt``.
        cell, mesh : Cell, Mesh, optional
            The reference cell and mesh (default ``chen2020()``, :data:`DEFAULT_MESH`).
        seed : int
            Recorded only (no model is identified).

        Returns
        -------
        ThermalSurrogate
        """
        if not isinstance(models, dict) or not models:
            raise ValueError(f"models must be a non-empty dict {{T_K: Surrogate}}, got {models!r}")
        first = next(iter(models.values()))
        if not isinstance(first, Surrogate):
            raise ValueError(f"models must hold Surrogates, got {type(first).__name__}")
        return cls(
            cell=chen2020() if cell is None else cell,
            mesh=DEFAULT_MESH if mesh is None else mesh,
            temperatures_K=tuple(sorted(float(T) for T in models)),
            kind=first.kind,
            seed=seed,
            dt=first.dt,
            models=models,
        )

    @property
    def capacity_Ah(self) -> float:
        """The reference cell's capacity (its OCV window) [A h]: every local model's."""
        return self.cell.window.capacity_Ah

    def _grid_point(self, temperature_K, name: str = "temperature_K") -> float:
        """The grid temperature ``temperature_K`` is (to 1e-9 K), or a ValueError."""
        if isinstance(temperature_K, Real) and math.isfinite(temperature_K):
            for T in self.temperatures_K:
                if abs(T - temperature_K) <= 1e-9:
                    return T
        raise ValueError(
            f"{name} must be one of the grid temperatures {self.temperatures_K} K, "
            f"got {temperature_K!r}"
        )

    def plant(self, temperature_K: float) -> DFN:
        """The DFN at ``temperature_K``: the reference cell's at ``REFERENCE_K``.

        Parameters
        ----------
        temperature_K : float
            In [263.15, 333.15] K.

        Returns
        -------
        DFN
        """
        T = _checked_temperature(temperature_K)
        if T == REFERENCE_K:
            return DFN(self.cell, self.mesh)
        return DFN(cell_at_temperature(T, self.cell), self.mesh)

    def local(self, temperature_K: float) -> Surrogate:
        """The local model identified at the grid temperature ``temperature_K``.

        Parameters
        ----------
        temperature_K : float
            One of :attr:`temperatures_K`.

        Returns
        -------
        Surrogate
        """
        T = self._grid_point(temperature_K)
        if T not in self.models:
            self.models[T] = identify(self.plant(T), kind=self.kind, seed=self.seed, dt=self.dt)
        return self.models[T]

    def weights(self, temperature_K: float) -> dict:
        """The grid models' weights in the blend at ``temperature_K``.

        Parameters
        ----------
        temperature_K : float
            In [263.15, 333.15] K.

        Returns
        -------
        dict
            ``{T_grid: weight}``: two neighbours, or one (weight 1) at a grid point or
            outside the grid.
        """
        T = _checked_temperature(temperature_K)
        grid = self.temperatures_K
        if T <= grid[0]:
            return {grid[0]: 1.0}
        if T >= grid[-1]:
            return {grid[-1]: 1.0}
        if T in grid:
            return {T: 1.0}
        for lo, hi in pairwise(grid):
            if lo < T < hi:
                w = (1.0 / T - 1.0 / lo) / (1.0 / hi - 1.0 / lo)
                return {lo: 1.0 - w, hi: w}
        raise AssertionError("unreachable: T lies in the grid")  # pragma: no cover

    def at(self, temperature_K: float) -> Surrogate:
        """The surrogate at ``temperature_K``: the blend of its two grid neighbours.

        At a grid temperature the local model itself; outside the grid the end model.

        Parameters
        ----------
        temperature_K : float
            The measured cell temperature, in [263.15, 333.15] K.

        Returns
        -------
        Surrogate

        Raises
        ------
        ValueError
            A temperature out of range, or between grid points of ``"paper"`` models.
        """
        weights = self.weights(temperature_K)
        if len(weights) == 1:
            return self.local(next(iter(weights)))
        T = float(temperature_K)
        if T in self._blends:
            return self._blends[T]
        if self.kind != "scheduled":
            raise ValueError(
                f"temperature_K {T!r} lies between grid temperatures: blending needs a shared "
                f"state basis, which the scheduled surrogate's prescribed poles give; kind "
                f"{self.kind!r} models are served at the grid temperatures {self.temperatures_K} "
                "only"
            )
        (t_lo, w_lo), (t_hi, w) = weights.items()
        lo, hi = self.local(t_lo), self.local(t_hi)
        _check_shared(lo, hi, t_lo, t_hi)

        def lin(a, b):
            return w_lo * np.asarray(a, dtype=float) + w * np.asarray(b, dtype=float)

        changes = {name: lin(getattr(lo, name), getattr(hi, name)) for name in _LINEAR}
        for name in _LINEAR_SCALARS:
            changes[name] = float(lin(getattr(lo, name), getattr(hi, name)))
        for name in _LOG_SCALARS:
            a, b = getattr(lo, name), getattr(hi, name)
            if not (a > 0 and b > 0):
                raise ValueError(f"{name} must be positive in both models to blend its logarithm")
            changes[name] = float(np.exp(lin(math.log(a), math.log(b))))
        changes["loss_correction"] = tuple(
            float(v) for v in lin(lo.loss_correction, hi.loss_correction)
        )
        blended = replace(
            lo,
            **changes,
            temperature_K=T,
            description=(
                f"{lo.kind} surrogate blended at {T - 273.15:.2f} °C ({T!r} K) from "
                f"{_celsius(t_lo)} and {_celsius(t_hi)} (weight {w!r} on {_celsius(t_hi)}): "
                f"[{lo.description}] and [{hi.description}]"
            ),
        )
        self._blends[T] = blended
        return blended

    def error_range(self, temperature_K: float) -> dict:
        """The blended validation error range at ``temperature_K`` (the back-off's input).

        The :meth:`weights`-weighted sum of the neighbours' ranges, each against its own plant.

        Parameters
        ----------
        temperature_K : float
            In [263.15, 333.15] K.

        Returns
        -------
        dict
            ``{name: (over, under)}`` for the six outputs.
        """
        self.at(temperature_K)  # checks the temperature, and that the two models blend
        ranges = {
            T: (w, cached_error_range(self.local(T), self._validation_plant(T)))
            for T, w in self.weights(temperature_K).items()
        }
        if len(ranges) == 1:
            return next(iter(ranges.values()))[1]
        return {
            name: tuple(
                float(sum(w * found[name][k] for w, found in ranges.values())) for k in (0, 1)
            )
            for name in OUTPUT_NAMES
        }

    def _validation_plant(self, T: float) -> DFN | None:
        """None (the default plant's cache key) where :meth:`plant` is ``DFN()``, else it."""
        if T == REFERENCE_K and self.mesh == DEFAULT_MESH and self.cell == chen2020():
            return None
        return self.plant(T)


def _check_shared(lo: Surrogate, hi: Surrogate, t_lo: float, t_hi: float) -> None:
    """A ValueError unless the two neighbours share what a blend keeps."""
    for name in _SHARED:
        a, b = getattr(lo, name), getattr(hi, name)
        same = np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b
        if not same:
            raise ValueError(
                f"the models at {t_lo} K and {t_hi} K must share {name} to be blended "
                "(identify both with the same kind, design and dt)"
            )


def thermal_surrogate(
    plant: DFN | None = None,
    temperatures_C=TEMPERATURES_C,
    kind: str = "scheduled",
    seed: int = 0,
    dt: float = 1.0,
) -> ThermalSurrogate:
    """A :class:`ThermalSurrogate` of ``plant`` over a grid of temperatures (none identified yet).

    Parameters
    ----------
    plant : DFN, optional
        At ``REFERENCE_K`` (default ``DFN()``).
    temperatures_C : sequence of float
        The grid [°C]: at least two, increasing, each in [-10, 60] °C.
    kind : {"scheduled", "paper"}
    seed, dt : int, float
        The identification's excitation seed; sampling time [s].

    Returns
    -------
    ThermalSurrogate
    """
    plant = DFN() if plant is None else plant
    if not isinstance(plant, DFN):
        raise ValueError(f"plant must be a DFN, got {type(plant).__name__}")
    if plant.cell.temperature_K != REFERENCE_K:
        raise ValueError(
            f"plant must be at the reference temperature {REFERENCE_K} K, "
            f"got {plant.cell.temperature_K} K"
        )
    grid = tuple(temperatures_C)
    if not all(isinstance(c, Real) and math.isfinite(c) and -10.0 <= c <= 60.0 for c in grid):
        raise ValueError(f"temperatures_C must hold finite °C in [-10, 60], got {grid!r}")
    return ThermalSurrogate(
        cell=plant.cell,
        mesh=plant.mesh,
        temperatures_K=tuple(round(float(c) + 273.15, 9) for c in grid),
        kind=kind,
        seed=seed,
        dt=dt,
    )
