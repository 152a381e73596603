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
* :mod:`~agecharge_edu.surrogate.thermal`: :class:`ThermalSurrogate`, surrogates
  identified at a few temperatures and blended on the measured one;
* :mod:`~agecharge_edu.surrogate.adapt`: a surrogate adapted to what a filter learnt
  (a capacity, an aged cell's rest map);
* :mod:`~agecharge_edu.surrogate.analysis`: pole and channel tables.
"""

from agecharge_edu.lazy import exports

#: The names re-exported here and the modules that define them, imported on first use.
_EXPORTS = {
    "LossModel": "agecharge_edu.surrogate.model",
    "Surrogate": "agecharge_edu.surrogate.model",
    "ThermalSurrogate": "agecharge_edu.surrogate.thermal",
    "identify": "agecharge_edu.surrogate.identification",
    "thermal_surrogate": "agecharge_edu.surrogate.thermal",
    "validate": "agecharge_edu.surrogate.validation",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = exports(__name__, _EXPORTS)
