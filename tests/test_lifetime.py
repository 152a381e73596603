"""Lifetime projection by cycle jumping on the DFN."""

import numpy as np
import pytest

from agecharge_edu.plant.ageing import aged_cell
from agecharge_edu.plant.cells import chen2020
from agecharge_edu.studies.lifetime import project_lifetime


@pytest.mark.slow
def test_capacity_falls_by_exactly_the_lithium_the_cycles_lost():
    res = project_lifetime("cccv", t_final_min=90.0, block_cycles=1000, n_blocks=2)
    assert res.cycles.tolist() == [0.0, 1000.0, 2000.0]
    assert np.all(np.diff(res.retention) < 0) and res.retention[0] == 1.0
    # conservation: the window after the blocks is the cell aged by their total loss
    lost = 1000 * res.loss_per_cycle_Ah.sum()
    assert res.capacity_Ah[-1] == pytest.approx(aged_cell(chen2020(), lost).window.capacity_Ah)
    # the discharge loses something too, but less than the charge
    assert np.all(res.charge_loss_Ah < res.loss_per_cycle_Ah)
    assert np.all(res.loss_per_cycle_Ah < 2 * res.charge_loss_Ah)
    assert np.allclose(res.final_soc, 0.9, atol=1e-6)  # CC-CV ends at the true SOC
    assert res.status == ("ok", "ok") and res.missed == 0
    # end of life extrapolated at the last block's rate
    assert res.extrapolated
    slope = (res.retention[-1] - res.retention[-2]) / 1000.0
    assert res.cycles_to_eol == pytest.approx(2000.0 + (0.8 - res.retention[-1]) / slope)


@pytest.mark.slow
def test_end_of_life_is_interpolated_when_it_is_reached():
    res = project_lifetime(
        "cccv", t_final_min=90.0, block_cycles=600, n_blocks=3, eol_retention=0.96
    )
    assert not res.extrapolated
    assert res.retention[-1] <= 0.96 < res.retention[-2]  # stopped at end of life
    assert len(res.cycles) < 4
    k = len(res.cycles) - 1
    assert res.cycles[k - 1] <= res.cycles_to_eol <= res.cycles[k]
    with pytest.raises(ValueError, match="block_cycles = 20000 is too coarse"):
        project_lifetime("cccv", t_final_min=90.0, block_cycles=20000, n_blocks=1)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(strategy="pulse"), "strategy must be one of"),
        (dict(strategy="cccv", block_cycles=0), "block_cycles"),
        (dict(strategy="cccv", n_blocks=1.5), "n_blocks"),
        (dict(strategy="cccv", discharge_c=5.0), r"discharge_c must lie in \(0, 3\]"),
        (dict(strategy="cccv", eol_retention=1.2), r"eol_retention must lie in \(0, 1\)"),
    ],
)
def test_bad_input_is_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        project_lifetime(**kwargs)


@pytest.mark.slow
def test_a_charge_that_misses_its_target_on_the_aged_cell_is_counted():
    """The offline plan, made for the fresh cell, overcharges the aged one: each such
    simulated charge carries its ``over: ...`` status, and ``missed`` counts it."""
    res = project_lifetime(
        "offline-surrogate", t_final_min=90.0, block_cycles=1000, n_blocks=2, n_intervals=10
    )
    assert res.status[0] == "ok"  # the fresh cell: the plan fits
    assert res.status[1].startswith("over:") and res.final_soc[1] > 0.9 + 2e-3
    assert res.missed == 1
