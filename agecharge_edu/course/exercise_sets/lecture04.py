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


def _ref_04_3():
    import control

    from agecharge_edu.estimation.filters import noise_model
    from agecharge_edu.estimation.kalman import KalmanFilter

    c = float(surrogate().dh(0.8)[0])
    R = noise_model(surrogate())[1]
    sys = control.ss([[1.0]], [[1.0]], [[c]], [[0.0]], 1.0)
    kf = KalmanFilter(sys, np.zeros((1, 1)), R, gamma=0.995)
    kf.reset([0.8], [[0.1**2]])
    for _ in range(5000):  # converges at the rate gamma per step
        kf.update(0.0, c * 0.8)
    return float(kf.L[0, 0])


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
    ),
    Exercise(
        "04.3",
        "Derive, then check: an SOC-only filter, s_{k+1} = s_k + (dt / 3600 C_b) I_k with no process "
        "noise (A = 1, Q = 0), measures y_k = c s_k + v_k (noise variance R) and forgets "
        "at gamma. Derive the prior variance P it settles to and its gain L = P c / (c^2 P "
        "+ gamma R) there, as formulas in gamma, c and R. Then evaluate L [1/V] for gamma "
        "= 0.995, c = dh_V/ds of the paper's surrogate at SOC 0.8 (surrogate.dh(0.8)) and "
        "R from noise_model(surrogate), and check your formula against the toolkit's "
        "KalmanFilter run on that scalar model for a few thousand steps.",
        "1/V",
        _ref_04_3,
        rel=0.002,
        hint="With forgetting, P+ = (1 - L c) P / gamma = P R / (c^2 P + gamma R); with A = 1 "
        "and Q = 0 the next prior is P+. Solve P = P R / (c^2 P + gamma R) for P > 0. To "
        "check: KalmanFilter(control.ss([[1.0]], [[1.0]], [[c]], [[0.0]], 1.0), "
        "np.zeros((1, 1)), R, gamma=0.995), then kf.L after many update(0.0, c s).",
    ),
    Discussion(
        "04.4",
        "The 'disturbance' design reads the SOC from the rest voltage, then only counts "
        "the measured current: no voltage during the charge corrects it. Name the errors "
        "of its SOC estimate that therefore stay uncorrected until the next rest, say how "
        "each grows over a charge (with time, with the charge delivered, or not at all), "
        "and what the toolkit does about each.",
    ),
]
