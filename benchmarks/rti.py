"""What the real-time iteration costs: RTI against the full SCP in the closed loop on the DFN.

    python benchmarks/rti.py [--minutes 67 100] [--gamma 0.999]

For each charge time, four closed-loop charges of the DFN (EKF + MPC, 100 plans each)
with the same planner settings (:class:`agecharge_edu.charging.mpc.ShrinkingHorizonMPC`,
with the default observer's margins): the full SCP at every plan (the default) and the real-time iteration
(``real_time=True``: the full SCP at ``k = 0``, one SCP iteration from the previous
plan afterwards), each with the exact exponential loss (``loss_model="exp"``, the
default) and with its quadratic model (``loss_model="quadratic"``, QP subproblems). Printed per run: the DFN's own loss ``q_loss_Ah`` of the charge, its
final SOC (a charge that missed its target SOC is followed by its status), the DFN's
worst bound violation, the median plan time, the mean number of solves per plan, and
the wall time of the charge. RTI's suboptimality is the
relative change of the loss against the full SCP's.
"""

import argparse
import time

import numpy as np

from agecharge_edu.charging.charger import closed_loop
from agecharge_edu.charging.mpc import ShrinkingHorizonMPC
from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.estimation.designs import DEFAULT_OBSERVER
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.surrogate.identification import identify

#: The planners compared: name, ``real_time``, ``loss_model``.
PLANNERS = (
    ("full SCP", False, "exp"),
    ("RTI", True, "exp"),
    ("QP SCP", False, "quadratic"),
    ("QP RTI", True, "quadratic"),
)


def run(plant, surrogate, minutes, gamma, real_time, loss_model="exp"):
    """One closed-loop charge; the result and the SCP iterations of each plan."""
    problem = ChargingProblem.from_minutes(minutes)
    mpc = ShrinkingHorizonMPC(surrogate, problem, real_time=real_time, loss_model=loss_model)
    iterations = []
    plan = mpc.plan

    def counting(*args, **kwargs):
        out = plan(*args, **kwargs)
        iterations.append(out.iterations)
        return out

    mpc.plan = counting  # count the solves of every plan (an instance attribute only)
    start = time.perf_counter()
    result = closed_loop(plant, mpc, gamma=gamma, observer=DEFAULT_OBSERVER)
    return result, np.array(iterations), time.perf_counter() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=int, nargs="+", default=[67, 100])
    parser.add_argument("--gamma", type=float, default=0.999)
    args = parser.parse_args()
    plant = DFN()
    surrogate = identify(plant)
    header = (
        f"{'t_f':>7s} {'planner':>9s} {'DFN Q_l [Ah]':>13s} {'vs SCP':>9s} {'final SOC':>10s} "
        f"{'max viol.':>10s} {'plan [ms]':>10s} {'solves/plan':>12s} {'charge [s]':>11s}"
    )
    print(f"closed loop on the DFN, gamma = {args.gamma}, observer {DEFAULT_OBSERVER!r}")
    print(header)
    print("-" * len(header))
    for minutes in args.minutes:
        reference = None
        for name, real_time, loss_model in PLANNERS:
            result, iterations, wall = run(
                plant, surrogate, minutes, args.gamma, real_time, loss_model
            )
            reference = result.q_loss_Ah if reference is None else reference
            print(
                f"{minutes:4d} min {name:>9s} {result.q_loss_Ah:13.6e} "
                f"{result.q_loss_Ah / reference - 1:+9.1e} {result.final_soc:10.5f} "
                f"{max(result.max_violation.values(), default=0.0):10.1e} {1e3 * np.median(result.plan_times_s):10.1f} "
                f"{iterations.mean():12.2f} {wall:11.2f}"
            )
            if result.status != "ok":  # a charge that missed its target says so
                print(f"  {result.status}")
            if result.fallbacks:
                print(f"  ({result.fallbacks} fallbacks)")


if __name__ == "__main__":
    main()
