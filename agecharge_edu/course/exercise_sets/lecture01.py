"""Lecture 01's exercises: the DFN plant."""

from __future__ import annotations

import functools

import numpy as np

from agecharge_edu.course.exercise_sets._shared import crossing, plant
from agecharge_edu.course.exercise_sets.base import Exercise


@functools.lru_cache(maxsize=1)
def _cc_1c():
    """A 1C (5 A) constant-current charge of the DFN from SOC 0.2, one hour long."""
    dfn = plant()
    return dfn.simulate(np.full(3600, dfn.cell.nominal_capacity_Ah), soc0=0.2)


def _ref_01_1():
    traj = _cc_1c()
    return crossing(traj.time, traj.soc, 0.9) / 60.0


def _ref_01_2():
    traj = _cc_1c()
    t = crossing(traj.time, traj.soc, 0.9)
    return 1e3 * float(np.interp(t, traj.time, traj.q_loss))


#: The lecture's exercises, in order.
EXERCISES = [
    Exercise(
        "01.1",
        "Charge the DFN at a constant 1C (5 A) from rest at SOC 0.2. After how many "
        "minutes does its SOC reach 0.9?",
        "min",
        _ref_01_1,
        abs=0.2,
        hint="simulate np.full(3600, 5.0) from soc0=0.2 and find where traj.soc crosses 0.9",
    ),
    Exercise(
        "01.2",
        "How much capacity [mAh] has that 1C charge lost to the side reaction when the "
        "SOC reaches 0.9?",
        "mAh",
        _ref_01_2,
        rel=0.02,
        hint="traj.q_loss is in A h; read it where the SOC crosses 0.9",
    ),
]
