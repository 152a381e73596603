"""Lifetime projection by cycle jumping on the DFN, behind one charger cut-off."""

import numpy as np
import pytest

from agecharge_edu.charging import strategies
from agecharge_edu.charging.protocols import CCCV
from agecharge_edu.charging.result import ChargeResult
from agecharge_edu.plant.ageing import aged_cell
from agecharge_edu.plant.bench import VoltageCutoff, delivered_Ah
from agecharge_edu.plant.cells import chen2020
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.studies.lifetime import Cutoffs, Cycling, project_lifetime

#: How far the DFN may overshoot the cut-off in the one 1-s step that reaches it [V].
STEP_TOLERANCE_V = 5e-3


@pytest.mark.slow
def test_capacity_falls_by_exactly_the_lithium_the_cycles_lost():
    res = project_lifetime("cccv", t_final_min=90.0, cycling=Cycling(block_cycles=1000, n_blocks=2))
    assert res.cycles.tolist() == [0.0, 1000.0, 2000.0]
    assert np.all(np.diff(res.retention) < 0) and res.retention[0] == 1.0
    # conservation: the window after the blocks is the cell aged by their total loss
    lost = 1000 * res.loss_per_cycle_Ah.sum()
    assert res.capacity_Ah[-1] == pytest.approx(aged_cell(chen2020(), lost).window.capacity_Ah)
    # the discharge loses something too, but less than the charge
    assert np.all(res.charge_loss_Ah < res.loss_per_cycle_Ah)
    assert np.all(res.loss_per_cycle_Ah < 2 * res.charge_loss_Ah)
    # the fresh cell's CC-CV is the time-matched one: its current cut-off is the current
    # at which that charge reached SOC 0.9; the aged cell, charged by the same rules,
    # gets less (its window is smaller) and no SOC oracle tops it up
    assert res.final_soc[0] == pytest.approx(0.9, abs=2e-4)
    assert res.charge_time_s[0] == pytest.approx(90 * 60.0, abs=2.0)
    assert res.status[0] == "ok" and res.final_soc[1] < res.final_soc[0]
    assert np.all(res.max_voltage_V <= res.cutoff_V + 1e-9)  # CV holds the cut-off
    assert np.all(res.delivered_Ah > 0) and res.delivered_Ah[1] < res.delivered_Ah[0]
    # end of life extrapolated at the last block's rate
    assert res.extrapolated
    slope = (res.retention[-1] - res.retention[-2]) / 1000.0
    assert res.cycles_to_eol == pytest.approx(2000.0 + (0.8 - res.retention[-1]) / slope)


@pytest.mark.slow
def test_end_of_life_is_interpolated_when_it_is_reached():
    cycling = Cycling(block_cycles=600, n_blocks=3, eol_retention=0.96)
    res = project_lifetime("cccv", t_final_min=90.0, cycling=cycling)
    assert not res.extrapolated
    assert res.retention[-1] <= 0.96 < res.retention[-2]  # stopped at end of life
    assert len(res.cycles) < 4
    k = len(res.cycles) - 1
    assert res.cycles[k - 1] <= res.cycles_to_eol <= res.cycles[k]
    with pytest.raises(ValueError, match="block_cycles = 20000 is too coarse"):
        project_lifetime("cccv", t_final_min=90.0, cycling=Cycling(block_cycles=20000, n_blocks=1))


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: project_lifetime("pulse"), "strategy must be one of"),
        (lambda: Cycling(block_cycles=0), "block_cycles"),
        (lambda: Cycling(n_blocks=1.5), "n_blocks"),
        (lambda: Cycling(discharge_c=5.0), r"discharge_c must lie in \(0, 3\]"),
        (lambda: Cycling(eol_retention=1.2), r"eol_retention must lie in \(0, 1\)"),
        (lambda: Cycling(rest_after_min=-1.0), r"rest_after_min must lie in \[0, 600\]"),
        (lambda: project_lifetime("cccv", cycling=None), "cycling must be a Cycling"),
        (
            lambda: project_lifetime("cccv", cutoffs=Cutoffs(4.3)),
            r"cutoff_V must lie in \(3\.\d+, 4\.2\] V",
        ),
        (
            lambda: project_lifetime("cccv", cutoffs=Cutoffs(3.0)),
            r"cutoff_V must lie in \(3\.\d+, 4\.2\] V",
        ),
        (lambda: project_lifetime("cccv", cutoffs=Cutoffs(float("nan"))), "cutoff_V must lie in"),
        (lambda: Cutoffs(cv_cutoff_c=0.0), r"cv_cutoff_c must be None or lie in \(0, 1\]"),
        (lambda: Cutoffs(cv_cutoff_c=2.0), r"cv_cutoff_c must be None or lie in \(0, 1\]"),
        (lambda: project_lifetime("cccv", gamma=0.99), "cccv takes no option"),
    ],
)
def test_bad_input_is_named(make, match):
    with pytest.raises(ValueError, match=match):
        make()


