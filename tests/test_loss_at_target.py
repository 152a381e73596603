"""The DFN's capacity loss at exactly the target SOC (charging.result.loss_at_target)."""

from dataclasses import replace

import numpy as np
import pytest

from agecharge_edu.charging.result import loss_at_target
from agecharge_edu.plant.dfn import DFN

CURRENT_A = 10.0  # 2C: 300 s carry SOC 0.2 to about 0.36


@pytest.fixture(scope="module")
def plant():
    return DFN()


@pytest.fixture(scope="module")
def long_charge(plant):
    return plant.simulate(np.full(300, CURRENT_A), soc0=0.2)


@pytest.fixture(scope="module")
def short_charge(plant):
    return plant.simulate(np.full(240, CURRENT_A), soc0=0.2)


def test_a_charge_past_its_target_reads_the_loss_where_it_crossed(long_charge):
    soc, q = long_charge.soc, long_charge.q_loss
    assert np.all(np.diff(soc) > 0)  # charging: np.interp applies
    at = loss_at_target(long_charge, 0.3)
    assert at.how == "interpolated" and at.extension_s == 0.0
    assert at.q_loss_Ah == pytest.approx(np.interp(0.3, soc, q), rel=1e-12)
    assert at.q_loss_Ah < q[-1]  # the charge as made went further and lost more
    secant = (np.interp(0.3, soc, q) - np.interp(0.298, soc, q)) / 0.002
    assert at.marginal_Ah == pytest.approx(secant, rel=1e-12)


def test_a_short_charge_is_extended_as_if_it_had_run_on(plant, short_charge, long_charge):
    target = 0.35
    assert short_charge.soc[-1] < target < long_charge.soc[-1]
    extended = loss_at_target(short_charge, target, plant)
    direct = loss_at_target(long_charge, target)  # the longer profile, simulated directly
    assert extended.how == "extended" and 0 < extended.extension_s <= 60
    assert extended.q_loss_Ah == pytest.approx(direct.q_loss_Ah, rel=1e-9)
    assert extended.marginal_Ah == pytest.approx(direct.marginal_Ah, rel=1e-9)
    # read back without a final state (a cached series): rebuilt by re-running it
    bare = replace(short_charge, final_state=None)
    rebuilt = loss_at_target(bare, target, plant)
    assert rebuilt.q_loss_Ah == pytest.approx(direct.q_loss_Ah, rel=1e-9)
    assert "rebuilt" in rebuilt.reason


def test_a_charge_that_cannot_arrive_says_why_not_nan(plant, short_charge):
    resting = plant.simulate(np.r_[np.full(100, CURRENT_A), np.zeros(5)], soc0=0.2)
    at = loss_at_target(resting, 0.35, plant)
    assert at.how == "unreached" and at.q_loss_Ah is None and "~ 0" in at.reason
    capped = loss_at_target(short_charge, 0.35, plant, max_extension_s=5.0)
    assert capped.q_loss_Ah is None and "5 s" in capped.reason
    row = capped.as_row()
    assert row["q_loss_at_target_Ah"] is None and row["at_target"].startswith("unreached")


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(trajectory="not a trajectory"), "PlantTrajectory"),
        (dict(target_soc=1.2), "target_soc"),
        (dict(target_soc=0.1), "not below the target"),
        (dict(band=0.0), "band"),
        (dict(max_extension_s=-1.0), "max_extension_s"),
        (dict(target_soc=0.35), "pass the plant"),
    ],
)
def test_bad_input_is_named(short_charge, kwargs, match):
    args = dict(trajectory=short_charge, target_soc=0.3, **{})
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        loss_at_target(**args)


def test_every_sweep_row_reports_the_loss_at_target_and_old_rows_are_completed(
    tmp_path, monkeypatch
):
    import json
    import os

    from agecharge_edu.studies.sweep import Case, run_case, runner, view

    folder = str(tmp_path / "sweep")
    case = Case("cccv", "i_min=0", 60.0)
    row = run_case(case, folder)
    at = view(case, folder).loss_at_target(case.plant())
    assert row["q_loss_at_target_Ah"] == pytest.approx(at.q_loss_Ah, rel=1e-9)
    assert np.isfinite(row["dq_loss_dsoc_Ah"]) and row["dq_loss_dsoc_Ah"] > 0
    assert row["at_target"] == at.reason
    # a row cached before the column existed is completed from its series, not re-run
    path = os.path.join(folder, case.key() + ".json")
    old = {k: v for k, v in row.items() if k not in at.as_row()}
    with open(path, "w") as fh:
        json.dump(old, fh)

    def boom(*args, **kwargs):
        raise AssertionError("a cached case was recomputed")

    monkeypatch.setattr(runner, "_compute", boom)
    again = run_case(case, folder)
    assert again["q_loss_at_target_Ah"] == pytest.approx(row["q_loss_at_target_Ah"], rel=1e-9)
    with open(path) as fh:
        assert "q_loss_at_target_Ah" in json.load(fh)  # written back


def test_a_difference_within_the_soc_tolerance_is_a_tie_as_made_but_not_at_the_target():
    import pandas as pd

    from agecharge_edu.charging.result import SOC_TOLERANCE
    from agecharge_edu.studies.sweep import claims
    from agecharge_edu.studies.sweep.table import verdict_threshold

    marginal = 2e-3  # A h per unit SOC
    noise = verdict_threshold(marginal, marginal)
    assert noise == pytest.approx(2 * SOC_TOLERANCE * marginal)
    base = 5e-4
    rows = []
    for t, gap in ((60.0, 0.5 * noise), (70.0, 2.0 * noise)):  # as made: a tie, a verdict
        for strategy, gamma, q in (
            ("offline-surrogate", None, base),
            ("closed-loop", 1.0, base - gap),
        ):
            late = strategy == "closed-loop" and t == 60.0
            rows.append(
                dict(
                    strategy=strategy,
                    gamma=gamma,
                    t_final_min=t,
                    q_loss_Ah=q,
                    # at the target the 60-min loop is the worse one: what is compared differs
                    q_loss_at_target_Ah=base + 2e-5 if late else q,
                    dq_loss_dsoc_Ah=marginal,
                )
            )
    table = pd.DataFrame(rows).assign(scenario="i_min=0", status="ok", observer=None)
    claim = "closed loop (gamma = 1) beats the offline surrogate"
    made = claims(table, margin=0.0, at_target=False).set_index("claim").loc[claim]
    assert made["holds_in"] == "1/2" and made["ties"] == 1  # the small gap is stopping noise
    assert made["threshold_pct"] == pytest.approx(100 * noise / base, abs=0.01)
    assert "as made" in made["basis"] and "SOC_TOLERANCE" in made["basis"]
    # at the same charge the tolerance does not enter: the 60-min loop, worse by 2e-5 A h,
    # loses its pair, the 70-min one holds, and nothing is a tie
    same = claims(table, margin=0.0).set_index("claim").loc[claim]
    assert same["holds_in"] == "1/2" and same["ties"] == 0
    assert same["threshold_pct"] == 0.0 and "target" in same["basis"]
    # as made without the marginal costs only the fixed margin applies: both pairs hold
    bare = claims(table.drop(columns="dq_loss_dsoc_Ah"), margin=0.0, at_target=False)
    assert bare.set_index("claim").loc[claim, "holds_in"] == "2/2"
    with pytest.raises(ValueError, match="marginal"):
        verdict_threshold(-1.0, 1.0)
