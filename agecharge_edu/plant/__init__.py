"""The plant: the "real" battery, a reduced DFN model with a capacity-loss side reaction.

The first stage of the data flow (cell, plant trajectory, surrogate, observer, plan,
charge result, Pareto table, figure):

* :mod:`~agecharge_edu.plant.cells`: frozen cell parameters; :func:`chen2020` is the
  LG M50 of Chen et al. (2020) with the side reaction of the paper's eqs. (5)-(7);
* :mod:`~agecharge_edu.plant.mesh`: the finite-volume meshes;
* :mod:`~agecharge_edu.plant.dfn`: the equations (``DFNEquations``, the readable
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

from agecharge_edu.lazy import exports

#: The names re-exported here and the modules that define them, imported on first use.
_EXPORTS = {
    "Cell": "agecharge_edu.plant.cells",
    "DEFAULT_MESH": "agecharge_edu.plant.mesh",
    "DFN": "agecharge_edu.plant.dfn",
    "Mesh": "agecharge_edu.plant.mesh",
    "PYBAMM_MESH": "agecharge_edu.plant.mesh",
    "PlantError": "agecharge_edu.plant.trajectory",
    "PlantOutputs": "agecharge_edu.plant.trajectory",
    "PlantState": "agecharge_edu.plant.trajectory",
    "PlantTrajectory": "agecharge_edu.plant.trajectory",
    "aged_cell": "agecharge_edu.plant.ageing",
    "cell_at_temperature": "agecharge_edu.plant.ageing",
    "chen2020": "agecharge_edu.plant.cells",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = exports(__name__, _EXPORTS)
