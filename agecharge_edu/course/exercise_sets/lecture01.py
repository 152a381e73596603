"""Lecture 01's exercises: the DFN plant and the standard protocols."""

from __future__ import annotations

import functools

import numpy as np

from agecharge_edu.charging.result import crossing
from agecharge_edu.course.exercise_sets._shared import plant
from agecharge_edu.course.exercise_sets.base import Discussion, Exercise


@functools.lru_cache(maxsize=1)
def _cccv_2c():
    """A 2C (10 A) CC-CV charge of the DFN to 4.2 V, from SOC 0.2 to 0.9."""
    from agecharge_edu.charging.protocols import CCCV

    return CCCV(current_A=2.0 * plant().cell.nominal_capacity_Ah, v_max_V=4.2).run(plant())


def cv_share(charge, v_max_V: float = 4.2) -> float:
    """The share [%] of a CC-CV charge's time spent in its CV phase (from the first sample
    at ``v_max_V``)."""
    traj = charge.trajectory
    k = int(np.argmax(traj.voltage >= v_max_V - 1e-9))
    if traj.voltage[k] < v_max_V - 1e-9:
        return 0.0
    return 100.0 * (1.0 - traj.time[k] / charge.charge_time_s)


@functools.lru_cache(maxsize=2)
def _cc_loss_mAh(c_rate: float) -> float:
    """Q_l [mAh] of a constant-current charge at ``c_rate`` from SOC 0.2 to 0.9."""
    dfn = plant()
    current = c_rate * dfn.cell.nominal_capacity_Ah
    steps = int(np.ceil(0.7 * dfn.capacity_Ah * 3600.0 / current)) + 5
    traj = dfn.simulate(np.full(steps, current), soc0=0.2)
    t = crossing(traj.soc, traj.time, 0.9)  # the time SOC 0.9 is reached
    if t is None:
        raise RuntimeError("the charge never reaches SOC 0.9")
    return 1e3 * float(np.interp(t, traj.time, traj.q_loss))


def _ref_01_1():
    return cv_share(_cccv_2c())


def _ref_01_2():
    return _cc_loss_mAh(1.0) / _cc_loss_mAh(0.5)


#: The lecture's exercises, in order.
EXERCISES = [
    Exercise(
        "01.1",
        "Predict, then verify. Section 7 printed the share of its charge time that "
        "section 3's 1C CC-CV charge spends in its CV phase. Charge the DFN with CC-CV at 2C (10 A) to 4.2 V, from rest at "
        "SOC 0.2 to SOC 0.9: what share of its charge time [%] is spent in the CV phase? "
        "Do you expect more or less than at 1C, and why? Write it down first.",
        "%",
        _ref_01_1,
        abs=1.0,
        hint="CCCV(current_A=10.0).run(plant); the CV phase begins at the first sample "
        "where trajectory.voltage reaches 4.2 V; compare that time with charge_time_s",
    ),
    Exercise(
        "01.2",
        "Predict, then verify. Charge the DFN at a constant 1C (5 A) and, separately, at "
        "0.5C (2.5 A), each from rest at SOC 0.2 until the SOC reaches 0.9. What is the "
        "ratio Q_l(1C) / Q_l(0.5C) of their capacity losses? (The 1C charge takes half "
        "as long: would a loss rate independent of the current give 0.5, 1 or 2?)",
        "-",
        _ref_01_2,
        rel=0.02,
        hint="simulate np.full(n, current) from soc0=0.2 for long enough, and read "
        "traj.q_loss where traj.soc crosses 0.9 (interpolate)",
    ),
    Discussion(
        "01.3",
        "Section 6 states the criterion for a trade-off: the overpotential eta2 at the "
        "separator must fall by more than RT / (2 alpha_c2 F) per e-fold of the current. "
        "Derive it from eqs. (5)-(7) for a constant-current charge between two fixed "
        "SOCs, and evaluate the threshold in mV at 25 °C and at 10 °C (alpha_c2 = 0.5): "
        "does a cold cell need a steeper or a gentler fall of eta2 for the faster charge "
        "to lose more?",
    ),
    Discussion(
        "01.4",
        "Run the mesh study of section 4 with 6 radial shells per particle instead of 10 "
        "(the rest of the default mesh unchanged). Which output would you expect to "
        "suffer most, and why?",
    ),
]