@pytest.mark.slow
def test_the_cut_off_stops_the_offline_plan_on_the_aged_cell(scheduled):
    """The offline plan, made for the fresh cell, would overcharge the aged one beyond
    4.2 V: the charger's cut-off opens the circuit at 4.2 V, so the charge delivers less,
    says so (``short: ...``), and ``missed`` counts it."""
    res = project_lifetime(
        "offline-surrogate",
        t_final_min=90.0,
        cycling=Cycling(block_cycles=1000, n_blocks=2),
        n_intervals=10,
        surrogate=scheduled,
    )
    assert res.status[0] == "ok"  # the fresh cell: the plan fits
    assert res.max_voltage_V[1] >= res.cutoff_V  # the aged cell: the cut-off is reached
    assert res.max_voltage_V[1] <= res.cutoff_V + STEP_TOLERANCE_V
    assert res.status[1].startswith("short:") and "voltage bound 4.2 V reached" in res.status[1]
    assert res.final_soc[1] < 0.9 and res.missed == 1
    assert res.delivered_Ah[1] < res.delivered_Ah[0]
    assert np.all(res.charge_time_s == 90 * 60.0)  # the window, the open circuit included


@pytest.mark.slow
@pytest.mark.parametrize("strategy", ["cccv", "mscc", "offline-surrogate", "closed-loop"])
def test_every_strategy_is_stopped_at_the_same_voltage(strategy, scheduled):
    planned = strategies.STRATEGIES[strategy].needs_surrogate  # a protocol takes no surrogate
    res = project_lifetime(
        strategy,
        t_final_min=60.0,
        cycling=Cycling(block_cycles=1500, n_blocks=2),
        n_intervals=5,
        **({"surrogate": scheduled} if planned else {}),
    )
    assert res.cutoff_V == 4.2  # the problem's voltage bound
    assert np.all(res.max_voltage_V <= res.cutoff_V + STEP_TOLERANCE_V)
    assert np.all(np.isfinite(res.loss_per_Ah)) and np.all(res.loss_per_Ah > 0)


def test_the_cut_off_opens_the_circuit_and_reports_the_current_it_applied():
    plant = DFN()
    charger = VoltageCutoff(plant, 4.1)
    traj = charger.simulate(np.full(120, 10.0), soc0=0.5)  # 2C: 4.1 V after 37 s
    k = int(np.argmax(traj.voltage >= 4.1))
    assert k > 1  # it charged first, then tripped
    assert traj.voltage.max() <= 4.1 + STEP_TOLERANCE_V
    assert np.all(traj.current[1 : k + 1] == 10.0) and np.all(traj.current[k + 1 :] == 0.0)
    assert charger.is_open(traj.final_state)
    assert delivered_Ah(traj) == pytest.approx(10.0 * k / 3600.0)
    # the outputs of one step report the applied current, not the asked-for one
    _, out = charger.step(traj.final_state, 10.0)
    assert out.current_A == 0.0
    # the latch is per state: the state before the tripping step is not open, and a
    # strategy that discards the tripping step (a protocol switching to CV) is not stopped
    before = traj.final_state
    state = plant.initial_state(0.5)
    for _ in range(k - 1):
        state, _ = charger.step(state, 10.0)
    tripped, out = charger.step(state, 10.0)
    assert out.voltage >= 4.1 and charger.is_open(tripped) and not charger.is_open(state)
    _, out = charger.step(state, 10.0)
    assert out.current_A == 10.0
    _, out = charger.step_voltage(state, 4.2)  # a CV hold is capped at the cut-off
    assert out.voltage == pytest.approx(4.1, abs=1e-6) and out.current_A > 0
    assert charger.is_open(before)
    assert charger.capacity_Ah == plant.capacity_Ah  # the rest is the plant's
    with pytest.raises(ValueError, match=r"cutoff_V must be a number of volts in \(0, 10\)"):
        VoltageCutoff(plant, 12.0)


