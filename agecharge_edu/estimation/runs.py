"""Runs of the surrogate's observers on a plant trajectory (lecture 04, Figs. 5-6)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from agecharge_edu.estimation.designs import (
    DEFAULT_OBSERVER,
    DESIGNS,
    ObserverSettings,
    SurrogateEKF,
)
from agecharge_edu.metrics import EstimateErrors
from agecharge_edu.plant.trajectory import PlantTrajectory
from agecharge_edu.surrogate.model import Surrogate

__all__ = ["EstimationResult", "estimate", "estimation_table", "open_loop"]


@dataclass(frozen=True, eq=False)
class EstimationResult(EstimateErrors):
    """The DFN's SOC and voltage beside an observer's estimates.

    Arrays are aligned with the plant trajectory (length N+1): ``soc_est[k]`` is the
    estimate of the SOC at ``time[k]`` given the voltages up to ``time[k]``, and
    ``voltage_est[k]`` the model's voltage there after the last measurement update.
    ``soc_rmse`` and ``voltage_rmse`` are those of
    :class:`agecharge_edu.metrics.EstimateErrors`.

    Attributes
    ----------
    label : str
    gamma : float or None
        None for the open-loop surrogate.
    time, current, soc_true, soc_est, soc_std, voltage_true, voltage_est : ndarray
    """

    label: str
    gamma: float | None
    time: np.ndarray
    current: np.ndarray
    soc_true: np.ndarray
    soc_est: np.ndarray
    soc_std: np.ndarray
    voltage_true: np.ndarray
    voltage_est: np.ndarray

    @property
    def final_soc_error(self) -> float:
        """Estimated minus true SOC at the end."""
        return float(self.soc_est[-1] - self.soc_true[-1])


def estimate(
    surrogate: Surrogate,
    trajectory: PlantTrajectory,
    design: str = DEFAULT_OBSERVER,
    soc0_guess: float | None = None,
    **settings,
) -> EstimationResult:
    """Run the surrogate's EKF on a plant trajectory's current and voltage.

    Parameters
    ----------
    surrogate : Surrogate
    trajectory : PlantTrajectory
        The measured current and voltage (the DFN's other fields are only used to
        score the estimate). It starts from rest.
    design : str
        A name in :data:`~agecharge_edu.estimation.designs.DESIGNS` (``"paper"``: the
        paper's filter of Figs. 5-6).
    soc0_guess : float, optional
        The filter's initial SOC; default the true one.
    **settings
        Fields of :class:`~agecharge_edu.estimation.designs.ObserverSettings` other than
        ``soc0``, e.g. ``gamma`` (the forgetting factor) and ``soc_std``.

    Returns
    -------
    EstimationResult
    """
    soc0 = float(trajectory.soc[0]) if soc0_guess is None else float(soc0_guess)
    ekf = SurrogateEKF(surrogate, design, ObserverSettings.of(settings, soc0=soc0))
    ekf.start(float(trajectory.voltage[0]))  # the trajectory starts from rest
    n = len(trajectory.time) - 1
    soc = np.empty(n + 1)
    std = np.empty(n + 1)
    volt = np.empty(n + 1)
    soc[0], std[0] = ekf.soc, ekf.soc_std
    volt[0] = surrogate.h(ekf.soc)[0] + ekf.voltage_offset
    for k in range(n):
        current = trajectory.current[k + 1]
        ekf.update(current, trajectory.voltage[k + 1])
        volt[k + 1] = ekf.voltage(current)
        soc[k + 1], std[k + 1] = ekf.soc, ekf.soc_std
    gamma = ekf.settings.gamma
    return EstimationResult(
        label=f"{DESIGNS[design].label}, gamma = {gamma:g}",
        gamma=float(gamma),
        time=trajectory.time,
        current=trajectory.current,
        soc_true=trajectory.soc,
        soc_est=soc,
        soc_std=std,
        voltage_true=trajectory.voltage,
        voltage_est=volt,
    )


def open_loop(surrogate: Surrogate, trajectory: PlantTrajectory, soc0: float | None = None):
    """The surrogate run open loop on the trajectory's current: no correction at all."""
    soc0 = float(trajectory.soc[0]) if soc0 is None else float(soc0)
    pred = surrogate.simulate(trajectory.current[1:], soc0)
    return EstimationResult(
        label="open-loop surrogate",
        gamma=None,
        time=trajectory.time,
        current=trajectory.current,
        soc_true=trajectory.soc,
        soc_est=pred.soc,
        soc_std=np.zeros_like(pred.soc),
        voltage_true=trajectory.voltage,
        voltage_est=pred.voltage,
    )


def estimation_table(results) -> pd.DataFrame:
    """SOC and voltage RMSE (and final SOC error) per result."""
    return pd.DataFrame(
        [
            dict(
                estimator=r.label,
                soc_rmse=r.soc_rmse,
                final_soc_error=r.final_soc_error,
                voltage_rmse_mV=1e3 * r.voltage_rmse,
            )
            for r in results
        ]
    ).set_index("estimator")
