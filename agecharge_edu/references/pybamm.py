"""PyBaMM's DFN as an independent reference for the plant (optional dependency).

PyBaMM's DFN with ``{"SEI": "reaction limited (asymmetric)"}`` on ``Chen2020``, the side
reaction mapped onto PyBaMM's SEI parameters:

===============================  ===============================================
paper                            PyBaMM
===============================  ===============================================
``2 alpha_c2``                   "SEI growth transfer coefficient"
``i02``                          "SEI reaction exchange current density [A.m-2]"
``U2``                           "SEI open-circuit potential [V]"
``R_f``                          "SEI resistivity [Ohm.m]" x "Initial SEI thickness [m]"
===============================  ===============================================

Outputs are extracted as :class:`agecharge_edu.plant.dfn.DFN` defines them; PyBaMM's sign
convention (positive = discharge) is converted here and only here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agecharge_edu.constants import F, R
from agecharge_edu.metrics import rmse
from agecharge_edu.plant.cells import Cell, chen2020
from agecharge_edu.plant.mesh import PYBAMM_MESH, Mesh
from agecharge_edu.plant.trajectory import PlantTrajectory

__all__ = [
    "PARTICLE_METHODS",
    "PYBAMM_HEAT_SOURCES",
    "ThermalAgreement",
    "pybamm_available",
    "build_pybamm_simulation",
    "run_pybamm",
    "thermal_agreement",
]

_SEI_OPTIONS = {"SEI": "reaction limited (asymmetric)"}
_CURRENT = "Current function [A]"


def pybamm_available() -> bool:
    """Whether PyBaMM can be imported."""
    try:
        import pybamm  # noqa: F401
    except ImportError:
        return False
    return True


def _import_pybamm():
    try:
        import pybamm
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "the PyBaMM reference needs pybamm: pip install 'agecharge-edu[test]'"
        ) from exc
    return pybamm


def _check_cell(cell: Cell) -> None:
    ref = chen2020(cell.side_reaction)
    names = ("negative", "separator", "positive", "electrolyte", "electrode_area_m2")
    if not all(getattr(cell, n) == getattr(ref, n) for n in names):
        raise ValueError(
            "cell: the PyBaMM reference maps only the Chen2020 cell (any side reaction)"
        )


#: The particle discretisations the reference offers (``particles=``).
PARTICLE_METHODS = ("finite-volume", "polynomial")


def _arrhenius_functions(pybamm, pv):
    """The transport properties Arrhenius-scaled as ``cell_at_temperature`` scales ours.

    PyBaMM's ``Chen2020`` leaves the particle and electrolyte transport constant in
    ``T`` (its exchange currents already carry our activation energies).
    """
    from agecharge_edu.plant.ageing import ACTIVATION_J_MOL
    from agecharge_edu.plant.thermal import REFERENCE_K

    def arrhenius(energy, T):
        return pybamm.exp(energy / pybamm.constants.R * (1.0 / REFERENCE_K - 1.0 / T))

    e = ACTIVATION_J_MOL
    d_n, d_p = (
        pv["Negative particle diffusivity [m2.s-1]"],
        pv["Positive particle diffusivity [m2.s-1]"],
    )
    d_e, k_e = pv["Electrolyte diffusivity [m2.s-1]"], pv["Electrolyte conductivity [S.m-1]"]
    return {
        "Negative particle diffusivity [m2.s-1]": lambda sto, T: (
            d_n * arrhenius(e["negative_diffusivity"], T)
        ),
        "Positive particle diffusivity [m2.s-1]": lambda sto, T: (
            d_p * arrhenius(e["positive_diffusivity"], T)
        ),
        "Electrolyte diffusivity [m2.s-1]": lambda c, T: (
            d_e(c, T) * arrhenius(e["electrolyte_diffusivity"], T)
        ),
        "Electrolyte conductivity [S.m-1]": lambda c, T: (
            k_e(c, T) * arrhenius(e["electrolyte_conductivity"], T)
        ),
        "SEI growth activation energy [J.mol-1]": e["sei_rate"],
    }


def _thermal_parameters(thermal) -> dict:
    """PyBaMM's names for a :class:`~agecharge_edu.plant.thermal.LumpedThermal`'s values."""
    return {
        "Ambient temperature [K]": thermal.ambient_K,
        "Initial temperature [K]": thermal.start_K,
        "Total heat transfer coefficient [W.m-2.K-1]": thermal.h_W_m2K,
        "Cell cooling surface area [m2]": thermal.cooling_area_m2,
        "Cell volume [m3]": thermal.cell_volume_m3,
    }


def build_pybamm_simulation(
    cell: Cell | None = None,
    mesh: Mesh = PYBAMM_MESH,
    soc0: float = 0.2,
    particles: str = "finite-volume",
    thermal=None,
):
    """Build (do not run) a ``pybamm.Simulation`` of the reference DFN, the current an
    input; :func:`run_pybamm` runs a profile on it.

    Parameters
    ----------
    cell : Cell, optional
        Must be :func:`agecharge_edu.plant.cells.chen2020` (its side reaction may vary).
    mesh : Mesh, optional
        Points per region and per particle.
    particles : {"finite-volume", "polynomial"}
        The particles' discretisation: the plant's uniform finite volumes, or PyBaMM's
        symmetric polynomial Galerkin method (PyBaMM >= 26.12).
    soc0 : float, optional
        Initial SOC (the voltage cut-offs are widened to 2.0-5.0 V).
    thermal : LumpedThermal, optional
        PyBaMM's ``{"thermal": "lumped"}`` DFN with these values (and its heat of
        mixing as ``thermal.heat_of_mixing``); its transport properties Arrhenius-scaled
        as :func:`~agecharge_edu.plant.ageing.cell_at_temperature` scales the plant's.
        Default isothermal.

    Returns
    -------
    pybamm.Simulation
        With ``"Current function [A]"`` an input parameter (PyBaMM sign: + discharge).
    """
    if particles not in PARTICLE_METHODS:
        raise ValueError(f"particles must be one of {PARTICLE_METHODS}, got {particles!r}")
    pybamm = _import_pybamm()
    if particles == "polynomial" and not hasattr(pybamm, "SymmetricPolynomialGalerkin"):
        raise ImportError(
            f"particles='polynomial' needs PyBaMM >= 26.12 (installed: {pybamm.__version__})"
        )
    cell = cell if cell is not None else chen2020()
    _check_cell(cell)
    side = cell.side_reaction
    pv = pybamm.ParameterValues("Chen2020")
    thickness = pv["Initial SEI thickness [m]"]
    pv.update(
        {
            "SEI growth transfer coefficient": 2.0 * side.alpha_c2,
            "SEI reaction exchange current density [A.m-2]": side.i02_A_m2,
            "SEI open-circuit potential [V]": side.U2_V,
            "SEI resistivity [Ohm.m]": side.R_f_Ohm_m2 / thickness,
        }
    )
    pv.set_initial_state(float(soc0))
    pv.update({"Upper voltage cut-off [V]": 5.0, "Lower voltage cut-off [V]": 2.0})
    pv.update({_CURRENT: "[input]"})
    options = dict(_SEI_OPTIONS)
    if thermal is not None:
        if any(thermal.entropic_V_K):
            raise ValueError("thermal: the PyBaMM reference maps only entropic_V_K = (0, 0)")
        pv.update(_arrhenius_functions(pybamm, pv))
        pv.update(_thermal_parameters(thermal))
        options.update(thermal="lumped", **{"heat of mixing": str(thermal.heat_of_mixing).lower()})
    model = pybamm.lithium_ion.DFN(options)
    var_pts = {
        "x_n": mesh.negative,
        "x_s": mesh.separator,
        "x_p": mesh.positive,
        "r_n": mesh.particle_negative,
        "r_p": mesh.particle_positive,
    }
    submesh_types = dict(model.default_submesh_types)
    spatial_methods = dict(model.default_spatial_methods)
    if particles == "finite-volume":  # as the plant's shells
        submesh, method = pybamm.Uniform1DSubMesh, pybamm.FiniteVolume
    else:
        submesh = pybamm.SymmetricPolynomialGalerkin1DSubMesh
        method = pybamm.SymmetricPolynomialGalerkin
    for domain in ("negative particle", "positive particle"):
        submesh_types[domain], spatial_methods[domain] = submesh, method()
    return pybamm.Simulation(
        model,
        parameter_values=pv,
        var_pts=var_pts,
        submesh_types=submesh_types,
        spatial_methods=spatial_methods,
        solver=pybamm.IDAKLUSolver(),
    )


def run_pybamm(
    current,
    dt: float = 1.0,
    soc0: float = 0.2,
    cell: Cell | None = None,
    mesh: Mesh = PYBAMM_MESH,
    particles: str = "finite-volume",
    thermal=None,
) -> PlantTrajectory:
    """Run a zero-order-hold current profile on PyBaMM's DFN, like
    :meth:`agecharge_edu.plant.dfn.DFN.simulate` (constant segments, sampled every ``dt``).

    Parameters
    ----------
    current : array_like
        One current per step [A], positive = charging.
    dt, soc0 : float
        Step [s]; initial SOC.
    cell : Cell, optional
        Chen2020 (any side reaction).
    mesh : Mesh
    particles : {"finite-volume", "polynomial"}
        The particles' discretisation (:func:`build_pybamm_simulation`).
    thermal : LumpedThermal, optional
        PyBaMM's lumped thermal DFN (:func:`build_pybamm_simulation`); default isothermal.

    Returns
    -------
    PlantTrajectory
        ``final_state`` is None; ``temperature_K`` PyBaMM's volume-averaged cell
        temperature (the cell's own, isothermal).
    """
    current = np.asarray(current, dtype=float)
    cell = cell if cell is not None else chen2020()
    sim = build_pybamm_simulation(cell, mesh, soc0, particles, thermal)
    breaks = np.flatnonzero(np.diff(current)) + 1
    starts = np.r_[0, breaks]
    stops = np.r_[breaks, current.size]
    for a, b in zip(starts, stops, strict=True):
        n = int(b - a)
        sim.step(
            dt=n * dt,
            t_interp=np.linspace(0.0, n * dt, n + 1),
            inputs={_CURRENT: -float(current[a])},
        )
    sol = sim.solution
    # each segment after the first repeats its start point: keep the first copy
    keep = np.r_[0, np.flatnonzero(np.diff(sol["Time [s]"].entries) > 1e-6 * dt) + 1]

    def var(name):
        return np.asarray(sol[name].entries)[..., keep]

    w = cell.window
    sn = var("Negative particle surface stoichiometry")
    sp = var("Positive particle surface stoichiometry")
    ce = var("Electrolyte concentration [mol.m-3]")
    dphi = var("Negative electrode surface potential difference [V]")
    j_tot = var("Negative electrode interfacial current density [A.m-2]") + var(
        "Negative electrode SEI interfacial current density [A.m-2]"
    )
    eta2 = dphi - cell.side_reaction.U2_V - cell.side_reaction.R_f_Ohm_m2 * j_tot
    eta2_b = 1.5 * eta2[-1] - 0.5 * eta2[-2]
    if thermal is None:
        temperature = np.full(eta2_b.shape, float(cell.temperature_K))  # isothermal, as the DFN
        i02 = np.full(eta2_b.shape, cell.side_reaction.i02_A_m2)
    else:
        from agecharge_edu.plant.ageing import ACTIVATION_J_MOL

        temperature = var("Volume-averaged cell temperature [K]")
        i02 = cell.side_reaction.i02_A_m2 * np.exp(
            ACTIVATION_J_MOL["sei_rate"] / R * (1.0 / cell.temperature_K - 1.0 / temperature)
        )
    beta2 = 2.0 * cell.side_reaction.alpha_c2 * F / (R * temperature)
    x_avg = var("Average negative particle stoichiometry")
    q = var("Loss of capacity to negative SEI [A.h]")
    cur = -var("Current [A]")
    cur[0] = 0.0
    return PlantTrajectory(
        time=var("Time [s]"),
        current=cur,
        voltage=var("Voltage [V]"),
        soc=(x_avg - w.x0) / (w.x100 - w.x0),
        eta2=eta2_b,
        sn_surf=1.5 * sn[mesh.negative - 1] - 0.5 * sn[mesh.negative - 2],
        sp_surf=1.5 * sp[0] - 0.5 * sp[1],
        ce0=ce[0] / cell.electrolyte.c0_mol_m3,
        ceL=ce[-1] / cell.electrolyte.c0_mol_m3,
        j2=-i02 / F * np.exp(-beta2 * eta2_b),
        q_loss=q - q[0],
        temperature_K=temperature,
        final_state=None,
    )


#: PyBaMM's lumped model's heat, by source [W], as ``HeatSources`` groups the plant's:
#: ``{PyBaMM variable: the HeatSources fields it sums}``.
PYBAMM_HEAT_SOURCES = {
    "Ohmic heating [W]": ("ohmic_solid", "ohmic_electrolyte"),
    "Irreversible electrochemical heating [W]": ("reaction",),
    "Reversible heating [W]": ("reversible",),
    "Heat of mixing [W]": ("mixing",),
}


@dataclass(frozen=True)
class ThermalAgreement:
    """How a thermal plant's trajectory agrees with PyBaMM's lumped DFN on one profile.

    Attributes
    ----------
    voltage_rmse_V : float
        Terminal-voltage RMSE from sample 1 on (the states after each step).
    temperature_rmse_K : float
        Cell-temperature RMSE from sample 1 on.
    peak_K, peak_reference_K : float
        The largest temperature of the plant and of PyBaMM.
    q_loss_error : float
        ``Q_l`` at the end relative to PyBaMM's, minus one.
    """

    voltage_rmse_V: float
    temperature_rmse_K: float
    peak_K: float
    peak_reference_K: float
    q_loss_error: float

    @property
    def peak_difference_K(self) -> float:
        """The plant's peak temperature minus PyBaMM's [K]."""
        return self.peak_K - self.peak_reference_K


def thermal_agreement(ours: PlantTrajectory, reference: PlantTrajectory) -> ThermalAgreement:
    """Compare a thermal plant's trajectory with :func:`run_pybamm`'s on the same profile.

    The RMSEs skip sample 0: the plant's row 0 is the rest state before the first step,
    PyBaMM's ``t = 0`` point the consistent initial state with the first current already
    on (its voltage the rest voltage plus the IR jump, some 0.2 V at 1.5C). Sample 0 is
    a convention, not an error of either model; from sample 1 on both report the state
    at the end of each 1-s step. The peaks take every sample; both start at the same
    temperature.

    Parameters
    ----------
    ours : PlantTrajectory
        ``DFN(thermal=...).simulate(current, soc0=...)``.
    reference : PlantTrajectory
        ``run_pybamm(current, soc0=..., thermal=...)``, the same current, SOC and thermal
        settings.

    Returns
    -------
    ThermalAgreement

    Raises
    ------
    ValueError
        The two trajectories are not sampled at the same times.
    """
    if ours.time.shape != reference.time.shape or not np.allclose(ours.time, reference.time):
        raise ValueError("ours and reference must be sampled at the same times (one profile)")
    return ThermalAgreement(
        voltage_rmse_V=rmse(ours.voltage[1:], reference.voltage[1:]),
        temperature_rmse_K=rmse(ours.temperature_K[1:], reference.temperature_K[1:]),
        peak_K=float(np.max(ours.temperature_K)),
        peak_reference_K=float(np.max(reference.temperature_K)),
        q_loss_error=float(ours.q_loss[-1] / reference.q_loss[-1] - 1.0),
    )
