"""Lecture 06's exercises: the Pareto fronts."""

from __future__ import annotations

import functools

import numpy as np

from agecharge_edu.course.exercise_sets.base import Discussion, Exercise


@functools.lru_cache(maxsize=1)
def cccv_at_target():
    """CC-CV at 60 min on the DFN, and its loss at exactly SOC 0.9, computed once."""
    from agecharge_edu.charging.problem import ChargingProblem
    from agecharge_edu.charging.strategies import charge
    from agecharge_edu.course.exercise_sets._shared import plant

    result = charge("cccv", plant(), ChargingProblem.from_minutes(60.0))
    return result, result.loss_at_target(plant())


def _ref_06_1():
    # stopping at the top of the tolerance instead of at 0.9 costs, to first order, the
    # marginal cost of charge times the extra SOC
    from agecharge_edu.charging.result import SOC_TOLERANCE

    _, at = cccv_at_target()
    return 100.0 * SOC_TOLERANCE * at.marginal_Ah / at.q_loss_Ah


#: Lecture 06's three-interval profile (its sensitivity check and its SCP step): the
#: currents [A], each held this long [s], from this SOC, on this many DFN steps each.
PROFILE_A, PROFILE_S, PROFILE_SOC0, PROFILE_SUBSTEPS = (8.0, 5.0, 3.0), 120.0, 0.3, 4


@functools.lru_cache(maxsize=1)
def profile_sensitivities():
    """The DFN's run of lecture 06's three-interval profile, with its sensitivities."""
    from agecharge_edu.charging.offline_dfn import sensitivities
    from agecharge_edu.course.exercise_sets._shared import plant

    currents = np.array(PROFILE_A)
    return sensitivities(plant(), currents, np.full(3, PROFILE_S), PROFILE_SOC0, PROFILE_SUBSTEPS)


def _ref_06_2():
    # the SCP's convex model of the loss: every DFN step k as q_k exp(g_k . delta / q_k)
    s = profile_sensitivities()
    delta = np.array([1.0, 0.0, 0.0])
    model = float(np.sum(s.q_steps * np.exp(s.d_q_steps @ delta / s.q_steps)))
    return 100.0 * (model / s.q_loss_Ah - 1.0)


#: The lecture's exercises, in order.
EXERCISES = [
    Exercise(
        "06.1",
        "A charge counts as delivered anywhere within SOC_TOLERANCE = 0.002 of SOC 0.9. "
        "Predict, before computing it: had CC-CV at t_f = 60 min stopped at SOC 0.902, "
        "the top of the tolerance, instead of at 0.9, by how many per cent of its loss at "
        "SOC 0.9 would its loss as made be larger? Use the marginal cost of charge "
        "dQ_l/dSOC and the loss at SOC 0.9 that the lecture prints for that charge.",
        "%",
        _ref_06_1,
        rel=0.03,
        hint="to first order, the extra loss is (dQ_l/dSOC) x (extra SOC); divide by the "
        "loss at the target",
    ),
    Exercise(
        "06.2",
        "Predict with the SCP's convex model of the loss, before you simulate: by how many "
        "per cent does the DFN's loss of the lecture's three-interval profile (8, 5 and "
        "3 A for 120 s each from SOC 0.3, 4 DFN steps per interval: the object s of its "
        "first cell) change when the first current is raised by 1 A and the others are "
        "kept? Use each step's loss s.q_steps and its gradient s.d_q_steps. Then verify: "
        "run sensitivities at the new currents, and compare both with the linear "
        "prediction s.d_q_loss . delta.",
        "%",
        _ref_06_2,
        rel=0.01,
        hint="the model's loss is sum_k q_k exp(g_k . delta / q_k) with delta = (1, 0, 0) A; "
        "divide by sum_k q_k = s.q_loss_Ah",
    ),
    Discussion(
        "06.3",
        "Predict, then argue. Lecture 02's corrected loss model fits the DFN's own loss "
        "far better than eq. (13). Planned on it, does the SOC-scheduled surrogate land "
        "nearer the DFN's optimum than with eq. (13)? Predict before you run python "
        "benchmarks/gap_split.py, which splits that plan's excess as this lecture splits "
        "the others; then explain with the two parts of the split how a better fit of the "
        "loss can give a worse plan.",
    ),
]
