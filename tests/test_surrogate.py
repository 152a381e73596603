"""The surrogate: h(s), the identified ARX, eq. (12), validation (Fig. 3) and caching."""

import control
import numpy as np
import pytest

from agecharge_edu.plant.trajectory import OUTPUT_NAMES
from agecharge_edu.surrogate.identification import excitation, identify
from agecharge_edu.surrogate.model import PAPER_ORDERS, ARXOrders, validation_profile
from agecharge_edu.surrogate.validation import validate


@pytest.fixture(scope="session")
def cache(surrogate_cache):
    return surrogate_cache


@pytest.fixture(scope="session")
def validation(surrogate, plant):
    return validate(surrogate, plant)


def test_paper_orders_are_eq_24():
    # transcribed from the paper's eq. (24), rows/columns [V, eta2, sn, sp, ce0, ceL]
    eq24 = "011111 011101 011010 010210 011011 010111"
    na = np.array([[int(c) for c in row] for row in eq24.split()])
    np.testing.assert_array_equal(np.array(PAPER_ORDERS.na), na)
    assert np.all(na[:, 0] == 0)  # the voltage feeds no other output
    assert PAPER_ORDERS.nb == (2, 2, 2, 2, 1, 1)


def test_h_is_the_equilibrium_map(surrogate, plant):
    for soc in (0.137, 0.5, 0.861):
        rest = plant.rest_outputs(plant.initial_state(soc)).vector
        np.testing.assert_allclose(surrogate.h(soc), rest, atol=2e-5)
    np.testing.assert_allclose(surrogate.h(0.4)[0], plant.cell.ocv(0.4), atol=2e-5)
    # dh is the derivative of h
    s, eps = 0.55, 1e-6
    fd = (surrogate.h(s + eps) - surrogate.h(s - eps)) / (2 * eps)
    np.testing.assert_allclose(surrogate.dh(s), fd, rtol=1e-5, atol=1e-9)
    assert surrogate.h(np.array([0.3, 0.4])).shape == (2, 6)
    # and the higher derivatives of the cubic spline (zero from the fourth on)
    fd2 = (surrogate.dh(s + eps) - surrogate.dh(s - eps)) / (2 * eps)
    np.testing.assert_allclose(surrogate.dh(s, order=2), fd2, rtol=1e-5, atol=1e-7)
    np.testing.assert_array_equal(surrogate.dh(s, order=1), surrogate.dh(s))
    np.testing.assert_allclose(surrogate.dh(s, order=4), 0.0)
    assert surrogate.dh(np.array([0.3, 0.4]), order=2).shape == (2, 6)
    with pytest.raises(ValueError, match="order"):
        surrogate.dh(s, order=0)


def test_rest_state_and_propagate_are_eq_12(surrogate):
    """A rest state is ``[s; 0]``, whose outputs are ``h(s)``; ``propagate`` is the 1-s
    recursion of eq. (12), the states behind ``simulate``'s outputs."""
    x0 = surrogate.rest_state(0.3)
    assert x0.shape == (surrogate.model.nstates,) and x0[0] == 0.3 and not np.any(x0[1:])
    at_rest = surrogate.simulate(np.zeros(50), x0=x0)
    np.testing.assert_allclose(at_rest.outputs, np.tile(surrogate.h(0.3), (51, 1)), atol=1e-15)
    current = np.r_[np.full(300, 6.0), np.zeros(100), np.full(200, 3.0)]
    states = surrogate.propagate(current, x0)
    assert states.shape == (current.size + 1, x0.size)
    np.testing.assert_array_equal(states[0], x0)
    resp = control.forced_response(
        surrogate.model, T=np.arange(current.size) * surrogate.dt, U=current, X0=x0
    )
    np.testing.assert_allclose(states[:-1].T, resp.states, rtol=1e-12, atol=1e-14)
    # the SOC row is eq. (9), Coulomb counting
    to_soc = surrogate.dt / (3600.0 * surrogate.capacity_Ah)
    np.testing.assert_allclose(
        states[:, 0], 0.3 + to_soc * np.r_[0.0, np.cumsum(current)], rtol=0, atol=1e-14
    )
    # simulate's outputs are y_k = C x_k + D I_k + h(s_k) on these states
    m = surrogate.model
    traj = surrogate.simulate(current, x0=x0)
    y = states[:-1] @ m.C.T + np.outer(current, m.D[:, 0]) + surrogate.h(states[:-1, 0])
    np.testing.assert_allclose(traj.outputs[1:], y, atol=1e-10)
    np.testing.assert_allclose(traj.soc, states[:, 0], atol=1e-14)
    assert surrogate.propagate([], x0).shape == (1, x0.size)
    with pytest.raises(ValueError, match="soc"):
        surrogate.rest_state(1.5)
    with pytest.raises(ValueError, match="x0"):
        surrogate.propagate(current, x0[:3])
    with pytest.raises(ValueError, match="current"):
        surrogate.propagate([1.0, np.nan], x0)


def test_augmented_model_is_eq_12(surrogate):
    m, lti = surrogate.model, surrogate.lti
    assert isinstance(m, control.StateSpace) and m.dt == surrogate.dt
    assert m.nstates == lti.nstates + 1
    assert m.A[0, 0] == 1.0 and np.all(m.A[0, 1:] == 0) and np.all(m.A[1:, 0] == 0)
    assert m.B[0, 0] == pytest.approx(surrogate.dt / (surrogate.capacity_Ah * 3600))
    assert np.all(m.C[:, 0] == 0)
    np.testing.assert_array_equal(m.D, lti.D)
    assert list(m.output_labels) == list(OUTPUT_NAMES)


