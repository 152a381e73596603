"""Offline optimisation on the DFN: exact sensitivities and the SCP (paper §4.2)."""

import numpy as np
import pytest
from scipy.optimize import minimize

from agecharge_edu.charging.offline_dfn import (
    SCPSettings,
    offline_dfn,
    offline_dfn_star,
    sensitivities,
)
from agecharge_edu.charging.problem import ChargingProblem

RNG = np.random.default_rng(7)
CURRENTS = RNG.uniform(2.0, 9.0, 6)
DURATIONS = np.array([60.0, 45.0, 60.0, 30.0, 60.0, 50.0])


@pytest.fixture(scope="module")
def base(plant):
    return sensitivities(plant, CURRENTS, DURATIONS, soc0=0.3, substeps=3)


def test_sensitivities_match_central_differences(plant, base):
    h = 1e-4  # A: the truncation error is O(h^2) = 1e-8 relative
    for j in range(CURRENTS.size):
        e = np.zeros_like(CURRENTS)
        e[j] = h
        up = sensitivities(plant, CURRENTS + e, DURATIONS, 0.3, 3)
        down = sensitivities(plant, CURRENTS - e, DURATIONS, 0.3, 3)
        fd_q = (up.q_loss_Ah - down.q_loss_Ah) / (2 * h)
        fd_y = (up.outputs - down.outputs) / (2 * h)
        fd_s = (up.final_soc - down.final_soc) / (2 * h)
        assert base.d_q_loss[j] == pytest.approx(fd_q, rel=1e-6)
        assert base.d_final_soc[j] == pytest.approx(fd_s, rel=1e-6)
        scale = np.max(np.abs(fd_y), axis=0) + 1e-12
        np.testing.assert_array_less(
            np.max(np.abs(base.d_outputs[:, :, j] - fd_y), axis=0), 1e-6 * scale + 1e-12
        )


def test_sensitivities_are_causal_and_consistent(base):
    steps = 3 * np.arange(1, CURRENTS.size + 1)  # last step of each interval
    for i in range(CURRENTS.size - 1):
        # nothing before interval i+1 depends on its current
        assert np.all(base.d_outputs[: steps[i], :, i + 1] == 0.0)
    assert base.q_steps.sum() == pytest.approx(base.q_loss_Ah, rel=1e-12)
    np.testing.assert_allclose(base.d_q_steps.sum(axis=0), base.d_q_loss, rtol=1e-12)


def test_sensitivities_reject_bad_input(plant):
    with pytest.raises(ValueError, match="same length"):
        sensitivities(plant, [1.0, 2.0], [10.0])
    with pytest.raises(ValueError, match="substeps"):
        sensitivities(plant, [1.0], [10.0], substeps=0)


@pytest.fixture(scope="module")
def small():
    """A short charge where the plating bound is active: 0.5 -> 0.7 in 12 min."""
    return ChargingProblem(
        12 * 60.0,
        soc0=0.5,
        soc_final=0.7,
        n_intervals=8,
        output_bounds={"voltage": (None, 4.2), "sn_surf": (None, 0.76)},
    )


@pytest.fixture(scope="module")
def small_opt(plant, small):
    return offline_dfn(plant, small)


def test_offline_dfn_meets_the_bounds_and_beats_constant_current(plant, small, small_opt):
    info = small_opt.info
    assert info["violation_opt"] < 1e-6
    assert small_opt.final_soc == pytest.approx(0.7, abs=2e-3)
    cc = np.full(8, 0.2 * plant.capacity_Ah * 3600.0 / small.t_final_s)
    flat = sensitivities(plant, cc, small.interval_steps() * 1.0, 0.5, 2)
    assert flat.outputs[:, 2].max() > 0.765  # the constant current breaks the bound
    assert info["q_loss_opt_Ah"] < flat.q_loss_Ah
    assert np.all(np.diff(info["merit_history"]) < 0)


def test_offline_dfn_agrees_with_slsqp_on_the_same_model(plant, small, small_opt):
    """An independent NLP solver (SLSQP) on the same sensitivities finds the same optimum."""
    dur = small.interval_steps() * 1.0
    cache = {}

    def run(x):
        key = x.tobytes()
        if key not in cache:
            cache[key] = sensitivities(plant, x, dur, 0.5, 2)
        return cache[key]

    q0 = small_opt.info["q_loss_opt_Ah"]
    res = minimize(
        lambda x: run(x).q_loss_Ah / q0,
        small_opt.info["currents"] * 0.9 + 1.0,
        jac=lambda x: run(x).d_q_loss / q0,
        method="SLSQP",
        bounds=[(0.0, 20.0)] * 8,
        constraints=[
            {
                "type": "ineq",
                "fun": lambda x: (0.76 - run(x).outputs[:, 2]) * 100,
                "jac": lambda x: -run(x).d_outputs[:, 2, :] * 100,
            },
            {
                "type": "ineq",
                "fun": lambda x: (4.2 - run(x).outputs[:, 0]) * 100,
                "jac": lambda x: -run(x).d_outputs[:, 0, :] * 100,
            },
            {
                "type": "ineq",
                "fun": lambda x: [(run(x).final_soc - 0.7) * 1e3],
                "jac": lambda x: [run(x).d_final_soc * 1e3],
            },
        ],
        options={"maxiter": 200, "ftol": 1e-10},
    )
    assert res.success, res.message
    assert small_opt.info["q_loss_opt_Ah"] == pytest.approx(run(res.x).q_loss_Ah, rel=5e-3)


def test_offline_dfn_star_starts_from_a_given_profile(plant, small, small_opt):
    applied = np.repeat(small_opt.info["currents"], small.interval_steps())
    star = offline_dfn_star(plant, small, applied, settings=SCPSettings(max_iterations=3))
    assert star.strategy == "offline-dfn-star"
    assert star.info["q_loss_opt_Ah"] <= small_opt.info["q_loss_opt_Ah"] * (1 + 1e-3)
    with pytest.raises(ValueError, match="initial_currents must be a charge of the same problem"):
        offline_dfn_star(plant, small, initial_currents=applied[:-1])
