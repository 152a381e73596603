"""Lecture 07's exercises: the closed loop at work and the paper's own run."""

from __future__ import annotations

import functools

from agecharge_edu.course.exercise_sets._shared import plant
from agecharge_edu.course.exercise_sets.base import Discussion, Exercise


@functools.lru_cache(maxsize=1)
def _explorer():
    from agecharge_edu.course.explorer import Explorer

    return Explorer(plant())


#: Exercise 07.1's closed loop: the paper's filter and planner on the paper's surrogate.
_PAPER_LOOP_07 = dict(
    strategy="closed-loop",
    t_final_min=67.0,
    n_intervals=20,
    surrogate="paper (eq. 24)",
    observer="paper",
    gamma=0.995,
)


def _ref_07_1():
    from dataclasses import asdict

    from agecharge_edu.course.explorer import Setting

    snap = _explorer().update(**asdict(Setting(**_PAPER_LOOP_07)))  # every other field default
    return float(snap.soc_est[-1] - snap.final_soc)  # the estimate minus the truth


def _final_soc_07_2(soc0_guess=None):
    """The final SOC of exercise 07.2's closed loop (default observer, gamma 0.999)."""
    from agecharge_edu.charging.problem import ChargingProblem
    from agecharge_edu.charging.strategies import charge

    options = {} if soc0_guess is None else {"soc0_guess": soc0_guess}
    problem = ChargingProblem(67 * 60.0, n_intervals=20)
    return charge("closed-loop", plant(), problem, gamma=0.999, **options).final_soc


def _ref_07_2():
    return 1e4 * (_final_soc_07_2(0.3) - _final_soc_07_2())


#: The lecture's exercises, in order.
EXERCISES = [
    Exercise(
        "07.1",
        "Predict, then verify. The explorer's closed loop at 67 min with 20 intervals, "
        "the paper's filter and planner on the paper's surrogate (observer='paper', "
        "surrogate='paper (eq. 24)') at gamma = 0.995. From the lecture's account of "
        "why the paper's filter stops short, predict the sign of the filter's final SOC "
        "estimate minus the DFN's final SOC. Then compute it: soc_est[-1] - final_soc "
        "of the explorer's snapshot.",
        "-",
        _ref_07_1,
        abs=0.004,
        hint="explorer.update(strategy='closed-loop', t_final_min=67, n_intervals=20, "
        "surrogate='paper (eq. 24)', observer='paper', gamma=0.995); the snapshot has "
        "soc_est and final_soc",
        worked="At gamma = 0.995 the paper's filter forgets every state, the SOC's too, "
        "and the account (the sweep's and the 67-min charges' status lines) has its "
        "estimate ending below the truth at every charge time from 60 to 120 min: "
        "predict a negative sign. One explorer update with the settings of the question "
        "gives the snapshot; subtract its final_soc from soc_est[-1]. With 20 intervals "
        "the numbers differ from those of the sweep's 100 (the committed 67-min row's "
        "estimate and final SOC), the sign does not.",
    ),
    Exercise(
        "07.2",
        "Predict, then verify: start the closed loop's observer from a wrong SOC "
        "(charge('closed-loop', plant, ChargingProblem(67 * 60.0, n_intervals=20), "
        "gamma=0.999, soc0_guess=0.3), the true SOC 0.2). Predict, for the default "
        "observer and for the paper's filter (observer='paper'), whether the final SOC "
        "moves, and why the two differ. Then compute, for the default observer, the "
        "change of the final SOC against the same loop from the true SOC, in units of "
        "1e-4: 1e4 (final SOC from the guess - final SOC from the true start).",
        "1e-4",
        _ref_07_2,
        rel=0.1,
        abs=0.5,
        hint="run the loop twice (with and without soc0_guess=0.3) and subtract the two "
        "results' final_soc; the sign says whether the loop delivered more or less. "
        "result.soc_est[0], the estimate after the rest, tells you what to expect",
        worked="The default (offset-free 'disturbance') observer starts from the rest "
        "before the charge: at rest the surrogate is exact (its dynamic state is zero and "
        "the voltage is h(s)), so one iterated update on the rest voltage, with the "
        "voltage sensor's accuracy, is an OCV look-up that replaces the wrong prior "
        "(SurrogateEKF.start). What is left of the error is the prior's small weight "
        "against the sensor's: result.soc_est[0] - 0.2 of the run from the guess. From "
        "then on the SOC is counted, not corrected, so that residual stays: the loop "
        "believes the cell fuller than it is and stops short by about it. The answer is "
        "therefore negative and close to -1e4 (soc_est[0] - 0.2). The paper's filter "
        "ignores the rest, but its voltage innovation moves the SOC at every step "
        "(lecture 04): it pulls the estimate to whatever SOC explains the measured "
        "voltage, so a wrong start is forgotten within minutes, and its final SOC hardly "
        "moves (run the same pair with observer='paper'); its shortfall from the target "
        "comes from the surrogate's own voltage error read as SOC, not from the start. "
        "The losses move with the delivered charge: compare them at the target SOC "
        "(ChargeResult.loss_at_target), not as made. The lesson: a wrong initial SOC is "
        "cheap to fix with a rest; an observer that reads model error as SOC is not.",
    ),
    Discussion(
        "07.3",
        "The closed loop written out updates the observer every second but re-plans only "
        "every t_f / n seconds, and each plan's voltage margin fades from the observer's "
        "disturbance d now into the offline back-off beta far ahead. Why not keep d as "
        "the margin over the whole remaining horizon, and why not use beta alone? What "
        "would re-planning every second buy, and what would it cost?",
        "d is what the surrogate gets wrong about the battery's voltage now: the "
        "offset-free observer integrates the measured error, so at the present it is "
        "better information than any prior. But the surrogate's error moves with the "
        "SOC and the current, and the voltage bound binds at the end of the charge (the "
        "bound activity of Figs. 7 and 8), where the current and the SOC are not those "
        "of now. Carried to the end, a d measured early (a transient at the start, or an "
        "error of the wrong sign for the tail) would loosen the binding bound, and the "
        "DFN would run over 4.2 V, or tighten it for nothing and cost loss. beta, the "
        "surrogate's worst validation error, is a safe margin where nothing is measured, "
        "but alone it ignores the measurement: it backs off by the worst case even when "
        "the battery is known to sit below the model. The fade (600 s) is a prior on how "
        "long a measured error persists; as the horizon shrinks, the end of the charge "
        "comes within it and the measured d takes over. Re-planning every second: by "
        "the principle of optimality a plan re-made from its own predicted state returns "
        "its own tail (lecture 05), so a new plan only changes anything when the "
        "estimate or d has moved away from the plan's prediction; with n intervals the "
        "loop already re-plans whenever that can matter, and re-planning every second "
        "would multiply the solves by t_f / n (each one an SCP of several convex "
        "programs) for corrections smaller than the solver's tolerance. The observer, "
        "by contrast, must see every sample: it is cheap, and every sample is "
        "information.",
    ),
]
