"""The observer designs and the closed loop that delivers its charge (lecture 04, issue:
"the closed loop delivers the charge it is asked for")."""

import warnings

import numpy as np
import pytest

from agecharge_edu.charging.charger import ChargerSettings
from agecharge_edu.charging.margins import MarginPolicy, Margins
from agecharge_edu.charging.mpc import ShrinkingHorizonMPC
from agecharge_edu.charging.offline_dfn import offline_dfn
from agecharge_edu.charging.problem import ChargingProblem, default_output_bounds
from agecharge_edu.charging.result import SOC_TOLERANCE
from agecharge_edu.charging.strategies import closed_loop
from agecharge_edu.estimation.designs import (
    DEFAULT_OBSERVER,
    DESIGNS,
    CoulombDesign,
    DisturbanceDesign,
    ObserverDesign,
    SurrogateEKF,
    design_of,
    register_observer,
)
from agecharge_edu.estimation.filters import noise_model, paper_filter
from agecharge_edu.estimation.kalman import KalmanFilter, MissingMeasurementWarning
from agecharge_edu.estimation.runs import estimate
from agecharge_edu.surrogate.model import validation_profile


@pytest.fixture(scope="module")
def charge(plant):
    """The 100-min validation charge from SOC 0.2, started at rest."""
    return plant.simulate(validation_profile(plant), soc0=0.2)


def test_the_paper_filter_is_kept_bit_for_bit(surrogate, charge):
    """``design="paper"`` is the paper's filter as ``paper_filter`` builds it: the
    same numbers to the last bit, so Figs. 5-6 still reproduce the paper."""
    res = estimate(surrogate, charge, gamma=0.995, soc0_guess=0.3, design="paper")
    kf = paper_filter(surrogate, gamma=0.995, soc0=0.3, soc_std=0.1)
    soc = [0.3]
    for k in range(len(charge.time) - 1):
        kf.update(charge.current[k + 1], charge.voltage[k + 1])
        soc.append(kf.x_prior[0])
    np.testing.assert_array_equal(res.soc_est, np.array(soc))


@pytest.mark.parametrize("design", tuple(DESIGNS))
def test_during_a_voltage_dropout_the_soc_is_coulomb_counting(surrogate, design):
    """Without voltages every design only predicts: its SOC is Coulomb counting (eq. 9)
    of the measured current, and its SOC variance grows by exactly the current sensor's
    contribution, ``(dt sigma / (3600 C_b))^2`` per step (``noise_model``)."""
    sigma, soc0, std0 = 0.05, 0.4, 1e-3
    ekf = SurrogateEKF(surrogate, design, gamma=0.995, soc0=soc0, soc_std=std0, current_std_A=sigma)
    assert ekf.soc_std == pytest.approx(std0, rel=1e-12)
    current = np.full(1800, 5.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MissingMeasurementWarning)
        for cur in current:
            ekf.update(cur, np.nan)
    to_soc = surrogate.dt / (3600.0 * surrogate.capacity_Ah)
    assert ekf.soc == pytest.approx(soc0 + to_soc * current.sum(), abs=1e-12)
    grown = ekf.soc_std**2 - std0**2
    assert grown == pytest.approx(current.size * (to_soc * sigma) ** 2, rel=1e-6)


