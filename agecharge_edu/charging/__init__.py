"""Charging: the problem, the protocols, the planners and one way to charge.

* :mod:`~agecharge_edu.charging.problem`: :class:`ChargingProblem` (eqs. 13-16);
* :mod:`~agecharge_edu.charging.result`: :class:`ChargeResult`, judged on the DFN;
* :mod:`~agecharge_edu.charging.protocols`: CC-CV and multi-stage CC;
* :mod:`~agecharge_edu.charging.prediction`: the surrogate lifted to the MPC's intervals;
* :mod:`~agecharge_edu.charging.mpc`: :class:`ShrinkingHorizonMPC`, the sequential
  convex program (cvxpy, Clarabel);
* :mod:`~agecharge_edu.charging.offline_dfn`: the paper's offline DFN and DFN*
  optimisations;
* :mod:`~agecharge_edu.charging.strategies`: :func:`charge` over the ``STRATEGIES``
  registry (protocols, surrogate plans and the closed loop, DFN optimisations).
"""

from agecharge_edu.lazy import exports

#: The names re-exported here and the modules that define them, imported on first use.
_EXPORTS = {
    "CCCV": "agecharge_edu.charging.protocols",
    "ChargeResult": "agecharge_edu.charging.result",
    "ChargingProblem": "agecharge_edu.charging.problem",
    "MSCC": "agecharge_edu.charging.protocols",
    "STRATEGIES": "agecharge_edu.charging.strategies",
    "ShrinkingHorizonMPC": "agecharge_edu.charging.mpc",
    "cccv_for_time": "agecharge_edu.charging.protocols",
    "charge": "agecharge_edu.charging.strategies",
    "mscc_for_time": "agecharge_edu.charging.protocols",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = exports(__name__, _EXPORTS)
