"""The observer designs side by side (lecture 04): which one keeps the SOC honest?

Every design on the paper's ARX surrogate, and the default ``"disturbance"`` design on the
SOC-scheduled surrogate of the fair strategies (the others need the ARX's innovation
model). Part 1 runs every design of ``agecharge_edu.estimation.designs.DESIGNS`` on two DFN
charges (the 100-min validation profile and a 67-min CC-CV), from the true initial
SOC and from a wrong one (0.35 for 0.2), and prints the final and the largest SOC
error after the first minute and the voltage RMSE. Part 2 closes the loop with each
design at 67 and 100 min and prints what the DFN received: its final SOC, its loss
and its worst violation of the bounds.

    python benchmarks/observers.py [--no-loops] [--step-time]

``--step-time`` prints only the median wall time of one ``SurrogateEKF.update`` per
design (gamma 0.999, the 67-min CC-CV's current and voltage, 5 passes).
"""

import argparse
import statistics
import time

import numpy as np
import pandas as pd

from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.protocols import cccv_for_time
from agecharge_edu.charging.strategies import charge, closed_loop
from agecharge_edu.estimation.designs import DESIGNS, SurrogateEKF
from agecharge_edu.estimation.runs import estimate
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.surrogate.identification import identify
from agecharge_edu.surrogate.model import validation_profile

GAMMAS = (1.0, 0.999, 0.995)
#: Every registered design, in lecture 04's order.
ALL_DESIGNS = tuple(DESIGNS)


def estimation(plant, surrogate, designs=ALL_DESIGNS):
    charges = {
        "validation 100 min": plant.simulate(validation_profile(plant), soc0=0.2),
        "CC-CV 67 min": cccv_for_time(plant, 67 * 60.0).trajectory,
    }
    rows = []
    for name, traj in charges.items():
        for guess in (None, 0.35):
            for design in designs:
                for g in GAMMAS:
                    r = estimate(surrogate, traj, gamma=g, soc0_guess=guess, design=design)
                    err = r.soc_est - r.soc_true
                    rows.append(
                        dict(
                            charge=name,
                            start="true" if guess is None else "0.35",
                            design=design,
                            gamma=g,
                            final_soc_error=err[-1],
                            max_error_after_1min=np.abs(err[60:]).max(),
                            voltage_rmse_mV=1e3 * r.voltage_rmse,
                        )
                    )
    table = pd.DataFrame(rows).set_index(["charge", "start", "design", "gamma"])
    print(f"1. SOC estimation on the DFN, {surrogate.kind} surrogate (error = estimate - truth)")
    print(table.round(4).to_string())


def step_time(plant, surrogate, passes=5, designs=ALL_DESIGNS):
    """The median wall time of one ``SurrogateEKF.update`` per design [ms]."""
    traj = cccv_for_time(plant, 67 * 60.0).trajectory
    print(
        f"SurrogateEKF.update on the {surrogate.kind} surrogate, {len(traj.time) - 1} steps, "
        f"median of {passes} passes:"
    )
    for design in designs:
        per_step = []
        for _ in range(passes):
            ekf = SurrogateEKF(surrogate, design, gamma=0.999, soc0=0.25)
            ekf.start(traj.voltage[0])
            start = time.perf_counter()
            for current, voltage in zip(traj.current[1:], traj.voltage[1:], strict=True):
                ekf.update(current, voltage)
            per_step.append((time.perf_counter() - start) / (len(traj.time) - 1))
        print(f"  {design:16s} {1e3 * statistics.median(per_step):.4f} ms")


def loops(plant, surrogate, designs=ALL_DESIGNS):
    rows = []
    for minutes in (67.0, 100.0):
        problem = ChargingProblem(60.0 * minutes)
        for design in designs:
            for g in (1.0, 0.995):
                r = charge(
                    "closed-loop", plant, problem, surrogate=surrogate, gamma=g, observer=design
                )
                rows.append(
                    dict(
                        t_final_min=minutes,
                        design=design,
                        gamma=g,
                        final_soc=r.final_soc,
                        soc_estimate=r.soc_est[-1],
                        q_loss_mAh=1e3 * r.q_loss_Ah,
                        over_4_2V_mV=1e3 * r.max_violation["voltage"],
                        plating_mV=1e3 * r.max_violation["eta2"],
                        status=r.status[:5],
                    )
                )
    table = pd.DataFrame(rows).set_index(["t_final_min", "design", "gamma"])
    print(f"\n2. Closed loops on the DFN, {surrogate.kind} surrogate, target SOC 0.9")
    print(table.round(4).to_string())


