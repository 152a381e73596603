"""The Kalman filter with forgetting factor and cross-correlated noise."""

import control
import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

from agecharge_edu.estimation.kalman import KalmanFilter, MissingMeasurementWarning, OutputMap


def _system(seed=0, n=4, p=2):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    A *= 0.9 / np.max(np.abs(np.linalg.eigvals(A)))
    B = rng.normal(size=(n, 1))
    C = rng.normal(size=(p, n))
    D = rng.normal(size=(p, 1))
    G = rng.normal(size=(n + p, n + p))
    joint = G @ G.T / (n + p)  # [[Q, S], [S^T, R]], positive definite
    Q, S, R = joint[:n, :n], joint[:n, n:], joint[n:, n:]
    return control.ss(A, B, C, D, 1.0), Q, R, S


def _run(kf, steps, seed=1):
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        kf.update(rng.normal(size=kf.m), rng.normal(size=kf.p))


def test_gamma_one_reaches_the_dare_with_cross_correlation():
    sys, Q, R, S = _system()
    kf = KalmanFilter(sys, Q, R, S, gamma=1.0)
    kf.reset(np.zeros(4), 10 * np.eye(4))
    _run(kf, 400)
    P_dare = solve_discrete_are(sys.A.T, sys.C.T, Q, R, s=S)
    np.testing.assert_allclose(kf.P_prior, P_dare, rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(kf.P_prior, kf.P_prior.T)
    np.testing.assert_array_equal(kf.P_post, kf.P_post.T)


def test_without_cross_correlation_it_is_the_textbook_filter():
    sys, Q, R, _ = _system(seed=2)
    A, B, C, D = sys.A, sys.B, sys.C, sys.D
    kf = KalmanFilter(sys, Q, R)
    x, P = np.ones(4), np.eye(4)
    kf.reset(x, P)
    rng = np.random.default_rng(3)
    for _ in range(50):
        u, y = rng.normal(size=1), rng.normal(size=2)
        kf.update(u, y)
        # textbook (inverse-based) measurement update, then prediction
        K = P @ C.T @ np.linalg.inv(C @ P @ C.T + R)
        x_post = x + K @ (y - C @ x - D @ u)
        P_post = (np.eye(4) - K @ C) @ P
        x, P = A @ x_post + B @ u, A @ P_post @ A.T + Q
        np.testing.assert_allclose(kf.x_post, x_post, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(kf.P_post, P_post, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(kf.x_prior, x, rtol=1e-10, atol=1e-12)


def g(x):
    """A smooth output nonlinearity of the 4-state test system."""
    return np.array([0.1 * np.sin(x[0]), 0.05 * x[1] ** 2])


def dg(x):
    """Its Jacobian."""
    J = np.zeros((2, 4))
    J[0, 0], J[1, 1] = 0.1 * np.cos(x[0]), 0.1 * x[1]
    return J


def test_one_step_is_the_documented_equations():
    """The module docstring's filter, written out with inverses: forgetting, an output
    nonlinearity (linearised at the prior for the update, at the posterior for the
    prediction) and the same-step correlation ``S`` at once."""
    sys, Q, R, S = _system(seed=6)
    A, B, C, D = (np.asarray(M) for M in (sys.A, sys.B, sys.C, sys.D))

    gamma = 0.97
    kf = KalmanFilter(sys, Q, R, S, gamma=gamma, output_map=OutputMap(g, dg))
    rng = np.random.default_rng(7)
    x, P = rng.normal(size=4), 0.5 * np.eye(4)
    kf.reset(x, P)
    SRinv = S @ np.linalg.inv(R)
    for _ in range(30):
        u, y = rng.normal(size=1), rng.normal(size=2)
        kf.update(u, y)
        C_k = C + dg(x)  # measurement update, eqs. (19)-(21)
        Sigma = C_k @ P @ C_k.T + gamma * R
        L = P @ C_k.T @ np.linalg.inv(Sigma)
        x_post = x + L @ (y - C @ x - D @ u - g(x))
        P_post = (np.eye(4) - L @ C_k) @ P / gamma
        C_post = C + dg(x_post)  # time update, eqs. (22)-(23)
        x = A @ x_post + B @ u + SRinv @ (y - C @ x_post - D @ u - g(x_post))
        Abar = A - SRinv @ C_post
        P = Abar @ P_post @ Abar.T + Q - SRinv @ S.T
        np.testing.assert_allclose(kf.Sigma, Sigma, rtol=1e-10)
        np.testing.assert_allclose(kf.K, L, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(kf.x_post, x_post, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(kf.P_post, P_post, rtol=1e-8, atol=1e-12)
        np.testing.assert_allclose(kf.x_prior, x, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(kf.P_prior, P, rtol=1e-8, atol=1e-12)


def test_forgetting_inflates_the_covariance():
    sys, Q, R, S = _system(seed=4)
    P = {}
    for gamma in (1.0, 0.99, 0.95):
        kf = KalmanFilter(sys, Q, R, S, gamma=gamma)
        _run(kf, 300)
        P[gamma] = kf.P_prior
    for lo, hi in ((0.99, 1.0), (0.95, 0.99)):
        assert np.min(np.linalg.eigvalsh(P[lo] - P[hi])) > 0
    # forgetting = ordinary update on P_prior / gamma: same gain
    kf = KalmanFilter(sys, Q, R, S, gamma=0.9)
    kf.reset(np.zeros(4), np.eye(4))
    kf.update([0.0], [1.0, -1.0])
    P_inf = np.eye(4) / 0.9
    L = P_inf @ sys.C.T @ np.linalg.inv(sys.C @ P_inf @ sys.C.T + R)
    np.testing.assert_allclose(kf.K, L, rtol=1e-10)


def test_the_measurement_gain_is_L_and_K_is_the_same_array():
    """``kf.L`` is eq. (20)'s gain ``L_k``; ``kf.K``, its older name, is the same array."""
    sys, Q, R, S = _system(seed=6)
    kf = KalmanFilter(sys, Q, R, S, gamma=0.95)
    assert kf.L is kf.K and not np.any(kf.L)  # zero before the first update
    kf.reset(np.zeros(4), np.eye(4))
    kf.update([0.5], [1.0, -1.0])
    P = np.eye(4)
    L = P @ sys.C.T @ np.linalg.inv(sys.C @ P @ sys.C.T + 0.95 * R)
    np.testing.assert_allclose(kf.L, L, rtol=1e-10)
    assert kf.L is kf.K and kf.L.shape == (4, 2)


def test_missing_measurement_predicts_only():
    sys, Q, R, S = _system(seed=5)
    kf = KalmanFilter(sys, Q, R, S)
    kf.reset(np.ones(4), np.eye(4))
    x0 = kf.x_prior.copy()
    with pytest.warns(MissingMeasurementWarning):
        kf.update([0.5], [np.nan, 1.0])
    np.testing.assert_allclose(kf.x_post, x0)
    np.testing.assert_allclose(kf.x_prior, sys.A @ x0 + sys.B @ [0.5])
    assert np.all(np.isfinite(kf.P_prior))


@pytest.mark.parametrize("gamma", [0.0, -0.5, 1.01, np.nan])
def test_bad_gamma(gamma):
    sys, Q, R, S = _system()
    with pytest.raises(ValueError, match="gamma"):
        KalmanFilter(sys, Q, R, S, gamma=gamma)


def test_bad_covariances_and_shapes():
    sys, Q, R, S = _system()
    with pytest.raises(ValueError, match="Q must be symmetric"):
        KalmanFilter(sys, Q + np.triu(np.ones((4, 4)), 1), R)
    with pytest.raises(ValueError, match="Q must be positive semidefinite"):
        KalmanFilter(sys, -np.eye(4), R)
    with pytest.raises(ValueError, match="R must be positive definite"):
        KalmanFilter(sys, Q, np.zeros((2, 2)))
    with pytest.raises(ValueError, match="Q must be 4 x 4"):
        KalmanFilter(sys, np.eye(3), R)
    with pytest.raises(ValueError, match="R must be 2 x 2"):
        KalmanFilter(sys, Q, np.eye(3))
    with pytest.raises(ValueError, match="S must be 4 x 2"):
        KalmanFilter(sys, Q, R, np.ones((3, 2)))
    with pytest.raises(ValueError, match=r"\[\[Q, S\], \[S\^T, R\]\]"):
        KalmanFilter(sys, Q, R, 100 * np.ones((4, 2)))
    with pytest.raises(ValueError, match="discrete-time"):
        KalmanFilter(control.ss(sys.A, sys.B, sys.C, sys.D), Q, R)
    kf = KalmanFilter(sys, Q, R, S)
    with pytest.raises(ValueError, match="y_k must have 2"):
        kf.update([0.0], [1.0])
    with pytest.raises(ValueError, match="x0"):
        kf.reset(np.zeros(3), np.eye(4))


@pytest.mark.parametrize("gamma", [1.0, 0.97, "vector"])
@pytest.mark.parametrize("correlated", [True, False])
def test_the_fast_step_is_update_then_predict_to_the_bit(gamma, correlated):
    """``KalmanFilter.update`` precomputes ``S R^-1`` and friends and calls LAPACK
    directly; its numbers are those of the module's ``update`` and ``predict``
    functions (scipy's Cholesky), written out here, to the last bit."""
    from scipy.linalg import cho_factor

    from agecharge_edu.estimation.kalman import predict, update

    sys, Q, R, S = _system(seed=8)
    S = S if correlated else None
    A, B, C, D = (np.asarray(M) for M in (sys.A, sys.B, sys.C, sys.D))
    gamma = np.array([1.0, 0.99, 0.95, 0.9]) if gamma == "vector" else gamma

    calls = []

    def both(x):
        calls.append(1)
        return g(x), dg(x)

    kf = KalmanFilter(sys, Q, R, S, gamma=gamma, output_map=OutputMap(g, dg, both))
    rng = np.random.default_rng(9)
    x, P = rng.normal(size=4), 0.5 * np.eye(4)
    kf.reset(x, P)
    R_chol = cho_factor(R)
    for _ in range(40):
        u, y = rng.normal(size=1), rng.normal(size=2)
        kf.update(u, y)
        innovation = y - (C @ x + D @ u + g(x))
        x_post, P_post, L, Sigma = update(x, P, C + dg(x), R, innovation, gamma)
        residual = y - (C @ x_post + D @ u + g(x_post)) if correlated else None
        x, P = predict(x_post, P_post, A, B, u, Q, S, R_chol, C + dg(x_post), residual)
        for got, want in (
            (kf.innovation, innovation),
            (kf.Sigma, Sigma),
            (kf.K, L),
            (kf.x_post, x_post),
            (kf.P_post, P_post),
            (kf.x_prior, x),
            (kf.P_prior, P),
        ):
            np.testing.assert_array_equal(got, want)
    assert len(calls) == 40 * (2 if correlated else 1)  # g and dg/dx in one call per state


def test_a_plain_number_is_taken_as_a_one_entry_vector():
    sys, Q, R, S = _system(seed=10, p=1)
    a, b = KalmanFilter(sys, Q, R, S, gamma=0.99), KalmanFilter(sys, Q, R, S, gamma=0.99)
    for u, y in ((0.5, 1.0), (np.float64(-0.2), 3), (1, np.float64(0.1))):
        a.update(u, y)
        b.update([float(u)], np.array([float(y)]))
        np.testing.assert_array_equal(a.P_prior, b.P_prior)
        np.testing.assert_array_equal(a.x_prior, b.x_prior)
    with pytest.raises(ValueError, match="u_k must be 1 finite"):
        a.update(np.inf, 1.0)
    with pytest.raises(ValueError, match="u_k must be 1 finite"):
        a.update([1.0, 2.0], 1.0)
    with pytest.raises(ValueError, match="y_k must have 1"):
        a.update(1.0, [1.0, 2.0])
