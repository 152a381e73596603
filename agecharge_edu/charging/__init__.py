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

from agecharge_edu.charging.mpc import ShrinkingHorizonMPC
from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.protocols import CCCV, MSCC, cccv_for_time, mscc_for_time
from agecharge_edu.charging.result import ChargeResult
from agecharge_edu.charging.strategies import STRATEGIES, charge

__all__ = [
    "CCCV",
    "MSCC",
    "STRATEGIES",
    "ChargeResult",
    "ChargingProblem",
    "ShrinkingHorizonMPC",
    "cccv_for_time",
    "charge",
    "mscc_for_time",
]
