"""Lecture 07's exercises: the explorer."""

from __future__ import annotations

import functools

from agecharge_edu.course.exercise_sets._shared import plant
from agecharge_edu.course.exercise_sets.base import Exercise


@functools.lru_cache(maxsize=1)
def _explorer():
    from agecharge_edu.course.explorer import Explorer

    return Explorer(plant())


#: Exercise 07's strategy and intervals; 07.1 charges in 90 min, 07.2 in 60 min, where
#: the plating bound binds (at 90 min the DFN's eta2 stays above -0.38 V whatever the
#: bound), and tightens the bound to this [V].
_SETTING_07 = dict(strategy="offline-surrogate", n_intervals=20)
_TIGHT_V_MAX_V = 4.18


def _charge_07(t_final_min, v_max_V=None):
    """The explorer's charge of exercise 07 in ``t_final_min`` with the voltage bound
    ``v_max_V`` (default the default bound; every other field at its default: the
    shared explorer keeps its last setting). It must be a delivered charge."""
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
    ),
]
