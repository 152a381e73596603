"""The fair strategies on the SOC-scheduled surrogate, judged on the DFN: within 1.5 % of
the DFN's own optimum and below the protocols, at equal delivered charge; the filter
behind them; the gap's parts."""

import numpy as np
import pytest

from agecharge_edu.charging.mpc import ShrinkingHorizonMPC
from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.protocols import cccv_for_time
from agecharge_edu.charging.strategies import charge
from agecharge_edu.estimation.designs import SurrogateEKF
from agecharge_edu.estimation.runs import estimate


@pytest.fixture(scope="module", params=[80.0, 120.0])
def charges(request, plant, scheduled):
    """The offline DFN optimum, the closed loop, the offline plan and MSCC at one t_f."""
    problem = ChargingProblem.from_minutes(request.param)
    return request.param, {
        "offline-dfn": charge("offline-dfn", plant, problem),
        "closed-loop": charge("closed-loop", plant, problem, gamma=0.999, surrogate=scheduled),
        "offline-surrogate": charge("offline-surrogate", plant, problem, surrogate=scheduled),
        "mscc": charge("mscc", plant, problem),
    }


def test_the_closed_loop_is_within_1_5_percent_of_the_dfn_optimum(charges):
    minutes, runs = charges
    optimum = runs["offline-dfn"]
    for name in ("closed-loop", "offline-surrogate"):
        run = runs[name]
        assert run.status == "ok", (minutes, name, run.status)  # equal delivered charge
        assert run.q_loss_Ah / optimum.q_loss_Ah - 1.0 < 0.015, (minutes, name)
        # ... and below the multi-stage protocol, by more than the comparison's noise (0.001
        # of SOC is about 0.3 % of the loss near the end of a charge)
        assert run.q_loss_Ah < 0.99 * runs["mscc"].q_loss_Ah, (minutes, name)
        assert max(run.max_violation.values()) < 1e-3  # within 1 mV of the DFN's bounds


def test_the_disturbance_observer_counts_the_soc_once_it_has_read_it_at_rest(
    plant, scheduled, surrogate
):
    """After the rest measurement the SOC is a consider state: the surrogate's errors at
    the start of the charge go to the disturbance, and the SOC is Coulomb counting."""
    run = cccv_for_time(plant, 67 * 60.0).trajectory
    for model in (scheduled, surrogate):
        est = estimate(model, run, gamma=0.999, design="disturbance", soc0_guess=0.3)
        charge_As = np.cumsum(np.diff(run.time) * run.current[1:])  # its last step is shorter
        counted = est.soc_est[0] + np.concatenate([[0.0], charge_As]) / (3600.0 * model.capacity_Ah)
        assert abs(est.soc_est[0] - 0.2) < 2e-3  # the rest voltage corrected the guess
        np.testing.assert_allclose(est.soc_est, counted, atol=1e-9)
        # the DFN's SOC lags the count only by the side reaction's charge
        assert abs(est.soc_est[-1] - run.soc[-1]) < 5e-4


def test_a_scheduled_surrogate_takes_only_the_disturbance_design(scheduled):
    for design in ("paper", "arx-forgetting", "coulomb"):
        with pytest.raises(ValueError, match="use design='disturbance'"):
            SurrogateEKF(scheduled, design)


@pytest.mark.parametrize("backend", ["daqp", "cvxpy"])
def test_the_planner_prices_the_loss_model_it_is_given(scheduled, backend):
    problem = ChargingProblem.from_minutes(100, n_intervals=25)
    plans = {}
    for loss in ("paper", "corrected"):
        mpc = ShrinkingHorizonMPC(scheduled, problem, loss=loss, backend=backend)
        plans[loss] = mpc.plan(scheduled.rest_state(0.2))
        # the plan's 1-s prediction prices its own loss model
        pred = scheduled.simulate(
            np.repeat(plans[loss].currents, mpc.steps), soc0=0.2, loss=loss
        ).q_loss[-1]
        assert plans[loss].q_loss_Ah == pytest.approx(pred, rel=1e-12)
    # eq. (13) prices the same charge 1.5-3 times higher than the corrected model
    assert 1.3 < plans["paper"].cost / plans["corrected"].cost < 3.5
    with pytest.raises(ValueError, match="loss must be one of"):
        ShrinkingHorizonMPC(scheduled, problem, loss="quadratic")
