"""Cells off the nominal one: lithium loss and film growth, and temperature."""

import numpy as np
import pytest

from agecharge_edu.constants import F, R
from agecharge_edu.plant.ageing import (
    _SEI,
    ACTIVATION_J_MOL,
    PLANT_CELLS,
    aged_cell,
    cell_at_temperature,
    film_growth_Ohm_m2,
)
from agecharge_edu.plant.cells import chen2020
from agecharge_edu.plant.dfn import DFN


def test_lost_lithium_leaves_the_inventory_and_the_window():
    fresh, aged = chen2020(), aged_cell(lithium_loss_Ah=0.25)
    neg = fresh.negative
    q_n = fresh.electrode_capacity_Ah(neg)
    lost = (neg.c_init_mol_m3 - aged.negative.c_init_mol_m3) / neg.c_max_mol_m3 * q_n
    assert lost == pytest.approx(0.25, rel=1e-12)  # exactly the inventory removed
    # the window shrinks by about the lost lithium (the OCV limits move it a little)
    assert fresh.window.capacity_Ah - aged.window.capacity_Ah == pytest.approx(0.25, abs=0.02)
    assert aged.positive == fresh.positive


def test_the_film_grows_as_the_sei_volume_says():
    cell = chen2020()
    neg = cell.negative
    surface = (
        3 * neg.active_fraction / neg.particle_radius_m * neg.thickness_m * cell.electrode_area_m2
    )
    loss_Ah = 0.01
    thickness = loss_Ah * 3600 / F / _SEI["li_per_sei"] * _SEI["molar_volume_m3_mol"] / surface
    assert film_growth_Ohm_m2(cell, loss_Ah) == pytest.approx(_SEI["resistivity_Ohm_m"] * thickness)
    assert film_growth_Ohm_m2(cell, 2 * loss_Ah) == pytest.approx(
        2 * film_growth_Ohm_m2(cell, loss_Ah)
    )
    aged = aged_cell(cell, loss_Ah)
    assert aged.side_reaction.R_f_Ohm_m2 - cell.side_reaction.R_f_Ohm_m2 == pytest.approx(
        film_growth_Ohm_m2(cell, loss_Ah)
    )


def test_an_aged_plant_charges_less_and_drops_more_voltage():
    fresh, aged = DFN(), DFN(aged_cell(lithium_loss_Ah=0.25))
    current = np.full(600, 5.0)
    a, b = fresh.simulate(current, soc0=0.5), aged.simulate(current, soc0=0.5)
    assert aged.capacity_Ah < fresh.capacity_Ah
    assert b.soc[-1] - 0.5 > a.soc[-1] - 0.5  # the same charge is more of a smaller window
    # the thicker film: a larger instantaneous voltage rise when the current starts
    assert b.voltage[1] - b.voltage[0] > a.voltage[1] - a.voltage[0]


def test_temperature_scales_by_arrhenius_and_reference_is_identity():
    same = cell_at_temperature(298.15)
    fresh = chen2020()
    assert same.negative.rate_constant == fresh.negative.rate_constant
    c = np.array([800.0, 1200.0])
    assert np.allclose(same.electrolyte.conductivity(c), fresh.electrolyte.conductivity(c))
    hot = cell_at_temperature(308.15)
    factor = np.exp(ACTIVATION_J_MOL["negative_rate"] / R * (1 / 298.15 - 1 / 308.15))
    assert hot.negative.rate_constant / fresh.negative.rate_constant == pytest.approx(factor)
    assert hot.side_reaction.i02_A_m2 > fresh.side_reaction.i02_A_m2
    assert np.all(hot.electrolyte.diffusivity(c) > fresh.electrolyte.diffusivity(c))
    # temperature enters the DFN's thermal voltage (Butler-Volmer, side reaction) too
    assert -DFN(hot).side_reaction_slope(1.0) == pytest.approx(2 * 0.5 * F / (R * 308.15))
    # faster kinetics and transport: a smaller voltage jump when a 1C charge starts
    current = np.full(5, 5.0)
    jumps = {}
    for name, cell in (("cold", cell_at_temperature(283.15)), ("ref", fresh), ("hot", hot)):
        traj = DFN(cell).simulate(current, soc0=0.5)
        jumps[name] = traj.voltage[1] - traj.voltage[0]
    assert jumps["cold"] > jumps["ref"] > jumps["hot"] > 0


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: aged_cell(lithium_loss_Ah=-1.0), r"lithium_loss_Ah must lie in \[0, "),
        (lambda: aged_cell(lithium_loss_Ah=4.0), "half the window"),
        (lambda: aged_cell(extra_film_Ohm_m2=-1.0), "extra_film_Ohm_m2"),
        (lambda: cell_at_temperature(400.0), r"temperature_K must lie in \[263.15, 333.15\]"),
        (lambda: film_growth_Ohm_m2(chen2020(), float("nan")), "lithium_loss_Ah"),
    ],
)
def test_bad_input_is_named(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_every_study_plant_is_a_valid_cell():
    for make in PLANT_CELLS.values():
        assert 4.5 < make().window.capacity_Ah < 5.3
