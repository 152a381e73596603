"""The surrogate's EKF on the DFN plant (paper §4.3, Figs. 5-6)."""

import numpy as np
import pytest

from agecharge_edu.charging.protocols import cccv_for_time
from agecharge_edu.estimation.designs import SurrogateEKF
from agecharge_edu.estimation.filters import VoltageMap, noise_model, paper_filter
from agecharge_edu.estimation.runs import estimate, estimation_table, open_loop
from agecharge_edu.metrics import EstimateErrors, rmse


@pytest.fixture(scope="module")
def charge(plant):
    """The 67-min CC-CV charge of Figs. 5 and 6."""
    return cccv_for_time(plant, 67 * 60.0).trajectory


def test_default_noise_model_is_innovation_form(surrogate):
    Q, R, S = noise_model(surrogate)
    R6 = surrogate.arx.residual_covariance()
    assert R[0, 0] == pytest.approx(R6[0, 0])
    joint = np.block([[Q, S], [S.T, R]])
    assert np.min(np.linalg.eigvalsh(joint)) > -1e-15
    # all six innovations enter the ARX states, none the SOC; S carries the voltage's
    assert Q[0, 1:].max() == 0 and S[0, 0] == 0


def test_the_soc_process_noise_is_the_current_sensor_integrated(surrogate):
    """A current sensor of standard deviation ``sigma`` [A] adds the variance of its
    Coulomb count, ``(dt sigma / (3600 C_b))^2`` per step, to the SOC row of ``Q`` and
    nothing anywhere else; the default sensor is 10 mA."""
    Q0, R0, S0 = noise_model(surrogate, 0.0)
    assert Q0[0, 0] == 0.0  # no innovation enters the SOC row
    per_amp2 = (surrogate.dt / (3600.0 * surrogate.capacity_Ah)) ** 2
    for sigma in (0.01, 0.05):
        Q, R, S = noise_model(surrogate, sigma)
        assert Q[0, 0] == pytest.approx(sigma**2 * per_amp2, rel=1e-12)
        rest = Q - Q0
        rest[0, 0] = 0.0
        assert not np.any(rest)
        np.testing.assert_array_equal(R, R0)
        np.testing.assert_array_equal(S, S0)
    assert noise_model(surrogate)[0][0, 0] == pytest.approx(0.01**2 * per_amp2, rel=1e-12)
    with pytest.raises(ValueError, match="current_std_A"):
        noise_model(surrogate, -0.01)


def test_the_paper_filter_is_tuned_and_started_as_documented(surrogate):
    kf = paper_filter(surrogate, gamma=0.995, soc0=0.3, soc_std=0.05)
    Q, R, S = noise_model(surrogate)
    np.testing.assert_array_equal(kf.Q, Q)
    np.testing.assert_array_equal(kf.R, R)
    np.testing.assert_array_equal(kf.S, S)
    assert kf.gamma == 0.995 and kf.p == 1  # scalar forgetting, the voltage measured
    np.testing.assert_array_equal(kf.x_prior, surrogate.rest_state(0.3))
    assert kf.P_prior[0, 0] == 0.05**2
    np.testing.assert_array_equal(kf.P_prior[1:, 1:], Q[1:, 1:])
    # the EKF's output map: h_V and its slope at the SOC
    x = surrogate.rest_state(0.6)
    assert kf.output(x, 0.0)[0] == pytest.approx(surrogate.h(0.6)[0], abs=1e-15)
    ekf = SurrogateEKF(surrogate, "paper", gamma=0.995, soc0=0.3, soc_std=0.05)
    np.testing.assert_array_equal(ekf.kf.P_prior, kf.P_prior)
    with pytest.raises(ValueError, match="gamma"):
        paper_filter(surrogate, gamma=0.0)
    with pytest.raises(ValueError, match="soc_std"):
        paper_filter(surrogate, soc_std=0.0)
    with pytest.raises(ValueError, match="soc"):
        paper_filter(surrogate, soc0=1.2)


def test_soc_converges_from_a_wrong_start(surrogate, charge):
    """Start at SOC 0.35 when the truth is 0.2: within 0.02 after 10 min (gamma = 1)."""
    res = estimate(surrogate, charge, design="paper", gamma=1.0, soc0_guess=0.35)
    err = np.abs(res.soc_est - res.soc_true)
    assert err[0] == pytest.approx(0.15)
    assert np.all(err[charge.time >= 600] < 0.02), err[charge.time >= 600].max()


def test_a_shorter_last_step_is_counted_for_its_length(plant, surrogate, charge):
    """The CC-CV charge stops at SOC 0.9 between two samples (its last step is a
    fraction of a second): the estimate at its end counts that step's charge over its
    length, not over a whole ``dt``. So Coulomb counting from an exact start is wrong by
    exactly the charge the DFN's side reaction took, ``Q_l / C_b``."""
    steps = np.diff(charge.time)
    assert np.all(steps[:-1] == surrogate.dt) and 0.0 < steps[-1] < 0.1 * surrogate.dt
    side = charge.q_loss[-1] / surrogate.capacity_Ah
    for res in (estimate(surrogate, charge, design="disturbance"), open_loop(surrogate, charge)):
        assert res.final_soc_error == pytest.approx(side, rel=1e-6)
        assert len(res.soc_est) == len(charge.time)
        to_soc = steps[-1] * charge.current[-1] / (3600.0 * surrogate.capacity_Ah)
        assert res.soc_est[-1] - res.soc_est[-2] == pytest.approx(to_soc, rel=1e-9)
    res = estimate(surrogate, charge, design="paper", gamma=0.995)
    assert res.voltage_est[-1] == res.voltage_est[-2] and res.soc_std[-1] == res.soc_std[-2]


