"""Surrogate validation against the DFN (Fig. 3) and the order-selection study."""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass

import numpy as np
import pandas as pd

from agecharge_edu._version import __version__
from agecharge_edu.config import deterministic
from agecharge_edu.metrics import rmse
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.trajectory import OUTPUT_NAMES, PlantTrajectory
from agecharge_edu.storage import atomic_write, cache_dir, read_cached, record_version
from agecharge_edu.surrogate.identification import (
    IdentificationData,
    cell_functions,
    collect_data,
    identify,
)
from agecharge_edu.surrogate.model import ARXOrders, Surrogate, validation_profile

__all__ = [
    "Validation",
    "backoff_from",
    "cached_error_range",
    "order_study",
    "stored_error_range",
    "validate",
    "validation_error",
]

_CHANNELS = (*OUTPUT_NAMES, "j2")


@dataclass(frozen=True, eq=False)
class Validation:
    """The surrogate against the DFN on one current profile.

    Attributes
    ----------
    table : pandas.DataFrame
        Per channel (the six outputs and ``j2``): RMSE and NRMSE of the surrogate and
        of ``h(s)`` alone.
    dfn, surrogate, corrected : PlantTrajectory
        The DFN's, and the surrogate's with the paper's and the corrected loss.
    h_only : ndarray, (N+1) x 6
        ``h(s)`` along the Coulomb-counted SOC.
    q_loss_dfn_Ah, q_loss_calibrated_Ah, q_loss_paper_Ah, q_loss_corrected_Ah : float
        Capacity loss of the DFN and as predicted with each loss model.
    """

    table: pd.DataFrame
    dfn: PlantTrajectory
    surrogate: PlantTrajectory
    corrected: PlantTrajectory
    h_only: np.ndarray
    q_loss_dfn_Ah: float
    q_loss_calibrated_Ah: float
    q_loss_paper_Ah: float
    q_loss_corrected_Ah: float

    def error_range(self) -> dict:
        """The surrogate's worst errors on this profile, both ways, per output.

        Returns
        -------
        dict
            ``{name: (over, under)}``: ``max(y_DFN - y_sur)`` and ``max(y_sur - y_DFN)``.
        """
        out = {}
        for name in OUTPUT_NAMES:
            err = getattr(self.dfn, name)[1:] - getattr(self.surrogate, name)[1:]
            out[name] = (float(np.max(err)), float(np.max(-err)))
        return out

    def backoff(self, bounds: dict, exclude=()) -> dict:
        """The constraint back-off for ``bounds`` on this profile (:func:`backoff_from`).

        Parameters
        ----------
        bounds : dict
            ``{name: (lower or None, upper or None)}``.
        exclude : sequence of str
            Outputs to leave without a back-off.

        Returns
        -------
        dict
            ``{name: margin}``.
        """
        return backoff_from(self.error_range(), bounds, exclude)

    @property
    def q_loss_error(self) -> float:
        """Relative error of the loss predicted with the paper's constants (eq. 13)."""
        return self.q_loss_paper_Ah / self.q_loss_dfn_Ah - 1.0

    @property
    def q_loss_error_calibrated(self) -> float:
        """Relative error of the loss predicted with the calibrated constants."""
        return self.q_loss_calibrated_Ah / self.q_loss_dfn_Ah - 1.0

    @property
    def q_loss_error_corrected(self) -> float:
        """Relative error of the loss predicted with the corrected loss model."""
        return self.q_loss_corrected_Ah / self.q_loss_dfn_Ah - 1.0


@deterministic
def validate(
    surrogate: Surrogate,
    plant: DFN,
    current=None,
    soc0: float = 0.2,
    dfn: PlantTrajectory | None = None,
) -> Validation:
    """Compare ``surrogate`` with ``plant`` on ``current`` (default: the 100-min profile).

    Parameters
    ----------
    surrogate, plant : Surrogate, DFN
    current : array_like, optional
        Default :func:`agecharge_edu.surrogate.model.validation_profile`.
    soc0 : float
    dfn : PlantTrajectory, optional
        The plant's trajectory for ``current``, if already computed.

    Returns
    -------
    Validation
    """
    current = validation_profile(plant, surrogate.dt) if current is None else np.asarray(current)
    dfn = plant.simulate(current, dt=surrogate.dt, soc0=soc0) if dfn is None else dfn
    sur = surrogate.simulate(current, soc0)
    h_only = surrogate.h(sur.soc)
    j2_h = -surrogate.j2_scale * np.exp(surrogate.alpha2 * h_only[:, 1])
    rows = []
    for k, name in enumerate(_CHANNELS):
        truth = getattr(dfn, name)
        guess = getattr(sur, name)
        static = j2_h if name == "j2" else h_only[:, k]
        span = float(np.ptp(truth)) or 1.0
        rows.append(
            dict(
                output=name,
                rmse=rmse(guess, truth),
                nrmse=rmse(guess, truth) / span,
                rmse_h_only=rmse(static, truth),
                nrmse_h_only=rmse(static, truth) / span,
            )
        )
    corrected = surrogate.simulate(current, soc0, "corrected")
    return Validation(
        table=pd.DataFrame(rows).set_index("output"),
        dfn=dfn,
        surrogate=sur,
        corrected=corrected,
        h_only=h_only,
        q_loss_dfn_Ah=float(dfn.q_loss[-1]),
        q_loss_calibrated_Ah=float(surrogate.simulate(current, soc0, "calibrated").q_loss[-1]),
        q_loss_paper_Ah=float(sur.q_loss[-1]),
        q_loss_corrected_Ah=float(corrected.q_loss[-1]),
    )