def _validation_backoff(surrogate, problem):
    from agecharge_edu.surrogate.validation import backoff_from, cached_error_range

    backoff = backoff_from(cached_error_range(surrogate), problem.output_bounds)
    return {k: round(v, 4) for k, v in backoff.items()}


def _fixed_backoff(surrogate, problem, backoff):
    """A planner whose every plan backs its bounds off by ``backoff`` in place of the
    margin policy's back-off (the policy's offsets are kept)."""
    from agecharge_edu.charging.margins import Margins
    from agecharge_edu.charging.mpc import ShrinkingHorizonMPC

    class FixedBackoff(ShrinkingHorizonMPC):
        def plan(self, x0, k=0, warm=None, margins=None):
            offset = {} if margins is None else margins.offset
            return super().plan(x0, k, warm, Margins(dict(backoff), offset))

    return FixedBackoff(surrogate, problem)


def mpc_use(plant, surrogate):
    """How the MPC uses what the observer knows: the fading disturbance, and the offline
    plan's back-off."""
    from agecharge_edu.charging.margins import MarginPolicy
    from agecharge_edu.charging.mpc import ShrinkingHorizonMPC
    from agecharge_edu.charging.strategies import offline_surrogate

    print("\n3. The voltage disturbance in the MPC, 70 min, gamma = 1")
    problem = ChargingProblem(70 * 60.0)
    for fade in (600.0, 1e12):
        r = charge("closed-loop", plant, problem, surrogate=surrogate, fade_s=fade)
        name = "fade over 10 min" if fade < 1e6 else "constant over the horizon"
        print(
            f"   {name:26s}: Q_l {1e3 * r.q_loss_Ah:.4f} mAh, SOC {r.final_soc:.4f}, "
            f"{1e3 * r.max_violation['voltage']:.1f} mV over 4.2 V"
        )
    problem = ChargingProblem(60 * 60.0)
    full = _validation_backoff(surrogate, problem)
    print(f"   the validation back-off of every bound: {full}")
    eta2_only = _fixed_backoff(surrogate, problem, {"eta2": full["eta2"]})
    r = closed_loop(plant, eta2_only)  # the offset-free observer's loop: no back-off of its own
    print(
        f"   closed loop, 60 min, backing eta2 off by it as well: SOC {r.final_soc:.4f} "
        f"({r.status[:5]}), Q_l {1e3 * r.q_loss_Ah:.4f} mAh"
    )
    print("   the offline plan, 60 and 67 min, with and without its validation back-off")
    for minutes in (60.0, 67.0):
        problem = ChargingProblem(60.0 * minutes)
        for name, mpc, backoff in (
            (
                "back-off",
                ShrinkingHorizonMPC(surrogate, problem),
                MarginPolicy(surrogate, problem).backoff,  # what offline_surrogate plans with
            ),
            ("none", _fixed_backoff(surrogate, problem, {}), {}),
        ):
            r = offline_surrogate(plant, mpc)
            print(
                f"   {minutes:g} min, {name:8s} {backoff}: Q_l {1e3 * r.q_loss_Ah:.4f} mAh, "
                f"{1e3 * r.max_violation['voltage']:.1f} mV over 4.2 V"
            )


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-loops", action="store_true", help="part 1 only")
    ap.add_argument("--step-time", action="store_true", help="the update's wall time only")
    args = ap.parse_args()
    plant = DFN()
    paper = identify(plant, kind="paper")  # the designs are the paper ARX's filters
    scheduled = identify(plant)  # the fair strategies' surrogate: its "disturbance" EKF
    if args.step_time:
        step_time(plant, paper)
        step_time(plant, scheduled, designs=("disturbance",))
        raise SystemExit
    estimation(plant, paper)
    estimation(plant, scheduled, designs=("disturbance",))
    if not args.no_loops:
        loops(plant, paper)
        loops(plant, scheduled, designs=("disturbance",))
        mpc_use(plant, scheduled)
