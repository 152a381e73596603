"""Lecture 06's derive-then-check exercise 06.2: the SCP's convex loss model predicts a
step's change of the DFN's loss, closer to the DFN than the linear model."""

import numpy as np
import pytest

from agecharge_edu.course.exercises import EXERCISES
from agecharge_edu.course.teacher import solution


@pytest.mark.slow
def test_06_2_is_the_convex_models_prediction_and_the_dfn_confirms_it():
    from agecharge_edu.charging.offline_dfn import sensitivities
    from agecharge_edu.course.exercise_sets import lecture06
    from agecharge_edu.course.exercise_sets._shared import plant

    s = lecture06.profile_sensitivities()
    predicted = solution("06.2")
    by_hand = 100 * (np.sum(s.q_steps * np.exp(s.d_q_steps[:, 0] / s.q_steps)) / s.q_loss_Ah - 1)
    assert predicted == pytest.approx(by_hand, rel=1e-12)
    moved = sensitivities(
        plant(),
        np.array(lecture06.PROFILE_A) + np.array([1.0, 0.0, 0.0]),
        np.full(3, lecture06.PROFILE_S),
        lecture06.PROFILE_SOC0,
        lecture06.PROFILE_SUBSTEPS,
    )
    true = 100 * (moved.q_loss_Ah / s.q_loss_Ah - 1)
    linear = 100 * s.d_q_loss[0] / s.q_loss_Ah
    assert linear < true < predicted  # "a little less", "clearly less still"
    assert abs(predicted - true) < abs(linear - true) / 2
    # the tolerance asks for the model, not the DFN's own change nor the linear one
    ex = EXERCISES["06.2"]
    assert (
        abs(true - predicted) > ex.rel * predicted and abs(linear - predicted) > ex.rel * predicted
    )
    assert f"{predicted:.1f}" not in ex.question
