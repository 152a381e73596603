"""Lecture 03's exercises: the surrogates' analysis."""

from __future__ import annotations

import numpy as np

from agecharge_edu.course.exercise_sets._shared import surrogate
from agecharge_edu.course.exercise_sets.base import Exercise


def _ref_03_1():
    from agecharge_edu.surrogate.analysis import pole_table

    tau = pole_table(surrogate().model)["time_constant_s"]
    return float(tau[np.isfinite(tau)].max())


def _ref_03_2():
    sur = surrogate()
    rest = sur.simulate(np.zeros(600), soc0=0.5)
    step = sur.simulate(np.ones(600), soc0=0.5)
    return 1e3 * float(step.voltage[-1] - rest.voltage[-1])


#: The lecture's exercises, in order.
EXERCISES = [
    Exercise(
        "03.1",
        "What is the time constant [s] of the surrogate's slowest pole inside the unit "
        "circle (not the SOC integrator)?",
        "s",
        _ref_03_1,
        rel=0.01,
        hint="a pole p of a 1-s model has the time constant -1 / ln|p|",
    ),
    Exercise(
        "03.2",
        "Start the surrogate at rest at SOC 0.5 and apply 1 A for 600 s. By how many mV "
        "is its voltage then above that of the same model left at rest?",
        "mV",
        _ref_03_2,
        rel=0.01,
        hint="surrogate.simulate(np.ones(600), soc0=0.5) against np.zeros(600)",
    ),
]
