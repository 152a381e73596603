"""A strategy added in one place reaches every consumer of the registry.

A toy strategy (a constant current that delivers the target in the charge time) is
registered once, by the fixture, and found in :func:`charge`, the CLI's choices and its
``charge`` command, a sweep row, Fig. 4's legend and the explorer's choices (and its
charge, read back from the sweep's cache). The consumers read the registry when they run,
so nothing else is patched.
"""

import time

import numpy as np
import pytest

from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.result import ChargeResult
from agecharge_edu.charging.strategies import (
    STRATEGIES,
    Strategy,
    charge,
    interactive_strategies,
    register,
)

TOY = "toy-cc"


def _constant_current(plant, problem):
    """A constant current that carries ``soc0`` to ``soc_final`` in ``t_final_s`` (no CV)."""
    start = time.perf_counter()
    current = 3600.0 * plant.capacity_Ah * (problem.soc_final - problem.soc0) / problem.t_final_s
    steps = int(round(problem.t_final_s / problem.dt))
    traj = plant.simulate(np.full(steps, current), dt=problem.dt, soc0=problem.soc0)
    return ChargeResult(
        strategy=TOY,
        gamma=None,
        problem=problem,
        trajectory=traj,
        soc_est=None,
        voltage_est=None,
        charge_time_s=float(traj.time[-1]),
        wall_time_s=time.perf_counter() - start,
    )


@pytest.fixture
def toy(monkeypatch):
    """The toy strategy, registered for one test: ONE entry of the registry."""
    strategy = Strategy(
        TOY,
        "a constant current of the charge time (no CV)",
        "protocol",
        _constant_current,
        label="toy CC",
        style=dict(color="tab:olive", ls="-.", marker="x"),
    )
    monkeypatch.setitem(STRATEGIES, TOY, strategy)  # as register(strategy) does
    return strategy


def test_register_adds_one_entry_once():
    strategy = Strategy(TOY, "a toy", "protocol", _constant_current)
    try:
        assert register(strategy) is strategy and STRATEGIES[TOY] is strategy
        assert list(STRATEGIES)[-1] == TOY  # after the others (Fig. 4's legend order)
        with pytest.raises(ValueError, match="registered already"):
            register(strategy)
    finally:
        STRATEGIES.pop(TOY, None)
    with pytest.raises(ValueError, match="must be a Strategy"):
        register("cccv")


def test_a_registered_strategy_is_charged_and_labelled(toy, plant):
    problem = ChargingProblem.from_minutes(30.0, soc0=0.6)
    result = charge(TOY, plant, problem)
    assert result.strategy == TOY and result.label == "toy CC"
    assert abs(result.final_soc - 0.9) < 1e-3
    with pytest.raises(ValueError, match=f"'{TOY}' does not take"):
        charge(TOY, plant, problem, gamma=1.0)


def test_a_registered_strategy_is_offered_by_the_cli(toy, capsys):
    from agecharge_edu.cli import build_parser, main

    assert TOY in interactive_strategies()
    assert build_parser().parse_args(["charge", "--strategy", TOY]).strategy == TOY
    code = main(["charge", "--strategy", TOY, "--t-final", "30", "--soc0", "0.6"])
    assert code in (0, 3)  # delivered, or missed by the toy's lack of CV
    assert "strategy        toy CC" in capsys.readouterr().out


def test_a_registered_strategy_is_a_sweep_row_a_curve_of_fig4_and_an_explorer_choice(toy, tmp_path):
    import dataclasses

    import pandas as pd

    from agecharge_edu.course.explorer import Explorer, Setting
    from agecharge_edu.plotting import plot_pareto
    from agecharge_edu.studies.sweep import Case, cases, run_case

    assert TOY in {c.strategy for c in cases((60,), ("i_min=0",))}
    case = Case(TOY, "i_min=0", 60.0)
    row = run_case(case, tmp_path)
    assert row["strategy"] == TOY and row["q_loss_Ah"] > 0 and row["status"]
    table = pd.DataFrame([row, {**row, "t_final_min": 90.0}])
    axes = plot_pareto(table)
    assert "toy CC" in axes[0].get_legend_handles_labels()[1]

    (spec,) = (f for f in dataclasses.fields(Setting) if f.name == "strategy")
    assert TOY in spec.metadata["choices"]
    snap = Explorer(sweep_cache=tmp_path).update(strategy=TOY, t_final_min=60.0)
    assert snap.source == "sweep cache"  # the sweep's row of the toy, read back
    assert snap.q_loss_Ah == pytest.approx(row["q_loss_Ah"], rel=0, abs=0)


# A toy observer design, registered the same way, is tested in tests/test_registry_observer.py.
