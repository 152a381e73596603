"""State estimation: the generic filter and the observer designs built on a surrogate.

* :mod:`~agecharge_edu.estimation.kalman`: :class:`KalmanFilter`, the paper's
  eqs. (17)-(23) (forgetting factor, cross-correlated noise), for any model;
* :mod:`~agecharge_edu.estimation.designs`: the observers on a surrogate (the paper's
  filter, :class:`SurrogateEKF` and its designs, registered in ``OBSERVER_DESIGNS``),
  and :func:`estimate` on a plant trajectory;
* :mod:`~agecharge_edu.estimation.drift`: what drifts (a current-sensor bias, the
  capacity, the lithium lost), learned from rests: :class:`DriftFilter`,
  :func:`learn_ageing`.
"""

from agecharge_edu.lazy import exports

#: The names re-exported here and the modules that define them, imported on first use.
_EXPORTS = {
    "DriftEstimate": "agecharge_edu.estimation.drift",
    "DriftFilter": "agecharge_edu.estimation.drift",
    "KalmanFilter": "agecharge_edu.estimation.kalman",
    "OBSERVER_DESIGNS": "agecharge_edu.estimation.designs",
    "SurrogateEKF": "agecharge_edu.estimation.designs",
    "estimate": "agecharge_edu.estimation.designs",
    "learn_ageing": "agecharge_edu.estimation.drift",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = exports(__name__, _EXPORTS)
