"""Charging protocols and the helpers that solve for a charge time."""

import numpy as np
import pytest

from agecharge_edu.charging.problem import InfeasibleProblemError
from agecharge_edu.charging.protocols import (
    CCCV,
    MSCC,
    MSCCShape,
    cccv_for_time,
    mscc_for_time,
)


def test_cccv_respects_voltage_and_ends_on_target(plant):
    charge = CCCV(10.0, 4.2, 0.9).run(plant)
    traj = charge.trajectory
    assert traj.voltage.max() <= 4.2 + 1e-9
    assert traj.soc[-1] == pytest.approx(0.9, abs=1e-6)
    cv = traj.voltage > 4.2 - 1e-9
    assert cv.sum() > 60  # a real CV phase, then the current tapers
    assert np.all(np.diff(traj.current[cv]) < 0)
    assert np.all(traj.current[1:][~cv[1:]] == 10.0)
    assert charge.charge_time_s == pytest.approx(traj.time[-1])


@pytest.fixture(scope="module")
def cccv_charges(plant):
    return {minutes: cccv_for_time(plant, minutes * 60.0) for minutes in (60, 100, 140)}


@pytest.mark.slow
@pytest.mark.parametrize("minutes", [60, 100, 140])
def test_cccv_for_time_hits_the_time(cccv_charges, minutes):
    charge = cccv_charges[minutes]
    assert abs(charge.charge_time_s - minutes * 60.0) <= 1.0  # the documented tolerance
    assert charge.trajectory.soc[-1] == pytest.approx(0.9, abs=1e-6)
    # the coarse search and its extrapolation land the one fine run within 1 s
    assert charge.fine_runs == 1 and 0 < charge.coarse_runs <= 8


@pytest.mark.slow
def test_faster_cccv_loses_more(cccv_charges):
    losses = [cccv_charges[m].q_loss_Ah for m in (60, 100, 140)]
    currents = [cccv_charges[m].protocol.current_A for m in (60, 100, 140)]
    assert losses[0] > losses[1] > losses[2]
    assert currents[0] > currents[1] > currents[2]


@pytest.mark.slow
def test_cccv_too_fast_states_minimum_time(plant):
    with pytest.raises(InfeasibleProblemError, match=r"minimum is 4\d\.\d min"):
        cccv_for_time(plant, 30 * 60.0)
    # a cap: the minimum is that of the CC-CV charge at the cap, ~53 min at 1C
    with pytest.raises(InfeasibleProblemError, match=r"minimum is 5\d\.\d min.*i_max = 5 A"):
        cccv_for_time(plant, 50 * 60.0, i_max_A=5.0)


@pytest.mark.slow
def test_mscc_stages_and_time(plant):
    charge = mscc_for_time(plant, 80 * 60.0)
    assert abs(charge.charge_time_s - 80 * 60.0) <= 1.0
    assert charge.fine_runs == 1
    # the charge found is the one its protocol gives on its own
    again = charge.protocol.run(plant)
    assert again.charge_time_s == charge.charge_time_s
    assert again.q_loss_Ah == charge.q_loss_Ah
    cur = charge.trajectory.current[1:]
    levels = charge.protocol.currents_A
    assert np.all(np.diff(levels) < 0)
    # every stage current is used, in order, and never exceeded
    for level in levels:
        assert np.any(np.isclose(cur, level))
    assert cur.max() <= levels[0] + 1e-9
    assert charge.trajectory.voltage.max() <= 4.2 + 1e-9


def test_protocol_bad_input(plant):
    with pytest.raises(ValueError, match="current_A"):
        CCCV(-1.0)
    with pytest.raises(ValueError, match="non-increasing"):
        MSCC((1.0, 2.0), (0.5,))
    with pytest.raises(ValueError, match="soc_breaks"):
        MSCC((2.0, 1.0), ())
    with pytest.raises(ValueError, match="soc_target"):
        CCCV(5.0, 4.2, 0.1).run(plant, soc0=0.2)
    with pytest.raises(ValueError, match="t_final_s"):
        cccv_for_time(plant, -5.0)
    with pytest.raises(ValueError, match="ratios"):
        mscc_for_time(plant, 3600.0, shape=MSCCShape((0.5, 0.2)))
    with pytest.raises(ValueError, match="soc_breaks"):
        MSCCShape((1.0, 0.5), (0.5, 0.7))
    assert MSCCShape().protocol(10.0, 4.2) == MSCC((10.0, 7.0, 4.0), (0.5, 0.7))
