"""The planner's two backends on whole charges: the DFN's loss, the final SOC, the time.

    python benchmarks/mpc_backends.py [--quick] [--case N]

Each charge runs three times on the DFN: with the default backend (``"daqp"``, the
condensed subproblem), with the reference (``"cvxpy"``, Clarabel at the planner's
default tolerances, :data:`~agecharge_edu.charging.mpc.CLARABEL_OPTIONS`), and with the
reference at tolerances near Clarabel's limits (the program's optimum). It prints each
one's DFN loss at the end of the charge, the relative moves between them, the final SOC,
the status, the largest voltage, the first plan's SCP merit (on the surrogate: the loss
and the bounds' l1 penalty, lower is better), the wall time and the median plan. The fast path is judged on the DFN's own
trajectory, as every result is; its tests (``tests/test_condensed.py``) compare the
subproblems themselves.
"""

from __future__ import annotations

import argparse
import statistics
import time

from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.strategies import charge
from agecharge_edu.plant.dfn import DFN

#: Clarabel near its limits: the reference's optimum.
TIGHT = {"tol_gap_rel": 1e-10, "tol_gap_abs": 1e-11, "tol_feas": 1e-10, "tol_ktratio": 1e-10}

BACKENDS = (
    ("daqp", {"backend": "daqp"}),
    ("cvxpy", {"backend": "cvxpy"}),
    ("cvxpy, tight", {"backend": "cvxpy", "solver_options": TIGHT}),
)

CASES = [
    ("offline-surrogate", 67, {}, {}),
    ("closed-loop", 67, {}, {}),
    ("closed-loop", 30, {}, {}),
    ("closed-loop", 100, {}, {}),
    ("closed-loop", 67, {}, {"observer": "paper", "gamma": 0.995}),
    (
        "closed-loop",
        100,
        {"i_max_A": 5.0},
        {"gamma": 0.995, "current_bias_A": 0.05, "voltage_noise_V": 0.002},
    ),
    ("closed-loop", 67, {}, {"observer": "arx-forgetting", "surrogate": "paper"}),
    ("offline-surrogate", 10, {}, {"surrogate": "paper"}),  # unreachable: the penalty decides
]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the first three cases only")
    parser.add_argument("--case", type=int, help="this case only (an index into CASES)")
    args = parser.parse_args()
    plant = DFN()
    cases = CASES[: 3 if args.quick else None] if args.case is None else [CASES[args.case]]
    for strategy, minutes, problem_options, options in cases:
        problem = ChargingProblem.from_minutes(minutes, **problem_options)
        print(f"{strategy}, {minutes} min {problem_options or ''} {options or ''}")
        runs = {}
        for name, planner in BACKENDS:
            start = time.perf_counter()
            result = charge(strategy, plant, problem, planner_options=planner, **options)
            wall = time.perf_counter() - start
            runs[name] = result
            plans = result.plan_times_s
            median = 1e3 * statistics.median(plans) if plans.size else float("nan")
            first = result.first_plan
            merit = min(h["merit"] for h in first.history) if first is not None else float("nan")
            print(
                f"  {name:13s} loss {1e3 * result.trajectory.q_loss[-1]:.9f} mAh, final SOC "
                f"{result.trajectory.soc[-1]:.6f}, {result.status.kind}, max voltage "
                f"{result.trajectory.voltage.max():.3f} V, first plan's merit {merit:.6g}, "
                f"{wall:6.2f} s, median plan {median:6.2f} ms"
            )
        loss = {name: float(r.trajectory.q_loss[-1]) for name, r in runs.items()}
        print(
            f"  daqp vs cvxpy {loss['daqp'] / loss['cvxpy'] - 1:+.2e}; daqp vs tight "
            f"{loss['daqp'] / loss['cvxpy, tight'] - 1:+.2e}; cvxpy vs tight "
            f"{loss['cvxpy'] / loss['cvxpy, tight'] - 1:+.2e}"
        )


if __name__ == "__main__":
    main()
