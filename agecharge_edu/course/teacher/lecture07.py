"""The worked solutions and model answers of lecture 07's exercises (teachers only)."""

from __future__ import annotations

#: Each numeric exercise's worked solution, by key.
WORKED = {
    "07.1": "At gamma = 0.995 the paper's filter forgets every state, the SOC's too, "
    "and the account (the sweep's and the 67-min charges' status lines) has its "
    "estimate ending below the truth at every charge time from 60 to 120 min: "
    "predict a negative sign. One explorer update with the settings of the question "
    "gives the snapshot; subtract its final_soc from soc_est[-1]. With 20 intervals "
    "the numbers differ from those of the sweep's 100 (the committed 67-min row's "
    "estimate and final SOC), the sign does not.",
    "07.2": "The default (offset-free 'disturbance') observer starts from the rest "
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
}

#: Each discussion's model answer, by key.
MODEL_ANSWERS = {
    "07.3": "Cost: a 67-min charge has 4,020 one-second steps against n = 100 re-plans, so re- "
    "planning every second means about 40 times as many plans; time one plan (a warm "
    "re-plan takes milliseconds with the default backend, a cold one more) and "
    "multiply: seconds to tens of seconds of planning per charge, which the real "
    "charger must fit inside each 1-s sample. Gain: the current reacts within a second "
    "to what the observer measures (a disturbance d that changes, a bound approached "
    "faster than predicted), not within the interval t_f / n; the piecewise-constant "
    "current can also follow the bound more closely. What it cannot reduce: an error of "
    "the estimate (re-planning from a wrong SOC plans wrongly more often) and the "
    "surrogate's own error further ahead (the back-off beta stays, since the far "
    "horizon is still predicted by the surrogate). What it does reduce: the error of "
    "holding one current over an interval while the state moves, and the lag between a "
    "measured voltage error and the plan's response to it. Here the margin's fade from "
    "d to beta already uses the measured error for the near future, so most of the gain "
    "is in the bound's last minutes.",
}
