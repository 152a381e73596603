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
    ``time[k]`` given the voltages up to ``time[k]``. An observer is sampled every
    ``surrogate.dt``; a trajectory's last step may be shorter (a protocol stopped by an
    event between samples): at its end the SOC estimate is the last sample's advanced by
    the charge counted over that step's length (eq. (9)), the voltage estimate and the
    SOC's standard deviation are the last sample's (see :func:`estimate`).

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
        The measured current and voltage, from rest (its other fields score the estimate),
        sampled every ``surrogate.dt``. Its last step may be shorter (a protocol stopped
        between samples): the observer takes no sample there; the SOC estimate at its
        end is the last sample's plus the charge counted over its length (eq. (9)).
    design : str
        A name in :data:`~agecharge_edu.estimation.designs.DESIGNS`.
    soc0_guess : float, optional
        The filter's initial SOC; default the true one.
    **settings
        Fields of :class:`~agecharge_edu.estimation.designs.ObserverSettings` but ``soc0``.

    Returns
    -------
    EstimationResult

    Raises
    ------
    ValueError
        A step of the trajectory, other than a shorter last one, is not ``surrogate.dt``.
    """
    soc0 = float(trajectory.soc[0]) if soc0_guess is None else float(soc0_guess)
    n, last = _samples(trajectory, surrogate.dt)
    ekf = SurrogateEKF(surrogate, design, ObserverSettings.of(settings, soc0=soc0))
    ekf.start(float(trajectory.voltage[0]))  # the trajectory starts from rest
    soc = np.empty(len(trajectory.time))
    std = np.empty_like(soc)
    volt = np.empty_like(soc)
    soc[0], std[0] = ekf.soc, ekf.soc_std
    volt[0] = surrogate.h(ekf.soc)[0] + ekf.voltage_offset
    for k in range(n):
        current = trajectory.current[k + 1]
        ekf.update(current, trajectory.voltage[k + 1])
        volt[k + 1] = ekf.voltage(current)
        soc[k + 1], std[k + 1] = ekf.soc, ekf.soc_std
    _partial_step(surrogate, trajectory, last, soc, std, volt)
    gamma = ekf.settings.gamma
    label = f"{DESIGNS[design].label}, gamma = {gamma:g}"
    return _result(label, float(gamma), trajectory, soc, std, volt)


def _samples(trajectory: PlantTrajectory, dt: float) -> tuple:
    """The trajectory's whole steps of ``dt`` and the length of a shorter last one.

    Returns
    -------
    n, last : int, float
        ``n`` steps of ``dt`` from the start; ``last`` the length [s] of the step after
        them (0 when every step is whole).

    Raises
    ------
    ValueError
        A step other than the last is not ``dt`` long, or the last is longer.
    """
    steps = np.diff(np.asarray(trajectory.time, dtype=float))
    whole = np.abs(steps - dt) <= 1e-6 * dt
    if steps.size and not whole[-1] and 0.0 < steps[-1] < dt:
        whole, last = whole[:-1], float(steps[-1])
    else:
        last = 0.0
    if not whole.all():
        k = int(np.flatnonzero(~whole)[0])
        raise ValueError(
            f"trajectory must be sampled every dt = {dt:g} s (the observer's step; only its "
            f"last step may be shorter), got a step of {steps[k]:g} s at t = "
            f"{trajectory.time[k]:g} s"
        )
    return whole.size, last


def _partial_step(surrogate, trajectory, last, soc, std, volt) -> None:
    """The end of a shorter last step, ``last`` seconds long (0: none), in place.

    No sample of the observer: the SOC is the last sample's plus the charge counted over
    ``last`` seconds (eq. (9)); the voltage estimate and the SOC's std are held.
    """
    if last == 0.0:
        return
    charge_As = last * float(trajectory.current[-1])
    soc[-1] = soc[-2] + charge_As / (3600.0 * surrogate.capacity_Ah)  # eq. (9) over `last`
    std[-1], volt[-1] = std[-2], volt[-2]


def _result(label, gamma, trajectory, soc, std, volt) -> EstimationResult:
    t = trajectory
    return EstimationResult(label, gamma, t.time, t.current, t.soc, soc, std, t.voltage, volt)


def open_loop(surrogate: Surrogate, trajectory: PlantTrajectory, soc0: float | None = None):
    """The surrogate run open loop on the trajectory's current: no correction at all.

    Parameters
    ----------
    surrogate : Surrogate
    trajectory : PlantTrajectory
        Sampled every ``surrogate.dt``; its last step may be shorter (:func:`estimate`).
    soc0 : float, optional
        The initial SOC; default the true one.

    Returns
    -------
    EstimationResult
    """
    soc0 = float(trajectory.soc[0]) if soc0 is None else float(soc0)
    n, last = _samples(trajectory, surrogate.dt)
    pred = surrogate.simulate(trajectory.current[1 : n + 1], soc0)
    soc, volt = np.append(pred.soc, np.nan), np.append(pred.voltage, np.nan)
    if last == 0.0:
        soc, volt = soc[:-1], volt[:-1]
    std = np.zeros_like(soc)
    _partial_step(surrogate, trajectory, last, soc, std, volt)
    return _result("open-loop surrogate", None, trajectory, soc, std, volt)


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
