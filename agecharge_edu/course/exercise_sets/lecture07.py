"""Lecture 07's exercises: the explorer."""

from __future__ import annotations

import functools

from agecharge_edu.course.exercise_sets._shared import plant
from agecharge_edu.course.exercise_sets.base import Discussion, Exercise


@functools.lru_cache(maxsize=1)
def _explorer():
    from agecharge_edu.course.explorer import Explorer

    return Explorer(plant())


#: Exercise 07's strategy and intervals; 07.2 tightens the voltage bound to this [V].
_SETTING_07 = dict(strategy="offline-surrogate", n_intervals=20)
_TIGHT_V_MAX_V = 4.18


def _charge_07(t_final_min, v_max_V=None):
    """The explorer's delivered charge of exercise 07 in ``t_final_min`` with the voltage
    bound ``v_max_V`` (default: the default), every other field at its default."""
    from dataclasses import asdict

    from agecharge_edu.course.explorer import Setting

    bound = {} if v_max_V is None else {"v_max_V": v_max_V}
    setting = Setting(**_SETTING_07, t_final_min=t_final_min, **bound)
    snap = _explorer().update(**asdict(setting))
    if not snap.delivered:
        raise RuntimeError(f"exercise 07: the explorer's charge is not delivered: {snap.status}")
    return snap


def _ref_07_1():
    return 1e3 * _charge_07(90.0).q_loss_Ah  # the default bounds


def _ref_07_2():
    default = _charge_07(60.0).q_loss_Ah
    tight = _charge_07(60.0, _TIGHT_V_MAX_V).q_loss_Ah
    return 100.0 * (tight - default) / default


#: The lecture's exercises, in order.
EXERCISES = [
    Exercise(
        "07.1",
        "With the explorer: the offline surrogate at 90 min and 20 intervals, default "
        "bounds (voltage <= 4.2 V, no plating: eta2 >= -0.4 V). What is the DFN's "
        "capacity loss [mAh]?",
        "mAh",
        _ref_07_1,
        rel=0.005,
        hint="explorer.update(strategy='offline-surrogate', t_final_min=90, n_intervals=20)",
    ),
    Exercise(
        "07.2",
        "The same strategy and intervals at t_f = 60 min, where the voltage bound binds at "
        "the end of the charge: tighten it to 4.18 V (v_max_V = 4.18). By how many per "
        "cent does the loss change against 60 min with the default bound (both charges "
        "deliver SOC 0.9)?",
        "%",
        _ref_07_2,
        abs=0.2,
        hint="explorer.update(t_final_min=60, v_max_V=4.2), then v_max_V=4.18; "
        "100 (Q_tight - Q_default) / Q_default; it can be either sign",
        worked="Two explorer updates of the offline surrogate at 60 min and 20 intervals, "
        "the default voltage bound and then v_max_V = 4.18, both delivering SOC 0.9, and "
        "the relative change of the DFN's loss. Exercise 07.3 asks for its sign.",
    ),
    Discussion(
        "07.3",
        "Explain the sign of 07.2's change: tightening the voltage bound from 4.2 to "
        "4.18 V at 60 min changes the DFN's loss in the direction you computed. Why that "
        "direction, and does the same tightening change anything at 90 min?",
        "The change is positive: the tighter bound costs loss (the reference of 07.2, "
        "about +3 % when this was written; the plan's own predicted loss rose too, by "
        "more, about +9 %). The planner minimises eq. (13) on the surrogate subject to "
        "the bounds. Tightening a bound shrinks the feasible set, so the optimum of the "
        "planner's problem cannot fall; where the bound is active (it is at 60 min: "
        "lecture 07 prints the voltage bound's activity on the plan) its Lagrange "
        "multiplier is positive and the optimum rises, to first order by the multiplier "
        "times 20 mV. Physically: the voltage limit shapes the CV-like tail at the end of "
        "the charge. Held 20 mV lower, the tail's current must fall sooner and further, "
        "and since the charge must still reach SOC 0.9 in 60 min, the missing charge "
        "moves into the earlier, higher-current part of the charge, where eta2 is more "
        "negative and the loss rate, exponential in eta2, is higher. On the DFN the "
        "argument is not a theorem (the DFN's loss is not what the plan minimises, and "
        "the plan is applied open loop), so the sign had to be computed: it is the "
        "plan's sign. At 90 min the voltage bound is not active: the plan's voltage "
        "peaks about 21 mV inside the default bound less its back-off, below even the "
        "tightened one, so the tightening cuts nothing off the optimum and the plan and "
        "the DFN's loss are unchanged, to the solver's tolerance (computed: a change of "
        "about 0.001 %). A bound that is not active has a zero multiplier.",
    ),
]
