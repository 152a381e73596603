"""Accuracy of the MPC's SCP against IPOPT, and what its solver settings cost or buy.

    python benchmarks/mpc_accuracy.py [--repeats 3]

0. The SOC-scheduled surrogate's SCP against IPOPT on its 1-s model (30 min to SOC 0.55,
   as ``tests/test_mpc.py``; 67 min; 90 min with the 1C cap).
1. On the paper's ARX surrogate, the two settings of ``tests/test_mpc.py`` (67 min, no
   cap; 90 min, 1C cap), plus
   60 and 140 min: SCP cost against CasADi + IPOPT on the same sampled OCP, and
   the largest constraint violation of each (``agecharge_edu.references.ipopt.evaluate``), with the
   exact exponential loss (``loss_model="exp"``) and its quadratic model (``"quadratic"``).
2. The cvxpy backend: Clarabel's default tolerances (1e-8) against the MPC's looser ones
   (and those with the static regularisation 1e-7 the MPC used before), and the default
   daqp backend, on the 67-min plan from rest: cost change and median warm re-plan time.
3. The largest curvature of ``h(s)`` per output on SOC [0.15, 0.95] (the MPC's
   linearisation error bound), and the blocked ``lsim`` against a step loop for
   the surrogate's 4020-step prediction.
"""

import argparse
import statistics
import time

import numpy as np

from agecharge_edu.charging.mpc import CLARABEL_OPTIONS, ShrinkingHorizonMPC
from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.trajectory import OUTPUT_NAMES
from agecharge_edu.references.ipopt import IpoptOCP, evaluate
from agecharge_edu.surrogate.identification import identify


def scheduled_check(plant):
    """The SCP on the SOC-scheduled surrogate against IPOPT on its 1-s model (step by step,
    limited-memory Hessian: tens of seconds a solve)."""
    scheduled = identify(plant)
    print("SOC-scheduled surrogate: SCP against IPOPT on the 1-s model (cost gap, violations):")
    for minutes, cap, soc_final, n in (
        (30, None, 0.55, 30),
        (67, None, 0.9, 100),
        (90, 5.0, 0.9, 100),
    ):
        problem = ChargingProblem(60.0 * minutes, soc_final=soc_final, n_intervals=n, i_max_A=cap)
        ref = IpoptOCP(scheduled, problem).solve()
        plan = ShrinkingHorizonMPC(scheduled, problem).plan(scheduled.rest_state(0.2))
        ours, theirs = (evaluate(scheduled, problem, c) for c in (plan.currents, ref.currents))
        label = f"{minutes} min to SOC {soc_final}, {n} intervals" + ("" if cap is None else ", 1C")
        print(
            f"  {label:34s} gap {ours['cost_Ah'] / theirs['cost_Ah'] - 1:+.1e}   violation SCP "
            f"{max(ours['violation'].values()):.1e}, IPOPT {max(theirs['violation'].values()):.1e} "
            f"({ref.status}, {ref.solve_time_s:.0f} s)"
        )


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    plant = DFN()
    surrogate = identify(plant, kind="paper")  # parts 1-3 on the paper's ARX
    one_c = plant.cell.nominal_capacity_Ah
    x0 = surrogate.rest_state(0.2)
    scheduled_check(plant)

    print("SCP against IPOPT on the same sampled OCP (cost gap relative, max violation):")
    for minutes, cap in ((67, None), (90, one_c), (60, None), (140, None)):
        problem = ChargingProblem(minutes * 60.0, i_max_A=cap)
        ref = IpoptOCP(surrogate, problem).solve()
        theirs = evaluate(surrogate, problem, ref.currents)
        label = f"{minutes} min" + ("" if cap is None else ", 1C cap")
        for model in ("exp", "quadratic"):
            plan = ShrinkingHorizonMPC(surrogate, problem, loss_model=model).plan(x0)
            ours = evaluate(surrogate, problem, plan.currents)
            print(
                f"  {label:16s} {model:9s} gap {ours['cost_Ah'] / theirs['cost_Ah'] - 1:+.1e}   "
                f"violation SCP {max(ours['violation'].values()):.1e}, "
                f"IPOPT {max(theirs['violation'].values()):.1e} ({ref.status})"
            )

    problem = ChargingProblem(67 * 60.0)
    print(f"Clarabel tolerances on the 67-min plan (median of {args.repeats} warm re-plans):")
    costs = {}
    for name, opts in (
        ("defaults (1e-8)", {"solver_options": {}}),
        (
            "MPC's, reg 1e-7",
            {"solver_options": dict(CLARABEL_OPTIONS, static_regularization_constant=1e-7)},
        ),
        ("MPC's", {"solver_options": dict(CLARABEL_OPTIONS)}),
        ("daqp backend", None),
    ):
        backend = {"backend": "daqp"} if opts is None else {"backend": "cvxpy", **opts}
        mpc = ShrinkingHorizonMPC(surrogate, problem, **backend)
        plan = mpc.plan(x0)
        wobble = plan.currents * (1 + 0.02 * np.sin(np.arange(plan.currents.size)))
        times = [mpc.plan(x0, 0, warm=wobble).solve_time_s for _ in range(args.repeats)]
        costs[name] = evaluate(surrogate, problem, plan.currents)["cost_Ah"]
        print(
            f"  {name:16s} cost {costs[name]:.9e} Ah, re-plan {1e3 * statistics.median(times):6.1f} ms"
        )
    a, b, c, d = costs.values()
    print(f"  cost change of the MPC's against the defaults {c / a - 1:+.1e} (relative)")
    print(f"  ... against the MPC's former static regularisation 1e-7 {c / b - 1:+.1e}")
    print(f"  the daqp backend against Clarabel's defaults {d / a - 1:+.1e}")

    soc = np.linspace(0.15, 0.95, 4001)
    curvature = np.max(np.abs(surrogate.dh(soc, order=2)), axis=0)
    print("max |h''(s)| on SOC [0.15, 0.95]:")
    print("  " + ", ".join(f"{n} {c:.3g}" for n, c in zip(OUTPUT_NAMES, curvature, strict=True)))

    current = np.full(4020, 5.0)
    m = surrogate.model
    A, B, C, D = (np.asarray(M) for M in (m.A, m.B, m.C, m.D))
    fast, loop = [], []
    for _ in range(args.repeats):
        t = time.perf_counter()
        surrogate.simulate(current, soc0=0.2)
        fast.append(time.perf_counter() - t)
        t = time.perf_counter()
        x = x0.copy()
        for cur in current:
            C @ x + D[:, 0] * cur
            x = A @ x + B[:, 0] * cur
        loop.append(time.perf_counter() - t)
    print(
        f"surrogate prediction, 4020 steps: Surrogate.simulate (blocked lsim) "
        f"{1e3 * statistics.median(fast):.1f} ms, step loop {1e3 * statistics.median(loop):.1f} ms"
    )


if __name__ == "__main__":
    main()
