"""The thermal plant: ``DFN(thermal=LumpedThermal(...))``, its energy balance and heat.

Physics checks: a closed profile's electrical work equals the heat stored plus the
heat lost; a symmetric constant current reaches the steady state its mean power
fixes; a cell at rest relaxes to the ambient exactly as implicit Euler says; the
heat sources vanish at rest and are each of the sign they must be. The agreement
with PyBaMM's lumped DFN is ``tests/physics/test_pybamm_thermal.py``.
"""

import math

import numpy as np
import pytest

from agecharge_edu.plant.ageing import cell_at_temperature
from agecharge_edu.plant.cells import SideReaction, chen2020
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.thermal import (
    CHEN2020_LAYERS,
    TEMPERATURE_RANGE_K,
    LumpedThermal,
    volumetric_heat_capacity,
)
from agecharge_edu.plant.trajectory import PlantError


def test_the_default_heat_capacity_is_the_layer_stack_times_the_can_volume():
    """C_th = V_cell * sum(L rho c_p) / sum(L): 42.78 J/K for the LG M50 (PyBaMM's value)."""
    L = sum(t for t, _, _ in CHEN2020_LAYERS.values())
    by_hand = sum(t * rho * cp for t, rho, cp in CHEN2020_LAYERS.values()) / L
    assert volumetric_heat_capacity() == pytest.approx(by_hand, rel=1e-15)
    th = LumpedThermal()
    assert th.heat_capacity_J_K == pytest.approx(2.42e-5 * by_hand)
    assert th.heat_capacity_J_K == pytest.approx(42.775, abs=1e-3)
    assert th.conductance_W_K == pytest.approx(10.0 * 5.31e-3)
    assert th.time_constant_s == pytest.approx(805.6, abs=0.1)
    assert LumpedThermal(h_W_m2K=0.0).time_constant_s == math.inf


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(h_W_m2K=-1.0), "h_W_m2K must be a finite number >= 0"),
        (dict(h_W_m2K=float("nan")), "h_W_m2K"),
        (dict(ambient_K=250.0), r"ambient_K must lie in \[263.15, 333.15\] K"),
        (dict(ambient_K=340.0), "ambient_K must lie in"),
        (dict(initial_K=400.0), "initial_K must lie in"),
        (dict(cooling_area_m2=0.0), "cooling_area_m2 must be a finite number > 0"),
        (dict(rho_cp_J_m3K=-5.0), "rho_cp_J_m3K"),
        (dict(entropic_V_K=(1.0, 0.0)), "entropic_V_K"),
        (dict(heat_of_mixing=1), "heat_of_mixing must be True or False"),
    ],
)
def test_bad_thermal_settings_are_refused_by_name(kwargs, match):
    with pytest.raises(ValueError, match=match):
        LumpedThermal(**kwargs)


def test_a_thermal_plant_takes_the_reference_cell_and_a_lumped_thermal_only():
    with pytest.raises(ValueError, match="thermal must be a LumpedThermal"):
        DFN(thermal={"h": 10})
    with pytest.raises(ValueError, match="reference 298.15 K"):
        DFN(cell=cell_at_temperature(283.15), thermal=LumpedThermal())
    with pytest.raises(ValueError, match="isothermal"):
        DFN().set_temperature(300.0)


def test_a_cell_leaving_the_property_range_raises_naming_the_temperature():
    """Adiabatic at 2C from 58 °C: the cell passes 60 °C and the step says so."""
    plant = DFN(thermal=LumpedThermal(ambient_K=331.15, h_W_m2K=0.0))
    with pytest.raises(PlantError, match="cell temperature reached") as info:
        plant.simulate(np.full(1200, 10.0), soc0=0.2)
    assert info.value.quantity == "cell temperature"
    assert TEMPERATURE_RANGE_K[1] == 333.15


def test_the_isothermal_plant_is_untouched():
    """thermal=None: no temperature in the state, the cell's own in every output."""
    plant = DFN()
    assert plant.thermal is None
    traj = plant.simulate(np.full(60, 5.0))
    assert traj.final_state.temperature_K is None
    assert np.all(traj.temperature_K == 298.15)


@pytest.mark.parametrize("kernel", ["numpy", "numba"])
def test_at_rest_the_cell_relaxes_to_the_ambient_as_implicit_euler_says(kernel):
    """No current, a uniform rest state and no side reaction (which runs at rest too): no
    heat, so T_k - T_amb = (T_0 - T_amb) r^k with implicit Euler's r = C / (C + hA dt)."""
    th = LumpedThermal(ambient_K=298.15, initial_K=308.15)
    cell = chen2020(SideReaction(i02_A_m2=0.0))
    plant = DFN(cell=cell, thermal=th, kernel=kernel)
    traj = plant.simulate(np.zeros(300), soc0=0.5)
    r = th.advance_gain(1.0)[0]
    expected = 298.15 + 10.0 * r ** np.arange(301)
    np.testing.assert_allclose(traj.temperature_K, expected, rtol=0, atol=1e-9)
    assert abs(_heat(plant, traj.final_state, 0.0).total) < 1e-12


def _heat(plant, start, current):
    """The heat of one step of ``current`` from ``start``."""
    new, _ = plant.step(start, current)
    return plant.heat_of(start, new)


