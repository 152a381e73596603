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
    "02.3": "Eq. (11) minimises the one-step-ahead error y_k - yhat_k, where yhat_k uses the "
    "measured past outputs. At a 1-s sampling time consecutive samples of a slow "
    "mode differ very little, so its effect on the one-step error is tiny: the "
    "criterion is dominated by the fast parts (the ohmic and kinetic response to "
    "current steps) and by the DFN's nonlinearity, and the coefficients of the slow "
    "modes are whatever fits those best. The regressors are also noisy versions of "
    "the outputs (the DFN's nonlinear, SOC-dependent residue plays the noise), and "
    "least squares with noisy lagged outputs as regressors is biased, pulling the "
    "poles: an error of 0.001 in a pole near 0.999 changes a 1000-s time constant "
    "by a factor of two, invisible one step ahead, large in simulation. Equivalently, "
    "the equation error is the output error filtered by A(q), a high-pass filter "
    "that weights high frequencies. With the poles prescribed, the model is a sum "
    "of known filtered inputs: states z_k = sum p^i (1 - p) beta I_(k-i) computed "
    "from the current alone, never from measured outputs. The prediction is then "
    "the simulation, linear in the remaining parameters (the input gains and the "
    "direct terms), so ordinary least squares minimises the simulation (output) "
    "error itself, with no bias from lagged outputs: an orthonormal-basis-function "
    "model. The price is the choice of the poles, made by hand (5, 60, 1000 s).",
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
