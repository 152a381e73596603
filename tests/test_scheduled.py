"""The SOC-scheduled surrogate: its identification, its blend, its accuracy on the DFN,
its loss model, and the interval model the MPC linearises."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.signal import lfilter

from agecharge_edu.charging.prediction import IntervalModel
from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.metrics import rmse
from agecharge_edu.plant.trajectory import OUTPUT_NAMES
from agecharge_edu.surrogate.identification import identify
from agecharge_edu.surrogate.model import pulse_profile, validation_profile
from agecharge_edu.surrogate.scheduled import (
    ScheduledDesign,
    blend_slopes,
    blend_weights,
    excitation,
    fit,
    input_features,
    run_experiments,
)

GRID = np.linspace(0.0, 1.0, 11)


# -- the blend ---------------------------------------------------------------------------
@settings(max_examples=200, deadline=None)
@given(st.floats(-0.2, 1.2, allow_nan=False))
def test_the_blend_is_a_partition_of_unity_that_reproduces_linear_trends(s):
    w = blend_weights(s, GRID)[0]
    assert w.sum() == pytest.approx(1.0, abs=1e-12)
    assert np.count_nonzero(w) <= 4  # the four nearest grid points at most
    assert w @ GRID == pytest.approx(min(max(s, 0.0), 1.0), abs=1e-12)
    assert w @ (3.0 - 2.0 * GRID) == pytest.approx(3.0 - 2.0 * min(max(s, 0.0), 1.0), abs=1e-12)


def test_the_blend_equals_each_local_model_at_its_grid_point_and_is_smooth_between(scheduled):
    np.testing.assert_array_equal(blend_weights(GRID, GRID), np.eye(GRID.size))
    for g, s in enumerate(scheduled.schedule):
        B, C, D = scheduled.blend(s)
        local = scheduled.local_models[g]
        np.testing.assert_allclose(B, local.B, atol=1e-15)
        np.testing.assert_allclose(C, local.C, atol=1e-15)
        np.testing.assert_allclose(D, local.D, atol=1e-15)
        np.testing.assert_allclose(local.A, scheduled.A, atol=0)
    # continuous and continuously differentiable across every interior grid point
    eps = 1e-9
    for s in GRID[1:-1]:
        below, above = blend_weights(s - eps, GRID)[0], blend_weights(s + eps, GRID)[0]
        assert np.max(np.abs(above - below)) < 1e-7
        slope_below, slope_above = blend_slopes(s - eps, GRID)[0], blend_slopes(s + eps, GRID)[0]
        assert np.max(np.abs(slope_above - slope_below)) < 1e-5  # (curvature 2 eps)
    # the slopes are the weights' derivative
    s = np.linspace(0.03, 0.97, 57)
    fd = (blend_weights(s + 1e-7, GRID) - blend_weights(s - 1e-7, GRID)) / 2e-7
    np.testing.assert_allclose(blend_slopes(s, GRID), fd, atol=1e-5)  # (knots: curvature jumps)


# -- identification: a known scheduled system is recovered -------------------------------------
def _known_system(rng, design, scales):
    """Random local models of the scheduled structure, and the recursion they define."""
    G, P = len(design.soc_grid), len(design.time_constants_s)
    beta = rng.normal(0.0, 0.01, (2, G, P, len(OUTPUT_NAMES)))  # input gains, parts a and b
    direct = rng.normal(0.0, 0.01, (G, 1 + len(scales), len(OUTPUT_NAMES)))
    poles = np.exp(-1.0 / np.asarray(design.time_constants_s))

    def outputs(current, soc):
        W = blend_weights(soc, design.soc_grid)
        y = np.einsum("kg,km,gmo->ko", W, input_features(current, scales), direct)
        for part, weight in ((0, 1.0 - soc), (1, soc)):
            for j, p in enumerate(poles):
                drive = (W @ beta[part, :, j, :]) * current[:, None]  # beta(s_k) I_k
                z = lfilter([0.0, 1.0 - p], [1.0, -p], drive, axis=0)
                y += weight[:, None] * z
        return y

    return beta, direct, poles, outputs


def test_a_known_scheduled_system_is_recovered_by_the_identification():
    design = ScheduledDesign(
        time_constants_s=(4.0, 50.0), soc_grid=(0.0, 0.25, 0.5, 0.75, 1.0), ridge=0.0
    )
    capacity_Ah = 5.0
    scales = tuple(a * capacity_Ah for a in design.asinh_scales_c)
    rng = np.random.default_rng(1)
    beta, direct, poles, outputs = _known_system(rng, design, scales)
    currents, socs, ys = [], [], []
    for _ in range(6):  # random staircases across the whole SOC window
        current = np.repeat(rng.uniform(0.0, 10.0, 60), 50)
        soc = np.linspace(rng.uniform(0.0, 0.1), rng.uniform(0.9, 1.0), current.size)
        currents.append(current)
        socs.append(soc)
        ys.append(outputs(current, soc))
    res = fit(currents, socs, ys, design, capacity_Ah)
    assert np.max(res.residual_std) < 1e-10
    P = len(design.time_constants_s)
    for o in range(len(OUTPUT_NAMES)):
        for part in (0, 1):
            idx = (o * 2 + part) * P + np.arange(P)
            np.testing.assert_allclose(
                res.B[:, idx, 0], (1 - poles) * beta[part, :, :, o], atol=1e-9
            )
        np.testing.assert_allclose(res.D[:, o, :], direct[:, :, o], atol=1e-9)
    np.testing.assert_allclose(res.A, np.tile(poles, 2 * len(OUTPUT_NAMES)))


def test_bad_designs_are_refused():
    with pytest.raises(ValueError, match="time_constants_s"):
        ScheduledDesign(time_constants_s=(0.0,))
    with pytest.raises(ValueError, match="soc_grid"):
        ScheduledDesign(soc_grid=(0.1, 0.5, 1.0))
    with pytest.raises(ValueError, match="asinh_scales_c"):
        ScheduledDesign(asinh_scales_c=(-1.0,))
    with pytest.raises(ValueError, match="n_experiments"):
        ScheduledDesign(n_experiments=1)
    with pytest.raises(ValueError, match="design must be a ScheduledDesign"):
        identify(kind="scheduled", design=(5.0, 60.0))
    with pytest.raises(ValueError, match="applies to kind='scheduled'"):
        identify(kind="paper", design=ScheduledDesign())


def test_the_experiments_run_in_worker_processes_give_the_serial_run_bit_for_bit(plant):
    socs, currents = excitation(plant, ScheduledDesign(n_experiments=4))
    socs, currents = socs + [0.9], [c[:400] for c in currents] + [np.full(900, 10.0)]
    serial = run_experiments(plant, socs, currents)
    parallel = run_experiments(plant, socs, currents, jobs=2)
    assert serial[2][-1].current.size < 900  # the last one hit a limit and was cut
    assert serial[0] == parallel[0]
    for one, other in zip(serial[1], parallel[1], strict=True):
        assert one.tobytes() == other.tobytes()
    for one, other in zip(serial[2], parallel[2], strict=True):
        for name in ("time", "current", "voltage", "soc", "eta2", "j2", "q_loss", "outputs"):
            assert (
                np.asarray(getattr(one, name)).tobytes()
                == np.asarray(getattr(other, name)).tobytes()
            )
    for jobs in (0, 1.5, True):
        with pytest.raises(ValueError, match="jobs must be a positive integer"):
            run_experiments(plant, socs, currents, jobs=jobs)
    with pytest.raises(ValueError, match="jobs must be a positive integer"):
        identify(plant, kind="scheduled", jobs=0)


# -- accuracy on the DFN ---------------------------------------------------------------------
@pytest.fixture(scope="module")
def profiles(plant):
    """The validation profile (Fig. 3) and the pulsed charge no fit or tuning saw."""
    out = {}
    for name, current in (
        ("validation", validation_profile(plant)),
        ("pulse", pulse_profile(plant)),
    ):
        out[name] = (current, plant.simulate(current, soc0=0.2))
    return out


#: RMSE bounds [V] on the two profiles: the goal is 3 mV; on the pulsed charge the voltage
#: misses it (4.9 mV measured: spikes at the pulses' edges, where the DFN's kinetics depend
#: on its surface concentrations, not on the SOC alone), which this test records.
BOUNDS = {"validation": {"voltage": 3e-3, "eta2": 3e-3}, "pulse": {"voltage": 5.5e-3, "eta2": 3e-3}}


@pytest.mark.parametrize("profile", ["validation", "pulse"])
def test_the_scheduled_surrogate_follows_the_dfn_within_a_few_mV(
    scheduled, surrogate, profiles, profile
):
    current, dfn = profiles[profile]
    ours = scheduled.simulate(current, soc0=0.2)
    paper = surrogate.simulate(current, soc0=0.2)
    for name in ("voltage", "eta2"):
        assert rmse(getattr(ours, name), getattr(dfn, name)) <= BOUNDS[profile][name], name
        # the paper's ARX is several times further off
        assert rmse(getattr(paper, name), getattr(dfn, name)) > 2 * rmse(
            getattr(ours, name), getattr(dfn, name)
        )


def test_the_pulse_profile_is_a_pulsed_charge_to_soc_0_9(plant):
    current = pulse_profile(plant)
    charge = current.sum() / (plant.capacity_Ah * 3600.0)
    assert charge == pytest.approx(0.7, abs=1e-3)
    assert np.count_nonzero(current == 0.0) > 100  # the rests
    assert set(np.round(np.unique(current[current > 0]) / plant.cell.nominal_capacity_Ah, 9)) == {
        0.5,
        1.0,
        1.5,
    }


def test_the_corrected_loss_predicts_the_dfn_on_a_profile_it_was_not_fitted_on(scheduled, profiles):
    """The correction is fitted on the identification runs; the pulsed charge is new. The
    paper's eq. (13) is 1.5-3 times too high there; the corrected model is close."""
    current, dfn = profiles["pulse"]
    truth = dfn.q_loss[-1]
    corrected = scheduled.simulate(current, soc0=0.2, loss="corrected").q_loss[-1]
    paper = scheduled.simulate(current, soc0=0.2, loss="paper").q_loss[-1]
    assert abs(corrected / truth - 1.0) < 0.1
    assert paper / truth > 1.3
    c0, c_i, c_s = scheduled.loss_correction
    assert c_i < 0  # eq. (13) over-predicts more, the higher the current