def order_study(
    plant: DFN,
    candidates: dict,
    data: IdentificationData | None = None,
    current=None,
    soc0: float = 0.2,
) -> pd.DataFrame:
    """Validation error and state count for several ARX order choices.

    Parameters
    ----------
    plant : DFN
    candidates : dict of str -> ARXOrders
    data : IdentificationData, optional
        Shared identification data.
    current : array_like, optional
        Validation profile (default the 100-min profile).
    soc0 : float

    Returns
    -------
    pandas.DataFrame
        One row per candidate: states, parameters, stability, NRMSE, ``Q_l`` errors.
    """
    data = collect_data(plant) if data is None else data
    current = validation_profile(plant) if current is None else np.asarray(current)
    dfn = plant.simulate(current, soc0=soc0)
    rows = []
    for name, orders in candidates.items():
        if not isinstance(orders, ARXOrders):
            raise ValueError(f"candidates[{name!r}] must be an ARXOrders")
        sur = identify(plant, orders, data=data, kind="paper")
        val = validate(sur, plant, current, soc0, dfn=dfn)
        row = dict(
            orders=name,
            states=sur.lti.nstates,
            parameters=sur.arx.n_parameters,
            stable=not sur.arx.unstable,
        )
        row.update({f"nrmse_{k}": v for k, v in val.table["nrmse"].items()})
        row["q_loss_error"] = val.q_loss_error
        row["q_loss_error_calibrated"] = val.q_loss_error_calibrated
        rows.append(row)
    return pd.DataFrame(rows).set_index("orders")


def backoff_from(error_range: dict, bounds: dict, exclude=()) -> dict:
    """The constraint back-off for ``bounds`` from a surrogate's validation errors.

    ``over`` (floored at 0) for an upper bound, ``under`` for a lower one.

    Parameters
    ----------
    error_range : dict
        ``{name: (over, under)}`` (:meth:`Validation.error_range`).
    bounds : dict
        ``{name: (lower or None, upper or None)}``, as ``ChargingProblem``'s.
    exclude : sequence of str
        Outputs to leave without a back-off.

    Returns
    -------
    dict
        ``{name: margin}`` for every bounded output not excluded.
    """
    out = {}
    for name, (lo, hi) in bounds.items():
        if name in exclude:
            continue
        over, under = error_range[name]
        margin = 0.0
        if hi is not None:
            margin = max(margin, over)
        if lo is not None:
            margin = max(margin, under)
        out[name] = margin
    return out


def validation_error(surrogate: Surrogate) -> dict:
    """The validation error range a planner on ``surrogate`` backs off by.

    Its own ``error_range`` where it carries one, else :func:`cached_error_range`.

    Parameters
    ----------
    surrogate : Surrogate

    Returns
    -------
    dict
        ``{name: (over, under)}`` for the six outputs.
    """
    if surrogate.error_range is not None:
        return surrogate.error_range
    return cached_error_range(surrogate)


def cached_error_range(surrogate: Surrogate, plant: DFN | None = None) -> dict:
    """:meth:`Validation.error_range` of ``surrogate`` against ``plant`` on the default
    validation profile (Fig. 3), cached on disk (``<cache>/validation``).

    Parameters
    ----------
    surrogate : Surrogate
    plant : DFN, optional
        The plant to validate against; default ``DFN()``.

    Returns
    -------
    dict
        ``{name: (over, under)}`` for the six outputs.
    """
    if plant is not None and not isinstance(plant, DFN):
        raise ValueError(f"plant must be a DFN or None, got {type(plant).__name__}")
    return stored_error_range(
        _range_key(surrogate, plant),
        OUTPUT_NAMES,
        lambda: validate(surrogate, DFN() if plant is None else plant).error_range(),
    )


def stored_error_range(key: str, names, compute) -> dict:
    """An error range cached in ``<cache>/validation/errors-<key>.json``: read, or computed
    and written (atomically) when missing or not a range of ``names``.

    Parameters
    ----------
    key : str
        The cache key (what the range depends on, hashed).
    names : sequence of str
        The outputs the range must name.
    compute : callable
        ``compute()`` -> ``{name: (over, under)}``.

    Returns
    -------
    dict
    """
    names = tuple(names)

    def problem(found: dict):
        """Why a stored range is not one (``names``, a finite pair each), or None."""
        if set(found) != set(names):
            return f"it names {sorted(found)}, not the outputs {list(names)}"
        if not all(
            len(p) == 2 and all(isinstance(v, (int, float)) and np.isfinite(v) for v in p)
            for p in found.values()
        ):
            return "its entries are not finite (over, under) pairs"
        return None

    path = os.path.join(cache_dir("validation"), f"errors-{key}.json")
    found = read_cached(path, _load_range, check=problem)
    if found is None:
        found = compute()
        atomic_write(path, lambda tmp: _dump_json(found, tmp))
        record_version(path)
    return found


def _load_range(path) -> dict:
    with open(path, encoding="utf-8") as fh:
        return {name: tuple(pair) for name, pair in json.load(fh).items()}


def _dump_json(data, path) -> None:
    with open(path, "w") as fh:
        json.dump(data, fh)


def _range_key(surrogate: Surrogate, plant: DFN | None = None) -> str:
    """The key of a surrogate's validation error range (its content, version, plant)."""
    text = surrogate.fingerprint + __version__
    if plant is not None:
        text += repr((plant.cell, cell_functions(plant.cell), plant.mesh))
        if plant.kernel != "numba":  # the kernels agree to rounding, not bit for bit
            text += plant.kernel
    return hashlib.sha256(text.encode()).hexdigest()[:20]
