"""Speed of the shrinking-horizon MPC on both surrogates (goal: a warm re-plan on the
SOC-scheduled surrogate at most 1.5x the paper surrogate's of 0.6.0).

    python benchmarks/mpc.py [--repeats 3] [--gamma 0.999] [--every 10] [--real-time]
                             [--kind scheduled paper] [--no-ipopt]

1. ``--repeats`` closed-loop 67-min charges of the DFN (EKF + MPC, 100 plans each), per
   surrogate kind: the median wall time of a charge and the median time of one plan
   (full SCP, warm-started from the previous plan, as in the loop; with ``--real-time``
   the planner's real-time iteration, ``benchmarks/rti.py`` compares the two).
2. Every ``--every``-th plan of the last charge solved again from the same warm start
   (best of 3 each): the median warm re-plan, and its ratio to the other kind's in the
   same run.
3. For the paper's surrogate, the same OCPs by CasADi + IPOPT (exact Hessian), from the
   same warm start (the previous plan, shifted: primal only for IPOPT). IPOPT's problem
   is built outside the timing, which favours it. Also a cold plan from rest at t = 0
   for both. (On the scheduled surrogate IPOPT solves the 1-s model step by step,
   tens of seconds a solve: ``benchmarks/mpc_accuracy.py`` checks its optimum instead.)
"""

import argparse
import statistics
import time

import numpy as np

from agecharge_edu.charging.charger import closed_loop
from agecharge_edu.charging.margins import MarginPolicy
from agecharge_edu.charging.mpc import ShrinkingHorizonMPC
from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.references.ipopt import IpoptOCP, evaluate
from agecharge_edu.surrogate.identification import identify


def record(mpc):
    """Wrap ``mpc.plan`` to keep the inputs of every plan, to solve the same OCPs again."""
    calls, plan = [], mpc.plan

    def recording(x0, k=0, warm=None, margins=None):
        calls.append((np.array(x0), int(k), None if warm is None else np.array(warm), margins))
        return plan(x0, k, warm, margins)

    mpc.plan = recording
    return calls, plan


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--gamma", type=float, default=0.999)
    parser.add_argument("--every", type=int, default=10)
    parser.add_argument("--real-time", action="store_true", help="the RTI planner")
    parser.add_argument("--kind", nargs="+", default=["scheduled", "paper"])
    parser.add_argument("--no-ipopt", action="store_true")
    args = parser.parse_args()
    plant = DFN()
    problem = ChargingProblem(67 * 60.0)
    replans = {}
    for kind in args.kind:
        surrogate = identify(plant, kind=kind)
        walls, plan_medians = [], []
        for _ in range(args.repeats):
            mpc = ShrinkingHorizonMPC(surrogate, problem, real_time=args.real_time)
            calls, plan = record(mpc)
            start = time.perf_counter()
            result = closed_loop(plant, mpc, gamma=args.gamma, observer="disturbance")
            walls.append(time.perf_counter() - start)
            plan_medians.append(float(np.median(result.plan_times_s)))
        print(
            f"{kind} surrogate: closed loop, 67 min, gamma = {args.gamma}, median of {args.repeats}:"
        )
        print(f"  one charge (100 plans, 4020 DFN + EKF steps)   {statistics.median(walls):6.2f} s")
        print(
            f"  one plan (median over the charge)              {1e3 * statistics.median(plan_medians):6.1f} ms"
        )
        print(
            f"  fallbacks {result.fallbacks}, DFN Q_l {result.q_loss_Ah:.4e} Ah, "
            f"final SOC {result.final_soc:.4f}"
        )
        ours = [
            min(plan(x0, k, warm, off).solve_time_s for _ in range(3))
            for x0, k, warm, off in calls[:: args.every]
        ]
        replans[kind] = statistics.median(ours)
        print(
            f"  warm re-plan, {len(ours)} plans of the last charge (best of 3 each), median "
            f"{1e3 * replans[kind]:6.1f} ms"
        )
        if kind == "paper" and not args.no_ipopt:
            scp_t, ipopt_t, gaps = [], [], []
            for x0, k, warm, _ in calls[:: args.every]:  # IpoptOCP has no margins
                ipopt = IpoptOCP(surrogate, problem, x0=x0, k=k)  # built outside the timing
                p = min((plan(x0, k, warm) for _ in range(3)), key=lambda q: q.solve_time_s)
                theirs = min((ipopt.solve(warm) for _ in range(3)), key=lambda r: r.solve_time_s)
                scp_t.append(p.solve_time_s)
                ipopt_t.append(theirs.solve_time_s)
                c_ours = evaluate(surrogate, problem, p.currents, x0=x0, k=k)["cost_Ah"]
                c_theirs = evaluate(surrogate, problem, theirs.currents, x0=x0, k=k)["cost_Ah"]
                gaps.append(c_ours / c_theirs - 1.0)
            s, i = statistics.median(scp_t), statistics.median(ipopt_t)
            print("  the same OCPs without the observer's margins, SCP against CasADi + IPOPT:")
            print(
                f"    SCP {1e3 * s:7.1f} ms, IPOPT {1e3 * i:7.1f} ms, ratio {s / i:5.2f}, "
                f"cost gap max {max(gaps):.1e}"
            )
            x_rest = surrogate.rest_state(problem.soc0)
            offline = MarginPolicy(surrogate, problem).margins()  # the offline plan's back-off
            cold = [
                ShrinkingHorizonMPC(surrogate, problem).plan(x_rest, margins=offline).solve_time_s
                for _ in range(3)
            ]
            ipopt = IpoptOCP(surrogate, problem)
            cold_ipopt = [ipopt.solve().solve_time_s for _ in range(3)]
            print(
                f"    cold plan from rest: SCP (with cvxpy's first compile) "
                f"{statistics.median(cold):.3f} s, IPOPT {statistics.median(cold_ipopt):.3f} s"
            )
    if {"scheduled", "paper"} <= set(replans):
        print(
            f"warm re-plan, scheduled / paper surrogate: {replans['scheduled'] / replans['paper']:.2f}"
        )


if __name__ == "__main__":
    main()
