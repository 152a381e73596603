"""The plant: the "real" battery, a reduced DFN model with a capacity-loss side reaction.

Cells (:mod:`~agecharge_edu.plant.cells`, :mod:`~agecharge_edu.plant.ageing`), meshes,
the equations (:mod:`~agecharge_edu.plant.dfn`; :mod:`~agecharge_edu.plant.fused` is the
same residual fused for speed, :mod:`~agecharge_edu.plant.kernel` compiled with numba:
change them together), the time stepping, the step's
derivatives and what the plant hands out (:mod:`~agecharge_edu.plant.trajectory`).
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
