"""The closed loop learns what drifts: a current-sensor bias at rest, an aged cell's
lithium loss from two rests, and it carries both to the next charge."""

from dataclasses import replace

import numpy as np
import pytest

from agecharge_edu.charging.mpc import ShrinkingHorizonMPC
from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.result import SOC_TOLERANCE
from agecharge_edu.charging.strategies import charge, closed_loop
from agecharge_edu.estimation.drift import DriftEstimate, learn_ageing
from agecharge_edu.plant.ageing import aged_cell
from agecharge_edu.plant.cells import chen2020
from agecharge_edu.plant.dfn import DFN

SHORT = ChargingProblem(10 * 60.0, soc0=0.3, soc_final=0.4, n_intervals=6)


def _certain(surrogate) -> DriftEstimate:
    """A prior so sure of a zero bias (1 nA) that a rest cannot move it: a charger that
    does not learn (a minute of 10-mA readings moves it by 1e-12 of what they read)."""
    return DriftEstimate.prior(surrogate.capacity_Ah, bias_std_A=1e-9)


def test_a_perfect_sensor_charges_bit_for_bit_as_without_learning(plant, scheduled):
    learned = charge("closed-loop", plant, SHORT, surrogate=scheduled)
    plain = charge("closed-loop", plant, SHORT, surrogate=scheduled, learned=_certain(scheduled))
    np.testing.assert_array_equal(learned.trajectory.current, plain.trajectory.current)
    np.testing.assert_array_equal(learned.soc_est, plain.soc_est)
    assert learned.learned.current_bias_A == 0.0


def test_the_bias_learned_at_rest_keeps_the_charge_on_target(plant, scheduled):
    bias = 0.2  # 200 mA over 10 min is 0.0065 of SOC: outside the tolerance unless learned
    fooled = charge(
        "closed-loop",
        plant,
        SHORT,
        surrogate=scheduled,
        current_bias_A=bias,
        learned=_certain(scheduled),
    )
    assert abs(fooled.learned.current_bias_A) < 1e-9  # it learned nothing ...
    assert fooled.final_soc < SHORT.soc_final - SOC_TOLERANCE  # ... so the test has teeth
    res = charge("closed-loop", plant, SHORT, surrogate=scheduled, current_bias_A=bias)
    assert abs(res.final_soc - SHORT.soc_final) <= SOC_TOLERANCE
    est = res.learned
    assert est.current_bias_A == pytest.approx(bias, abs=3 * est.current_bias_std_A)
    for sign in (1, -1):  # and a sensor that reads low
        low = charge("closed-loop", plant, SHORT, surrogate=scheduled, current_bias_A=-sign * bias)
        assert abs(low.final_soc - SHORT.soc_final) <= SOC_TOLERANCE


def test_the_learned_estimate_carries_over_and_sharpens(plant, scheduled):
    first = charge("closed-loop", plant, SHORT, surrogate=scheduled, current_bias_A=0.05)
    again = charge(
        "closed-loop",
        plant,
        SHORT,
        surrogate=scheduled,
        current_bias_A=0.05,
        learned=first.learned,
    )
    a, b = first.learned, again.learned
    assert b.rests == a.rests + 1
    assert b.current_bias_std_A < a.current_bias_std_A


def test_closed_loop_refuses_bad_learning_options(plant, scheduled):
    mpc = ShrinkingHorizonMPC(scheduled, SHORT)
    with pytest.raises(ValueError, match="learned must be a DriftEstimate"):
        closed_loop(plant, mpc, learned=0.1)
    # a charger always learns the bias at the rest: there is no switch to turn it off
    with pytest.raises(ValueError, match=r"closed_loop does not take \['learn'\]; it takes \["):
        closed_loop(plant, mpc, learn=False)
    with pytest.raises(ValueError, match="rest_s"):
        closed_loop(plant, mpc, rest_s=0)
    with pytest.raises(ValueError, match="problem"):
        closed_loop(plant, lambda rest: mpc)


@pytest.mark.slow
def test_an_aged_cell_is_charged_to_target_once_its_lithium_loss_is_learned(scheduled):
    """One charge on the aged cell, a 30-min rest, the lithium loss learned from the two
    rest voltages; the next charge then reads its SOC on the aged map and counts with the
    aged capacity."""
    fresh = chen2020()
    aged = DFN(aged_cell(fresh, lithium_loss_Ah=0.25))
    problem = ChargingProblem.from_minutes(90, n_intervals=50)
    first = charge("closed-loop", aged, problem)
    assert first.final_soc > problem.soc_final + SOC_TOLERANCE  # the fresh map overcharges
    # the rest after the charge: the DFN relaxes; the charger reads the voltage at its end
    state = first.trajectory.final_state
    for _ in range(1800):
        state, out = aged.step(state, 0.0, 1.0)
    counted_As = float(np.sum(first.trajectory.current[1:])) * problem.dt
    learned = learn_ageing(
        first.learned,
        fresh,
        float(first.trajectory.voltage[0]),
        out.voltage,
        counted_As,
        problem.t_final_s + 1800.0,
    )
    assert learned.lithium_loss_Ah == pytest.approx(0.25, abs=0.03)
    second = charge("closed-loop", aged, problem, learned=replace(learned))
    assert abs(second.final_soc - problem.soc_final) <= SOC_TOLERANCE
    assert second.max_violation["voltage"] <= 5e-3
