"""Lecture 04's exercises: the state observer."""

from __future__ import annotations

import functools

import numpy as np

from agecharge_edu.course.exercise_sets._shared import plant, surrogate
from agecharge_edu.course.exercise_sets.base import Exercise


@functools.lru_cache(maxsize=1)
def _wrong_start():
    from agecharge_edu.estimation.designs import estimate

    traj = plant().simulate(np.full(1800, 5.0), soc0=0.2)
    return estimate(surrogate(), traj, gamma=1.0, soc0_guess=0.4)


def _ref_04_1():
    return float(_wrong_start().soc_est[-1])


def _ref_04_2():
    res = _wrong_start()
    err = np.abs(np.asarray(res.soc_est) - np.asarray(res.soc_true))
    return float(res.time[int(np.argmax(err < 0.01))]) / 60.0


#: The lecture's exercises, in order.
EXERCISES = [
    Exercise(
        "04.1",
        "Charge the DFN at 5 A for 30 min from SOC 0.2 and run the EKF (gamma = 1) on it, "
        "started wrongly at SOC 0.4. What SOC does it estimate at the end?",
        "-",
        _ref_04_1,
        abs=0.005,
        hint="agecharge_edu.estimation.designs.estimate(surrogate, trajectory, gamma, soc0_guess)",
    ),
    Exercise(
        "04.2",
        "In that run, after how many minutes is the SOC error first below 0.01?",
        "min",
        _ref_04_2,
        abs=0.1,
        hint="the result has soc_est, soc_true and time [s]",
    ),
]
