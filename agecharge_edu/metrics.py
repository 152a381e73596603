"""Small shared measures: RMSE, estimate errors and the largest violation of output bounds."""

from __future__ import annotations

import numpy as np

__all__ = ["EstimateErrors", "bound_violations", "rmse"]


def rmse(estimate, truth) -> float:
    """Root-mean-square difference of two equally long series."""
    return float(np.sqrt(np.mean((np.asarray(estimate) - np.asarray(truth)) ** 2)))


def bound_violations(series, bounds: dict) -> dict:
    """The largest violation of each ``{name: (lower or None, upper or None)}`` bound.

    Parameters
    ----------
    series : mapping
        ``{name: values}`` of each bounded output.
    bounds : dict

    Returns
    -------
    dict
        ``{name: violation}``, 0 where the bound is met everywhere.
    """
    out = {}
    for name, (lo, hi) in bounds.items():
        y = np.asarray(series[name])
        v = 0.0
        if hi is not None:
            v = max(v, float(np.max(y - hi)))
        if lo is not None:
            v = max(v, float(np.max(lo - y)))
        out[name] = v
    return out


class EstimateErrors:
    """The errors of an SOC and a voltage estimate: a mixin reading ``soc_est``,
    ``soc_true``, ``voltage_est``, ``voltage_true`` and ``label``."""

    @property
    def soc_rmse(self) -> float:
        """RMSE of the SOC estimate (raises ValueError if there is none)."""
        return rmse(self._estimate("soc_est"), self.soc_true)

    @property
    def voltage_rmse(self) -> float:
        """RMSE of the voltage estimate [V] (raises ValueError if there is none)."""
        return rmse(self._estimate("voltage_est"), self.voltage_true)

    def _estimate(self, name: str) -> np.ndarray:
        value = getattr(self, name)
        if value is None:
            raise ValueError(f"{self.label} has no {name}")
        return value
