"""Lecture 08's exercises: robustness and lifetime."""

from __future__ import annotations

from agecharge_edu.course.exercise_sets.base import Exercise


def _ref_08_1():
    from agecharge_edu.plant.ageing import aged_cell

    return aged_cell(lithium_loss_Ah=0.25).window.capacity_Ah


def _ref_08_2():
    from agecharge_edu.plant.ageing import film_growth_Ohm_m2
    from agecharge_edu.plant.cells import chen2020

    return 1e3 * film_growth_Ohm_m2(chen2020(), 0.010)


#: The lecture's exercises, in order.
EXERCISES = [
    Exercise(
        "08.1",
        "What is the SOC-window capacity [Ah] of the cell that lost 250 mAh of cyclable "
        "lithium (agecharge_edu.plant.ageing.aged_cell)?",
        "Ah",
        _ref_08_1,
        abs=1e-3,
        hint="a Cell's window.capacity_Ah; it is not simply 5.153 - 0.25 (the window moves)",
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
]
