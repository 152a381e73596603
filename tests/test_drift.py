"""The drift filter: a current-sensor bias and the capacity, learned from rests."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from agecharge_edu.estimation.drift import DriftEstimate, DriftFilter
from agecharge_edu.plant.cells import chen2020

CELL = chen2020()
NOMINAL_AH = CELL.window.capacity_Ah


def _soc_from_rest_voltage(voltage):
    return brentq(lambda s: float(CELL.ocv(s)) - voltage, 0.0, 1.0, xtol=1e-12)


def _synthetic_cycle(bias_A, capacity_Ah, rng, current_A=5.0, charge_s=2000, noise_A=0.01):
    """A synthetic cell (an OCV map on a Coulomb integrator of capacity ``capacity_Ah``)
    and a current sensor off by ``bias_A``: a 60-s rest, a constant-current charge, a
    rest. Returns the rest readings and what the charger sees of the charge."""
    soc0 = 0.2
    rest = bias_A + noise_A * rng.standard_normal(60)  # true current 0
    readings = current_A + bias_A + noise_A * rng.standard_normal(charge_s)
    soc1 = soc0 + current_A * charge_s / (3600.0 * capacity_Ah)  # the truth
    v0, v1 = float(CELL.ocv(soc0)), float(CELL.ocv(soc1))  # rest voltages, relaxed
    return rest, readings, _soc_from_rest_voltage(v0), _soc_from_rest_voltage(v1)


def _learn(bias_A, capacity_Ah, seed=0, with_rest=True):
    rng = np.random.default_rng(seed)
    rest, readings, s0, s1 = _synthetic_cycle(bias_A, capacity_Ah, rng)
    f = DriftFilter(DriftEstimate.prior(NOMINAL_AH))
    if with_rest:
        f.at_rest(rest)
    return f.between_rests(s0, s1, 1e-4, float(readings.sum()), float(readings.size))


def test_a_known_bias_and_capacity_are_recovered_with_a_rest_before_the_charge():
    est = _learn(0.05, 0.95 * NOMINAL_AH)
    assert est.current_bias_A == pytest.approx(0.05, abs=3 * est.current_bias_std_A)
    assert est.current_bias_std_A < 2e-3  # 60 readings of 10 mA: 1.3 mA
    assert est.capacity_Ah == pytest.approx(0.95 * NOMINAL_AH, rel=2e-3)
    assert abs(est.capacity_Ah - 0.95 * NOMINAL_AH) < 3 * est.capacity_std_Ah
    assert est.rests == 2


def test_without_the_rest_a_bias_passes_for_a_capacity_error():
    # under one constant current a bias and a capacity error drift the SOC alike: the
    # charge alone cannot tell them apart, and the estimate of either is off
    est = _learn(0.05, 0.95 * NOMINAL_AH, with_rest=False)
    P = np.array(est.covariance)
    corr = P[0, 1] / np.sqrt(P[0, 0] * P[1, 1])
    assert abs(corr) > 0.99
    assert abs(est.current_bias_A - 0.05) > 0.02


def test_the_two_drifts_are_indistinguishable_at_constant_current():
    # the SOC change of a charge at I, counted with the nominal capacity, is the same
    # for the bias b and for the capacity C = C0 I / (I - b) with no bias
    current, duration, b = 5.0, 2400.0, 0.05
    c_equiv = NOMINAL_AH * current / (current - b)
    with_bias = (current - b) * duration / (3600 * NOMINAL_AH)
    with_capacity = current * duration / (3600 * c_equiv)
    assert with_bias == pytest.approx(with_capacity, rel=1e-12)


@settings(max_examples=25, deadline=None)
@given(
    bias=st.floats(-0.1, 0.1),
    ratio=st.floats(0.8, 1.05),
    seed=st.integers(0, 2**16),
)
def test_recovery_holds_across_biases_and_capacities(bias, ratio, seed):
    est = _learn(bias, ratio * NOMINAL_AH, seed)
    assert abs(est.current_bias_A - bias) < 5 * est.current_bias_std_A
    assert abs(est.capacity_Ah - ratio * NOMINAL_AH) < max(5 * est.capacity_std_Ah, 1e-3)


def test_no_bias_reads_exactly_zero():
    # bit for bit: a perfect sensor leaves the loop as it was
    est = DriftFilter(DriftEstimate.prior(NOMINAL_AH)).at_rest(np.zeros(60))
    assert est.current_bias_A == 0.0
    assert est.capacity_Ah == NOMINAL_AH


def test_estimates_carry_over():
    f = DriftFilter(DriftEstimate.prior(NOMINAL_AH))
    first = f.at_rest(np.full(60, 0.05))
    second = DriftFilter(first).at_rest(np.full(60, 0.05))
    assert second.current_bias_std_A < first.current_bias_std_A
    assert second.rests == 2


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        (dict(current_bias_A=float("nan"), capacity_Ah=5.0, covariance=((1, 0), (0, 1))), "bias"),
        (dict(current_bias_A=0.0, capacity_Ah=-1.0, covariance=((1, 0), (0, 1))), "capacity_Ah"),
        (dict(current_bias_A=0.0, capacity_Ah=5.0, covariance=((1, 2), (0, 1))), "covariance"),
        (dict(current_bias_A=0.0, capacity_Ah=5.0, covariance=((-1, 0), (0, 1))), "semidefinite"),
    ],
)
def test_bad_estimates_are_refused(kwargs, name):
    with pytest.raises(ValueError, match=name):
        DriftEstimate(**kwargs)


def test_bad_measurements_are_refused():
    f = DriftFilter(DriftEstimate.prior(NOMINAL_AH))
    with pytest.raises(ValueError, match="current_readings"):
        f.at_rest([])
    with pytest.raises(ValueError, match="current_readings"):
        f.at_rest([0.0, np.nan])
    with pytest.raises(ValueError, match="soc_after"):
        f.between_rests(0.2, 1.2, 1e-3, 1e4, 3600.0)
    with pytest.raises(ValueError, match="duration_s"):
        f.between_rests(0.2, 0.9, 1e-3, 1e4, 0.0)
    with pytest.raises(ValueError, match="current_std_A"):
        DriftFilter(DriftEstimate.prior(NOMINAL_AH), current_std_A=0.0)
    with pytest.raises(ValueError, match="estimate"):
        DriftFilter("5 Ah")


def _aged_rests(loss_Ah, soc_a=0.2, soc_b=0.9):
    from agecharge_edu.plant.ageing import aged_cell

    aged = aged_cell(CELL, lithium_loss_Ah=loss_Ah)
    charge_As = (soc_b - soc_a) * aged.window.capacity_Ah * 3600.0
    return aged, float(aged.ocv(soc_a)), float(aged.ocv(soc_b)), charge_As


@pytest.mark.parametrize("loss", [0.1, 0.25, 0.4])
def test_the_lithium_lost_is_recovered_from_two_relaxed_rests(loss):
    from agecharge_edu.estimation.drift import AgeingFit, learn_ageing

    aged, v1, v2, q = _aged_rests(loss)
    est = learn_ageing(
        DriftEstimate.prior(NOMINAL_AH), CELL, v1, v2, q, 5400.0, AgeingFit(voltage_std_V=1e-5)
    )
    assert est.lithium_loss_Ah == pytest.approx(loss, abs=2e-3)
    assert est.capacity_Ah == pytest.approx(aged.window.capacity_Ah, rel=5e-4)
    assert est.lithium_loss_std_Ah < 0.01


def test_a_fresh_cell_learns_no_ageing():
    from agecharge_edu.estimation.drift import AgeingFit, learn_ageing

    _, v1, v2, q = _aged_rests(0.0)
    est = learn_ageing(
        DriftEstimate.prior(NOMINAL_AH), CELL, v1, v2, q, 5400.0, AgeingFit(voltage_std_V=1e-5)
    )
    assert est.lithium_loss_Ah < 2e-3


def test_an_inaccurate_voltage_leaves_the_ageing_uncertain_and_the_prior_weighs():
    from agecharge_edu.estimation.drift import AgeingFit, learn_ageing

    _, v1, v2, q = _aged_rests(0.25)
    prior = DriftEstimate.prior(NOMINAL_AH)
    sharp = learn_ageing(prior, CELL, v1, v2, q, 5400.0, AgeingFit(voltage_std_V=1e-5))
    blunt = learn_ageing(prior, CELL, v1, v2, q, 5400.0, AgeingFit(voltage_std_V=2e-3))
    assert blunt.lithium_loss_std_Ah > 5 * sharp.lithium_loss_std_Ah
    assert blunt.lithium_loss_std_Ah < prior.lithium_loss_std_Ah


def test_learn_ageing_refuses_bad_input():
    from agecharge_edu.estimation.drift import AgeingFit, learn_ageing

    prior = DriftEstimate.prior(NOMINAL_AH)
    with pytest.raises(ValueError, match="voltage_after"):
        learn_ageing(prior, CELL, 3.5, 9.0, 1e4, 3600.0)
    with pytest.raises(ValueError, match="duration_s"):
        learn_ageing(prior, CELL, 3.5, 4.0, 1e4, -1.0)
    with pytest.raises(ValueError, match="estimate"):
        learn_ageing(None, CELL, 3.5, 4.0, 1e4, 3600.0)
    with pytest.raises(ValueError, match="fit must be an AgeingFit"):
        learn_ageing(prior, CELL, 3.5, 4.0, 1e4, 3600.0, 1e-3)
    with pytest.raises(ValueError, match="voltage_std_V"):
        AgeingFit(voltage_std_V=0.0)
    with pytest.raises(ValueError, match="iterations"):
        AgeingFit(iterations=0)
