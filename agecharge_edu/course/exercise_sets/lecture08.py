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
    default = _charge_08(60.0).q_loss_Ah
    tight = _charge_08(60.0, _TIGHT_V_MAX_V).q_loss_Ah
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
        worked="The lost lithium leaves the negative electrode (aged_cell lowers its "
        "lithium content by 0.25 A h). At the top of the window (4.2 V) the positive "
        "electrode is nearly emptied of lithium at the same stoichiometry y100 in both "
        "cells, so the negative electrode there holds 0.25 A h less: x100 falls by "
        "0.25 A h / Q_n. At the bottom (2.5 V) the positive electrode can no longer be "
        "filled as far (y0 falls), and its open-circuit potential at lower lithiation is "
        "higher, so the cut-off is reached with the negative electrode emptied a little "
        "further: x0 falls too, and the window gains back a little charge at its bottom. "
        "So the capacity falls by less than the lithium lost: the ratio is just below 1. "
        "Compute it as (chen2020().window.capacity_Ah - aged_cell(chen2020(), "
        "lithium_loss_Ah=0.25).window.capacity_Ah) / 0.25. Degradation-mode analysis "
        "calls this loss of lithium inventory; how much of it shows as capacity depends "
        "on where the electrodes' OCP curves are steep at the window's ends.",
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
        worked="learn_ageing fits V_1 = OCV_L(s_1) and V_2 = OCV_L(s_1 + Q / (3600 C(L))) "
        "for the SOC at the first rest s_1 and the lithium lost L, with the voltages "
        "trusted to AgeingFit(1e-4).voltage_std_V = 0.1 mV. A bias b adds to both "
        "voltages. Sliding s_1 alone would shift V_1 by b but V_2 by a different amount, "
        "since the OCV slope at SOC 0.9 differs from the slope at 0.2; the fit explains "
        "the rest of the mismatch with L, which changes the map's shape and the capacity "
        "that turns Q into an SOC change. Since the rest voltages change by only a few "
        "mV per hundred mAh of lithium lost at a fixed counted charge, a 5-mV bias moves "
        "L by of order a hundred mAh, far beyond the reported standard deviation (which "
        "only propagates the 0.1-mV noise the fit was told of, not a bias it does not "
        "model). Compute it: est = learn_ageing(DriftEstimate.prior(C0), fresh, "
        "float(aged.ocv(0.2)) + 0.005, float(aged.ocv(0.9)) + 0.005, q, 5400.0, "
        "AgeingFit(1e-4)) with q = 0.7 aged.window.capacity_Ah 3600; the answer is "
        "1e3 est.lithium_loss_Ah, above 250: a high reading is taken for more lithium "
        "lost. Exercise 08.3 asks why, and what would tell the two apart.",
    ),
    Discussion(
        "08.3",
        "In exercise 08.2 a voltage-sensor bias of a few millivolts moved the lithium "
        "loss that learn_ageing learns far beyond the standard deviation learn_ageing "
        "reports. Why is the two-rest fit so sensitive to a common voltage bias, why "
        "does its own standard deviation not show the error, and what measurement or "
        "model change would separate a voltage bias from the lithium lost?",
        "The fit has two equations, V_1 = OCV_L(s_1) and V_2 = OCV_L(s_1 + Q / (3600 "
        "C(L))), in two unknowns, the SOC at the first rest s_1 and the lithium lost L. "
        "A bias b of the voltage sensor is a third unknown it does not carry, so it must "
        "explain b with s_1 and L. Sliding s_1 moves both voltages by the local OCV "
        "slopes, which differ between the two rests; what a common shift leaves "
        "unexplained goes into L. L itself is weakly observable: at a fixed counted "
        "charge it moves the rest voltages by only a few mV per hundred mAh (through "
        "the shape of the aged map and the capacity C(L) that turns Q into an SOC "
        "change), so a few mV of bias are read as of order a hundred mAh. The standard "
        "deviation learn_ageing reports propagates only the voltage noise it is told of "
        "(AgeingFit.voltage_std_V) and the prior through the linearised equations: a "
        "bias is a model error, not noise, and no amount of averaging shrinks it. To "
        "separate the two: add a third equation, a third relaxed rest at an SOC where "
        "the OCV slope differs again (three rests, three unknowns), or calibrate the "
        "voltage sensor at a state whose voltage is known (a reference cell or a "
        "precision meter at service); or carry b as a state of the filter with an "
        "honest prior (Zhao, Duncan & Howey 2017 carry sensor biases as states), which "
        "at least makes the reported uncertainty of L include it. Raising "
        "voltage_std_V to the sensor's real accuracy is the cheapest honest fix: the "
        "learnt L then reports an uncertainty of the size of its possible error, and "
        "a charger can decide how far to trust the aged map.",
    ),
    Exercise(
        "08.4",
        "Predict, then verify. The offline surrogate at t_f = 60 min and 20 intervals, "
        "where the voltage bound binds at the end of the charge: tighten it to 4.18 V "
        "(v_max_V = 4.18). Predict the sign of the change of the DFN's loss from what a "
        "tighter active bound does to the planner's optimum. Then compute: by how many "
        "per cent does the loss change against 60 min with the default bound (both "
        "charges deliver SOC 0.9)?",
        "%",
        _ref_08_4,
        abs=0.2,
        hint="explorer.update(strategy='offline-surrogate', t_final_min=60, "
        "n_intervals=20, v_max_V=4.2), then v_max_V=4.18; 100 (Q_tight - Q_default) / "
        "Q_default",
        worked="A tighter bound shrinks the planner's feasible set, and where the bound is "
        "active its optimum rises: predict a positive change. Two explorer updates of "
        "the offline surrogate at 60 min and 20 intervals, the default voltage bound and "
        "then v_max_V = 4.18, both delivering SOC 0.9, and the relative change of the "
        "DFN's loss. Exercise 08.5 asks why the sign holds on the DFN too.",
    ),
    Discussion(
        "08.5",
        "Explain the sign of 08.4's change: tightening the voltage bound from 4.2 to "
        "4.18 V at 60 min changes the DFN's loss in the direction you computed. Why that "
        "direction, and does the same tightening change anything at 90 min? (Compute it.)",
        "The change is positive: the tighter bound costs loss (solution('08.4') gives it; "
        "compare the two plans' own predicted losses, plan.q_loss_Ah, to see that the "
        "plan's rises too). The planner minimises eq. (13) on the surrogate subject to "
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
        "plan's sign. At 90 min the voltage bound is not active: compute the plan's "
        "largest voltage (evaluate(surrogate, problem, plan.currents)['outputs']"
        "['voltage'].max()) against 4.2 V less the back-off beta, and it sits below even "
        "the tightened bound, so the tightening cuts nothing off the optimum; the two "
        "90-min explorer updates (v_max_V = 4.2 and 4.18) give the same DFN loss to the "
        "solver's tolerance. A bound that is not active has a zero multiplier.",
    ),
    Discussion(
        "08.6",
        "In the lecture's experiment gamma = 0.98 moved the paper's filter's charge and "
        "left the default observer's almost where it was. From what each observer "
        "design forgets (lecture 04), explain why, and say what the forgetting factor's "
        "memory is at gamma = 0.98, 0.995 and 0.999 in seconds of 1-s samples.",
        "The paper's filter applies its scalar forgetting factor to every state's "
        "covariance, the SOC's included: each step the prior covariance is divided by "
        "gamma, so old information fades with a memory of about 1/(1 - gamma) samples: "
        "50 s at 0.98, 200 s at 0.995, 1000 s at 0.999, none at 1. With the SOC's "
        "information forgotten, the SOC is re-estimated from the recent voltage, and "
        "the part of the paper surrogate's voltage error that the filter puts on the "
        "SOC moves the estimate by that voltage over the OCV's slope. The planner plans "
        "from that estimate and stops when it reads the target (or when the surrogate, "
        "from that state, predicts plating), so gamma changes when and how the charge "
        "ends, and its loss at the target. The default 'disturbance' design fixes the "
        "SOC at rest, where the surrogate is exact, and then counts it: the voltage "
        "never corrects it, and gamma forgets only the integrating voltage disturbance "
        "d, which the planner adds to its voltage prediction (fading into the back-off "
        "beta). A shorter memory of d changes how fast it follows the measured error "
        "but not the SOC, which decides when the charge ends: the charge barely moves. "
        "Gamma matters where the observer forgets a state the plan depends on.",
    ),
]
