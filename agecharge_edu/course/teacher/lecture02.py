"""The worked solutions and model answers of lecture 02's exercises (teachers only)."""

from __future__ import annotations

#: Each numeric exercise's worked solution, by key.
WORKED = {
    "02.1": "Eq. (13) sums alpha1 exp(alpha2 eta2_k) over the steps. Shifting every "
    "eta2_k by -5 mV multiplies every term, hence the sum, by exp(-0.005 alpha2), "
    "whatever the charge: the relative error is exp(-0.005 alpha2) - 1. With "
    "alpha2 = -2 alpha_c2 F / (R T) (about -39 1/V for alpha_c2 = 0.5 at 298 K) it is "
    "about a fifth of the loss: a few millivolts of bias in the surrogate's eta2 "
    "cost more than its voltage error suggests.",
    "02.2": "The one-step-ahead prediction is what eq. (11) minimises: each step is "
    "corrected by the DFN's measured past outputs, so the errors of the slow "
    "dynamics never accumulate. In simulation the model feeds back its own past "
    "outputs, and a small error in a pole close to 1 grows over hundreds of "
    "steps. The eta2 row's own coefficient on eta2(k-1) is close to -1 (a pole near "
    "1), so one step ahead it mostly copies the measured eta2(k-1), and in "
    "simulation it carries every earlier error along. The ratio is well above 1: "
    "the identification criterion is not the error the controller sees. (The "
    "voltage row has no past voltage, only the other outputs' past values: try it, "
    "and explain why its two errors are alike.)",
}

#: Each discussion's model answer, by key.
MODEL_ANSWERS = {
    "02.3": "Least squares of y_k on y_{k-1} converges to cov(y_k, y_{k-1}) / var(y_{k-1}). "
    "Since v is white and independent of x, cov(y_k, y_{k-1}) = cov(x_k, x_{k-1}) = a "
    "var(x) and var(y) = var(x) + sigma_v^2, so a_hat -> a var(x) / (var(x) + "
    "sigma_v^2) = a / (1 + r) with r = sigma_v^2 / var(x): an attenuation towards zero "
    "(errors in the regressor, 'errors in variables'). The time constant tau = -dt / ln "
    "a shrinks: with a = 1 - dt / tau near 1, ln a_hat = ln a - ln(1 + r) ~ -dt / tau - "
    "r, so tau_hat ~ tau / (1 + r tau / dt). A slow mode (tau / dt of thousands at 1-s "
    "sampling) is shortened a lot by a tiny noise ratio, a fast one hardly: the bias is "
    "worst for the slow modes, and eq. (11)'s regressors are the measured past outputs, "
    "noise included. Prescribing the poles makes the regressors the inputs filtered by "
    "the known poles, which carry no output noise: the model is linear in its remaining "
    "parameters, its one-step prediction is its simulation, and least squares minimises "
    "the simulation (output) error with regressors uncorrelated with the noise, so the "
    "estimate is consistent.",
    "02.4": "Expect the voltage and eta2 to suffer most, and most on the pulsed charge. The table shows the DFN's "
    "one-second response per ampere falling with the C-rate (the Butler-Volmer "
    "kinetics make the kinetic overpotential an asinh of the current), while a "
    "linear direct term has one slope for every current. A least-squares fit "
    "averages that slope over the data, so it over-predicts the jump at high "
    "currents and under-predicts it at low ones. The smooth validation charge "
    "changes its current slowly, and the slow states partly absorb the averaged "
    "error; the pulsed charge jumps between 1.5C, 1C, 0.5C and rest every minute, "
    "so the instantaneous overpotential, where the asinh is most curved (near zero "
    "current), is exercised at every edge. The surface stoichiometries and the "
    "electrolyte are driven through the slow states and hardly change. Through "
    "eq. (13), a biased eta2 costs the loss model an exponential of the bias "
    "(Exercise 02.1). Verify it by identifying the design (a few minutes) and "
    "comparing the accuracy tables.",
}
