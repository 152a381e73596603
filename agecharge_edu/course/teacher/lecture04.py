"""The worked solutions and model answers of lecture 04's exercises (teachers only)."""

from __future__ import annotations

_WORKED_04_3 = (
    "Measurement update with forgetting: Sigma = c^2 P + gamma R, L = P c / Sigma, P+ = "
    "(1 - L c) P / gamma = P gamma R / (Sigma gamma) = P R / (c^2 P + gamma R). With A = 1 "
    "and Q = 0 the next prior is P+, so a fixed point P > 0 solves c^2 P + gamma R = R: "
    "P = (1 - gamma) R / c^2, and there L = P c / (c^2 P + gamma R) = (1 - gamma) R / c / R "
    "= (1 - gamma) / c, whatever R. Evaluate c = surrogate.dh(0.8)[0], then (1 - 0.995) / c; "
    "the KalmanFilter on control.ss([[1]], [[1]], [[c]], [[0]], 1) with Q = 0, R = "
    "noise_model(surrogate)[1] and gamma = 0.995, updated a few thousand times, gives kf.L "
    "to many digits (p = c^2 P / R follows p -> p / (p + gamma), which converges at the "
    "rate gamma per step). Reading: the information 1 / P = c^2 / ((1 - gamma) R) is that "
    "of 1 / (1 - gamma) measurements, so forgetting keeps a window of about 1 / (1 - "
    "gamma) samples and the gain never falls below (1 - gamma) / c; at gamma = 1 P and L "
    "fall to zero and the estimate settles on what it has seen. In the paper's filter "
    "the ARX states are forgotten too and explain the same voltage, so its SOC keeps "
    "far less than this bound: the lecture's account shows its standard deviation "
    "growing along the charge at gamma = 0.995."
)

#: Each numeric exercise's worked solution, by key.
WORKED = {
    "04.1": "traj = plant.simulate(np.full(1800, 5.0), soc0=0.2); res = estimate(surrogate, "
    "traj, design='paper', gamma=1.0, soc0_guess=0.4); res.soc_est[-1]. The OCV slope makes the SOC "
    "observable from the voltage, so the wrong start is corrected within the first "
    "minutes, and the estimate ends near the true SOC (0.2 plus 2.5 A h over the "
    "window's capacity), off by what the surrogate's voltage error maps to through "
    "dh_V/ds, not by the 0.2 of the wrong start.",
    "04.2": "lin = surrogate.linearize(0.5); A, C = lin.A, lin.C[:1]; Q, R, S = "
    "noise_model(surrogate); P = scipy.linalg.solve_discrete_are(A.T, C.T, Q, R, "
    "s=S); std = sqrt(C P C^T + R). The filter's time update with S, "
    "P- = (A - S R^-1 C) P+ (A - S R^-1 C)^T + Q - S R^-1 S^T with P+ the ordinary "
    "measurement update, is the Riccati recursion with cross term S, so P_prior "
    "converges to its fixed point (running KalmanFilter gives the same to four "
    "digits within a few hundred steps; P itself converges slowly, its SOC entry "
    "like a random walk's). The innovation std is only slightly above sqrt(R): "
    "the ARX is in innovation form, so its one-step prediction error is nearly "
    "the identification residual; the rest is the uncertainty of the states the "
    "voltage does not see and of the SOC.",
    "04.3": _WORKED_04_3,
}

#: Each discussion's model answer, by key.
MODEL_ANSWERS = {
    "04.4": "Four. (1) The rest reading's own error: the reading weighs the rest voltage "
    "(the sensor's accuracy sigma_V, voltage_std_V) against the prior, so it is off by "
    "about sigma_V / (dh_V/ds) plus the small pull of a wrong prior (the lecture's "
    "start at SOC 0.35 shows the pull), constant over the charge. (2) A "
    "current-sensor bias b_I: counted every second, it adds b_I t / (3600 C_b), linear in "
    "time whatever the current. The charger measures b_I from the rest's current "
    "readings (Charger.rest, DriftFilter.at_rest) and subtracts it "
    "(Charger.observe). (3) A capacity error: the count divides the charge by C_b, so "
    "a relative error eps of the capacity makes the SOC's increase wrong by eps times "
    "that increase: it grows with the charge delivered. The drift filter "
    "(agecharge_edu.estimation.drift) learns the capacity from the SOC change "
    "between two rests against the charge counted between them, and carries it to "
    "the next charge (lecture 08). (4) The side reaction's charge, which the DFN's "
    "SOC loses and the count does not: Q_l / C_b, growing with the side reaction's "
    "rate over the charge; it is the design's whole final error from a true start in the "
    "lecture, and the next rest reading absorbs it. Why not correct them from the "
    "voltage: the SOC and a voltage disturbance are not jointly detectable (the rank "
    "test), so any correction would take the surrogate's voltage error for SOC, which "
    "is exactly the paper's filter's drift.",
}