def test_every_irreversible_source_heats_on_charge_and_on_discharge():
    """Ohmic, reaction and mixing heat are > 0 either way; the reversible heat
    a i_1 T dU/dT is zero for Chen2020 (dU/dT = 0), and with dU/dT = s in the negative
    electrode alone it is -T s I (the electrode's interfacial current integrates to
    -I / A), odd in the current."""
    plant = DFN(thermal=LumpedThermal())
    s = -1e-4  # V/K
    for current in (7.5, -7.5):
        traj = plant.simulate(np.full(300, current), soc0=0.5)
        solution = _solution(plant, traj.final_state, current)
        heat = plant.heat_sources(*solution)
        assert heat.ohmic_solid > 0 and heat.ohmic_electrolyte > 0
        assert heat.reaction > 0 and heat.mixing > 0
        assert heat.reversible == 0.0
        rev = plant.heat_sources(*solution, entropic=(s, 0.0)).reversible
        T = traj.final_state.temperature_K
        assert rev == pytest.approx(-T * s * current, rel=1e-3)


def _solution(plant, start, current):
    new, _ = plant.step(start, current)
    plant.set_temperature(start.temperature_K)
    ctx = plant.step_context(start, 1.0)
    return new.z, ctx, new.c_s_n, new.c_s_p, -current / plant.cell.electrode_area_m2


def test_a_closed_profile_turns_its_electrical_work_into_heat_stored_and_lost():
    """Charge, discharge back to the same SOC, rest 2 h: sum(I V dt) = C_th dT + sum(hA (T - T_amb) dt).

    The side reaction's lithium and the electrolyte's heat of mixing (not modelled)
    leave 0.1 %; a missing or doubled source would leave tens of per cent.
    """
    th = LumpedThermal(h_W_m2K=10.0)
    plant = DFN(thermal=th)
    traj = plant.simulate(np.r_[np.full(1200, 5.0), np.full(1200, -5.0), np.zeros(7200)], soc0=0.3)
    assert traj.soc[-1] == pytest.approx(0.3, abs=1e-4)
    assert traj.temperature_K.max() > th.ambient_K + 3.0  # it did warm
    work = float(np.sum(traj.current[1:] * traj.voltage[1:]))  # J (1-s steps)
    stored = th.heat_capacity_J_K * (traj.temperature_K[-1] - traj.temperature_K[0])
    lost = float(np.sum(th.conductance_W_K * (traj.temperature_K[1:] - th.ambient_K)))
    assert stored + lost == pytest.approx(work, rel=3e-3)


def test_a_reversed_constant_current_reaches_the_steady_state_its_power_fixes():
    """+-10 A reversed every 10 s (the SOC stays put): in the periodic steady state
    h A (mean T - T_amb) = mean(I V), the work the cell turns into heat."""
    th = LumpedThermal(h_W_m2K=10.0, rho_cp_J_m3K=2e5)  # tau = 91 s
    plant = DFN(thermal=th)
    traj = plant.simulate(np.tile(np.r_[np.full(10, 10.0), np.full(10, -10.0)], 100), soc0=0.5)
    last = slice(len(traj) - 400, len(traj))
    power = float(np.mean(traj.current[last] * traj.voltage[last]))
    rise = float(np.mean(traj.temperature_K[last])) - th.ambient_K
    assert rise > 20.0
    assert th.conductance_W_K * rise == pytest.approx(power, rel=0.02)


def test_the_cell_warms_more_with_poor_cooling_and_its_kinetics_follow():
    """1.5C for 10 min: poor cooling (h = 5) ends warmer than good (h = 50), and the
    warmer cell's voltage is lower (faster kinetics and transport)."""
    runs = {
        h: DFN(thermal=LumpedThermal(h_W_m2K=h)).simulate(np.full(600, 7.5), soc0=0.2)
        for h in (5.0, 50.0)
    }
    assert runs[5.0].temperature_K[-1] > runs[50.0].temperature_K[-1] + 3.0
    assert runs[5.0].voltage[-1] < runs[50.0].voltage[-1]


def test_both_kernels_step_the_thermal_plant_alike():
    th = LumpedThermal(ambient_K=283.15, h_W_m2K=10.0)
    current = np.r_[np.full(300, 7.5), np.zeros(60), np.full(200, -5.0)]
    a = DFN(thermal=th, kernel="numpy").simulate(current)
    b = DFN(thermal=th, kernel="numba").simulate(current)
    np.testing.assert_allclose(a.temperature_K, b.temperature_K, rtol=0, atol=1e-8)
    np.testing.assert_allclose(a.voltage, b.voltage, rtol=0, atol=1e-9)
    assert a.q_loss[-1] == pytest.approx(b.q_loss[-1], rel=1e-9)


def test_a_plant_error_crosses_a_process_boundary_whole():
    """A worker's PlantError (a cell past 60 °C in a study's process pool) reaches the
    parent with its message, time and quantity."""
    import pickle

    err = PlantError("the cell temperature reached 334.00 K", 812.0, "cell temperature")
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is PlantError and str(back) == str(err)
    assert (back.time_s, back.quantity) == (812.0, "cell temperature")
