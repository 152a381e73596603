"""agecharge-edu: ageing-aware fast charging of Li-ion batteries, for teaching.

Reproduces *Closed-loop Optimal Ageing-Aware Charging of Li-ion Batteries Using a
Surrogate Model* stage by stage: cell parameters (:mod:`~agecharge_edu.plant.cells`),
the DFN plant (:mod:`~agecharge_edu.plant.dfn`), standard protocols
(:mod:`~agecharge_edu.charging.protocols`), and plots (:mod:`~agecharge_edu.plotting`).
"""

from agecharge_edu._version import __version__
from agecharge_edu.charging.protocols import CCCV, MSCC, cccv_for_time, mscc_for_time
from agecharge_edu.plant.cells import Cell, chen2020
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.mesh import DEFAULT_MESH, PYBAMM_MESH, Mesh
from agecharge_edu.plant.trajectory import PlantError, PlantState, PlantTrajectory

__all__ = [
    "__version__",
    "CCCV",
    "DEFAULT_MESH",
    "DFN",
    "MSCC",
    "PYBAMM_MESH",
    "Cell",
    "Mesh",
    "PlantError",
    "PlantState",
    "PlantTrajectory",
    "cccv_for_time",
    "chen2020",
    "mscc_for_time",
]
