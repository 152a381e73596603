"""The plant: the "real" battery, a reduced DFN model with a capacity-loss side reaction.

The first stage of the data flow (cell, plant trajectory, surrogate, observer, plan,
charge result, Pareto table, figure):

* :mod:`~agecharge_edu.plant.cells`: frozen cell parameters; :func:`chen2020` is the
  LG M50 of Chen et al. (2020) with the side reaction of the paper's eqs. (5)-(7);
* :mod:`~agecharge_edu.plant.mesh`: the finite-volume meshes;
* :mod:`~agecharge_edu.plant.dfn`: the equations (:class:`DFNEquations`, the readable
  reference) and :class:`DFN` (step, simulate, linearize);
* :mod:`~agecharge_edu.plant.fused`: the same Newton residual fused for speed
  (:class:`~agecharge_edu.plant.fused.FusedResidual`); change it together with
  ``DFNEquations.residual``;
* :mod:`~agecharge_edu.plant.stepping`: implicit-Euler time stepping;
* :mod:`~agecharge_edu.plant.sensitivity`: derivatives of one step;
* :mod:`~agecharge_edu.plant.trajectory`: what the plant hands out
  (:class:`PlantState`, :class:`PlantOutputs`, :class:`PlantTrajectory`,
  :class:`PlantError`);
* :mod:`~agecharge_edu.plant.ageing`: aged cells and cells at other temperatures.
"""

from agecharge_edu.plant.ageing import aged_cell, cell_at_temperature
from agecharge_edu.plant.cells import Cell, chen2020
from agecharge_edu.plant.dfn import DFN, DFNEquations
from agecharge_edu.plant.mesh import DEFAULT_MESH, PYBAMM_MESH, Mesh
from agecharge_edu.plant.trajectory import PlantError, PlantOutputs, PlantState, PlantTrajectory

__all__ = [
    "DEFAULT_MESH",
    "DFN",
    "PYBAMM_MESH",
    "Cell",
    "DFNEquations",
    "Mesh",
    "PlantError",
    "PlantOutputs",
    "PlantState",
    "PlantTrajectory",
    "aged_cell",
    "cell_at_temperature",
    "chen2020",
]
