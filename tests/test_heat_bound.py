"""A plan's temperature and its bound (``charging.heat_bound``, ``output_bounds["temperature_K"]``).

The planner predicts the temperature with the surrogate's heat model over its
quadrature spans; that prediction is the heat model's own at 1 s (to the spans'
quadrature), its slope in the currents is the finite difference's, and a bound on it
is kept by both backends alike.
"""

import numpy as np
import pytest

from agecharge_edu.charging.mpc import ShrinkingHorizonMPC
from agecharge_edu.charging.problem import ChargingProblem, default_output_bounds
from agecharge_edu.plant.thermal import LumpedThermal
from agecharge_edu.surrogate.heat_model import HeatModel

pytestmark = pytest.mark.slow

START = (298.15, 0.0)


@pytest.fixture(scope="module")
def heat(scheduled):
    th = LumpedThermal(ambient_K=298.15, h_W_m2K=10.0)
    return HeatModel.from_surrogate(
        scheduled, 298.15, heat_capacity_J_K=th.heat_capacity_J_K,
        conductance_W_K=th.conductance_W_K, storage_J_A2=10.0, storage_time_s=300.0,
    )  # fmt: skip


def _problem(t_max=None, minutes=70, n=40):
    bounds = default_output_bounds()
    if t_max is not None:
        bounds["temperature_K"] = (None, t_max)
    return ChargingProblem.from_minutes(minutes, n_intervals=n, output_bounds=bounds)


def test_the_sampled_temperature_is_the_heat_models_own(scheduled, heat):
    """At the end of each quadrature span, the planner's temperature is the heat model's
    1-s prediction on the surrogate's 1-s voltage, to 0.05 K."""
    mpc = ShrinkingHorizonMPC(scheduled, _problem(330.0), heat_model=heat)
    x0 = scheduled.rest_state(0.2)
    plan = mpc.plan(x0, heat=START)
    live, T = mpc._temp.predict(mpc.model.predict(x0, 0, plan.currents), plan.currents, 0, START)[
        :2
    ]
    ends = np.round(np.cumsum(mpc.model.sample_weight_s)).astype(int)
    one_second = plan.outputs_1s["temperature_K"]
    assert one_second.max() > 298.15 + 8.0  # it warmed
    np.testing.assert_allclose(T, one_second[ends], rtol=0, atol=0.05)


@pytest.mark.parametrize("k", [0, 7])
def test_the_temperatures_slope_is_the_finite_differences(scheduled, heat, k):
    mpc = ShrinkingHorizonMPC(scheduled, _problem(330.0, n=20), heat_model=heat)
    model, temp = mpc.model, mpc._temp
    x0 = scheduled.rest_state(0.3)[model.states]
    currents = np.r_[np.zeros(k), np.linspace(6.0, 2.0, 20 - k)]
    start = (301.0, 20.0)
    lin = model.linearise(scheduled.rest_state(0.3), k, currents)
    t = temp.linearise(lin, x0, k, currents, start)
    h = 1e-4
    for i in range(k, 20, 4):
        up, down = currents.copy(), currents.copy()
        up[i] += h
        down[i] -= h
        rest = scheduled.rest_state(0.3)
        T_up = temp.predict(model.predict(rest, k, up), up, k, start)[1]
        T_down = temp.predict(model.predict(rest, k, down), down, k, start)[1]
        fd = (T_up - T_down) / (2 * h)
        np.testing.assert_allclose(t.jacobian[:, i - k], fd, rtol=1e-5, atol=1e-9)


def test_a_bound_that_binds_is_kept_by_both_backends(scheduled, heat):
    """Unbounded, a 70-min charge peaks near 311 K; bounded 0.6 K lower, the plan keeps
    the bound on its own prediction, still delivers, and loses more."""
    x0 = scheduled.rest_state(0.2)
    free = ShrinkingHorizonMPC(scheduled, _problem(330.0), heat_model=heat).plan(x0, heat=START)
    peak = float(free.outputs_1s["temperature_K"].max())
    bound = peak - 0.6
    plans = {}
    for backend in ("daqp", "cvxpy"):
        mpc = ShrinkingHorizonMPC(scheduled, _problem(bound), heat_model=heat, backend=backend)
        plans[backend] = plan = mpc.plan(x0, heat=START)
        assert plan.ok
        assert plan.outputs_1s["temperature_K"].max() <= bound + 0.05
        assert plan.violation["soc_final"] < 1e-6
        assert plan.q_loss_Ah > free.q_loss_Ah
    assert plans["cvxpy"].q_loss_Ah == pytest.approx(plans["daqp"].q_loss_Ah, rel=2e-3)


def test_a_temperature_bound_needs_its_heat_model_and_a_valid_start(scheduled, heat):
    with pytest.raises(ValueError, match="heat_model: a bound on temperature_K"):
        ShrinkingHorizonMPC(scheduled, _problem(310.0))
    mpc = ShrinkingHorizonMPC(scheduled, _problem(310.0, n=10), heat_model=heat)
    with pytest.raises(ValueError, match="heat must be"):
        mpc.plan(scheduled.rest_state(0.2), heat=(300.0, -1.0))
