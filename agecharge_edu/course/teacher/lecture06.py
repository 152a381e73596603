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
    "06.3": "It does not, except at the shortest charge time: benchmarks/gap_split.py prints "
    "the corrected plan's excess above the eq. (13) plan's at every charge time from 80 "
    "min on, although its loss-model part (the corrected model optimised on the DFN's "
    "own dynamics) is smaller. So the corrected model is the better loss model and the "
    "worse planning model: its excess is in the dynamics part, the price of planning on "
    "the surrogate's eta2 and voltage instead of the DFN's. An optimiser ranks near- "
    "optimal charges by the loss model's gradients along the directions it can move, "
    "not by how well the model fits the loss values of the charges it was fitted on; "
    "the correction makes the loss steeper in the current (c_I, lecture 02's account of "
    "eq. (13)'s error), which weighs the surrogate's errors in eta2 more where the plan "
    "moves current, and an optimiser exploits exactly the errors its objective is most "
    "sensitive to. Eq. (13)'s errors instead are close to a common factor at one charge "
    "time (the mean current is fixed by t_f), so they shift every plan's price alike "
    "and leave the ranking nearly intact. This is why the toolkit, like the paper, "
    "keeps eq. (13) as the planners' default.",
}