def test_a_trajectory_not_sampled_every_dt_is_refused(plant, surrogate):
    traj = plant.simulate(np.full(30, 5.0), soc0=0.3)
    from dataclasses import replace

    bad = replace(traj, time=np.r_[traj.time[:10], traj.time[10:] + 0.5])
    for run in (lambda: estimate(surrogate, bad), lambda: open_loop(surrogate, bad)):
        with pytest.raises(ValueError, match="trajectory must be sampled every dt"):
            run()
    whole = estimate(surrogate, traj, design="disturbance")  # no shorter last step
    assert len(whole.soc_est) == len(traj.time)


@pytest.mark.parametrize("gamma", [0.999, 0.995])
def test_forgetting_stays_finite_and_bounded(surrogate, charge, gamma):
    res = estimate(surrogate, charge, design="paper", gamma=gamma, soc0_guess=0.35)
    err = res.soc_est - res.soc_true
    print(
        f"gamma {gamma}: SOC error at 10 min {err[600]:+.4f}, max after {np.abs(err[600:]).max():.4f}"
    )
    assert np.all(np.isfinite(res.soc_est)) and np.all(np.isfinite(res.voltage_est))
    assert np.max(np.abs(err[600:])) < 0.1


def test_paper_claim_lower_gamma_tracks_voltage_better(surrogate, charge):
    """§4.3: as gamma falls the voltage is tracked better and the SOC worse.

    Here the voltage half holds at every step of gamma; the SOC half holds between
    gamma = 1 and 0.995 but not between 1 and 0.999 (lecture 04 reports it).
    """
    res = {g: estimate(surrogate, charge, design="paper", gamma=g) for g in (1.0, 0.999, 0.995)}
    assert isinstance(res[1.0], EstimateErrors)
    assert res[1.0].soc_rmse == rmse(res[1.0].soc_est, charge.soc)
    v = [res[g].voltage_rmse for g in (1.0, 0.999, 0.995)]
    assert v[0] > v[1] > v[2]
    assert res[0.995].soc_rmse > res[1.0].soc_rmse
    table = estimation_table([*res.values(), open_loop(surrogate, charge)])
    assert table.loc["open-loop surrogate", "voltage_rmse_mV"] > 5 * max(v) * 1e3


def test_the_voltage_map_is_the_surrogates_spline_to_the_bit(surrogate):
    """The EKF's float evaluation of ``h_V`` and ``dh_V/ds`` (one call for both) gives
    the numbers of ``surrogate.h`` and ``surrogate.dh``, in the grid and beyond it."""
    voltage = VoltageMap(surrogate)
    assert voltage.exact
    lo, hi = surrogate.soc_grid[0], surrogate.soc_grid[-1]
    socs = np.r_[np.random.default_rng(0).uniform(lo - 0.1, hi + 0.1, 500), surrogate.soc_grid]
    for s in socs:
        assert voltage(s) == (surrogate.h(s)[0], surrogate.dh(s)[0])
    assert all(np.isnan(voltage(np.nan)))


def test_the_ekf_step_is_the_documented_filter_on_the_surrogate(surrogate, charge):
    """Each design's step equals the filter written out with scipy's spline, Cholesky
    and the module's ``update`` / ``predict``, to the last bit."""
    from scipy.linalg import cho_factor

    from agecharge_edu.estimation.kalman import predict, update

    for design in ("paper", "arx-forgetting", "disturbance", "coulomb"):
        ekf = SurrogateEKF(surrogate, design, gamma=0.995, soc0=0.3)
        kf = ekf.kf
        x, P, count = kf.x_prior.copy(), kf.P_prior.copy(), 0.3
        to_soc = surrogate.dt / (3600.0 * surrogate.capacity_Ah)
        R_chol = cho_factor(kf.R)

        def g(x, kf=kf):
            out = np.zeros(kf.p)
            out[0] = surrogate.h(x[0])[0]
            return out

        def C_at(x, kf=kf):
            C = kf.C.copy()
            C[0, 0] += surrogate.dh(x[0])[0]
            return C

        for k in range(1, 300):
            current, volt = charge.current[k], charge.voltage[k]
            ekf.update(current, volt)
            y = np.array([volt, count]) if design == "coulomb" else np.array([volt])
            count += to_soc * current
            u = np.array([current])
            innovation = y - (kf.C @ x + kf.D @ u + g(x))
            x_post, P_post, _, _ = update(x, P, C_at(x), kf.R, innovation, kf.gamma)
            residual = y - (kf.C @ x_post + kf.D @ u + g(x_post))
            x, P = predict(
                x_post, P_post, kf.A, kf.B, u, kf.Q, kf.S, R_chol, C_at(x_post), residual
            )
            np.testing.assert_array_equal(kf.x_post, x_post)
            np.testing.assert_array_equal(kf.x_prior, x)
            np.testing.assert_array_equal(kf.P_prior, P)
