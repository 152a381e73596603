"""Lecture 02's exercises: the surrogates' identification."""

from __future__ import annotations

from agecharge_edu.course.exercise_sets._shared import surrogate
from agecharge_edu.course.exercise_sets.base import Exercise


def _ref_02_1():
    return float(surrogate().h(0.5)[0])


def _ref_02_2():
    return float(surrogate().model.nstates)


#: The lecture's exercises, in order.
EXERCISES = [
    Exercise(
        "02.1",
        "What open-circuit voltage [V] does the surrogate's static map h(s) give at SOC 0.5?",
        "V",
        _ref_02_1,
        abs=2e-3,
        hint="h(s) returns all six outputs; the voltage is the first",
    ),
    Exercise(
        "02.2",
        "How many states has the paper-order surrogate's state-space model (eq. 12)?",
        "states",
        _ref_02_2,
        abs=0.0,
        hint="surrogate.model is a control.StateSpace",
    ),
]
