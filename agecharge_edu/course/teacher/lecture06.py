"""The worked solutions and model answers of lecture 06's exercises (teachers only)."""

from __future__ import annotations

#: Each numeric exercise's worked solution, by key.
WORKED = {
    "06.1": "Near the target the loss grows with the SOC at the marginal cost m = "
    "dQ_l/dSOC, the secant over the last 0.002 of SOC that loss_at_target reports "
    "(marginal_Ah). Stopping 0.002 later adds about 0.002 m, so the answer is "
    "100 x 0.002 x m / Q_l(0.9). Two charges can each be anywhere in the band, so "
    "their losses as made can differ by SOC_TOLERANCE x (m_a + m_b) for no reason of "
    "strategy: about twice this number, the threshold a comparison as made needs "
    "(sweep.table.verdict_threshold), and the reason to compare at exactly SOC 0.9.",
    "06.2": "Step k's loss q_k = s.q_steps[k] and its gradient g_k = s.d_q_steps[k] "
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
}

#: Each discussion's model answer, by key.
MODEL_ANSWERS = {
    "06.3": "With the SOC-scheduled surrogate it no longer does: the lecture prints MSCC "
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
}
