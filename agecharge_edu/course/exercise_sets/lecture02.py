"""Lecture 02's exercises: the surrogates' identification."""

from __future__ import annotations

import functools

import numpy as np

from agecharge_edu.course.exercise_sets._shared import plant, surrogate
from agecharge_edu.course.exercise_sets.base import Discussion, Exercise


@functools.lru_cache(maxsize=1)
def _validation_run():
    """The DFN on the validation profile from SOC 0.2 (lecture 02's Fig. 3 run)."""
    from agecharge_edu.surrogate.model import validation_profile

    dfn = plant()
    return dfn.simulate(validation_profile(dfn), soc0=0.2)


def _ref_02_1():
    # eq. (13): loss = alpha1 exp(alpha2 eta2); eta2 lower by 5 mV multiplies it by
    # exp(-alpha2 * 0.005) at every step (alpha2 < 0)
    return 100.0 * (np.exp(-surrogate().alpha2 * 0.005) - 1.0)


def _ref_02_2():
    from agecharge_edu.surrogate.identification import coulomb

    sur, run = surrogate(), _validation_run()
    current = run.current[1:]
    ytilde = run.outputs[1:] - sur.h(coulomb(0.2, current, sur.dt, sur.capacity_Ah))
    one_step = sur.arx.predict(current, ytilde)[:, 1]  # the eta2 row
    free_run = sur.arx.simulate(current)[:, 1]
    rms = lambda e: float(np.sqrt(np.mean(e**2)))  # noqa: E731
    return rms(free_run - ytilde[:, 1]) / rms(one_step - ytilde[:, 1])


#: The lecture's exercises, in order.
EXERCISES = [
    Exercise(
        "02.1",
        "Predict, then verify. Suppose the surrogate's eta2 were 5 mV too negative at every "
        "step of a charge, and everything else right. By how many per cent would eq. (13), "
        "with the paper's alpha2 (surrogate.alpha2), over-predict the capacity loss? "
        "Derive it first; then verify it numerically on a charge of your choice.",
        "%",
        _ref_02_1,
        rel=0.01,
        hint="eq. (13) is a sum of alpha1 exp(alpha2 eta2_k); shift every eta2_k by the "
        "same amount and factor the shift out of the sum",
    ),
    Exercise(
        "02.2",
        "Predict, then verify. Run the paper's ARX (surrogate.arx) on the validation "
        "profile twice: as a one-step predictor (ARXModel.predict, fed the DFN's own past outputs "
        "y - h(s)) and in free-run simulation (ARXModel.simulate, fed its own). What is "
        "the ratio of the eta2 row's simulation RMSE to its one-step-ahead RMSE, both "
        "against the DFN's y - h(s)? Predict first whether it is near 1, and why.",
        "-",
        _ref_02_2,
        rel=0.03,
        hint="simulate the DFN on validation_profile(plant) from soc0=0.2; ytilde = "
        "outputs[1:] - surrogate.h(coulomb(0.2, current, 1.0, plant.capacity_Ah)); "
        "column 1 is eta2",
    ),
    Discussion(
        "02.3",
        "The lecture says the equation-error fit of eq. (11) biases the slow modes. Show "
        "it on the simplest case: a first-order system x_k = a x_{k-1} + w_k measured as "
        "y_k = x_k + v_k, with white w and v. Derive the limit of the least-squares "
        "estimate of a from regressing y_k on y_{k-1}, say why it pulls a slow pole (a "
        "near 1) towards zero and by how much its time constant shrinks for a small noise "
        "ratio, and why fixing the poles (the scheduled surrogate's fit) removes this "
        "bias.",
    ),
    Discussion(
        "02.4",
        "Identify the SOC-scheduled surrogate without its input nonlinearity, "
        "ScheduledDesign(asinh_scales_c=()), so that the direct term is linear in the "
        "current. Which channel would you expect to suffer most, and on which of the two "
        "profiles? Argue from the table of section 'A surrogate good enough for its "
        "controller' (the DFN's dV/I and d(eta2)/I at four C-rates).",
    ),
]
