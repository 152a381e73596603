"""Lecture 05's exercises: optimal charging."""

from __future__ import annotations

import functools

from agecharge_edu.course.exercise_sets._shared import plant, surrogate
from agecharge_edu.course.exercise_sets.base import Discussion, Exercise


@functools.lru_cache(maxsize=2)
def _plan_90(i_max_A=None):
    """The 90-min plan of exercises 05.1-05.2 with the current cap ``i_max_A`` [A]."""
    from agecharge_edu.charging.mpc import ShrinkingHorizonMPC
    from agecharge_edu.charging.problem import ChargingProblem

    problem = ChargingProblem(90 * 60.0, n_intervals=30, i_max_A=i_max_A)
    return ShrinkingHorizonMPC(surrogate(), problem).plan(surrogate().rest_state(0.2), 0)


def _ref_05_1():
    return 1e3 * float(_plan_90().predicted.q_loss[-1])


def _ref_05_2():
    one_c = plant().cell.nominal_capacity_Ah
    free = float(_plan_90().predicted.q_loss[-1])
    capped = float(_plan_90(one_c).predicted.q_loss[-1])
    return 100.0 * (capped - free) / free


#: The lecture's exercises, in order.
EXERCISES = [
    Exercise(
        "05.1",
        "Plan a 90-min charge with 30 intervals on the surrogate from rest at SOC 0.2 "
        "(one plan, I >= 0, the default bounds). What capacity loss [mAh] does the "
        "plan predict?",
        "mAh",
        _ref_05_1,
        rel=0.01,
        hint="ShrinkingHorizonMPC(surrogate, ChargingProblem(5400, n_intervals=30)).plan(x0) "
        "from x0 = surrogate.rest_state(0.2); plan.q_loss_Ah is in A h",
        worked="Build the problem ChargingProblem(5400, n_intervals=30), plan once from the "
        "rest state at SOC 0.2 and read the plan's predicted loss (the surrogate's 1-s "
        "prediction of eq. 13), in mAh. It is the surrogate's prediction, not the DFN's: "
        "eq. (13) on the paper's surrogate predicts more loss than the DFN has (lecture "
        "06 compares the two).",
    ),
    Exercise(
        "05.2",
        "Predict, then verify: the 90-min plan of 05.1 with a 1C cap (i_max_A = 5.0 A, "
        "the nominal capacity's 1C). Predict from the uncapped plan's peak current "
        "whether the cap changes the plan, and the sign of the change of its predicted "
        "loss. Then compute: by how many per cent does the predicted loss change with "
        "the cap, 100 (Q_capped - Q_free) / Q_free?",
        "%",
        _ref_05_2,
        rel=0.05,
        abs=0.01,
        hint="plan both problems (ChargingProblem(..., i_max_A=5.0) for the cap) and compare "
        "plan.q_loss_Ah; a cap that cuts the optimum cannot make the planned loss smaller",
        worked="The uncapped plan's peak current is its first interval's and exceeds 1C "
        "(plan.currents.max() / 5), so the cap cuts the optimum: the feasible set shrinks "
        "and the optimal cost cannot fall; it rises. The rise is small because only the "
        "first minutes of the plan exceed 1C: the charge the cap takes out of them is "
        "moved into the next intervals, at a slightly higher SOC and loss rate. This is "
        "Fig. 8 against Fig. 7 on one plan.",
    ),
    Discussion(
        "05.3",
        "The planner checks the output bounds at its samples only (two per interval). "
        "With samples_per_interval=1 the 60-min plan's 1-s prediction goes over 4.2 V "
        "further than the default's. Where within an interval of constant current does "
        "the voltage peak, and why can one sample per interval let the charge break the "
        "bound?",
        "Under a constant charging current the terminal voltage rises through the "
        "interval: the SOC (and the OCV) rise, and the surrogate's dynamic overpotential "
        "builds up towards its steady value after the current steps up. So the voltage "
        "is highest at the interval's end. One sample sits at the interval's midpoint "
        "(the quadrature takes the midpoints of q equal sub-intervals), so the plan can hold "
        "the midpoint at 4.2 V and let the second half of every interval climb above it; "
        "the optimiser even prefers it, because a higher current in the CV-like tail "
        "delivers the charge sooner. Two samples (at a quarter and three quarters) see "
        "closer to the end, and the plan's own 1-s prediction (plan.violation, and the "
        "inter-sample dip of lecture 08) measures what is left. The remedy is more "
        "samples, a margin that follows the measured dip, or a bound at the interval "
        "ends. The loss quadrature is the other side of the same choice: one sample "
        "prices eq. (13) at the midpoint only, a coarser quadrature of the 1-s sum.",
    ),
    Discussion(
        "05.4",
        "The output bounds and the final SOC are soft (exact l1 penalties on slacks). "
        "What does the planner return when they cannot all hold (the electrolyte window "
        "ce in [0.4, 1.6] at 60 min), and why is that better in a closed loop than hard "
        "bounds?",
        "With hard bounds an infeasible subproblem has no solution: the solver returns a "
        "status, not a current, and a closed loop must then invent a fallback at every "
        "re-plan where the surrogate, the estimate or the bounds leave no room. With "
        "exact l1 penalties the subproblem is always feasible: each bound gets a slack, "
        "and the cost adds penalty x slack. Above a finite penalty weight (larger than "
        "the constraint's Lagrange multiplier) the soft problem has the hard problem's "
        "solution whenever that exists, so nothing is lost where the bounds can hold. "
        "Where they cannot, the planner returns the plan that violates them least in "
        "the weighted l1 sense and reports the violation (plan.violation): at 60 min the "
        "electrolyte window gives a ceL violation while the current still charges the "
        "cell. A mismatch between the DFN and the surrogate then shows up as a reported "
        "violation, never as a failed plan; the DFN's own violations are reported for "
        "every charge (ChargeResult.max_violation).",
    ),
    Discussion(
        "05.5",
        "Start the closed loop's observer from a wrong SOC (soc0_guess=0.3, the true SOC "
        "0.2). Predict how much the loss and the final SOC change with the default "
        "observer and with the paper's filter (observer='paper'), and explain the "
        "difference.",
        "The default (offset-free 'disturbance') observer starts from the rest before "
        "the charge: at rest the surrogate is exact (x_bar = 0, the voltage is h(s)), so "
        "one iterated update on the rest voltage, with the voltage sensor's accuracy, is "
        "an OCV look-up that replaces the wrong prior (SurrogateEKF.start). What is left "
        "of the error is the prior's small weight against the sensor's: from then on the "
        "SOC is counted, not corrected, so that residual stays, and the final SOC on the "
        "DFN is short by about it. The paper's filter ignores the rest, but its voltage "
        "innovation moves the SOC at every step (lecture 04): it pulls the estimate to "
        "whatever SOC explains the measured voltage, so a wrong start is forgotten within "
        "minutes, and the loop ends where it ends from the true start. Its shortfall "
        "comes from the surrogate's own voltage error read as SOC, not from the start. "
        "In a run at 67 min (20 intervals, gamma = 0.999) the default loop ended at SOC "
        "0.8991 from the guess 0.3 against 0.8999 from the true start (its estimate "
        "after the rest: 0.2008), the paper's filter at 0.8902 against 0.8903. The "
        "losses move with the delivered charge. The lesson: a wrong initial SOC is cheap "
        "to fix with a rest; an observer that reads model error as SOC is not.",
    ),
]
