"""Lecture 07's exercises: the closed loop at work, the paper's own run and the explorer."""

from __future__ import annotations

import functools

from agecharge_edu.course.exercise_sets._shared import plant
from agecharge_edu.course.exercise_sets.base import Discussion, Exercise


@functools.lru_cache(maxsize=1)
def _explorer():
    from agecharge_edu.course.explorer import Explorer

    return Explorer(plant())


#: Exercise 07's strategy and intervals; 07.2 tightens the voltage bound to this [V].
_SETTING_07 = dict(strategy="offline-surrogate", n_intervals=20)
_TIGHT_V_MAX_V = 4.18


def _charge_07(t_final_min, v_max_V=None):
    """The explorer's delivered charge of exercise 07 in ``t_final_min`` with the voltage
    bound ``v_max_V`` (default: the default), every other field at its default."""
    from dataclasses import asdict

    from agecharge_edu.course.explorer import Setting

    bound = {} if v_max_V is None else {"v_max_V": v_max_V}
    setting = Setting(**_SETTING_07, t_final_min=t_final_min, **bound)
    snap = _explorer().update(**asdict(setting))
    if not snap.delivered:
        raise RuntimeError(f"exercise 07: the explorer's charge is not delivered: {snap.status}")
    return snap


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


def _ref_07_2():
    default = _charge_07(60.0).q_loss_Ah
    tight = _charge_07(60.0, _TIGHT_V_MAX_V).q_loss_Ah
    return 100.0 * (tight - default) / default


def _final_soc_07_5(soc0_guess=None):
    """The final SOC of exercise 07.5's closed loop (default observer, gamma 0.999)."""
    from agecharge_edu.charging.problem import ChargingProblem
    from agecharge_edu.charging.strategies import charge

    options = {} if soc0_guess is None else {"soc0_guess": soc0_guess}
    problem = ChargingProblem(67 * 60.0, n_intervals=20)
    return charge("closed-loop", plant(), problem, gamma=0.999, **options).final_soc


def _ref_07_5():
    return 1e4 * (_final_soc_07_5(0.3) - _final_soc_07_5())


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
        "Predict, then verify. The offline surrogate at t_f = 60 min and 20 intervals, "
        "where the voltage bound binds at the end of the charge: tighten it to 4.18 V "
        "(v_max_V = 4.18). Predict the sign of the change of the DFN's loss from what a "
        "tighter active bound does to the planner's optimum. Then compute: by how many "
        "per cent does the loss change against 60 min with the default bound (both "
        "charges deliver SOC 0.9)?",
        "%",
        _ref_07_2,
        abs=0.2,
        hint="explorer.update(strategy='offline-surrogate', t_final_min=60, "
        "n_intervals=20, v_max_V=4.2), then v_max_V=4.18; 100 (Q_tight - Q_default) / "
        "Q_default",
        worked="A tighter bound shrinks the planner's feasible set, and where the bound is "
        "active its optimum rises: predict a positive change. Two explorer updates of "
        "the offline surrogate at 60 min and 20 intervals, the default voltage bound and "
        "then v_max_V = 4.18, both delivering SOC 0.9, and the relative change of the "
        "DFN's loss. Exercise 07.3 asks why the sign holds on the DFN too.",
    ),
    Discussion(
        "07.3",
        "Explain the sign of 07.2's change: tightening the voltage bound from 4.2 to "
        "4.18 V at 60 min changes the DFN's loss in the direction you computed. Why that "
        "direction, and does the same tightening change anything at 90 min? (Compute it.)",
        "The change is positive: the tighter bound costs loss (solution('07.2') gives it; "
        "compare the two plans' own predicted losses, plan.q_loss_Ah, to see that the "
        "plan's rises too). The planner minimises eq. (13) on the surrogate subject to "
        "the bounds. Tightening a bound shrinks the feasible set, so the optimum of the "
        "planner's problem cannot fall; where the bound is active (it is at 60 min: "
        "lecture 07 prints the voltage bound's activity on the plan) its Lagrange "
        "multiplier is positive and the optimum rises, to first order by the multiplier "
        "times 20 mV. Physically: the voltage limit shapes the CV-like tail at the end of "
        "the charge. Held 20 mV lower, the tail's current must fall sooner and further, "
        "and since the charge must still reach SOC 0.9 in 60 min, the missing charge "
        "moves into the earlier, higher-current part of the charge, where eta2 is more "
        "negative and the loss rate, exponential in eta2, is higher. On the DFN the "
        "argument is not a theorem (the DFN's loss is not what the plan minimises, and "
        "the plan is applied open loop), so the sign had to be computed: it is the "
        "plan's sign. At 90 min the voltage bound is not active: compute the plan's "
        "largest voltage (evaluate(surrogate, problem, plan.currents)['outputs']"
        "['voltage'].max()) against 4.2 V less the back-off beta, and it sits below even "
        "the tightened bound, so the tightening cuts nothing off the optimum; the two "
        "90-min explorer updates (v_max_V = 4.2 and 4.18) give the same DFN loss to the "
        "solver's tolerance. A bound that is not active has a zero multiplier.",
    ),
    Discussion(
        "07.4",
        "In the lecture's experiment gamma = 0.98 moved the paper's filter's charge and "
        "left the default observer's almost where it was. From what each observer "
        "design forgets (lecture 04), explain why, and say what the forgetting factor's "
        "memory is at gamma = 0.98, 0.995 and 0.999 in seconds of 1-s samples.",
        "The paper's filter applies its scalar forgetting factor to every state's "
        "covariance, the SOC's included: each step the prior covariance is divided by "
        "gamma, so old information fades with a memory of about 1/(1 - gamma) samples: "
        "50 s at 0.98, 200 s at 0.995, 1000 s at 0.999, none at 1. With the SOC's "
        "information forgotten, the SOC is re-estimated from the recent voltage, and "
        "the part of the paper surrogate's voltage error that the filter puts on the "
        "SOC moves the estimate by that voltage over the OCV's slope. The planner plans "
        "from that estimate and stops when it reads the target (or when the surrogate, "
        "from that state, predicts plating), so gamma changes when and how the charge "
        "ends, and its loss at the target. The default 'disturbance' design fixes the "
        "SOC at rest, where the surrogate is exact, and then counts it: the voltage "
        "never corrects it, and gamma forgets only the integrating voltage disturbance "
        "d, which the planner adds to its voltage prediction (fading into the back-off "
        "beta). A shorter memory of d changes how fast it follows the measured error "
        "but not the SOC, which decides when the charge ends: the charge barely moves. "
        "Gamma matters where the observer forgets a state the plan depends on.",
    ),
    Exercise(
        "07.5",
        "Predict, then verify: start the closed loop's observer from a wrong SOC "
        "(charge('closed-loop', plant, ChargingProblem(67 * 60.0, n_intervals=20), "
        "gamma=0.999, soc0_guess=0.3), the true SOC 0.2). Predict, for the default "
        "observer and for the paper's filter (observer='paper'), whether the final SOC "
        "moves, and why the two differ. Then compute, for the default observer, the "
        "change of the final SOC against the same loop from the true SOC, in units of "
        "1e-4: 1e4 (final SOC from the guess - final SOC from the true start).",
        "1e-4",
        _ref_07_5,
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
]
