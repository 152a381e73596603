"""The thermal study (``studies.thermal``) and its figure."""

import numpy as np
import pandas as pd
import pytest

from agecharge_edu.plotting import plot_thermal_fronts
from agecharge_edu.studies import thermal
from agecharge_edu.studies.thermal import BOUND_READERS, STRATEGIES, thermal_point, thermal_study


def test_a_protocol_point_is_judged_on_the_thermal_dfn():
    row = thermal_point(60.0, 25.0, "poor", "cccv")
    assert row["final_soc"] == pytest.approx(0.9, abs=2e-3)
    assert row["q_loss_at_target_Ah"] <= row["q_loss_Ah"] + 1e-12
    assert row["peak_temperature_C"] > 25.0 + 5.0  # it warmed
    assert row["over_voltage_mV"] <= 0.01  # CC-CV holds 4.2 V exactly
    assert row["bounded"] and row["h_W_m2K"] == 10.0


def test_the_study_charges_each_bound_reader_with_and_without_the_bound(monkeypatch):
    calls = []

    def fake(t, ambient, cooling, strategy, bounded, n):
        calls.append((strategy, bounded))
        return dict(t_final_min=t, ambient_C=ambient, cooling=cooling, strategy=strategy,
                    bounded=bounded)  # fmt: skip

    monkeypatch.setattr(thermal, "thermal_point", fake)
    table = thermal_study((60.0,), (25.0,), ("poor",))
    assert len(table) == len(STRATEGIES) + len(BOUND_READERS)
    assert {s for s, b in calls if not b} == set(BOUND_READERS)
    assert len(thermal_study((60.0,), (25.0,), ("poor",), unbounded=False)) == len(STRATEGIES)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(cooling="icy"), "cooling must be one of"),
        (dict(strategy="cc"), "strategy must be one of"),
    ],
)
def test_bad_study_points_are_refused(kwargs, match):
    point = {**dict(t_final_min=60.0, ambient_C=25.0, cooling="poor", strategy="cccv"), **kwargs}
    with pytest.raises(ValueError, match=match):
        thermal_point(**point)
    with pytest.raises(ValueError, match="jobs must be"):
        thermal_study(jobs=0)


def test_the_fronts_have_a_panel_per_ambient_and_cross_the_missed_charges():
    rows = []
    for ambient in (10.0, 25.0):
        for t in (60.0, 90.0):
            for strategy in ("thermal", "cccv"):
                missed = ambient == 10.0 and t == 60.0 and strategy == "thermal"
                rows.append(dict(
                    t_final_min=t, ambient_C=ambient, cooling="poor", strategy=strategy,
                    bounded=True, q_loss_Ah=1e-3, q_loss_at_target_Ah=np.nan if missed else 1e-3,
                    final_soc=0.85 if missed else 0.9,
                    over_temperature_K=0.0, over_voltage_mV=0.0, plating_mV=0.0,
                ))  # fmt: skip
    axes = plot_thermal_fronts(pd.DataFrame(rows))
    assert [ax.get_title() for ax in axes] == ["ambient 10 °C", "ambient 25 °C"]
    crosses = [ln for ln in axes[0].lines if ln.get_marker() == "x" and len(ln.get_xdata())]
    assert len(crosses) == 1 and list(crosses[0].get_xdata()) == [60.0]
