"""Lecture 08's exercises: robustness and lifetime, and the explorer (08.4-08.6)."""

from __future__ import annotations

import functools

from agecharge_edu.course.exercise_sets._shared import plant
from agecharge_edu.course.exercise_sets.base import Discussion, Exercise

#: The lithium lost by the aged cell of lecture 08's section 4 and exercise 08.1 [A h].
_LITHIUM_LOSS_AH = 0.25
#: The SOCs of the two rests of lecture 08's section 4 (exercise 08.2).
_REST_SOCS = (0.2, 0.9)
#: The voltage sensor's bias of exercise 08.2 [V].
_VOLTAGE_BIAS_V = 5e-3


def _ref_08_1():
    from agecharge_edu.plant.ageing import aged_cell
    from agecharge_edu.plant.cells import chen2020

    fresh = chen2020()
    aged = aged_cell(fresh, lithium_loss_Ah=_LITHIUM_LOSS_AH)
    return (fresh.window.capacity_Ah - aged.window.capacity_Ah) / _LITHIUM_LOSS_AH


def _ref_08_2():
    """The lithium loss [mAh] section 4's two-rest fit learns when both rest voltages
    read ``_VOLTAGE_BIAS_V`` high (the same call as the lecture's, voltages shifted)."""
    from agecharge_edu.estimation.drift import AgeingFit, DriftEstimate, learn_ageing
    from agecharge_edu.plant.ageing import aged_cell
    from agecharge_edu.plant.cells import chen2020

    fresh = chen2020()
    aged = aged_cell(fresh, lithium_loss_Ah=_LITHIUM_LOSS_AH)
    low, high = _REST_SOCS
    v1, v2 = (float(aged.ocv(s)) + _VOLTAGE_BIAS_V for s in _REST_SOCS)
    q = (high - low) * aged.window.capacity_Ah * 3600
    prior = DriftEstimate.prior(fresh.window.capacity_Ah)
    est = learn_ageing(prior, fresh, v1, v2, q, 5400.0, AgeingFit(1e-4))
    return 1e3 * est.lithium_loss_Ah


@functools.lru_cache(maxsize=1)
def _explorer():
    from agecharge_edu.course.explorer import Explorer

    return Explorer(plant())


#: Exercise 08.4's strategy and intervals; it tightens the voltage bound to this [V].
_SETTING_08 = dict(strategy="offline-surrogate", n_intervals=20)
_TIGHT_V_MAX_V = 4.18


def _charge_08(t_final_min, v_max_V=None):
    """The explorer's delivered charge of exercise 08.4 in ``t_final_min`` with the voltage
    bound ``v_max_V`` (default: the default), every other field at its default."""
    from dataclasses import asdict

    from agecharge_edu.course.explorer import Setting

    bound = {} if v_max_V is None else {"v_max_V": v_max_V}
    setting = Setting(**_SETTING_08, t_final_min=t_final_min, **bound)
    snap = _explorer().update(**asdict(setting))
    if not snap.delivered:
        raise RuntimeError(f"exercise 08.4: the explorer's charge is not delivered: {snap.status}")
    return snap


def _ref_08_4():
    default = _charge_08(60.0).q_loss_at_target_Ah  # both at SOC 0.9: the same charge
    tight = _charge_08(60.0, _TIGHT_V_MAX_V).q_loss_at_target_Ah
    return 100.0 * (tight - default) / default


#: The lecture's exercises, in order.
EXERCISES = [
    Exercise(
        "08.1",
        "Predict, then verify: the cell that lost 250 mAh of cyclable lithium "
        "(agecharge_edu.plant.ageing.aged_cell). Does its SOC-window capacity (between "
        "the OCV limits) fall by more, by less, or by exactly the lithium lost? Compute "
        "the capacity lost per A h of lithium lost, (C_fresh - C_aged) / 0.25 A h.",
        "-",
        _ref_08_1,
        abs=2e-3,
        hint="a Cell's window.capacity_Ah, fresh (chen2020()) and aged; compare the two "
        "windows' x0 and x100 (the negative electrode's stoichiometry at SOC 0 and 1) "
        "to see where the window moved",
    ),
    Exercise(
        "08.2",
        "Predict, then verify: the voltage sensor reads b = 5 mV too high at both rests "
        "of section 4 (the aged cell at SOC 0.2 and 0.9, the charge between them counted "
        "exactly). Predict whether learn_ageing, given these readings, learns more or "
        "less than the true 250 mAh of lithium lost, and whether the error is of the "
        "size of the standard deviation it reports (a few mAh) or far larger. Then "
        "compute the lithium loss it learns [mAh]: section 4's call with both rest "
        "voltages raised by b.",
        "mAh",
        _ref_08_2,
        abs=3.0,
        hint="learn_ageing(DriftEstimate.prior(C0), fresh, aged.ocv(0.2) + b, "
        "aged.ocv(0.9) + b, q, 5400.0, AgeingFit(1e-4)) with section 4's q; its "
        "lithium_loss_Ah is in A h",
    ),
    Discussion(
        "08.3",
        "In exercise 08.2 a voltage-sensor bias of a few millivolts moved the lithium "
        "loss that learn_ageing learns far beyond the standard deviation learn_ageing "
        "reports. Why is the two-rest fit so sensitive to a common voltage bias, why "
        "does its own standard deviation not show the error, and what measurement or "
        "model change would separate a voltage bias from the lithium lost?",
    ),
    Exercise(
        "08.4",
        "Predict, then verify. The offline surrogate at t_f = 60 min and 20 intervals, "
        "where the voltage bound binds at the end of the charge: tighten it to 4.18 V "
        "(v_max_V = 4.18). Predict the sign of the change of the DFN's loss from what a "
        "tighter active bound does to the planner's optimum. Then compute: by how many "
        "per cent does the DFN's loss at the target SOC (snap.q_loss_at_target_Ah) change "
        "against 60 min with the default bound (both charges deliver SOC 0.9)?",
        "%",
        _ref_08_4,
        abs=0.2,
        hint="explorer.update(strategy='offline-surrogate', t_final_min=60, "
        "n_intervals=20, v_max_V=4.2), then v_max_V=4.18; 100 (Q_tight - Q_default) / "
        "Q_default, with each Q the snapshot's loss at the target SOC",
    ),
    Discussion(
        "08.5",
        "Explain the sign of 08.4's change: tightening the voltage bound from 4.2 to "
        "4.18 V at 60 min changes the DFN's loss in the direction you computed. Why that "
        "direction, and does the same tightening change anything at 90 min? (Compute it.)",
    ),
    Discussion(
        "08.6",
        "In the lecture's experiment gamma = 0.98 moved the paper's filter's charge and "
        "left the default observer's almost where it was. From what each observer "
        "design forgets (lecture 04), explain why, and say what the forgetting factor's "
        "memory is at gamma = 0.98, 0.995 and 0.999 in seconds of 1-s samples.",
    ),
]
