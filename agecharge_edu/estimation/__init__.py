"""State estimation: the generic filter and the observer designs built on a surrogate.

:mod:`~agecharge_edu.estimation.kalman` holds :class:`KalmanFilter` (eqs. (17)-(23)),
:mod:`~agecharge_edu.estimation.filters` the surrogate's filters,
:mod:`~agecharge_edu.estimation.designs` the observer designs and :class:`SurrogateEKF`,
:mod:`~agecharge_edu.estimation.runs` :func:`estimate`, and
:mod:`~agecharge_edu.estimation.drift` what drifts, learned from rests.
"""

from agecharge_edu.lazy import exports

#: The names re-exported here and the modules that define them, imported on first use.
_EXPORTS = {
    "DriftEstimate": "agecharge_edu.estimation.drift",
    "DriftFilter": "agecharge_edu.estimation.drift",
    "KalmanFilter": "agecharge_edu.estimation.kalman",
    "DESIGNS": "agecharge_edu.estimation.designs",
    "SurrogateEKF": "agecharge_edu.estimation.designs",
    "estimate": "agecharge_edu.estimation.runs",
    "learn_ageing": "agecharge_edu.estimation.drift",
    "register_observer": "agecharge_edu.estimation.designs",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = exports(__name__, _EXPORTS)
