"""Lecture 09's exercises: the cell that warms as it charges (the thermal plant)."""

from __future__ import annotations

from agecharge_edu.course.exercise_sets.base import Discussion, Exercise

#: The charge of lecture 09's section 2 and exercise 09.2: 1.5C from SOC 0.2 for 20 min.
_CHARGE_C_RATE, _CHARGE_SOC0, _CHARGE_S = 1.5, 0.2, 1200
#: Exercise 09.2: the poor cooling [W/(m^2 K)], the ambient and the pre-warmed start [K].
_POOR_H, _AMBIENT_K, _PREWARMED_K = 10.0, 298.15, 308.15


def _ref_09_1():
    """|eta_2| [mV] where i_02(T) exp(-2 alpha_c2 F eta_2 / RT) does not depend on T."""
    from agecharge_edu.constants import F
    from agecharge_edu.plant.ageing import ACTIVATION_J_MOL
    from agecharge_edu.plant.cells import chen2020

    alpha = chen2020().side_reaction.alpha_c2
    return 1e3 * ACTIVATION_J_MOL["sei_rate"] / (2.0 * alpha * F)


def _loss_09_2(initial_K):
    import numpy as np

    from agecharge_edu.plant.dfn import DFN
    from agecharge_edu.plant.thermal import LumpedThermal

    thermal = LumpedThermal(ambient_K=_AMBIENT_K, h_W_m2K=_POOR_H, initial_K=initial_K)
    plant = DFN(thermal=thermal)
    current = _CHARGE_C_RATE * plant.cell.nominal_capacity_Ah
    return plant.simulate(np.full(_CHARGE_S, current), soc0=_CHARGE_SOC0).q_loss[-1]


def _ref_09_2():
    """The change of section 2's poor-cooling loss when the cell starts at 35 °C [%]."""
    return 100.0 * (_loss_09_2(_PREWARMED_K) / _loss_09_2(None) - 1.0)


#: The lecture's exercises, in order.
EXERCISES = [
    Exercise(
        "09.1",
        "Derive, then check. At a fixed eta_2 the side reaction's current density is "
        "i_2 = -i_02(T) exp(-2 alpha_c2 F eta_2 / (R T)), with i_02(T) = i_02(T_ref) "
        "exp(E/R (1/T_ref - 1/T)) and E = ACTIVATION_J_MOL['sei_rate'] (alpha_c2 = 0.5). "
        "Derive the |eta_2| at which the rate does not depend on the temperature: "
        "beyond it (eta_2 more negative) a warmer cell loses less at the same eta_2, "
        "short of it more. Then compute it, in mV.",
        "mV",
        _ref_09_1,
        abs=2.0,
        hint="write ln|i_2| as a function of 1/T at fixed eta_2 and set its slope to "
        "zero; the activation energy is in agecharge_edu.plant.ageing.ACTIVATION_J_MOL, "
        "alpha_c2 in chen2020().side_reaction, F in agecharge_edu.constants",
    ),
    Exercise(
        "09.2",
        "Predict, then verify. Section 2's charge with poor cooling (1.5C from SOC 0.2 "
        "for 20 min, h = 10 W/(m^2 K), ambient 25 °C), but the cell starts pre-warmed "
        "to 35 °C (LumpedThermal(..., initial_K=308.15)). Predict the sign of the change "
        "of the loss from what section 2 found. Then compute: by how many per cent does "
        "the loss of the charge (its trajectory's last q_loss) change against the start "
        "at 25 °C?",
        "%",
        _ref_09_2,
        abs=0.5,
        hint="two DFN(thermal=LumpedThermal(ambient_K=298.15, h_W_m2K=10.0, "
        "initial_K=...)).simulate(np.full(1200, 7.5), soc0=0.2) runs, initial_K None "
        "and 308.15; 100 (Q_warm / Q_25 - 1)",
    ),
    Discussion(
        "09.3",
        "The closed loop that follows the temperature re-plans every interval on the "
        "surrogate blended at the temperature it measures, and holds that blend for the "
        "whole horizon; the offline DFN optimum plans on the thermal plant itself. From "
        "the study's numbers (the loss at the target and the peak temperature of each) "
        "and the live point's trajectories, explain why the offline optimum holds back "
        "its current at first and heats the cell to the bound in the middle of the "
        "charge, why the loop cannot, and what the planner would need to foresee the "
        "heat (say which of its parts would change, and what it would cost).",
    ),
    Discussion(
        "09.4",
        "On this cell model a warmer cell loses less lithium in a fast charge, and the "
        "offline optimum heats the cell towards its temperature bound on purpose. What "
        "does the model leave out that a real cell's ageing at 45 °C would add, and what "
        "would that do to the study's ranking and to the case for a temperature bound?",
    ),
]
