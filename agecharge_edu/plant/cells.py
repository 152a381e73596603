"""Cell parameter sets: a frozen :class:`Cell` of frozen regions, SI units in the field names.

Functions of state (OCPs, electrolyte transport) travel with the numbers, each beside
its analytical derivative. :func:`chen2020` is the LG M50 of Chen et al. (2020) with the
side reaction of eqs. (5)-(7). Change any value with :func:`dataclasses.replace`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from scipy.optimize import brentq

from agecharge_edu.constants import F

__all__ = [
    "Cell",
    "Electrode",
    "Electrolyte",
    "Separator",
    "SideReaction",
    "StoichiometryWindow",
    "chen2020",
]

ArrayFn = Callable[[np.ndarray], np.ndarray]


def _check_positive(obj, *names: str) -> None:
    for name in names:
        value = getattr(obj, name)
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(
                f"{type(obj).__name__}.{name} must be a finite number > 0, got {value!r}"
            )


def _check_nonnegative(obj, *names: str) -> None:
    for name in names:
        value = getattr(obj, name)
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"{type(obj).__name__}.{name} must be >= 0, got {value!r}")


def _check_fraction(obj, *names: str) -> None:
    for name in names:
        value = getattr(obj, name)
        if not (isinstance(value, (int, float)) and 0.0 < value < 1.0):
            raise ValueError(f"{type(obj).__name__}.{name} must lie in (0, 1), got {value!r}")


@dataclass(frozen=True)
class Electrode:
    """One porous electrode of spherical active particles.

    Parameters
    ----------
    thickness_m : float
        Electrode thickness ``delta`` [m].
    porosity : float
        Electrolyte volume fraction ``eps_e`` [-].
    active_fraction : float
        Active-material volume fraction ``eps_s`` [-]; ``eps_e + eps_s <= 1``.
    bruggeman_electrolyte : float
        Bruggeman exponent ``b``: effective transport scales as ``eps_e**b`` [-].
    bruggeman_electrode : float
        Bruggeman exponent of the solid conductivity, ``eps_s**b`` [-].
    particle_radius_m : float
        Particle radius ``R_s`` [m].
    c_max_mol_m3 : float
        Maximum lithium concentration in the particles [mol/m^3].
    diffusivity_m2_s : float
        Solid diffusivity ``D_s`` (constant) [m^2/s].
    rate_constant : float
        ``m_ref`` in ``i0 = m_ref c_e^0.5 c_ss^0.5 (c_max - c_ss)^0.5``
        [(A/m^2)(m^3/mol)^1.5].
    conductivity_S_m : float
        Solid-phase conductivity ``sigma`` [S/m].
    c_init_mol_m3 : float
        Reference-state concentration that fixes the cyclable lithium [mol/m^3].
    ocp, docp : callable
        Open-circuit potential ``U(sto)`` [V] and ``dU/dsto`` [V].
    """

    thickness_m: float
    porosity: float
    active_fraction: float
    bruggeman_electrolyte: float
    bruggeman_electrode: float
    particle_radius_m: float
    c_max_mol_m3: float
    diffusivity_m2_s: float
    rate_constant: float
    conductivity_S_m: float
    c_init_mol_m3: float
    ocp: ArrayFn = field(repr=False)
    docp: ArrayFn = field(repr=False)

    def __post_init__(self):
        _check_positive(
            self,
            "thickness_m",
            "particle_radius_m",
            "c_max_mol_m3",
            "diffusivity_m2_s",
            "rate_constant",
            "conductivity_S_m",
            "c_init_mol_m3",
        )
        _check_fraction(self, "porosity", "active_fraction")
        if self.porosity + self.active_fraction > 1.0 + 1e-12:
            raise ValueError(
                "Electrode porosity + active_fraction must be <= 1, got "
                f"{self.porosity} + {self.active_fraction}"
            )
        _check_nonnegative(self, "bruggeman_electrolyte", "bruggeman_electrode")
        if not 0.0 < self.c_init_mol_m3 < self.c_max_mol_m3:
            raise ValueError(
                f"Electrode.c_init_mol_m3 must lie in (0, c_max_mol_m3), got {self.c_init_mol_m3!r}"
            )
        for name in ("ocp", "docp"):
            if not callable(getattr(self, name)):
                raise ValueError(f"Electrode.{name} must be callable")

    @property
    def surface_area_m2_m3(self) -> float:
        """Specific interfacial area ``a_s = 3 eps_s / R_s`` [1/m]."""
        return 3.0 * self.active_fraction / self.particle_radius_m


@dataclass(frozen=True)
class Separator:
    """The separator: thickness [m], porosity [-] and Bruggeman exponent [-]."""

    thickness_m: float
    porosity: float
    bruggeman_electrolyte: float

    def __post_init__(self):
        _check_positive(self, "thickness_m")
        _check_fraction(self, "porosity")
        if not self.bruggeman_electrolyte >= 0:
            raise ValueError(
                f"Separator.bruggeman_electrolyte must be >= 0, got {self.bruggeman_electrolyte!r}"
            )


@dataclass(frozen=True)
class Electrolyte:
    """Binary electrolyte.

    Parameters
    ----------
    c0_mol_m3 : float
        Average (and initial) salt concentration [mol/m^3].
    transference_number : float
        Cation transference number ``t+`` (constant) [-].
    diffusivity, ddiffusivity : callable
        ``D_e(c_e)`` [m^2/s] and ``dD_e/dc_e`` [m^5/(mol s)].
    conductivity, dconductivity : callable
        ``kappa(c_e)`` [S/m] and ``dkappa/dc_e`` [S m^2/mol].
    """

    c0_mol_m3: float
    transference_number: float
    diffusivity: ArrayFn = field(repr=False)
    ddiffusivity: ArrayFn = field(repr=False)
    conductivity: ArrayFn = field(repr=False)
    dconductivity: ArrayFn = field(repr=False)

    def __post_init__(self):
        _check_positive(self, "c0_mol_m3")
        _check_fraction(self, "transference_number")
        c = np.array([self.c0_mol_m3])
        for name in ("diffusivity", "conductivity"):
            value = getattr(self, name)(c)
            if not (np.all(np.isfinite(value)) and np.all(value > 0)):
                raise ValueError(f"Electrolyte.{name} must be > 0 at c0_mol_m3, got {value!r}")


@dataclass(frozen=True)
class SideReaction:
    """The lithium-consuming side reaction in the negative electrode, eqs. (5)-(6).

    Parameters
    ----------
    alpha_c2 : float
        Cathodic transfer coefficient ``alpha_c,2`` [-].
    i02_A_m2 : float
        Exchange current density ``i_0,2`` [A/m^2]. Zero switches the reaction off.
    U2_V : float
        Equilibrium potential ``U_2`` [V].
    R_f_Ohm_m2 : float
        Film resistance ``R_f`` [Ohm m^2], also in the main overpotential (eq. 6).
    """

    alpha_c2: float = 0.5
    i02_A_m2: float = 1.5e-10
    U2_V: float = 0.4
    R_f_Ohm_m2: float = 1e-3

    def __post_init__(self):
        _check_positive(self, "alpha_c2")
        _check_nonnegative(self, "i02_A_m2", "R_f_Ohm_m2")
        if not math.isfinite(self.U2_V):
            raise ValueError(f"SideReaction.U2_V must be finite, got {self.U2_V!r}")


@dataclass(frozen=True)
class StoichiometryWindow:
    """Electrode stoichiometries at SOC 0 and 1 (OCV ``v_min_V``, ``v_max_V``) and the capacity between."""

    x0: float
    x100: float
    y0: float
    y100: float
    capacity_Ah: float

    def stoichiometries(self, soc: float) -> tuple[float, float]:
        """Negative and positive stoichiometry at equilibrium at ``soc``."""
        return (
            self.x0 + soc * (self.x100 - self.x0),
            self.y0 + soc * (self.y100 - self.y0),
        )


@dataclass(frozen=True)
class Cell:
    """A lithium-ion cell for the DFN plant (all values SI).

    Parameters
    ----------
    negative, separator, positive : Electrode, Separator, Electrode
        The three regions, from the negative current collector at ``x = 0``.
    electrolyte : Electrolyte
    side_reaction : SideReaction
    electrode_area_m2 : float
        Electrode (plate) area ``A_surf`` [m^2].
    temperature_K : float
        Cell temperature, constant [K].
    v_min_V, v_max_V : float
        Open-circuit voltages that define SOC 0 and SOC 1 [V].
    nominal_capacity_Ah : float
        Nominal capacity used for C-rates [A h].
    name : str
    """

    negative: Electrode
    separator: Separator
    positive: Electrode
    electrolyte: Electrolyte
    side_reaction: SideReaction
    electrode_area_m2: float
    temperature_K: float = 298.15
    v_min_V: float = 2.5
    v_max_V: float = 4.2
    nominal_capacity_Ah: float = 5.0
    name: str = "cell"

    def __post_init__(self):
        _check_positive(
            self, "electrode_area_m2", "temperature_K", "v_min_V", "nominal_capacity_Ah"
        )
        if not self.v_max_V > self.v_min_V:
            raise ValueError(
                f"Cell.v_max_V ({self.v_max_V!r}) must exceed v_min_V ({self.v_min_V!r})"
            )

    @property
    def thickness_m(self) -> float:
        """Distance between the current collectors ``L`` [m]."""
        return self.negative.thickness_m + self.separator.thickness_m + self.positive.thickness_m

    def electrode_capacity_Ah(self, electrode: Electrode) -> float:
        """Capacity of a fully lithiated electrode [A h]."""
        return (
            electrode.active_fraction
            * electrode.thickness_m
            * self.electrode_area_m2
            * electrode.c_max_mol_m3
            * F
            / 3600.0
        )

    @cached_property
    def window(self) -> StoichiometryWindow:
        """The SOC window (stoichiometries at 0 and 100 % SOC), computed once.

        Returns
        -------
        StoichiometryWindow
        """
        return _stoichiometry_window(self)

    def ocv(self, soc):
        """Open-circuit voltage at ``soc`` (scalar or array) [V]."""
        x, y = self.window.stoichiometries(np.asarray(soc, dtype=float))
        return self.positive.ocp(y) - self.negative.ocp(x)


def _stoichiometry_window(cell: Cell) -> StoichiometryWindow:
    neg, pos = cell.negative, cell.positive
    q_n, q_p = cell.electrode_capacity_Ah(neg), cell.electrode_capacity_Ah(pos)
    # Cyclable lithium of the reference state, expressed as a charge [A h].
    q_li = neg.c_init_mol_m3 / neg.c_max_mol_m3 * q_n + pos.c_init_mol_m3 / pos.c_max_mol_m3 * q_p

    def solve(voltage: float) -> tuple[float, float]:
        def gap(x):
            y = (q_li - x * q_n) / q_p
            return float(pos.ocp(np.array(y)) - neg.ocp(np.array(x))) - voltage

        x_lo = max(1e-6, (q_li - (1 - 1e-6) * q_p) / q_n)
        x_hi = min(1 - 1e-6, (q_li - 1e-6 * q_p) / q_n)
        if gap(x_lo) * gap(x_hi) > 0:
            raise ValueError(f"Cell.v_min_V/v_max_V: no stoichiometry gives an OCV of {voltage} V")
        x = brentq(gap, x_lo, x_hi, xtol=1e-14, rtol=1e-14)
        return x, (q_li - x * q_n) / q_p

    x0, y0 = solve(cell.v_min_V)
    x100, y100 = solve(cell.v_max_V)
    return StoichiometryWindow(x0, x100, y0, y100, capacity_Ah=(x100 - x0) * q_n)


# Chen et al. (2020): LG M50 21700, as PyBaMM's ``Chen2020`` parameter set; electrolyte:
# Nyman, Behm and Lindbergh, Electrochim. Acta 53 (2008) 6356.
# The OCP fits' tanh terms, sum_i w_i tanh(a_i (sto - b_i)), as (w, a, b) arrays.
_GRAPHITE_TANH = (
    np.array([-0.0909, -0.04478, -0.0205]),
    np.array([29.8538, 14.9159, 30.4444]),
    np.array([0.1234, 0.2769, 0.6103]),
)
_NMC_TANH = (
    np.array([-0.0428, -17.7326, 17.5842]),
    np.array([18.5138, 15.7890, 15.9308]),
    np.array([0.5542, 0.3117, 0.3120]),
)


def _tanh_sum(sto, terms):
    w, a, b = terms
    return np.dot(np.tanh(a * (sto[..., None] - b)), w)


def _sech2(z):
    return 1.0 - np.tanh(z) ** 2


def graphite_ocp_chen2020(sto):
    """LG M50 graphite OCP [V] of the stoichiometry (Chen et al. 2020)."""
    sto = np.asarray(sto, dtype=float)
    return 1.9793 * np.exp(-39.3631 * sto) + 0.2482 + _tanh_sum(sto, _GRAPHITE_TANH)


def graphite_docp_chen2020(sto):
    """Derivative of :func:`graphite_ocp_chen2020` with respect to sto [V]."""
    sto = np.asarray(sto, dtype=float)
    return (
        -1.9793 * 39.3631 * np.exp(-39.3631 * sto)
        - 0.0909 * 29.8538 * _sech2(29.8538 * (sto - 0.1234))
        - 0.04478 * 14.9159 * _sech2(14.9159 * (sto - 0.2769))
        - 0.0205 * 30.4444 * _sech2(30.4444 * (sto - 0.6103))
    )


def nmc_ocp_chen2020(sto):
    """LG M50 NMC 811 OCP [V] of the stoichiometry (Chen et al. 2020)."""
    sto = np.asarray(sto, dtype=float)
    return -0.8090 * sto + 4.4875 + _tanh_sum(sto, _NMC_TANH)


def nmc_docp_chen2020(sto):
    """Derivative of :func:`nmc_ocp_chen2020` with respect to sto [V]."""
    sto = np.asarray(sto, dtype=float)
    return (
        -0.8090
        - 0.0428 * 18.5138 * _sech2(18.5138 * (sto - 0.5542))
        - 17.7326 * 15.7890 * _sech2(15.7890 * (sto - 0.3117))
        + 17.5842 * 15.9308 * _sech2(15.9308 * (sto - 0.3120))
    )


def electrolyte_diffusivity_nyman2008(c_e):
    """LiPF6 in EC:EMC (3:7) diffusivity [m^2/s] (Nyman et al. 2008)."""
    c = np.asarray(c_e, dtype=float) / 1000.0
    return (8.794e-11 * c - 3.972e-10) * c + 4.862e-10  # Horner: 8.794e-11 c^2 - ...


def electrolyte_ddiffusivity_nyman2008(c_e):
    """Derivative of :func:`electrolyte_diffusivity_nyman2008` [m^5/(mol s)]."""
    c = np.asarray(c_e, dtype=float) / 1000.0
    return (2 * 8.794e-11 * c - 3.972e-10) / 1000.0


def electrolyte_conductivity_nyman2008(c_e):
    """LiPF6 in EC:EMC (3:7) conductivity [S/m] (Nyman et al. 2008)."""
    c = np.asarray(c_e, dtype=float) / 1000.0
    return c * (0.1297 * c * c - 2.51 * np.sqrt(c) + 3.329)  # 0.1297 c^3 - 2.51 c^1.5 + 3.329 c


def electrolyte_dconductivity_nyman2008(c_e):
    """Derivative of :func:`electrolyte_conductivity_nyman2008` [S m^2/mol]."""
    c = np.asarray(c_e, dtype=float) / 1000.0
    return (3 * 0.1297 * c**2 - 1.5 * 2.51 * np.sqrt(c) + 3.329) / 1000.0


def chen2020(side_reaction: SideReaction | None = None) -> Cell:
    """The LG M50 21700 cell of Chen et al. (2020) with the paper's side reaction.

    Parameters
    ----------
    side_reaction : SideReaction, optional
        Default ``SideReaction()`` (after PyBaMM's "reaction limited (asymmetric)" SEI).

    Returns
    -------
    Cell
        5 A h nominal, 2.5-4.2 V SOC window, 298.15 K.
    """
    negative = Electrode(
        thickness_m=8.52e-5,
        porosity=0.25,
        active_fraction=0.75,
        bruggeman_electrolyte=1.5,
        bruggeman_electrode=0.0,
        particle_radius_m=5.86e-6,
        c_max_mol_m3=33133.0,
        diffusivity_m2_s=3.3e-14,
        rate_constant=6.48e-7,
        conductivity_S_m=215.0,
        c_init_mol_m3=29866.0,
        ocp=graphite_ocp_chen2020,
        docp=graphite_docp_chen2020,
    )
    positive = Electrode(
        thickness_m=7.56e-5,
        porosity=0.335,
        active_fraction=0.665,
        bruggeman_electrolyte=1.5,
        bruggeman_electrode=0.0,
        particle_radius_m=5.22e-6,
        c_max_mol_m3=63104.0,
        diffusivity_m2_s=4e-15,
        rate_constant=3.42e-6,
        conductivity_S_m=0.18,
        c_init_mol_m3=17038.0,
        ocp=nmc_ocp_chen2020,
        docp=nmc_docp_chen2020,
    )
    return Cell(
        negative=negative,
        separator=Separator(thickness_m=1.2e-5, porosity=0.47, bruggeman_electrolyte=1.5),
        positive=positive,
        electrolyte=Electrolyte(
            c0_mol_m3=1000.0,
            transference_number=0.2594,
            diffusivity=electrolyte_diffusivity_nyman2008,
            ddiffusivity=electrolyte_ddiffusivity_nyman2008,
            conductivity=electrolyte_conductivity_nyman2008,
            dconductivity=electrolyte_dconductivity_nyman2008,
        ),
        side_reaction=side_reaction if side_reaction is not None else SideReaction(),
        electrode_area_m2=0.065 * 1.58,
        temperature_K=298.15,
        v_min_V=2.5,
        v_max_V=4.2,
        nominal_capacity_Ah=5.0,
        name="Chen2020 (LG M50)",
    )
