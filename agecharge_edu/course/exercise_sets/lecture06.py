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
        worked="Near the target the loss grows with the SOC at the marginal cost m = "
        "dQ_l/dSOC, the secant over the last 0.002 of SOC that loss_at_target reports "
        "(marginal_Ah). Stopping 0.002 later adds about 0.002 m, so the answer is "
        "100 x 0.002 x m / Q_l(0.9). Two charges can each be anywhere in the band, so "
        "their losses as made can differ by SOC_TOLERANCE x (m_a + m_b) for no reason of "
        "strategy: about twice this number, the threshold a comparison as made needs "
        "(sweep.table.verdict_threshold), and the reason to compare at exactly SOC 0.9.",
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
        worked="Step k's loss q_k = s.q_steps[k] and its gradient g_k = s.d_q_steps[k] "
        "give the SCP's model q_k exp(g_k . delta / q_k): exact in value and gradient at "
        "delta = 0. With delta = (1, 0, 0) A the prediction is 100 (sum_k q_k "
        "exp(g_k[0] / q_k) / s.q_loss_Ah - 1) per cent (solution() computes it). The DFN "
        "itself, sensitivities(plant, [9, 5, 3], [120] * 3, 0.3, 4).q_loss_Ah, changes by "
        "a little less; the linear prediction 100 s.d_q_loss[0] / s.q_loss_Ah by clearly "
        "less still, about three times further from the DFN than the model's. The side "
        "reaction grows exponentially with its overpotential, which rises with the "
        "current: a model "
        "exponential in the step follows it over steps of an ampere, where a linear one "
        "does not, which is what lets the SCP take long steps and still have the DFN "
        "accept them.",
    ),
    Discussion(
        "06.3",
        "Where a plain protocol (MSCC) beats the surrogate strategies, why can it? Check "
        "the table first: with the SOC-scheduled surrogate, does MSCC still beat any of "
        "them? Then, from the gap split of this lecture: why did it beat the paper's "
        "ARX's plan, and why not at every charge time?",
        "With the SOC-scheduled surrogate it no longer does: the lecture prints MSCC "
        "above the worst surrogate strategy at every charge time and scenario, by more "
        "than even the as-made threshold, and the surrogate strategies within a fraction "
        "of a per cent of the offline DFN. A protocol can beat an optimiser only when the "
        "optimiser optimises the wrong thing, and the gap split says what was wrong with "
        "the paper's ARX. Not mainly the loss model: eq. (13)'s part is measured on the "
        "DFN's own dynamics, so it is the same for both surrogates, and it is small "
        "beside the ARX's total excess. Lecture 02 gives eq. (13)'s error itself and how "
        "it depends on the current (section 'The loss model's error, eq. (13)'); what "
        "this lecture measures is only what that error costs an optimum on the DFN's "
        "dynamics. The rest, nearly all of the ARX's excess, is the dynamics: the ARX's "
        "eta2 and voltage along a charge are not the DFN's, so its plan keeps the wrong "
        "bound margins at the wrong time and spends current where the DFN pays most; its "
        "misranking column says how far it prefers its own plan to the DFN's optimum. "
        "Compare, at each charge time of the gap split, the ARX's total excess with "
        "MSCC's excess over the offline DFN (the verdicts' table): where the first is "
        "larger, from 80 min on, a three-stage CC that is near-constant and keeps away "
        "from the bounds beats a plan that is optimal for a model whose dynamics are off. "
        "At 60 min MSCC's own excess is the larger: there the optimum gains most over a "
        "protocol.",
    ),
]
