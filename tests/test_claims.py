"""The claims' verdicts (studies.sweep.claims): a claim within its own noise is a tie; and
the extension minutes of a completed short charge (studies.sweep.extension_minutes)."""

import numpy as np
import pandas as pd
import pytest

from agecharge_edu.studies.sweep import claims, extension_minutes


def _table(gaps):
    """The offline surrogate and the gamma = 1 loop at one charge time per relative gap."""
    rows = []
    for k, gap in enumerate(gaps):
        t = 60.0 + 10.0 * k
        for strategy, gamma, q in (
            ("offline-surrogate", None, 1e-3),
            ("closed-loop", 1.0, 1e-3 * (1 - gap)),
        ):
            rows.append(
                dict(
                    strategy=strategy,
                    gamma=gamma,
                    t_final_min=t,
                    q_loss_Ah=q,
                    q_loss_at_target_Ah=q,
                    dq_loss_dsoc_Ah=2e-3,
                )
            )
    return pd.DataFrame(rows).assign(scenario="i_min=0", status="ok", observer=None)


CLAIM = "closed loop (gamma = 1) beats the offline surrogate"


@pytest.mark.parametrize(
    "gaps, verdict, counts",
    [
        ((0.005, 0.004), "reproduced", ("2/2", 0, 0)),
        ((0.0005, -0.0002), "tie", ("0/2", 2, 0)),  # every pair within the 0.1 % margin
        ((0.0005, -0.004), "not reproduced", ("0/2", 1, 1)),
        ((0.005, 0.0002), "partly", ("1/2", 1, 0)),
    ],
)
def test_a_claim_within_its_own_noise_is_a_tie(gaps, verdict, counts):
    row = claims(_table(gaps)).set_index("claim").loc[CLAIM]
    assert row["verdict"] == verdict
    assert (row["holds_in"], row["ties"], row["reversed"]) == counts


def test_the_same_claim_is_a_tie_as_made_where_the_tolerance_blurs_it():
    # 0.5 %: a verdict at the target, within SOC_TOLERANCE x (m_a + m_b) = 0.8 % as made
    table = _table((0.005, 0.005))
    assert claims(table).set_index("claim").loc[CLAIM, "verdict"] == "reproduced"
    assert claims(table, at_target=False).set_index("claim").loc[CLAIM, "verdict"] == "tie"


def test_extension_minutes_reads_the_column_or_an_old_tables_text():
    reasons = [
        "interpolated where the SOC crossed 0.9",
        "extended from its final state by 130 s at 2.09 A (from SOC 0.8855)",
        "unreached: stopped at SOC 0.8448 with the last current 5.15e-11 A ~ 0",
        "no charge",
    ]
    old = pd.DataFrame({"at_target": reasons, "q_loss_at_target_Ah": [1.0, 1.0, None, None]})
    minutes = extension_minutes(old)
    assert minutes.iloc[0] == 0.0 and minutes.iloc[1] == pytest.approx(130 / 60)
    assert minutes.iloc[2:].isna().all()
    new = old.assign(extension_s=[0.0, 130.0, 900.0, None])
    assert extension_minutes(new).iloc[:2].tolist() == [0.0, pytest.approx(130 / 60)]
    assert extension_minutes(new).iloc[2:].isna().all()  # no loss at the target
    mixed = new.assign(extension_s=[0.0, None, None, None])  # a cache of old and new rows
    assert extension_minutes(mixed).iloc[1] == pytest.approx(130 / 60)
    assert np.isnan(extension_minutes(pd.DataFrame({"q_loss_Ah": [1.0]})).iloc[0])
