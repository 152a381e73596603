"""The surrogate: a static SOC map ``h(s)`` and linear dynamics identified from DFN data.

Modules: ``arx`` (MIMO ARX least squares), ``scheduled`` (the SOC-scheduled model),
``model`` (:class:`Surrogate`, :class:`LossModel`), ``identification`` (:func:`identify`),
``validation`` (:func:`validate`, Fig. 3), ``thermal`` (temperature blends),
``heat_model`` (the surrogate's own temperature, :func:`identify_heat_model`), ``adapt``
(learned capacity, aged rest map) and ``analysis`` (pole and channel tables).
"""

from agecharge_edu.lazy import exports

#: The names re-exported here and the modules that define them, imported on first use.
_EXPORTS = {
    "HeatModel": "agecharge_edu.surrogate.heat_model",
    "LossModel": "agecharge_edu.surrogate.model",
    "Surrogate": "agecharge_edu.surrogate.model",
    "ThermalSurrogate": "agecharge_edu.surrogate.thermal",
    "identify": "agecharge_edu.surrogate.identification",
    "identify_heat_model": "agecharge_edu.surrogate.heat_model",
    "thermal_surrogate": "agecharge_edu.surrogate.thermal",
    "validate": "agecharge_edu.surrogate.validation",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = exports(__name__, _EXPORTS)
