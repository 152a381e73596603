"""Lecture 08's exercises: robustness and lifetime."""

from __future__ import annotations

from agecharge_edu.course.exercise_sets.base import Discussion, Exercise

#: The lithium lost by the aged cell of lecture 08's section 4 and exercise 08.1 [A h].
_LITHIUM_LOSS_AH = 0.25


def _ref_08_1():
    from agecharge_edu.plant.ageing import aged_cell
    from agecharge_edu.plant.cells import chen2020

    fresh = chen2020()
    aged = aged_cell(fresh, lithium_loss_Ah=_LITHIUM_LOSS_AH)
    return (fresh.window.capacity_Ah - aged.window.capacity_Ah) / _LITHIUM_LOSS_AH


def _ref_08_2():
    from agecharge_edu.plant.ageing import film_growth_Ohm_m2
    from agecharge_edu.plant.cells import chen2020

    return 1e3 * film_growth_Ohm_m2(chen2020(), 0.010)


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
        "Degradation-mode analysis calls this loss of lithium inventory; how much of it "
        "shows as capacity depends on where the electrodes' OCP curves are steep at the "
        "window's ends.",
    ),
    Exercise(
        "08.2",
        "How much film resistance [mOhm m^2] does the loss of 10 mAh of lithium to the "
        "SEI add to the fresh cell?",
        "mOhm m^2",
        _ref_08_2,
        rel=0.01,
        hint="agecharge_edu.plant.ageing.film_growth_Ohm_m2(cell, lithium_loss_Ah), in Ohm m^2",
    ),
    Discussion(
        "08.3",
        "A charger meets an aged cell it has never seen and reads one relaxed rest "
        "voltage before the first charge. Why can that one reading not tell the SOC from "
        "the lithium lost, and what does learn_ageing need besides it?",
        "The rest voltage is one equation, V_1 = OCV_L(s_1), in two unknowns, the SOC s_1 "
        "and the lithium lost L. For every assumed L the aged map OCV_L is a monotone "
        "function of the SOC, so some s_1 explains V_1 exactly: a fresh-cell reading "
        "(L = 0) and an aged reading at another SOC give the same voltage, and nothing "
        "in a single reading prefers one. (Section 4 prints the size: the aged cell at "
        "SOC 0.2 rests at a voltage the fresh map reads as a higher SOC.) A second "
        "relaxed rest at a different SOC, with the charge Q counted between the two, adds "
        "V_2 = OCV_L(s_1 + Q / (3600 C(L))): two equations for two unknowns. They "
        "separate because L changes both the map's shape (the electrodes' OCPs are read "
        "at shifted stoichiometries) and the capacity C(L) that converts Q into an SOC "
        "change, while s_1 only slides along one curve. The two rests should be far "
        "apart in SOC (section 4 uses 0.2 and 0.9) and well relaxed, since the "
        "sensitivity of the pair to L is small and a rest that has not relaxed biases "
        "the voltage: learn_ageing solves the pair as an iterated EKF update from the "
        "prior, and its standard deviation (printed in section 4) grows with the voltage "
        "noise. This is why the first charge on an unknown aged cell runs on the fresh "
        "map, and the lithium lost is learnt from that charge's rests for the next one.",
    ),
]
