"""The gap split (studies.gap): a surrogate plan's excess over the DFN's optimum, compared
at exactly the target SOC, with the extension minutes beside."""

from types import SimpleNamespace

import numpy as np
import pytest

from agecharge_edu.charging.result import LossAtTarget
from agecharge_edu.studies.gap import GapSplit, gap_table


def _charge(q_made, status="ok", minutes=60.0):
    problem = SimpleNamespace(t_final_s=60.0 * minutes, i_max_A=None)
    return SimpleNamespace(q_loss_Ah=q_made, status=status, problem=problem)


def _at(q, extension_s=0.0):
    how = "interpolated" if extension_s == 0 else "extended"
    return LossAtTarget(q, 1e-3, how, how, extension_s)


def _split():
    # as made the plan stopped short and looks cheaper than it is: at the target it is not
    optimum, priced, plan = _charge(1.000e-3), _charge(1.001e-3), _charge(1.0005e-3)
    at = (_at(1.000e-3), _at(1.0012e-3, 30.0), _at(1.004e-3, 120.0))
    return GapSplit("paper", "paper", optimum, priced, plan, 2.0e-3, 1.9e-3, at_target=at)


def test_the_split_compares_losses_at_the_target_soc_and_reports_the_extensions():
    split = _split()
    assert split.total == pytest.approx(4.0e-3)
    assert split.loss_model_share == pytest.approx(1.2e-3)
    assert split.dynamics_share == pytest.approx(2.8e-3)
    made = split.shares(at_target=False)
    assert made["total"] == pytest.approx(5e-4) and made["loss_model"] == pytest.approx(1e-3)
    row = gap_table([split]).iloc[0]
    assert row["total [%]"] == pytest.approx(0.4)
    assert row["loss model [%]"] + row["dynamics [%]"] == pytest.approx(row["total [%]"])
    assert row["misranking [%]"] == pytest.approx(100 * (2.0 / 1.9 - 1))
    assert (row["optimum ext. [min]"], row["loss model ext. [min]"], row["plan ext. [min]"]) == (
        0.0,
        0.5,
        2.0,
    )
    as_made = gap_table([split], at_target=False)
    assert "plan ext. [min]" not in as_made
    assert as_made.iloc[0]["total [%]"] == pytest.approx(0.05)


def test_an_unreached_target_is_nan_and_a_split_without_losses_at_the_target_says_so():
    split = _split()
    unreached = LossAtTarget(None, None, "unreached", "unreached: ...", 900.0)
    broken = GapSplit(
        *[
            getattr(split, f)
            for f in (
                "surrogate",
                "loss",
                "optimum",
                "loss_model_optimum",
                "plan",
                "price_of_optimum_Ah",
                "price_of_plan_Ah",
            )
        ],
        at_target=(split.at_target[0], split.at_target[1], unreached),
    )
    assert np.isnan(broken.total) and np.isfinite(broken.loss_model_share)
    bare = GapSplit("paper", "paper", split.optimum, split.loss_model_optimum, split.plan, 1.0, 1.0)
    with pytest.raises(ValueError, match="at_target=False"):
        _ = bare.total
    assert bare.shares(at_target=False)["total"] == pytest.approx(5e-4)
