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
        worked="Eq. (13) sums alpha1 exp(alpha2 eta2_k) over the steps. Shifting every "
        "eta2_k by -5 mV multiplies every term, hence the sum, by exp(-0.005 alpha2), "
        "whatever the charge: the relative error is exp(-0.005 alpha2) - 1. With "
        "alpha2 = -2 alpha_c2 F / (R T) (about -39 1/V for alpha_c2 = 0.5 at 298 K) it is "
        "about a fifth of the loss: a few millivolts of bias in the surrogate's eta2 "
        "cost more than its voltage error suggests.",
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
        worked="The one-step-ahead prediction is what eq. (11) minimises: each step is "
        "corrected by the DFN's measured past outputs, so the errors of the slow "
        "dynamics never accumulate. In simulation the model feeds back its own past "
        "outputs, and a small error in a pole close to 1 grows over hundreds of "
        "steps. The eta2 row's own coefficient on eta2(k-1) is close to -1 (a pole near "
        "1), so one step ahead it mostly copies the measured eta2(k-1), and in "
        "simulation it carries every earlier error along. The ratio is well above 1: "
        "the identification criterion is not the error the controller sees. (The "
        "voltage row has no past voltage, only the other outputs' past values: try it, "
        "and explain why its two errors are alike.)",
    ),
    Discussion(
        "02.3",
        "Why does the equation-error fit of eq. (11) bias the slow modes of the paper's "
        "ARX, and why does prescribing the poles (the SOC-scheduled surrogate) turn the "
        "fit into an output-error one?",
        "Eq. (11) minimises the one-step-ahead error y_k - yhat_k, where yhat_k uses the "
        "measured past outputs. At a 1-s sampling time consecutive samples of a slow "
        "mode differ very little, so its effect on the one-step error is tiny: the "
        "criterion is dominated by the fast parts (the ohmic and kinetic response to "
        "current steps) and by the DFN's nonlinearity, and the coefficients of the slow "
        "modes are whatever fits those best. The regressors are also noisy versions of "
        "the outputs (the DFN's nonlinear, SOC-dependent residue plays the noise), and "
        "least squares with noisy lagged outputs as regressors is biased, pulling the "
        "poles: an error of 0.001 in a pole near 0.999 changes a 1000-s time constant "
        "by a factor of two, invisible one step ahead, large in simulation. Equivalently, "
        "the equation error is the output error filtered by A(q), a high-pass filter "
        "that weights high frequencies. With the poles prescribed, the model is a sum "
        "of known filtered inputs: states z_k = sum p^i (1 - p) beta I_(k-i) computed "
        "from the current alone, never from measured outputs. The prediction is then "
        "the simulation, linear in the remaining parameters (the input gains and the "
        "direct terms), so ordinary least squares minimises the simulation (output) "
        "error itself, with no bias from lagged outputs: an orthonormal-basis-function "
        "model. The price is the choice of the poles, made by hand (5, 60, 1000 s).",
    ),
    Discussion(
        "02.4",
        "Identify the SOC-scheduled surrogate without its input nonlinearity, "
        "ScheduledDesign(asinh_scales_c=()), so that the direct term is linear in the "
        "current. Which channel would you expect to suffer most, and on which of the two "
        "profiles? Argue from the table of section 'A surrogate good enough for its "
        "controller' (the DFN's dV/I and d(eta2)/I at four C-rates).",
        "Expect the voltage and eta2 to suffer most, and most on the pulsed charge. The table shows the DFN's "
        "one-second response per ampere falling with the C-rate (the Butler-Volmer "
        "kinetics make the kinetic overpotential an asinh of the current), while a "
        "linear direct term has one slope for every current. A least-squares fit "
        "averages that slope over the data, so it over-predicts the jump at high "
        "currents and under-predicts it at low ones. The smooth validation charge "
        "changes its current slowly, and the slow states partly absorb the averaged "
        "error; the pulsed charge jumps between 1.5C, 1C, 0.5C and rest every minute, "
        "so the instantaneous overpotential, where the asinh is most curved (near zero "
        "current), is exercised at every edge. The surface stoichiometries and the "
        "electrolyte are driven through the slow states and hardly change. Through "
        "eq. (13), a biased eta2 costs the loss model an exponential of the bias "
        "(Exercise 02.1). Verify it by identifying the design (a few minutes) and "
        "comparing the accuracy tables.",
    ),
]
