"""Lecture 05's exercises: optimal charging."""

from __future__ import annotations

import functools

import numpy as np

from agecharge_edu.course.exercise_sets._shared import plant, surrogate
from agecharge_edu.course.exercise_sets.base import Exercise


@functools.lru_cache(maxsize=1)
def _plan_90():
    from agecharge_edu.charging.mpc import ShrinkingHorizonMPC
    from agecharge_edu.charging.problem import ChargingProblem

    mpc = ShrinkingHorizonMPC(surrogate(), ChargingProblem(90 * 60.0, n_intervals=30))
    return mpc.plan(surrogate().rest_state(0.2), 0)


def _ref_05_1():
    return 1e3 * float(_plan_90().predicted.q_loss[-1])


def _ref_05_2():
    return float(np.max(_plan_90().currents)) / plant().cell.nominal_capacity_Ah


#: The lecture's exercises, in order.
EXERCISES = [
    Exercise(
        "05.1",
        "Plan a 90-min charge with 30 intervals on the surrogate from rest at SOC 0.2 "
        "(one plan, I >= 0, the default bounds). What capacity loss [mAh] does the "
        "plan predict?",
        "mAh",
        _ref_05_1,
        rel=0.01,
        hint="ShrinkingHorizonMPC(surrogate, ChargingProblem(5400, n_intervals=30)).plan(x0)",
    ),
    Exercise(
        "05.2",
        "What is that plan's peak current as a C-rate (of the nominal 5 Ah)?",
        "C",
        _ref_05_2,
        rel=0.01,
        hint="plan.currents is in A",
    ),
]
