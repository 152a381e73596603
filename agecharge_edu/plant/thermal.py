"""A lumped (0-D) energy balance for the DFN plant: the cell warms as it charges.

The cell is one temperature ``T`` (uniform, as in PyBaMM's ``{"thermal": "lumped"}``
model, against which ``tests/test_thermal_plant.py`` checks it) with

.. math::

   C_{th} \\frac{dT}{dt} = Q - h A (T - T_{amb}),
   \\qquad Q = Q_{ohm,s} + Q_{ohm,e} + Q_{rxn} + Q_{rev} + Q_{mix},

the heat sources of ``DFN.heat_sources`` (:mod:`agecharge_edu.plant.heat`, each beside its code),
integrated across the electrodes and the separator and multiplied by the electrode
area. The effective heat capacity ``C_th = V_cell rho c_p`` follows PyBaMM's lumped
model: the cell's volume times the thickness-weighted mean of density times specific
heat over the five layers (the two current collectors, the electrodes and the
separator). The parameters of the electrochemistry follow ``T`` through the Arrhenius
factors of :func:`agecharge_edu.plant.ageing.cell_at_temperature` and ``F / RT``.

Time stepping (``DFN(thermal=LumpedThermal(...))``): a step of the DFN from ``T_k``
holds the cell's parameters at ``T_k``, as an isothermal step of the cell at ``T_k``;
the heat of its converged end-of-step solution then advances the temperature by
implicit Euler, :meth:`LumpedThermal.advance`. With 1-s steps against a thermal time
constant of several hundred seconds the lag is a small fraction of a kelvin per hour.

Sources. Layer densities, specific heats, the heat-transfer coefficient, the cooling
area and the cell volume: PyBaMM's ``Chen2020`` parameter set (its thermal values are
those of Marquis et al. 2019, J. Electrochem. Soc. 166 A3693; the area and volume are
the 21700 can's: ``pi d l + 2 pi r^2`` and ``pi r^2 l`` with ``d = 21`` mm, ``l = 70``
mm). Chen et al. (2020) give no entropic coefficients (PyBaMM's set has ``dU/dT = 0``);
:class:`LumpedThermal` takes constant ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = [
    "CHEN2020_LAYERS",
    "REFERENCE_K",
    "TEMPERATURE_RANGE_K",
    "LumpedThermal",
    "volumetric_heat_capacity",
]

#: The temperature of the reference cell's values [K] (``chen2020()``'s, 25 °C).
REFERENCE_K = 298.15
#: The temperatures the cell's property functions cover [K] (``cell_at_temperature``'s).
TEMPERATURE_RANGE_K = (263.15, 333.15)

#: The layers of the LG M50 stack: ``(thickness [m], density [kg/m^3], c_p [J/(kg K)])``
#: (PyBaMM ``Chen2020``; thermal values after Marquis et al. 2019).
CHEN2020_LAYERS = {
    "negative current collector": (12e-6, 8960.0, 385.0),
    "negative electrode": (85.2e-6, 1657.0, 700.0),
    "separator": (12e-6, 397.0, 700.0),
    "positive electrode": (75.6e-6, 3262.0, 700.0),
    "positive current collector": (16e-6, 2700.0, 897.0),
}


def volumetric_heat_capacity(layers=None) -> float:
    """The thickness-weighted mean ``rho c_p`` of a layer stack [J/(m^3 K)].

    Parameters
    ----------
    layers : dict, optional
        ``{name: (thickness [m], density [kg/m^3], c_p [J/(kg K)])}``; default
        :data:`CHEN2020_LAYERS`.

    Returns
    -------
    float
        ``sum(L rho c_p) / sum(L)`` (PyBaMM's ``rho_c_p_eff``).
    """
    layers = CHEN2020_LAYERS if layers is None else layers
    total = sum(t for t, _, _ in layers.values())
    return sum(t * rho * cp for t, rho, cp in layers.values()) / total


def _check_temperature(name: str, value) -> float:
    lo, hi = TEMPERATURE_RANGE_K
    if not (isinstance(value, (int, float)) and math.isfinite(value) and lo <= value <= hi):
        raise ValueError(
            f"{name} must lie in [{lo}, {hi}] K (the range of the cell's property "
            f"functions, -10 to 60 °C), got {value!r}"
        )
    return float(value)


@dataclass(frozen=True)
class LumpedThermal:
    """The lumped thermal model of the cell: ``C_th dT/dt = Q - h A (T - T_amb)``.

    Parameters
    ----------
    ambient_K : float
        Ambient temperature ``T_amb`` [K], in :data:`TEMPERATURE_RANGE_K`.
    h_W_m2K : float
        Heat-transfer coefficient ``h`` to the ambient [W/(m^2 K)], >= 0 (0: adiabatic).
        Default 10 (PyBaMM ``Chen2020``, natural convection).
    cooling_area_m2 : float
        Cooled surface ``A`` [m^2] (default the 21700 can's, 5.31e-3).
    cell_volume_m3 : float
        The cell's volume ``V_cell`` [m^3] (default the 21700 can's, 2.42e-5).
    rho_cp_J_m3K : float
        Effective volumetric heat capacity [J/(m^3 K)]; default
        :func:`volumetric_heat_capacity` of :data:`CHEN2020_LAYERS`.
    initial_K : float, optional
        The temperature at rest before a charge [K]; default ``ambient_K``.
    heat_of_mixing : bool
        Include the particles' heat of mixing ``Q_mix`` (PyBaMM's default).
    entropic_V_K : tuple of float
        ``dU/dT`` of the negative and the positive electrode [V/K] (constant), for
        the reversible heat ``Q_rev``; default ``(0, 0)`` (Chen2020, as PyBaMM).

    Examples
    --------
    >>> th = LumpedThermal(ambient_K=298.15, h_W_m2K=10.0)
    >>> round(th.heat_capacity_J_K, 2), round(th.time_constant_s)
    (42.78, 806)
    """

    ambient_K: float = 298.15
    h_W_m2K: float = 10.0
    cooling_area_m2: float = 5.31e-3
    cell_volume_m3: float = 2.42e-5
    rho_cp_J_m3K: float = volumetric_heat_capacity()
    initial_K: float | None = None
    heat_of_mixing: bool = True
    entropic_V_K: tuple = (0.0, 0.0)

    def __post_init__(self):
        _check_temperature("ambient_K", self.ambient_K)
        if self.initial_K is not None:
            _check_temperature("initial_K", self.initial_K)
        h = self.h_W_m2K
        if not (isinstance(h, (int, float)) and math.isfinite(h) and h >= 0):
            raise ValueError(f"h_W_m2K must be a finite number >= 0 W/(m^2 K), got {h!r}")
        for name in ("cooling_area_m2", "cell_volume_m3", "rho_cp_J_m3K"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
        if not isinstance(self.heat_of_mixing, bool):
            raise ValueError(f"heat_of_mixing must be True or False, got {self.heat_of_mixing!r}")
        s = self.entropic_V_K
        if not (
            isinstance(s, tuple)
            and len(s) == 2
            and all(isinstance(v, (int, float)) and abs(v) < 1e-2 for v in s)
        ):
            raise ValueError(
                f"entropic_V_K must be a pair of numbers of volts per kelvin (|dU/dT| < 1e-2), "
                f"got {s!r}"
            )

    @property
    def start_K(self) -> float:
        """The temperature a charge starts at [K] (``initial_K``, else the ambient)."""
        return self.ambient_K if self.initial_K is None else self.initial_K

    @property
    def heat_capacity_J_K(self) -> float:
        """``C_th = V_cell rho c_p`` [J/K]."""
        return self.cell_volume_m3 * self.rho_cp_J_m3K

    @property
    def conductance_W_K(self) -> float:
        """``h A`` [W/K]: the heat lost per kelvin above the ambient."""
        return self.h_W_m2K * self.cooling_area_m2

    @property
    def time_constant_s(self) -> float:
        """``C_th / (h A)`` [s] (infinite when adiabatic)."""
        g = self.conductance_W_K
        return math.inf if g == 0 else self.heat_capacity_J_K / g

    def advance(self, temperature_K: float, heat_W: float, dt: float) -> float:
        """The temperature after ``dt`` seconds of heat ``heat_W``, by implicit Euler.

        ``C_th (T_new - T) / dt = Q - h A (T_new - T_amb)``.

        Parameters
        ----------
        temperature_K : float
            At the start of the step [K].
        heat_W : float
            Heat generated over the step [W].
        dt : float
            Step [s].

        Returns
        -------
        float
            ``T_new`` [K].
        """
        c, g = self.heat_capacity_J_K / dt, self.conductance_W_K
        return (c * temperature_K + heat_W + g * self.ambient_K) / (c + g)

    def advance_gain(self, dt: float) -> tuple[float, float]:
        """``(dT_new/dT, dT_new/dQ)`` of :meth:`advance` [-, K/W] (its linear coefficients)."""
        c, g = self.heat_capacity_J_K / dt, self.conductance_W_K
        return c / (c + g), 1.0 / (c + g)
