"""Small shared measures: RMSE and the largest violation of output bounds."""

from __future__ import annotations

import numpy as np

__all__ = ["bound_violations", "rmse"]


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
