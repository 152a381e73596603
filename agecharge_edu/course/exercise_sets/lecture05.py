"""Lecture 05's exercises: optimal charging."""

from __future__ import annotations

import functools
import math

from agecharge_edu.course.exercise_sets._shared import plant, surrogate
from agecharge_edu.course.exercise_sets.base import Discussion, Exercise

#: The step of exercise 05.1: it lowers eta2 by this much [V].
_ETA2_STEP_V = 0.025


def _ref_05_1():
    from agecharge_edu.constants import F, R

    cell = plant().cell
    alpha2 = -2.0 * cell.side_reaction.alpha_c2 * F / (R * cell.temperature_K)
    x = alpha2 * -_ETA2_STEP_V  # the change of the term's exponent
    return 100.0 * ((1.0 + x + x**2 / 2.0) / math.exp(x) - 1.0)


@functools.lru_cache(maxsize=2)
def _plan_70(i_max_A=None):
    """The 70-min plan of exercise 05.2 (30 intervals) with the current cap ``i_max_A`` [A]."""
    from agecharge_edu.charging.mpc import ShrinkingHorizonMPC
    from agecharge_edu.charging.problem import ChargingProblem

    problem = ChargingProblem(70 * 60.0, n_intervals=30, i_max_A=i_max_A)
    return ShrinkingHorizonMPC(surrogate(), problem).plan(surrogate().rest_state(0.2), 0)


def _ref_05_2():
    one_c = plant().cell.nominal_capacity_Ah
    free = float(_plan_70().predicted.q_loss[-1])
    capped = float(_plan_70(one_c).predicted.q_loss[-1])
    return 100.0 * (capped - free) / free


#: The lecture's exercises, in order.
EXERCISES = [
    Exercise(
        "05.1",
        "Derive, then check: SQP models each term alpha1 exp(alpha2 eta2) of eq. (13) by "
        "its second-order Taylor polynomial around the iterate. With the paper's alpha2 = "
        "-2 alpha_c2 F / (R T), alpha_c2 = 0.5 and T = 298.15 K, what is the model's "
        "relative error, 100 (model - exact) / exact, for one term when a step lowers "
        "eta2 by 25 mV?",
        "%",
        _ref_05_1,
        rel=0.01,
        abs=0.05,
        hint="write the term as exp(alpha2 eta_bar) e^x with x = alpha2 (eta2 - eta_bar), "
        "the change of its exponent; the model replaces e^x by 1 + x + x^2/2. Mind the sign "
        "of x: alpha2 < 0 and eta2 falls",
    ),
    Exercise(
        "05.2",
        "Predict, then verify: plan a 70-min charge from rest at SOC 0.2 on 30 "
        "intervals (the default bounds), without a current cap and with a 1C cap (i_max_A = 5.0 A, the nominal "
        "capacity's 1C). Predict from the uncapped plan's peak current whether the cap "
        "changes the plan, and the sign of the change of its predicted loss "
        "(plan.predicted.q_loss[-1]). Then compute the change, "
        "100 (Q_capped - Q_free) / Q_free.",
        "%",
        _ref_05_2,
        rel=0.03,
        abs=0.05,
        hint="plan both problems (ChargingProblem(4200, n_intervals=30) and the same with "
        "i_max_A=5.0) from surrogate.rest_state(0.2) and compare plan.predicted.q_loss[-1]; "
        "a cap that cuts the optimum cannot make the planned loss smaller",
    ),
    Discussion(
        "05.3",
        "The planner checks the output bounds at its samples only (two per interval). Plan "
        "the 60-min charge with samples_per_interval=1 and with the default 2, and find "
        "the peak of each plan's 1-s voltage prediction. Which goes further over 4.2 V, "
        "where within an interval of constant current does the voltage peak, and why?",
    ),
    Discussion(
        "05.4",
        "The output bounds and the final SOC are soft (exact l1 penalties on slacks). An "
        "exact penalty gives back the hard-bounded optimum whenever one exists, if its "
        "weight is large enough: how large, in terms of the hard problem's Lagrange "
        "multipliers, and why can no finite weight do it for a smooth (squared) penalty? "
        "Then say what the planner returns at 60 min with the electrolyte window ce in "
        "[0.4, 1.6], which no charge keeps, and what a closed loop gains from that.",
    ),
]
