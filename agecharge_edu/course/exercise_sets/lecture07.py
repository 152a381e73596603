"""Lecture 07's exercises: the closed loop at work and the paper's own run."""

from __future__ import annotations

import functools

from agecharge_edu.course.exercise_sets._shared import plant
from agecharge_edu.course.exercise_sets.base import Discussion, Exercise


@functools.lru_cache(maxsize=1)
def _explorer():
    from agecharge_edu.course.explorer import Explorer

    return Explorer(plant())


#: Exercise 07.1's closed loop: the paper's filter and planner on the paper's surrogate.
_PAPER_LOOP_07 = dict(
    strategy="closed-loop",
    t_final_min=67.0,
    n_intervals=20,
    surrogate="paper (eq. 24)",
    observer="paper",
    gamma=0.995,
)


def _ref_07_1():
    from dataclasses import asdict

    from agecharge_edu.course.explorer import Setting

    snap = _explorer().update(**asdict(Setting(**_PAPER_LOOP_07)))  # every other field default
    return float(snap.soc_est[-1] - snap.final_soc)  # the estimate minus the truth


def _final_soc_07_2(soc0_guess=None):
    """The final SOC of exercise 07.2's closed loop (default observer, gamma 0.999)."""
    from agecharge_edu.charging.problem import ChargingProblem
    from agecharge_edu.charging.strategies import charge

    options = {} if soc0_guess is None else {"soc0_guess": soc0_guess}
    problem = ChargingProblem(67 * 60.0, n_intervals=20)
    return charge("closed-loop", plant(), problem, gamma=0.999, **options).final_soc


def _ref_07_2():
    return 1e4 * (_final_soc_07_2(0.3) - _final_soc_07_2())


#: The lecture's exercises, in order.
EXERCISES = [
    Exercise(
        "07.1",
        "Predict, then verify. The explorer's closed loop at 67 min with 20 intervals, "
        "the paper's filter and planner on the paper's surrogate (observer='paper', "
        "surrogate='paper (eq. 24)') at gamma = 0.995. From the lecture's account of "
        "why the paper's filter stops short, predict the sign of the filter's final SOC "
        "estimate minus the DFN's final SOC. Then compute it: soc_est[-1] - final_soc "
        "of the explorer's snapshot.",
        "-",
        _ref_07_1,
        abs=0.004,
        hint="explorer.update(strategy='closed-loop', t_final_min=67, n_intervals=20, "
        "surrogate='paper (eq. 24)', observer='paper', gamma=0.995); the snapshot has "
        "soc_est and final_soc",
    ),
    Exercise(
        "07.2",
        "Predict, then verify: start the closed loop's observer from a wrong SOC "
        "(charge('closed-loop', plant, ChargingProblem(67 * 60.0, n_intervals=20), "
        "gamma=0.999, soc0_guess=0.3), the true SOC 0.2). Predict, for the default "
        "observer and for the paper's filter (observer='paper'), whether the final SOC "
        "moves, and why the two differ. Then compute, for the default observer, the "
        "change of the final SOC against the same loop from the true SOC, in units of "
        "1e-4: 1e4 (final SOC from the guess - final SOC from the true start).",
        "1e-4",
        _ref_07_2,
        rel=0.1,
        abs=0.5,
        hint="run the loop twice (with and without soc0_guess=0.3) and subtract the two "
        "results' final_soc; the sign says whether the loop delivered more or less. "
        "result.soc_est[0], the estimate after the rest, tells you what to expect",
    ),
    Discussion(
        "07.3",
        "The closed loop written out updates the observer every second but re-plans only "
        "every t_f / n seconds. What would re-planning every second buy, and what would "
        "it cost? Estimate the cost for the 67-min charge from the re-plan time you can "
        "measure (time one plan), and say which of the loop's errors (the estimate's, the "
        "surrogate's voltage error, the plan's sampling of the bounds) re-planning more "
        "often can and cannot reduce.",
    ),
]
