"""The worked solutions and model answers of lecture 05's exercises (teachers only)."""

from __future__ import annotations

#: Each numeric exercise's worked solution, by key.
WORKED = {
    "05.1": "Around the iterate eta_bar the term is alpha1 exp(alpha2 eta_bar) e^x, with "
    "x = alpha2 (eta2 - eta_bar). SQP's second-order model keeps 1 + x + x^2/2 of e^x, "
    "so its relative error is (1 + x + x^2/2) e^(-x) - 1, whatever alpha1 and eta_bar "
    "are. Here alpha2 = -2 alpha_c2 F / (R T) = -F / (R T) at alpha_c2 = 0.5 (the "
    "surrogate's alpha2) and the step lowers eta2 by 0.025 V, so x = 0.025 F / (R T), "
    "a little under 1: the side reaction speeds up as eta2 falls, and the model prices "
    "it short by about x^3/6 of the term. SCP keeps the term exact (an exponential cone): "
    "its model errs only by the linearisation of h(s) inside eta2.",
    "05.2": "The uncapped plan's peak current is its first interval's and exceeds 1C "
    "(plan.currents.max() / 5), so the cap cuts the optimum: the feasible set shrinks "
    "and the optimal cost cannot fall; it rises. It rises by a few per cent, not by a "
    "rounding, because at 70 min the first few intervals run above 1C (count them: "
    "(plan.currents > 5).sum()); the charge the cap takes out of them has to go in "
    "later, at a higher SOC where the loss rate is higher, and more of it against the "
    "voltage limit. The effect is the planner's, not its stopping rule's: re-planned "
    "with ShrinkingHorizonMPC(..., tol_soc=1e-5, tol_merit=1e-6, max_iterations=30) "
    "the number moves by far less than the check's tolerance. (At 90 min the uncapped "
    "plan exceeds 1C only in its first minutes, and the same change is a small "
    "fraction of this one, too close to the planner's tolerance to check; at 60 min "
    "it is about twice this one.) Lecture 07 shows the "
    "same on the DFN: Fig. 8 against Fig. 7.",
}

#: Each discussion's model answer, by key.
MODEL_ANSWERS = {
    "05.3": "One sample per interval lets the 1-s prediction go further over 4.2 V: compare "
    "plan.predicted.voltage.max() (and plan.violation['voltage']) of the two plans. "
    "Under a constant charging current the terminal voltage rises through the "
    "interval: the SOC (and the OCV) rise, and the surrogate's dynamic overpotential "
    "builds up towards its steady value after the current steps up. So the voltage "
    "is highest at the interval's end. One sample sits at the interval's midpoint "
    "(the quadrature takes the midpoints of q equal sub-intervals), so the plan can hold "
    "the midpoint at 4.2 V and let the second half of every interval climb above it; "
    "the optimiser even prefers it, because a higher current in the CV-like tail "
    "delivers the charge sooner. Two samples (at a quarter and three quarters) see "
    "closer to the end, and the plan's own 1-s prediction (plan.violation, and the "
    "inter-sample dip of lecture 08) measures what is left. The remedy is more "
    "samples, a margin that follows the measured dip, or a bound at the interval "
    "ends. The loss quadrature is the other side of the same choice: one sample "
    "prices eq. (13) at the midpoint only, a coarser quadrature of the 1-s sum.",
    "05.4": "For an exact l1 penalty the penalised problem's minimiser is the constrained one "
    "as soon as the weight exceeds the largest Lagrange multiplier of the constraints "
    "(the dual infinity norm, weight > max |lambda_i|; Nocedal & Wright, Numerical "
    "Optimization, Thm. 17.3): at the constrained optimum the penalty's subgradient "
    "then covers the multiplier, so no slack pays. A squared penalty w s^2 has zero "
    "slope at s = 0, so a small violation always lowers the cost by about lambda s - w "
    "s^2 > 0: it reaches the constrained optimum only as w -> infinity. The planner's "
    "violation weights are far above the loss's multipliers, so where a feasible plan "
    "exists it is the plan. With ce in [0.4, 1.6] at 60 min none exists: the subproblem "
    "stays feasible through the slacks, and the planner returns the plan that violates "
    "the window least in the weighted l1 sense (reported in plan.violation), instead of "
    "a solver status. A closed loop then always has a current to apply and keeps re- "
    "planning from the measured state; with hard bounds it would need a fallback "
    "invented at every infeasible re-plan, and a mismatch between surrogate and cell "
    "would make that happen often.",
}
