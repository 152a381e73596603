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
    "07.3": "d is what the surrogate gets wrong about the battery's voltage now: the "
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
}
