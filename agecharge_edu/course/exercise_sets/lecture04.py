"""Lecture 04's exercises: the state observer."""

from __future__ import annotations

import functools

import numpy as np

from agecharge_edu.course.exercise_sets._shared import plant, surrogate
from agecharge_edu.course.exercise_sets.base import Discussion, Exercise


@functools.lru_cache(maxsize=1)
def _wrong_start():
    from agecharge_edu.estimation.runs import estimate

    traj = plant().simulate(np.full(1800, 5.0), soc0=0.2)
    return estimate(surrogate(), traj, design="paper", gamma=1.0, soc0_guess=0.4)


def _ref_04_1():
    return float(_wrong_start().soc_est[-1])


def _ref_04_2():
    import scipy.linalg

    from agecharge_edu.estimation.filters import noise_model

    lin = surrogate().linearize(0.5)
    A, C = np.asarray(lin.A), np.asarray(lin.C[:1])
    Q, R, S = noise_model(surrogate())
    P = scipy.linalg.solve_discrete_are(A.T, C.T, Q, R, s=S)
    return 1e3 * float(np.sqrt(C @ P @ C.T + R)[0, 0])


#: The lecture's exercises, in order.
EXERCISES = [
    Exercise(
        "04.1",
        "Predict first, then verify: charge the DFN at 5 A for 30 min from SOC 0.2 and run "
        "the EKF (gamma = 1) on it, started wrongly at SOC 0.4. Coulomb counting from that "
        "start would end 0.2 too high. What SOC does the EKF estimate at the end?",
        "-",
        _ref_04_1,
        abs=0.005,
        hint="agecharge_edu.estimation.runs.estimate(surrogate, trajectory, 'paper', soc0_guess, gamma=1)",
        worked="traj = plant.simulate(np.full(1800, 5.0), soc0=0.2); res = estimate(surrogate, "
        "traj, design='paper', gamma=1.0, soc0_guess=0.4); res.soc_est[-1]. The OCV slope makes the SOC "
        "observable from the voltage, so the wrong start is corrected within the first "
        "minutes, and the estimate ends near the true SOC (0.2 plus 2.5 A h over the "
        "window's capacity), off by what the surrogate's voltage error maps to through "
        "dh_V/ds, not by the 0.2 of the wrong start.",
    ),
    Exercise(
        "04.2",
        "Predict first: on the surrogate linearised at SOC 0.5 (surrogate.linearize(0.5), "
        "its voltage row as the measurement), with gamma = 1 and the noise_model's Q, R "
        "and S, is the standard deviation of the converged voltage innovation above or "
        "below sqrt(R), and by much? Then compute it [mV]: the prior covariance P_prior "
        "converges to the solution of the discrete algebraic Riccati equation with the "
        "cross term S.",
        "mV",
        _ref_04_2,
        rel=0.001,
        hint="scipy.linalg.solve_discrete_are(A.T, C.T, Q, R, s=S) is the converged "
        "P_prior; the innovation's variance is C P C^T + R (gamma = 1). Or run "
        "KalmanFilter(sys, Q, R, S) for a few hundred steps and read sqrt(kf.Sigma)",
        worked="lin = surrogate.linearize(0.5); A, C = lin.A, lin.C[:1]; Q, R, S = "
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
    ),
    Discussion(
        "04.3",
        "Show that forgetting is prior inflation: the measurement update with forgetting "
        "factor gamma (Sigma = C P C^T + gamma R, L = P C^T Sigma^-1, P+ = (I - L C) P / "
        "gamma in its Joseph form) is an ordinary Kalman update on the prior covariance "
        "P' = P / gamma. What does that say about Q, and how does it differ from Simon's "
        "fading-memory filter?",
        "Substitute P = gamma P'. Then Sigma = gamma C P' C^T + gamma R = gamma (C P' C^T + "
        "R) = gamma Sigma', and L = gamma P' C^T (gamma Sigma')^-1 = P' C^T Sigma'^-1 = L': "
        "the gain, and hence the posterior mean x+ = x- + L e, are those of an ordinary "
        "update with prior P'. The covariance: (I - L C) P / gamma = (I - L' C) P', the "
        "ordinary posterior of P'; in Joseph form (I - L C) P (I - L C)^T / gamma + L R L^T "
        "= (I - L' C) P' (I - L' C)^T + L' R L'^T, the ordinary Joseph form of P'. So every "
        "step divides the prior by gamma before an ordinary update: the filter behaves as "
        "if its prediction were 1/gamma times less certain than computed, and leans on the "
        "measurement. Since P- = A P+ A^T + Q (plus the S terms), the whole prior is "
        "inflated, Q included: it is equivalent to an ordinary filter with A P+ A^T / gamma "
        "and Q / gamma. Simon's fading-memory filter (2006, sec. 7.4) inflates only "
        "alpha^2 A P+ A^T and adds Q unscaled; the two coincide with alpha^2 = 1/gamma when "
        "Q = 0. Only the innovation covariance reported, Sigma = gamma Sigma', differs by "
        "the factor gamma. At gamma < 1 the information about slow states (the SOC) is "
        "thrown away every step, which is why the SOC estimate follows the voltage "
        "residual more as gamma falls.",
    ),
]
