"""The surrogate: a static SOC map ``h(s)`` and linear dynamics identified from DFN data.

* :mod:`~agecharge_edu.surrogate.arx`: MIMO ARX least squares and its exact
  ``control.StateSpace`` realisation (the paper's surrogate, Section 3);
* :mod:`~agecharge_edu.surrogate.scheduled`: the SOC-scheduled (LPV) model's
  structure, excitation and output-error fit;
* :mod:`~agecharge_edu.surrogate.model`: :class:`Surrogate` (either kind) and
  :class:`LossModel` (eq. 13);
* :mod:`~agecharge_edu.surrogate.identification`: :func:`identify` (cached on disk);
* :mod:`~agecharge_edu.surrogate.validation`: :func:`validate` (Fig. 3) and the
  constraint back-off drawn from it;
* :mod:`~agecharge_edu.surrogate.analysis`: pole and channel tables.
"""

from agecharge_edu.surrogate.identification import identify
from agecharge_edu.surrogate.model import LossModel, Surrogate
from agecharge_edu.surrogate.validation import validate

__all__ = ["LossModel", "Surrogate", "identify", "validate"]
