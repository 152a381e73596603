"""Vectorised pieces of the closed loop against the plain loops they replace.

The inter-sample dip of a plan (``margins.intersample_dip``, on the 1-s outputs the plan
computes, ``Plan.outputs_1s``, against its full prediction, ``Plan.predicted``) and the scheduled
surrogate's first-order recursions (``Surrogate.propagate``, the states that share a pole
filtered together) are checked against loops written out here, interval by interval and
state by state.
"""

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from agecharge_edu.charging.margins import intersample_dip
from agecharge_edu.charging.mpc import ShrinkingHorizonMPC
from agecharge_edu.charging.problem import ChargingProblem, quadrature


def _dip_by_intervals(plan, problem, name="eta2"):
    """The dip interval by interval: each interval's 1-s minimum less its samples' (<= 0)."""
    interval, offset, _ = quadrature(problem)
    steps = problem.interval_steps()
    start = np.concatenate([[0], np.cumsum(steps)]) - np.sum(steps[: plan.k])
    y = np.asarray(getattr(plan.predicted, name), dtype=float)
    out = np.zeros(int(steps[plan.k :].sum()))
    for i in range(plan.k, steps.size):
        a, b = int(start[i]), int(start[i + 1])
        sampled = y[a + offset[interval == i] + 1]
        out[a:b] = min(float(np.min(y[a + 1 : b + 1]) - np.min(sampled)), 0.0)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("minutes, k", [(67, 0), (67, 41), (30, 99), (90, 7)])
def test_the_intersample_dip_is_the_interval_loop(scheduled, minutes, k):
    problem = ChargingProblem.from_minutes(minutes)
    mpc = ShrinkingHorizonMPC(scheduled, problem)
    x0 = scheduled.rest_state(problem.soc0 + 0.7 * k / problem.n_intervals * 0.7)
    with threadpool_limits(1):  # as a charge runs: one BLAS thread, the same numbers
        plan = mpc.plan(x0, k)
        dip = intersample_dip(plan, problem)  # from the plan's own 1-s outputs
        assert np.array_equal(dip, _dip_by_intervals(plan, problem))  # from its trajectory
        for name in ("voltage", "sn_surf"):  # any output, not only the plating one
            assert np.array_equal(
                intersample_dip(plan, problem, name), _dip_by_intervals(plan, problem, name)
            )
    assert dip.size == int(problem.interval_steps()[k:].sum()) and np.all(dip <= 0.0)


@pytest.mark.slow
def test_the_shared_pole_recursion_is_the_state_by_state_one(scheduled):
    poles = np.diag(scheduled.A)
    assert np.array_equal(scheduled.A, np.diag(poles)) and np.unique(poles).size < poles.size
    rng = np.random.default_rng(5)
    current = np.r_[np.full(300, 7.0), rng.uniform(-4.0, 9.0, 500), np.zeros(100)]
    x0 = scheduled.rest_state(0.3)
    x0[1:] = rng.normal(0.0, 0.05, x0.size - 1)
    got = scheduled.propagate(current, x0)
    soc = got[:, 0]
    drive = np.einsum(
        "kg,gnm,km->kn", scheduled.weights(soc[:-1]), scheduled.B, scheduled.inputs(current)
    )
    want = np.empty_like(got)
    want[0] = x0
    for k in range(current.size):  # x_{k+1} = A x_k + B(s_k) phi(I_k), one state at a time
        want[k + 1, 1:] = poles * want[k, 1:] + drive[k]
    want[:, 0] = soc
    assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want))


@pytest.mark.slow
@pytest.mark.parametrize("names", [("voltage",), ("voltage", "sn_surf"), ("ce0", "ceL"), ()])
def test_simulate_outputs_are_simulates_columns(scheduled, surrogate, names):
    rng = np.random.default_rng(11)
    current = np.r_[np.full(200, 8.0), rng.uniform(-3.0, 9.0, 700), np.zeros(50)]
    for model in (scheduled, surrogate):  # the blend of local models, and one LTI model
        x0 = model.rest_state(0.25)
        x0[1:] = rng.normal(0.0, 0.02, x0.size - 1)
        with threadpool_limits(1):
            full = model.simulate(current, x0=x0, loss="corrected")
            soc, outputs, q_loss = model.simulate_outputs(current, x0, names, "corrected")
        assert set(outputs) == {"eta2", *names}
        assert np.array_equal(soc, full.soc) and np.array_equal(q_loss, full.q_loss)
        for name, y in outputs.items():
            assert np.array_equal(y, getattr(full, name)), name
    with pytest.raises(ValueError, match="names"):
        scheduled.simulate_outputs(current, x0, ("temperature",))
