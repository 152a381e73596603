"""agecharge-edu: ageing-aware fast charging of Li-ion batteries, for teaching.

Reproduces *Closed-loop Optimal Ageing-Aware Charging of Li-ion Batteries Using a
Surrogate Model* stage by stage, one subpackage per stage of the data flow:

* :mod:`agecharge_edu.plant`: the DFN plant with its capacity-loss side reaction;
* :mod:`agecharge_edu.surrogate`: the static map ``h(s)`` and the identified dynamics;
* :mod:`agecharge_edu.estimation`: the Kalman filter and the observer designs;
* :mod:`agecharge_edu.charging`: the problem, the protocols, the MPC and
  :func:`~agecharge_edu.charging.strategies.charge`;
* :mod:`agecharge_edu.references`: PyBaMM and CasADi + IPOPT cross-checks;
* :mod:`agecharge_edu.plotting`: every figure;
* :mod:`agecharge_edu.studies`: the Pareto sweep, ``reproduce``, robustness, lifetime;
* :mod:`agecharge_edu.course`: the course site, exercises, the explorer and its app.

A module imports only from its own layer, the layers listed before it, and the
top-level utilities (``config``, ``storage``, ``constants``, ``metrics``). The
names a first session needs are re-exported here: :class:`Cell`, :func:`chen2020`,
:class:`DFN`, the meshes, the plant's trajectory types, and the protocols.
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