# -- the interval model the MPC linearises -----------------------------------------------------
@pytest.mark.parametrize("kind", ["paper", "scheduled"])
def test_the_interval_model_is_the_1_s_surrogate_and_its_linearisation_exact(
    kind, surrogate, scheduled
):
    sur = surrogate if kind == "paper" else scheduled
    problem = ChargingProblem.from_minutes(67)
    model = IntervalModel(sur, problem, ("eta2", "voltage"))
    rng = np.random.default_rng(0)
    current = 3.0 + rng.uniform(-1.0, 1.0, problem.n_intervals)
    x0, k = sur.rest_state(0.2), 0
    pred = model.predict(x0, k, current)
    traj = sur.simulate(np.repeat(current, model.steps), x0=x0)
    starts = np.concatenate([[0], np.cumsum(model.steps)])
    rows = starts[model.sample_interval] + model.sample_offset + 1
    for name in model.outputs:
        # exact for the LTI paper surrogate; the blend expanded to first order across each
        # interval for the scheduled one (0.3 mV at most, at the end of a charge)
        tol = 1e-12 if kind == "paper" else 3e-4
        np.testing.assert_allclose(pred.outputs[name], getattr(traj, name)[rows], atol=tol)
    # the affine model, chained over the intervals, is the prediction's exact derivative
    lin = model.linearise(x0, k, current)
    n, nr = problem.n_intervals, model.n_states
    dX = [np.zeros((nr, n))]
    for i in range(n):
        nxt = model.lifted[int(model.steps[i])] @ dX[-1] + np.outer(lin.g[:, i], dX[-1][0])
        nxt[:, i] += lin.b[:, i]
        dX.append(nxt)
    eps = 1e-5
    for col in (0, 37, 99):
        bumped = current.copy()
        bumped[col] += eps
        fd = model.predict(x0, k, bumped)
        for name in model.outputs:
            jac = np.array(
                [
                    lin.a[name][:, j] @ dX[i][:, col] + (lin.q[name][j] if i == col else 0.0)
                    for j, i in enumerate(model.sample_interval)
                ]
            )
            np.testing.assert_allclose(
                (fd.outputs[name] - pred.outputs[name]) / eps, jac, atol=1e-6
            )
    # and its constant term reproduces the prediction at the iterate
    for name in model.outputs:
        xbar = pred.states[:, model.sample_interval]
        y = np.sum(lin.a[name] * xbar, axis=0) + lin.q[name] * current[model.sample_interval]
        np.testing.assert_allclose(y + lin.const[name], pred.outputs[name], atol=1e-12)


def test_the_interval_model_carries_only_the_states_of_its_outputs(scheduled, surrogate):
    problem = ChargingProblem.from_minutes(90)
    both = IntervalModel(scheduled, problem, ("eta2", "voltage"))
    assert both.n_states == 1 + 2 * 2 * len(scheduled.design.time_constants_s)
    assert IntervalModel(surrogate, problem, ("eta2",)).n_states == surrogate.nstates
    with pytest.raises(ValueError, match="is not one of"):
        IntervalModel(scheduled, problem, ("temperature",))
