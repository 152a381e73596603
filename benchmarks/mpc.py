"""Speed of the shrinking-horizon MPC (goals: median plan <= 100 ms, 67-min closed loop <= 20 s).

    python benchmarks/mpc.py [--repeats 3] [--gamma 0.999] [--every 10] [--real-time]

1. ``--repeats`` closed-loop 67-min charges of the DFN (EKF + MPC, 100 plans each):
   the median wall time of a charge and the median time of one plan (full SCP,
   warm-started from the previous plan, as in the loop; with ``--real-time`` the
   planner's real-time iteration, ``benchmarks/rti.py`` compares the two).
2. Side by side on the same OCPs: every ``--every``-th plan of the last charge is
   solved again by the SCP and by CasADi + IPOPT (exact Hessian), both from the
   same warm start (the previous plan, shifted: primal only for IPOPT). IPOPT's
   problem is built outside the timing, which favours it. Also a cold plan from
   rest at t = 0 for both.
"""

import argparse
import statistics
import time

import numpy as np

from agecharge_edu.charging import closed_loop
from agecharge_edu.dfn import DFN
from agecharge_edu.mpc import ShrinkingHorizonMPC
from agecharge_edu.ocp_reference import IpoptOCP, evaluate
from agecharge_edu.problem import ChargingProblem
from agecharge_edu.surrogate import identify


class RecordingMPC(ShrinkingHorizonMPC):
    """Keeps the inputs of every plan, to solve the same OCPs again."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.calls = []

    def plan(self, x0, k=0, warm=None, **kwargs):
        # the re-solves below (SCP and IPOPT alike) leave out the observer's voltage
        # offset, which IpoptOCP does not model: the same OCP for both
        self.calls.append((np.array(x0), int(k), None if warm is None else np.array(warm)))
        return super().plan(x0, k, warm, **kwargs)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--gamma", type=float, default=0.999)
    parser.add_argument("--every", type=int, default=10)
    parser.add_argument("--real-time", action="store_true", help="the RTI planner")
    args = parser.parse_args()
    plant = DFN()
    surrogate = identify(plant)
    problem = ChargingProblem(67 * 60.0)

    walls, plan_medians = [], []
    for _ in range(args.repeats):
        mpc = RecordingMPC(surrogate, problem, real_time=args.real_time)
        start = time.perf_counter()
        result = closed_loop(plant, mpc, gamma=args.gamma)
        walls.append(time.perf_counter() - start)
        plan_medians.append(float(np.median(result.plan_times_s)))
    print(f"closed loop, 67 min, gamma = {args.gamma}, median of {args.repeats} charges:")
    print(f"  one charge (100 plans, 4020 DFN + EKF steps)   {statistics.median(walls):6.2f} s")
    print(
        f"  one plan (median over the charge)              {1e3 * statistics.median(plan_medians):6.1f} ms"
    )
    print(
        f"  fallbacks {result.fallbacks}, DFN Q_l {result.q_loss_Ah:.4e} Ah, final SOC {result.final_soc:.4f}"
    )

    scp_t, ipopt_t, gaps = [], [], []
    for x0, k, warm in mpc.calls[:: args.every]:
        ipopt = IpoptOCP(surrogate, problem, x0=x0, k=k)  # built outside the timing
        ours = min((mpc.plan(x0, k, warm=warm) for _ in range(3)), key=lambda p: p.solve_time_s)
        theirs = min((ipopt.solve(warm) for _ in range(3)), key=lambda r: r.solve_time_s)
        scp_t.append(ours.solve_time_s)
        ipopt_t.append(theirs.solve_time_s)
        c_ours = evaluate(surrogate, problem, ours.currents, x0=x0, k=k)["cost_Ah"]
        c_theirs = evaluate(surrogate, problem, theirs.currents, x0=x0, k=k)["cost_Ah"]
        gaps.append(c_ours / c_theirs - 1.0)
    s, i = statistics.median(scp_t), statistics.median(ipopt_t)
    print(
        f"same OCPs, warm-started, {len(scp_t)} plans of the last charge (best of 3 each), median:"
    )
    print(f"  SCP (cvxpy + Clarabel)      {1e3 * s:7.1f} ms")
    print(f"  CasADi + IPOPT              {1e3 * i:7.1f} ms")
    print(f"  ratio SCP / IPOPT           {s / i:7.2f}")
    print(f"  cost gap SCP vs IPOPT       max {max(gaps):.1e} (relative)")

    x_rest = surrogate.rest_state(problem.soc0)
    cold_scp = [ShrinkingHorizonMPC(surrogate, problem).plan(x_rest).solve_time_s for _ in range(3)]
    ipopt = IpoptOCP(surrogate, problem)
    cold_ipopt = [ipopt.solve().solve_time_s for _ in range(3)]
    print("cold plan from rest at t = 0, median of 3:")
    print(f"  SCP (incl. cvxpy's first compile)  {statistics.median(cold_scp):6.3f} s")
    print(f"  CasADi + IPOPT (excl. building)    {statistics.median(cold_ipopt):6.3f} s")


if __name__ == "__main__":
    main()
