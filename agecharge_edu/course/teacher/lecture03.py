"""The worked solutions and model answers of lecture 03's exercises (teachers only)."""

from __future__ import annotations

#: Each numeric exercise's worked solution, by key.
WORKED = {
    "03.1": "At z = 1 the modal sum gives H(1) = d + sum_i r_i / (1 - lambda_i). The three "
    "poles at 1 (the SOC integrator, the lithium in the solid, the salt in the "
    "electrolyte) have no residue in ce0: a rest state's electrolyte is uniform at "
    "every SOC, so moving along the integrator does not change ce0. Dropped, the rest "
    "of the sum is finite. A step run for 5000 s or more (a few of the slowest "
    "time constants at SOC 0.2) gives the same number: the electrolyte's steady "
    "concentration drop at x = 0 for a 1 A charge.",
    "03.2": "A pole lambda = exp(-dt / tau) contributes a step response proportional to "
    "1 - lambda^k. With tau several hundred thousand seconds, after k = 3600 steps "
    "this is about 3600 / tau: about one percent, and the response is still a "
    "straight line in time, which is what an integrator gives. Over a charge the "
    "mode cannot be told from an integrator, so a model identified on charges "
    "(the ARX) cannot pin its time constant: one reason its slowest pole is no "
    "physical mode.",
    "03.4": "Write tan(mu) = mu as f(mu) = sin(mu) - mu cos(mu) = 0, smooth everywhere. "
    "Between the poles of tan, f changes sign once per branch: f(2 pi) = -2 pi < 0 and "
    "f(5 pi / 2) = 1 > 0, so mu_2 lies in (2 pi, 5 pi / 2), just below 5 pi / 2 "
    "(tan grows to meet the line mu there). Solve f = 0 on that interval (brentq). "
    "The mode decays as exp(-mu_2^2 D_n t / R_n^2), so its time constant is "
    "R_n^2 / (mu_2^2 D_n): R_n^2 / D_n (section 1 prints it) divided by mu_2^2, "
    "about three times mu_1^2, so about a third of the slowest particle mode's time "
    "constant, in the 10-100 s decade. The particle's modes form a ladder "
    "mu_k ~ (k + 1/2) pi falling off as 1/k^2: none of them is near the ARX's "
    "slowest pole.",
}

#: Each discussion's model answer, by key.
MODEL_ANSWERS = {
    "03.3": "A constant charging current adds lithium to the negative electrode at a constant "
    "rate forever: the SOC ramps, the open-circuit voltage follows it, so the "
    "voltage grows without bound. That is the pole at 1 with a residue dOCV/ds times "
    "ds/dI in the voltage. The electrolyte does not accumulate anything: at steady "
    "state lithium enters it in one electrode as fast as it leaves in the other, so "
    "its concentration profile settles to the steady solution of the transport "
    "equation, and the integrator's residue in ce0 is zero (a rest state's "
    "electrolyte is uniform at every SOC). The gain is SOC independent because at DC "
    "every particle must take the same share of the current: if one charged faster "
    "than its neighbours its surface OCV would drift away from theirs without "
    "bound, which the steady state does not allow. With a uniform pore-wall flux the "
    "electrolyte's steady profile depends only on transport (D_e, t+, porosity, "
    "thicknesses), not on the kinetics or the SOC. The SOC-dependent slow modes only "
    "set how long ce0 takes to get there.",
}
