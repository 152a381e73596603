"""A planner that follows the temperature: ``ShrinkingHorizonMPC.retarget``.

A planner built on the blend at one temperature and retargeted to the blend at another
plans what a planner built on the second would: the same currents bit for bit with
the condensed backend, to the solver's tolerance with the cvxpy reference.
"""

from dataclasses import replace

import numpy as np
import pytest

from agecharge_edu.charging.mpc import ShrinkingHorizonMPC
from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.surrogate.thermal import thermal_surrogate

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def blends(scheduled, scheduled_10c):
    """Two blends of the 10 and 25 °C models (identified once per session)."""
    models = thermal_surrogate()
    return models.at(285.15), models.at(295.15)


@pytest.mark.parametrize("backend", ["daqp", "cvxpy"])
def test_a_retargeted_planner_plans_as_one_built_on_the_new_surrogate(blends, backend):
    cold, warm = blends
    problem = ChargingProblem.from_minutes(60, n_intervals=30)
    moved = ShrinkingHorizonMPC(cold, problem, backend=backend)
    before = moved.plan(cold.rest_state(problem.soc0))
    moved.retarget(warm)
    fresh = ShrinkingHorizonMPC(warm, problem, backend=backend)
    x0 = warm.rest_state(problem.soc0)
    a, b = moved.plan(x0), fresh.plan(x0)
    assert a.ok and b.ok
    if backend == "daqp":
        np.testing.assert_array_equal(a.currents, b.currents)
        assert a.q_loss_Ah == b.q_loss_Ah
    else:
        np.testing.assert_allclose(a.currents, b.currents, rtol=0, atol=2e-3)
        assert a.q_loss_Ah == pytest.approx(b.q_loss_Ah, rel=1e-4)
    # and the temperature mattered, or this compared nothing
    assert abs(before.q_loss_Ah - a.q_loss_Ah) > 0.05 * a.q_loss_Ah


def test_a_retarget_refuses_a_surrogate_of_another_structure(blends):
    cold, _ = blends
    problem = ChargingProblem.from_minutes(60, n_intervals=20)
    mpc = ShrinkingHorizonMPC(cold, problem)
    with pytest.raises(ValueError, match="same state basis"):
        mpc.retarget(replace(cold, A=0.5 * cold.A))
    with pytest.raises(ValueError, match="must be a Surrogate"):
        mpc.retarget("warm")
