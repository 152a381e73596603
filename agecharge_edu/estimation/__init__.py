"""State estimation: the generic filter and the observer designs built on a surrogate.

* :mod:`~agecharge_edu.estimation.kalman`: :class:`KalmanFilter`, the paper's
  eqs. (17)-(23) (forgetting factor, cross-correlated noise), for any model;
* :mod:`~agecharge_edu.estimation.designs`: the observers on a surrogate (the paper's
  filter, :class:`SurrogateEKF` and its designs, registered in ``OBSERVER_DESIGNS``),
  and :func:`estimate` on a plant trajectory.
"""

from agecharge_edu.estimation.designs import OBSERVER_DESIGNS, SurrogateEKF, estimate, paper_filter
from agecharge_edu.estimation.kalman import KalmanFilter

__all__ = ["OBSERVER_DESIGNS", "KalmanFilter", "SurrogateEKF", "estimate", "paper_filter"]