def test_simulate_is_the_state_space_model_plus_h(surrogate):
    current = np.r_[np.full(300, 6.0), np.zeros(100), np.full(200, 3.0)]
    traj = surrogate.simulate(current, soc0=0.3)
    resp = control.forced_response(
        surrogate.model,
        T=np.arange(current.size) * 1.0,
        U=current,
        X0=np.r_[0.3, np.zeros(surrogate.lti.nstates)],
    )
    soc = resp.states[0]
    expected = resp.outputs.T + surrogate.h(soc)
    np.testing.assert_allclose(traj.outputs[1:], expected, atol=1e-10)
    np.testing.assert_allclose(traj.outputs[0], surrogate.h(0.3))
    # eq. (13): the loss per step is alpha1 exp(alpha2 eta2)
    per_step = np.diff(traj.q_loss) * 3600
    np.testing.assert_allclose(
        per_step, surrogate.alpha1 * np.exp(surrogate.alpha2 * traj.eta2[1:])
    )


def test_paper_loss_constants(surrogate, plant):
    cell = plant.cell
    assert surrogate.alpha2 == pytest.approx(-2 * 0.5 * 96485.33212 / (8.314462618 * 298.15))
    expected = 1.5e-10 * cell.negative.surface_area_m2_m3 * cell.electrode_area_m2 * 1.0 * 8.52e-5
    assert surrogate.alpha1 == pytest.approx(expected)


def test_identified_model_is_stable(surrogate):
    assert not surrogate.arx.unstable
    assert np.all(np.abs(surrogate.lti.poles()) < 1)


def test_surrogate_beats_h_alone_on_every_channel(validation):
    """Fig. 3 acceptance: the ARX part earns its place on every dynamic channel."""
    t = validation.table
    assert np.all(t["rmse"] < t["rmse_h_only"]), t
    assert t.loc["voltage", "rmse"] < 0.02  # V


def test_predicted_loss_within_25_percent(validation):
    assert abs(validation.q_loss_error) <= 0.25, validation.q_loss_error
    assert abs(validation.q_loss_error_calibrated) <= 0.25


def test_validation_profile_is_not_the_excitation(plant):
    prof = validation_profile(plant)
    assert prof.size == 6000
    assert prof.sum() / 3600 == pytest.approx(0.7 * plant.capacity_Ah)
    assert np.all(np.diff(prof) < 0)  # smooth and decaying, unlike a staircase
    _, exps = excitation(plant)
    assert all(np.count_nonzero(np.diff(e)) < 0.1 * e.size for e in exps)


def test_excitation_is_seeded(plant):
    a = excitation(plant, seed=3)
    b = excitation(plant, seed=3)
    c = excitation(plant, seed=4)
    assert all(np.array_equal(x, y) for x, y in zip(a[1], b[1], strict=True))
    assert not np.array_equal(a[1][0], c[1][0])


def test_cache_returns_the_same_model(surrogate, plant, cache):
    assert len(list(cache.glob("surrogate-paper-*.npz"))) >= 1
    again = identify(plant, kind="paper")
    np.testing.assert_array_equal(again.arx.a, surrogate.arx.a)
    np.testing.assert_array_equal(again.h_grid, surrogate.h_grid)
    assert again.alpha2_fit == surrogate.alpha2_fit


def test_linearisations(surrogate, plant):
    """The DFN's linearisation reproduces a small-signal step of the plant."""
    sys = plant.linearize(0.5)
    assert isinstance(sys, control.StateSpace) and sys.dt == 1.0
    assert np.max(np.abs(sys.poles())) == pytest.approx(1.0, abs=1e-9)  # lithium is conserved
    current = np.full(600, 0.05)
    traj = plant.simulate(current, soc0=0.5)
    lin = control.forced_response(sys, T=np.arange(600.0), U=current).outputs.T
    dev = traj.outputs[1:] - traj.outputs[0]
    assert np.all(np.max(np.abs(lin - dev), axis=0) <= 0.01 * np.max(np.abs(dev), axis=0))
    lin_s = surrogate.linearize(0.5)
    np.testing.assert_allclose(lin_s.C[:, 0], surrogate.dh(0.5))


def test_bad_orders_are_rejected():
    with pytest.raises(ValueError, match="na must be 6 x 6"):
        ARXOrders(na=((1,),), nb=(1,) * 6)
    with pytest.raises(ValueError, match="nb must have 6"):
        ARXOrders(na=PAPER_ORDERS.na, nb=(1, 1))
    with pytest.raises(ValueError, match="integers >= 0"):
        ARXOrders(na=PAPER_ORDERS.na, nb=(1, 1, 1, 1, 1, -1))
    with pytest.raises(ValueError, match="orders"):
        identify(orders=((1,),), kind="paper")
    with pytest.raises(ValueError, match="apply to kind='paper' only"):
        identify(orders=PAPER_ORDERS)  # the default kind is the scheduled one
    with pytest.raises(ValueError, match="kind must be one of"):
        identify(kind="lpv")


def test_surrogate_bad_input(surrogate):
    with pytest.raises(ValueError, match="current"):
        surrogate.simulate(np.array([1.0, np.nan]))
    with pytest.raises(ValueError, match="soc0"):
        surrogate.simulate(np.ones(3), soc0=1.5)
    with pytest.raises(ValueError, match="loss must be one of"):
        surrogate.simulate(np.ones(3), loss="other")