def test_uniform_per_state_forgetting_is_the_scalar_form(surrogate):
    m = surrogate.model
    sys = m[0, 0]  # the voltage row
    Q, R, S = noise_model(surrogate)
    rng = np.random.default_rng(3)
    filters = [
        KalmanFilter(sys, Q, R, S, gamma=g) for g in (0.99, np.full(surrogate.model.nstates, 0.99))
    ]
    for kf in filters:
        kf.reset(
            np.r_[0.4, np.zeros(m.nstates - 1)], np.diag(np.r_[1e-2, np.full(m.nstates - 1, 1e-6)])
        )
    for _ in range(50):
        u, y = rng.uniform(0, 5), rng.normal(0, 0.01)
        for kf in filters:
            kf.update(u, y)
    np.testing.assert_allclose(filters[0].x_prior, filters[1].x_prior, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(filters[0].P_prior, filters[1].P_prior, rtol=1e-8, atol=1e-16)


def test_bad_forgetting_vectors_and_designs_are_named(plant, surrogate):
    sys = surrogate.model[0, 0]
    Q, R, S = noise_model(surrogate)
    with pytest.raises(ValueError, match=r"gamma must be a number in \(0, 1\] or"):
        KalmanFilter(sys, Q, R, S, gamma=np.full(sys.nstates, 1.2))
    with pytest.raises(ValueError, match="design must be one of"):
        SurrogateEKF(surrogate, design="luenberger")
    with pytest.raises(ValueError, match=r"disturbance_std_V must lie in \(0, 1\)"):
        SurrogateEKF(surrogate, disturbance_std_V=0.0)
    with pytest.raises(ValueError, match="observer must be one of"):
        design_of("luenberger")
    with pytest.raises(ValueError, match="observer must be one of"):
        ChargerSettings(observer="luenberger")


def test_an_output_disturbance_and_the_soc_cannot_be_told_apart(surrogate):
    """Offset-free detectability (Pannocchia & Rawlings 2003): with the voltage as the
    only measurement, ``rank [[I - A, -B_d], [C, C_d]] < n + n_d`` at every SOC, so
    the disturbance design must take the SOC from the rest voltage instead."""
    lin = surrogate.linearize(0.5)
    A, C = np.asarray(lin.A), np.asarray(lin.C[:1])
    n = A.shape[0]
    Bd, Cd = np.zeros((n, 1)), np.ones((1, 1))
    M = np.block([[np.eye(n) - A, -Bd], [C, Cd]])
    assert np.linalg.matrix_rank(M) == n  # one short of n + n_d = n + 1
    # without the SOC integrator (its row and column removed) the test passes
    M_arx = np.block([[np.eye(n - 1) - A[1:, 1:], -Bd[1:]], [C[:, 1:], Cd]])
    assert np.linalg.matrix_rank(M_arx) == n


@pytest.mark.parametrize("gamma", [1.0, 0.995])
def test_the_disturbance_observer_keeps_the_soc_honest(surrogate, charge, gamma):
    """A nominal charge: the SOC error stays below 2e-3 all along, where the paper's
    filter drifts by about 0.01 (its voltage innovation moves the SOC)."""
    res = estimate(surrogate, charge, gamma=gamma, design="disturbance")
    paper = estimate(surrogate, charge, gamma=gamma, design="paper")
    assert abs(res.final_soc_error) < SOC_TOLERANCE
    assert np.max(np.abs(res.soc_est - res.soc_true)) < SOC_TOLERANCE
    assert abs(paper.final_soc_error) > 5e-3


def test_a_wrong_initial_soc_is_corrected_at_rest(plant, surrogate):
    """Started at 0.35 for a true 0.25: the rest voltage fixes the SOC before the charge."""
    traj = plant.simulate(np.full(1800, 5.0), soc0=0.25)
    res = estimate(surrogate, traj, gamma=0.999, soc0_guess=0.35, design="disturbance")
    err = np.abs(res.soc_est - res.soc_true)
    assert err[0] < 1e-3  # after the rest update
    assert np.all(err < SOC_TOLERANCE), err.max()


def test_the_voltage_offset_is_the_same_as_a_tighter_bound(surrogate):
    """Offset-free MPC: adding ``d`` to the voltage prediction equals lowering the voltage
    bound by ``d`` (both are parameter values of one built problem)."""
    pb = ChargingProblem(60 * 60.0, n_intervals=20)
    x0 = surrogate.rest_state(0.2)
    mpc = ShrinkingHorizonMPC(surrogate, pb)
    shifted = mpc.plan(x0, margins=Margins(offset={"voltage": 0.01}))
    tighter = mpc.plan(x0, margins=Margins(backoff={"voltage": 0.01}))
    np.testing.assert_allclose(shifted.currents, tighter.currents, rtol=1e-4, atol=1e-4)
    assert shifted.bounds == pb.output_bounds  # the offset moves the prediction, not the bound
    assert tighter.bounds["voltage"] == (None, pb.output_bounds["voltage"][1] - 0.01)
    with pytest.raises(ValueError, match="must be a finite offset"):
        mpc.plan(x0, margins=Margins(offset={"voltage": np.nan}))
    with pytest.raises(ValueError, match="backoff: 'sn_surf' has no bound"):
        mpc.plan(x0, margins=Margins(backoff={"sn_surf": 0.01}))


def test_the_back_off_is_the_validation_error_in_the_unsafe_direction(plant, surrogate):
    from agecharge_edu.surrogate.validation import validate

    val = validate(surrogate, plant)
    b = val.backoff({"voltage": (None, 4.2), "eta2": (-0.4, None)})
    assert b["voltage"] == pytest.approx(np.max(val.dfn.voltage[1:] - val.surrogate.voltage[1:]))
    assert b["eta2"] == pytest.approx(np.max(val.surrogate.eta2[1:] - val.dfn.eta2[1:]))
    assert 0.005 < b["voltage"] < 0.05
    # the offline plan backs off the voltage; the offset-free closed loop does not
    pb = ChargingProblem(60 * 60.0, n_intervals=20)
    assert MarginPolicy(surrogate, pb).backoff == {"voltage": b["voltage"]}
    assert MarginPolicy(surrogate, pb, design_of("disturbance")).backoff == {}
    assert MarginPolicy(surrogate, pb, design_of("paper")).backoff == {}


@pytest.mark.slow
def test_the_default_bounds_keep_the_offline_dfn_feasible_at_60_min(plant):
    """The DFN's own optimum keeps 4.2 V and the plating condition at 60 min (it could
    not keep the paper's sn_surf <= 0.93: it needs about 0.98)."""
    res = offline_dfn(plant, ChargingProblem(60 * 60.0))
    assert res.problem.output_bounds == default_output_bounds()
    assert res.status == "ok", res.status
    assert max(res.max_violation.values()) < 1e-3, res.max_violation
    assert np.max(res.trajectory.sn_surf) > 0.95


@pytest.mark.parametrize("minutes", [60.0, 140.0])
@pytest.mark.parametrize("gamma", [1.0, 0.995])
def test_the_closed_loop_delivers_its_charge(plant, surrogate, minutes, gamma):
    """On the DFN's own trajectory the closed loop ends within 2e-3 of SOC 0.9 and keeps
    the voltage within 10 mV of 4.2 V and the plating bound."""
    problem = ChargingProblem(60.0 * minutes)
    res = closed_loop(plant, ShrinkingHorizonMPC(surrogate, problem), gamma=gamma)
    print(f"{minutes} min, gamma {gamma}: SOC {res.final_soc:.4f}, {res.max_violation}")
    assert res.status == "ok", res.status
    assert abs(res.final_soc - 0.9) <= SOC_TOLERANCE
    assert abs(res.soc_est[-1] - res.final_soc) < SOC_TOLERANCE
    assert res.max_violation["voltage"] < 0.01 and res.max_violation["eta2"] < 0.01
    assert res.info["observer"] == "disturbance"


def test_every_design_in_the_registry_builds_as_its_class_says(surrogate, scheduled):
    assert tuple(DESIGNS) == ("paper", "arx-forgetting", "coulomb", "disturbance")
    assert DEFAULT_OBSERVER in DESIGNS
    rest = surrogate.h(0.5)[0]
    for name, spec in DESIGNS.items():
        assert spec.name == name and spec.label.startswith("EKF")
        ekf = SurrogateEKF(surrogate, name, soc0=0.5)
        assert ekf.design == name
        assert ekf.spec is spec and design_of(name) is spec
        outputs = 2 if isinstance(spec, CoulombDesign) else 1
        extra = 1 if spec.offset_free else 0
        assert ekf.kf.C.shape == (outputs, surrogate.model.nstates + extra)
        ekf.start(rest + 0.01)  # only a disturbance design takes the rest voltage
        assert (ekf.soc != 0.5) == spec.offset_free == isinstance(spec, DisturbanceDesign)
        if spec.scheduled:
            assert SurrogateEKF(scheduled, name).design == name
        else:
            with pytest.raises(ValueError, match=f"design {name!r} is tuned by the paper ARX"):
                SurrogateEKF(scheduled, name)
    with pytest.raises(ValueError, match="use design='disturbance', or identify"):
        SurrogateEKF(scheduled, "coulomb")
    # a design is registered once, under a name of its own
    with pytest.raises(ValueError, match="'coulomb' is registered already"):
        register_observer(CoulombDesign())
    with pytest.raises(ValueError, match="design must be an ObserverDesign with a name"):
        register_observer(ObserverDesign())
    with pytest.raises(ValueError, match="design must be an ObserverDesign with a name"):
        register_observer("coulomb")
    assert tuple(DESIGNS) == ("paper", "arx-forgetting", "coulomb", "disturbance")


def test_every_design_runs_and_is_named(surrogate, charge):
    labels = {estimate(surrogate, charge, design=d).label for d in DESIGNS}
    assert len(labels) == len(DESIGNS)


def test_an_offset_per_second_equals_a_constant_one(surrogate):
    """The fading disturbance of the closed loop enters as one offset per second; a
    constant array is the same as the number, and too short an array is an error."""
    pb = ChargingProblem(60 * 60.0, n_intervals=20)
    mpc = ShrinkingHorizonMPC(surrogate, pb)
    x0 = surrogate.rest_state(0.3)
    k, remaining = 5, int(mpc.steps[5:].sum())
    number = mpc.plan(x0, k, margins=Margins(offset={"voltage": 0.015}))
    array = mpc.plan(x0, k, margins=Margins(offset={"voltage": np.full(remaining, 0.015)}))
    np.testing.assert_allclose(number.currents, array.currents, rtol=1e-6, atol=1e-6)
    with pytest.raises(ValueError, match=f"each of the {remaining} remaining seconds"):
        mpc.plan(x0, k, margins=Margins(offset={"voltage": np.zeros(remaining - 1)}))


def test_a_closed_loop_names_its_bad_arguments(plant, surrogate):
    pb = ChargingProblem(10 * 60.0, soc0=0.3, soc_final=0.4, n_intervals=10)
    mpc = ShrinkingHorizonMPC(surrogate, pb)
    with pytest.raises(ValueError, match="observer must be one of"):
        closed_loop(plant, mpc, observer="kalman")
    with pytest.raises(ValueError, match="fade_s must be a positive number"):
        closed_loop(plant, mpc, fade_s=0.0)


def test_a_design_names_the_surrogate_a_closed_loop_plans_on_by_default():
    assert design_of().surrogate_kind == "scheduled"  # the default design's
    assert {name: design.surrogate_kind for name, design in DESIGNS.items()} == {
        "paper": "paper",
        "arx-forgetting": "paper",
        "coulomb": "paper",
        "disturbance": "scheduled",
    }
    with pytest.raises(ValueError, match="observer must be one of"):
        design_of("kalman")
