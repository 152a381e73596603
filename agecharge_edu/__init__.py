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
top-level utilities (``config``, ``storage``, ``constants``, ``metrics``).

The names a first session needs (``__all__``) are re-exported here, each imported on
first use (importing the package loads no solver):

>>> from agecharge_edu import DFN, ChargingProblem, charge, identify
>>> problem = ChargingProblem(67 * 60.0)  # doctest: +SKIP
>>> result = charge("closed-loop", DFN(), problem, surrogate=identify())  # doctest: +SKIP
"""

from agecharge_edu._version import __version__
from agecharge_edu.lazy import exports

#: The names re-exported here and the modules that define them, imported on first use.
_EXPORTS = {
    "CCCV": "agecharge_edu.charging.protocols",
    "ChargeResult": "agecharge_edu.charging.result",
    "ChargingProblem": "agecharge_edu.charging.problem",
    "Cell": "agecharge_edu.plant.cells",
    "DEFAULT_MESH": "agecharge_edu.plant.mesh",
    "DFN": "agecharge_edu.plant.dfn",
    "MSCC": "agecharge_edu.charging.protocols",
    "Mesh": "agecharge_edu.plant.mesh",
    "PYBAMM_MESH": "agecharge_edu.plant.mesh",
    "PlantError": "agecharge_edu.plant.trajectory",
    "PlantState": "agecharge_edu.plant.trajectory",
    "PlantTrajectory": "agecharge_edu.plant.trajectory",
    "STRATEGIES": "agecharge_edu.charging.strategies",
    "Surrogate": "agecharge_edu.surrogate.model",
    "cccv_for_time": "agecharge_edu.charging.protocols",
    "charge": "agecharge_edu.charging.strategies",
    "chen2020": "agecharge_edu.plant.cells",
    "estimate": "agecharge_edu.estimation.runs",
    "identify": "agecharge_edu.surrogate.identification",
    "mscc_for_time": "agecharge_edu.charging.protocols",
    "validate": "agecharge_edu.surrogate.validation",
}
__all__ = ["__version__", *sorted(_EXPORTS)]
__getattr__, __dir__ = exports(__name__, _EXPORTS)
