"""Feedback under mismatch: a plant at another temperature, charged with no option.

The cell at 14 °C is charged on the blend of the 10 and 25 °C models; the 10 °C model
is identified once per session (the session fixture ``scheduled_10c``, shared with
``tests/test_thermal.py`` through the session's surrogate cache)."""

import pytest

from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.result import SOC_TOLERANCE
from agecharge_edu.charging.strategies import charge
from agecharge_edu.plant.ageing import cell_at_temperature
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.studies.robustness import oracle_table

COLD = 287.15  # 14 °C, between the grid points 10 and 25 °C


@pytest.fixture(scope="module")
def cold_charge(scheduled, scheduled_10c):
    """The default closed loop on the cell at 14 °C: nothing but the plant and the problem
    (90 min: 60 min at 10-14 °C is beyond what the bounds allow, lecture 08)."""
    plant = DFN(cell_at_temperature(COLD))
    return charge("closed-loop", plant, ChargingProblem.from_minutes(90, n_intervals=50))


@pytest.mark.slow
def test_a_plant_at_another_temperature_needs_no_option_to_be_charged_well(cold_charge):
    assert cold_charge.info["temperature_K"] == COLD  # it read the temperature
    # and planned on the blend of the models of the grid temperatures around it
    planned_on = cold_charge.info["surrogate"]
    assert "blended at 14.00 °C" in planned_on and "from 10 °C and 25 °C" in planned_on
    assert abs(cold_charge.final_soc - 0.9) <= SOC_TOLERANCE
    assert cold_charge.max_violation["voltage"] <= 5e-3


@pytest.mark.slow
def test_a_cold_cell_is_charged_with_no_plating_beyond_2_mV(cold_charge):
    assert cold_charge.trajectory.eta2.min() >= -0.4 - 2e-3


def test_the_oracle_table_scores_each_goal():
    row = dict(case="c", t_final_min=60.0, status="ok", wall_time_s=1.0)
    rows = [
        {
            **row,
            "who": "closed loop",
            "final_soc": 0.9005,
            "q_loss_mAh": 1.02,
            "max_violation_voltage": 1e-3,
            "max_violation_eta2": 2.5e-3,
        },
        {
            **row,
            "who": "oracle",
            "final_soc": 0.9000,
            "q_loss_mAh": 1.00,
            "max_violation_voltage": 0.0,
            "max_violation_eta2": 0.0,
        },
        {
            **row,
            "who": "offline",
            "final_soc": 0.9200,
            "q_loss_mAh": 1.10,
            "max_violation_voltage": 30e-3,
            "max_violation_eta2": 1e-3,
        },
    ]
    t = oracle_table(rows).iloc[0]
    assert t["loss vs oracle [%]"] == 2.0 and t["loss ok"]
    assert t["over [mV], offline"] == 30.0 and t["plating [mV], closed loop"] == 2.5
    assert t["SOC ok"] and t["over ok"] and not t["plating ok"]
    assert not t["beats offline"]  # it plates more than the offline plan, beyond 2 mV
