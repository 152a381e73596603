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

    Arrays are aligned with the plant trajectory: ``soc_est[k]`` is the SOC at
    ``time[k]`` given the voltages up to ``time[k]``.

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
        The measured current and voltage, from rest (its other fields score the estimate).
    design : str
        A name in :data:`~agecharge_edu.estimation.designs.DESIGNS`.
    soc0_guess : float, optional
        The filter's initial SOC; default the true one.
    **settings
        Fields of :class:`~agecharge_edu.estimation.designs.ObserverSettings` but ``soc0``.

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
    label = f"{DESIGNS[design].label}, gamma = {gamma:g}"
    return _result(label, float(gamma), trajectory, soc, std, volt)


def _result(label, gamma, trajectory, soc, std, volt) -> EstimationResult:
    t = trajectory
    return EstimationResult(label, gamma, t.time, t.current, t.soc, soc, std, t.voltage, volt)


def open_loop(surrogate: Surrogate, trajectory: PlantTrajectory, soc0: float | None = None):
    """The surrogate run open loop on the trajectory's current: no correction at all."""
    soc0 = float(trajectory.soc[0]) if soc0 is None else float(soc0)
    pred = surrogate.simulate(trajectory.current[1:], soc0)
    std = np.zeros_like(pred.soc)
    return _result("open-loop surrogate", None, trajectory, pred.soc, std, pred.voltage)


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
