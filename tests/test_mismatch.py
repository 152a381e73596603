"""Feedback under mismatch: a plant at another temperature, charged with no option.

The cell at 14 °C is charged on the blend of the 10 and 25 °C models; the 10 °C model
is identified once per session (the session fixture ``scheduled_10c``, shared with
``tests/test_thermal.py`` through the session's surrogate cache)."""

import pytest

from agecharge_edu.charging.mpc import MPCSettings
from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.result import SOC_TOLERANCE
from agecharge_edu.charging.strategies import charge
from agecharge_edu.plant.ageing import cell_at_temperature
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.studies import robustness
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


def _row(who, final_soc, q_mAh, at_mAh, marginal=2e-3, extension=0.0, status="ok", **bounds):
    return dict(
        case="c",
        t_final_min=60.0,
        who=who,
        status=status,
        final_soc=final_soc,
        q_loss_mAh=q_mAh,
        q_loss_at_target_Ah=None if at_mAh is None else 1e-3 * at_mAh,
        dq_loss_dsoc_Ah=None if at_mAh is None else marginal,
        extension_min=extension,
        max_violation_voltage=bounds.get("over", 0.0),
        max_violation_eta2=bounds.get("plating", 0.0),
    )


def test_the_oracle_table_scores_each_goal():
    rows = [
        _row("closed loop", 0.9005, 1.02, 1.00, over=1e-3, plating=2.5e-3),
        _row("oracle", 0.9000, 1.00, 1.00),
        _row("offline", 0.9200, 1.10, 1.05, over=30e-3, plating=1e-3, status="over: ..."),
    ]
    t = oracle_table(rows).iloc[0]
    # compared at the target SOC (1.00 against 1.00), not as made (1.02 against 1.00)
    assert t["loss vs oracle [%]"] == 0.0 and t["vs oracle"] == "tie" and t["loss ok"]
    assert t["Q_l [mAh], closed loop"] == 1.02 and t["Q_l at target [mAh], closed loop"] == 1.0
    assert t["over [mV], offline"] == 30.0 and t["plating [mV], closed loop"] == 2.5
    assert t["SOC ok"] and t["over ok"] and not t["plating ok"]
    assert not t["beats offline"]  # it plates more than the offline plan, beyond 2 mV


def test_a_loss_difference_within_its_noise_is_a_tie_and_beyond_it_a_verdict():
    noise = robustness.loss_noise(1e-3, 1e-3)  # A h
    assert noise == pytest.approx(1e-3 * 1e-3 + MPCSettings().tol_merit * 2e-3)
    rel = noise / 1e-3  # 0.12 % of a 1-mAh loss: the claims' margin and two plans' tolerance
    for diff, verdict in ((0.5, "tie"), (-0.5, "tie"), (2.0, "higher"), (-2.0, "lower")):
        mine = 1.0 + diff * rel  # mAh, the oracle's 1.0
        rows = [_row("closed loop", 0.9, 1.0, mine), _row("oracle", 0.9, 1.0, 1.0)]
        t = oracle_table(rows).iloc[0]
        assert t["vs oracle"] == verdict, diff
        expected = robustness.loss_noise(1e-3 * mine, 1e-3) / 1e-3
        assert t["noise [%]"] == round(100 * expected, 2)
    # higher beyond the noise, yet within 3 % of the oracle's beyond it: the goal holds
    rows = [_row("closed loop", 0.9, 1.0, 1.031), _row("oracle", 0.9, 1.0, 1.0)]
    t = oracle_table(rows).iloc[0]
    assert t["vs oracle"] == "higher" and t["loss ok"]
    rows = [_row("closed loop", 0.9, 1.0, 1.05), _row("oracle", 0.9, 1.0, 1.0)]
    assert not oracle_table(rows).iloc[0]["loss ok"]
    with pytest.raises(ValueError, match="q_a"):
        robustness.loss_noise(-1.0, 0.0)
    with pytest.raises(ValueError, match="q_b"):
        robustness.loss_noise(1.0, float("nan"))


def test_a_charge_that_missed_its_target_says_so_with_its_extension():
    short = "short: final SOC 0.8964 < target 0.9 (voltage bound 4.2 V reached)"
    rows = [
        _row("closed loop", 0.8964, 0.456, 0.461, extension=0.65, status=short),
        _row("oracle", 0.8999, 0.461, 0.461),
    ]
    t = oracle_table(rows).iloc[0]
    assert t["vs oracle"] == "missed (short)" and not t["loss ok"] and not t["SOC ok"]
    assert t["extension [min], closed loop"] == 0.65 and t["loss vs oracle [%]"] == 0.0
    over = [_row("closed loop", 0.9113, 0.50, 0.48, status="over: final SOC 0.9113 > target 0.9")]
    t = oracle_table(over + rows[1:]).iloc[0]
    assert t["vs oracle"] == "missed (over)" and t["loss vs oracle [%]"] > t["noise [%]"]
    never = [_row("closed loop", 0.80, 1.2, None, extension=15.0, status="short: ...")]
    t = oracle_table(never + rows[1:]).iloc[0]
    assert t["vs oracle"].startswith("not compared") and not t["loss ok"]
    assert t["extension [min], closed loop"] == 15.0


def test_an_oracle_that_missed_is_named_and_the_loss_goal_still_read():
    rows = [
        _row("closed loop", 0.9, 1.0, 1.01),
        _row("oracle", 0.895, 0.98, 1.0, status="short: final SOC 0.8950 < target 0.9 (...)"),
    ]
    t = oracle_table(rows).iloc[0]
    assert t["vs oracle"] == "oracle missed (short)" and t["loss ok"] and t["SOC ok"]
