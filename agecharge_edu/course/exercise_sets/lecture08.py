"""Lecture 08's exercises: robustness and lifetime."""

from __future__ import annotations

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
]
