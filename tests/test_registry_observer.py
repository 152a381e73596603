"""A new observer design is one class, registered in one place: the closed loop and the
surrogate's EKF then find it by its name."""

import numpy as np
import pytest

from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.strategies import charge
from agecharge_edu.estimation import designs
from agecharge_edu.estimation.designs import (
    DisturbanceDesign,
    SurrogateEKF,
    design_of,
    register_observer,
)

SHORT = ChargingProblem.from_minutes(20, soc0=0.2, soc_final=0.55, n_intervals=6)


class CountingDisturbance(DisturbanceDesign):
    """The offset-free design, keeping the plating bound at the planner's samples only,
    and counting the steps it filters (to show the closed loop ran it)."""

    name, label = "toy-disturbance", "EKF (toy)"
    intersample = False

    def __init__(self):
        self.steps = 0

    def counted(self, observer, current):
        super().counted(observer, current)
        self.steps += 1


@pytest.fixture
def toy():
    """The toy design, registered for one test and removed after it."""
    design = register_observer(CountingDisturbance())
    try:
        yield design
    finally:
        del designs.DESIGNS[design.name]


def test_a_registered_design_is_found_by_the_ekf(toy, surrogate, scheduled):
    assert design_of("toy-disturbance") is toy and "toy-disturbance" in designs.DESIGNS
    ekf = SurrogateEKF(surrogate, "toy-disturbance", soc0=0.5)
    assert ekf.spec is toy and ekf.design == "toy-disturbance"
    assert ekf.kf.C.shape[1] == surrogate.model.nstates + 1  # d, as its parent builds it
    ekf.update(5.0, float(surrogate.h(0.5)[0]))
    assert toy.steps == 1
    # an offset-free design builds for the SOC-scheduled surrogate too (its parent's)
    assert SurrogateEKF(scheduled, "toy-disturbance").spec is toy
    with pytest.raises(ValueError, match="registered already"):
        register_observer(CountingDisturbance())


def test_a_registered_design_runs_in_the_closed_loop(toy, plant, surrogate):
    """``charge(..., observer=name)`` plans and filters with the design's class: the
    margins follow its flags (offset-free: no voltage back-off; no inter-sample
    tightening), so the charge is the parent's with ``intersample=False``, bit for bit."""
    res = charge("closed-loop", plant, SHORT, surrogate=surrogate, observer="toy-disturbance")
    assert toy.steps == int(SHORT.interval_steps().sum())  # one update a second
    assert res.info["observer"] == "toy-disturbance" and res.info["backoff"] == {}
    assert res.fallbacks == 0
    parent = charge(
        "closed-loop", plant, SHORT, surrogate=surrogate, observer="disturbance", intersample=False
    )
    np.testing.assert_array_equal(res.trajectory.current, parent.trajectory.current)
    np.testing.assert_array_equal(res.soc_est, parent.soc_est)
    assert res.q_loss_Ah == parent.q_loss_Ah


def test_a_registered_design_is_a_cli_choice_a_sweep_row_a_curve_of_fig4_and_an_explorer_choice(
    toy, tmp_path, scheduled
):
    """The CLI's ``--observer``, the sweep's cases, Fig. 4's legend (the design's label) and
    the explorer's observer choices all read the registry."""
    import dataclasses

    import pandas as pd

    from agecharge_edu.cli import build_parser
    from agecharge_edu.course.explorer import Setting
    from agecharge_edu.plotting import plot_pareto
    from agecharge_edu.studies.sweep import Case, run_case

    assert build_parser().parse_args(["charge", "--observer", toy.name]).observer == toy.name
    case = Case("closed-loop", "i_min=0", 30.0, 1.0, n_intervals=6, observer=toy.name)
    row = run_case(case, tmp_path)
    assert row["observer"] == toy.name and row["q_loss_Ah"] > 0
    assert toy.steps == 30 * 60  # the row's charge ran the toy's filter
    table = pd.DataFrame([row, {**row, "t_final_min": 40.0}])
    labels = plot_pareto(table)[0].get_legend_handles_labels()[1]
    assert any(toy.label in label for label in labels), labels
    (spec,) = (f for f in dataclasses.fields(Setting) if f.name == "observer")
    assert toy.name in spec.metadata["choices"]
    assert Setting(observer=toy.name).observer == toy.name


def test_the_explorers_default_observer_is_the_closed_loops():
    from agecharge_edu.course import explorer

    assert explorer._DEFAULT_OBSERVER == designs.DEFAULT_OBSERVER


def test_the_toy_is_not_left_in_the_registry():
    assert "toy-disturbance" not in designs.DESIGNS
    with pytest.raises(ValueError, match="observer must be one of"):
        design_of("toy-disturbance")


def test_contributings_two_recipes_register_in_one_step(monkeypatch):
    """CONTRIBUTING.md's "How to add a strategy / an observer design": each snippet, run
    as written, is the one step that registers it."""
    import pathlib
    import re

    from agecharge_edu.charging.strategies import STRATEGIES

    monkeypatch.setattr(designs, "DESIGNS", dict(designs.DESIGNS))  # restored after
    text = (pathlib.Path(__file__).parents[1] / "CONTRIBUTING.md").read_text()
    strategy, observer = re.findall(r"```python\n(.*?)```", text, re.S)
    before = dict(STRATEGIES)
    try:
        exec(strategy, {})
        (added,) = set(STRATEGIES) - set(before)
        assert STRATEGIES[added].label and STRATEGIES[added].kind == "protocol"
    finally:
        for name in set(STRATEGIES) - set(before):
            del STRATEGIES[name]
    exec(observer, {})
    assert "slow-disturbance" in designs.DESIGNS
    assert design_of("slow-disturbance").offset_free  # inherited from its parent
