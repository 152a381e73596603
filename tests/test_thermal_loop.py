"""A closed loop that follows the cell's temperature (``follow_temperature_K``).

With models that blend on temperature (the default loop's ``ThermalSurrogate``) the
charger reads the temperature every second and moves the observer and the planner to
the blend at the measured temperature; on a cell whose temperature does not move it is
the same charge, bit for bit.
"""

import numpy as np
import pytest

from agecharge_edu.charging.charger import ChargerSettings
from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.strategies import charge
from agecharge_edu.estimation.designs import SurrogateEKF
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.thermal import LumpedThermal

pytestmark = pytest.mark.slow

PROBLEM = ChargingProblem.from_minutes(60, n_intervals=30)


@pytest.fixture(scope="module")
def models(scheduled, scheduled_10c):
    """The default loop's models, their 10 and 25 °C grid points identified once."""
    return scheduled, scheduled_10c


def test_on_an_isothermal_plant_following_the_temperature_changes_nothing(models):
    plant = DFN()
    followed = charge("closed-loop", plant, PROBLEM, follow_temperature_K=0.25)
    once = charge("closed-loop", plant, PROBLEM, follow_temperature_K=None)
    assert followed.info["blends_K"] == ()
    for a, b in (
        (followed.trajectory.current, once.trajectory.current),
        (followed.trajectory.q_loss, once.trajectory.q_loss),
        (followed.soc_est, once.soc_est),
        (followed.voltage_est, once.voltage_est),
    ):
        np.testing.assert_array_equal(a, b)


def test_on_a_warming_cell_the_loop_follows_what_it_measures_and_delivers_more(models):
    """At 10 °C with good cooling the cell warms by about 5 K: the loop that moves its
    models to the measured temperature finds the current the warmer cell takes; the one
    that read it once, at rest, plans the whole charge on the cold cell and stops
    shorter. Both are short of SOC 0.9 here: the bounds bind at 10 °C."""
    plant = DFN(thermal=LumpedThermal(ambient_K=283.15, h_W_m2K=50.0))
    followed = charge("closed-loop", plant, PROBLEM, follow_temperature_K=0.25)
    once = charge("closed-loop", plant, PROBLEM, follow_temperature_K=None)
    assert once.info["blends_K"] == ()
    blends = np.array(followed.info["blends_K"])
    assert blends.size >= 5
    measured = set(followed.trajectory.temperature_K.tolist())
    assert all(T in measured for T in blends)  # each blend at a measured temperature
    assert np.all(np.abs(np.diff(np.r_[283.15, blends])) >= 0.25)
    assert followed.final_soc > once.final_soc + 0.01
    assert followed.trajectory.temperature_K.max() > 283.15 + 3.0


def test_an_observer_retargeted_to_its_own_surrogate_estimates_as_before(scheduled):
    current = np.r_[np.full(50, 5.0), np.full(50, 2.0)]
    measured = DFN().simulate(current, soc0=0.3).voltage
    runs = []
    for retarget in (False, True):
        ekf = SurrogateEKF(scheduled, soc0=0.3)
        ekf.start(measured[0])  # the rest voltage
        voltage = measured[1:]
        socs = []
        for k, (i, v) in enumerate(zip(current, voltage, strict=True)):
            if retarget and k == 50:
                ekf.retarget(scheduled)
            ekf.update(float(i), float(v))
            socs.append((ekf.soc, ekf.soc_std, ekf.voltage_offset))
        runs.append(np.array(socs))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_bad_following_settings_and_surrogates_are_refused(scheduled, surrogate):
    with pytest.raises(ValueError, match="follow_temperature_K must be a temperature step"):
        ChargerSettings(follow_temperature_K=-1.0)
    ekf = SurrogateEKF(scheduled, soc0=0.3)
    with pytest.raises(ValueError, match="same structure"):
        ekf.retarget(surrogate)