def test_cccv_with_a_current_cut_off_ends_its_cv_phase_there():
    plant = DFN()
    run = CCCV(10.0, 4.2, soc_target=None, i_cut_A=4.0).run(plant, soc0=0.8)
    traj = run.trajectory
    assert traj.current[-1] == pytest.approx(4.0, rel=2e-3)  # the partial step lands on it
    assert np.all(traj.current[1:-1] > 4.0)
    assert traj.voltage[-1] == pytest.approx(4.2, abs=1e-6) and traj.voltage.max() <= 4.2 + 1e-6
    assert run.charge_time_s == pytest.approx(traj.time[-1])
    with pytest.raises(ValueError, match="i_cut_A must be None or a current > 0"):
        CCCV(10.0, i_cut_A=-1.0)
    with pytest.raises(ValueError, match="soc_target is None: give i_cut_A"):
        CCCV(10.0, soc_target=None)


@pytest.mark.slow
def test_a_c20_cut_off_charges_further_and_the_loss_per_ah_shows_it():
    res = project_lifetime(
        "cccv", t_final_min=60.0, cycling=Cycling(1, 1), cutoffs=Cutoffs(cv_cutoff_c=0.05)
    )
    assert res.cv_cutoff_A == pytest.approx(0.05 * chen2020().nominal_capacity_Ah)
    assert res.final_soc[0] > 0.95 and res.status[0].startswith("over:")
    assert res.charge_time_s[0] > 60 * 60.0  # the CV phase runs on past the window
    assert res.delivered_Ah[0] > 0.75 * chen2020().window.capacity_Ah


def _fake_strategy(calls):
    """A strategy of the future closed loop's shape: takes ``learned`` and hands back
    ``learned``; its charge is one minute at 1C (known current, quick)."""

    def run(plant, problem, learned=None):
        calls.append(learned)
        traj = plant.simulate(np.full(60, 5.0), soc0=problem.soc0)
        return ChargeResult(
            strategy="fake",
            gamma=None,
            problem=problem,
            trajectory=traj,
            soc_est=None,
            voltage_est=None,
            charge_time_s=float(traj.time[-1]),
            wall_time_s=0.0,
            learned=("estimates after charge", len(calls)),
        )

    return strategies.Strategy(
        "fake", "a test strategy", "surrogate", run, options=frozenset({"learned"})
    )


def test_learned_estimates_carry_over_and_loss_per_ah_is_the_trajectorys(monkeypatch):
    calls = []
    monkeypatch.setitem(strategies.STRATEGIES, "fake", _fake_strategy(calls))
    res = project_lifetime("fake", t_final_min=60.0, cycling=Cycling(1, 2))
    # the first charge has nothing to carry over; the second gets the first's estimates
    assert calls == [None, ("estimates after charge", 1)]
    # known answer: the same minute at 1C and the 1C discharge, run independently
    plant = DFN()
    traj = plant.simulate(np.full(60, 5.0), soc0=0.2)
    charged = float(np.sum(traj.current[1:] * np.diff(traj.time))) / 3600.0
    assert charged == pytest.approx(5.0 / 60.0)
    charge_loss = float(traj.q_loss[-1] - traj.q_loss[0])
    state = traj.final_state
    for _ in range(30 * 60):  # the rest after the charge (rest_after_min = 30)
        state, _ = plant.step(state, 0.0, 1.0)
    t0 = state.time_s
    while state.soc > 0.2:
        state, _ = plant.step(state, -5.0, 1.0)
    discharged = 5.0 * (state.time_s - t0) / 3600.0
    cycle_loss = state.q_loss_Ah - traj.q_loss[0]
    assert res.delivered_Ah[0] == pytest.approx(charged, rel=1e-12)
    assert res.discharged_Ah[0] == pytest.approx(discharged, rel=1e-12)
    assert res.charge_loss_Ah[0] == pytest.approx(charge_loss, rel=1e-9)
    assert res.charge_loss_per_Ah[0] == pytest.approx(charge_loss / charged, rel=1e-9)
    assert res.loss_per_Ah[0] == pytest.approx(cycle_loss / discharged, rel=1e-9)
    assert res.cv_cutoff_A is None  # not a protocol


def test_a_strategy_without_the_learned_option_is_not_handed_it(monkeypatch):
    calls = []
    fake = _fake_strategy(calls)

    def run(plant, problem):  # no learned= option: charge() would refuse one
        return fake.run(plant, problem)

    monkeypatch.setitem(
        strategies.STRATEGIES, "fake", strategies.Strategy("fake", "no options", "surrogate", run)
    )
    res = project_lifetime("fake", t_final_min=60.0, cycling=Cycling(1, 2))
    assert calls == [None, None] and res.delivered_Ah.shape == (2,)
