"""Speed of the offline DFN optimisation: its sensitivities and its convex subproblem.

    python benchmarks/offline_dfn.py [--repeats 3] [--minutes 70 100]

1. One evaluation of :func:`agecharge_edu.charging.offline_dfn.sensitivities` (100 intervals,
   2 DFN steps each, exact derivatives of every output, the loss and the final SOC
   with respect to the 100 currents): the median wall time, and the same DFN run
   without derivatives.
2. The SCP's subproblem solved with Clarabel, its Jacobian parameters declared
   causal (block lower triangular, cvxpy's ``sparsity``) against the same problem
   with dense parameters: median solve time and the largest difference of the
   solutions (they are the same problem).
3. ``offline_dfn`` at each ``--minutes``: wall time, SCP iterations and the DFN's
   Q_l (median of ``--repeats``).
"""

import argparse
import statistics
import time

import numpy as np

from agecharge_edu.charging.offline_dfn import ConvexSubproblem, offline_dfn, sensitivities
from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.trajectory import OUTPUT_NAMES


def median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--minutes", type=float, nargs="+", default=[70.0, 100.0])
    args = parser.parse_args()
    plant = DFN()
    problem = ChargingProblem(70 * 60.0)
    durations = problem.interval_steps() * problem.dt
    # the constant current that just reaches soc_final (offline_dfn's default start)
    c = (problem.soc_final - problem.soc0) * plant.capacity_Ah * 3600.0 / problem.t_final_s
    current = np.full(problem.n_intervals, c)

    t_sens, sens = median_time(
        lambda: sensitivities(plant, current, durations, problem.soc0, substeps=2), args.repeats
    )
    t_plain, _ = median_time(
        lambda: plant.simulate(np.repeat(current, 2), dt=durations[0] / 2), args.repeats
    )
    print(f"sensitivities, 100 intervals x 2 steps, median of {args.repeats}:")
    print(f"  with exact derivatives    {t_sens:6.2f} s")
    print(f"  the DFN run alone         {t_plain:6.2f} s")

    one_c = plant.cell.nominal_capacity_Ah
    rows = [(OUTPUT_NAMES.index(k), -1.0, hi) for k, (_, hi) in problem.output_bounds.items()]
    times, solutions = {}, {}
    for causal in (True, False):
        sub = ConvexSubproblem(problem.n_intervals, sens.q_steps.size, rows, 1.0, causal=causal)
        q = np.maximum(sens.q_steps, 1e-300)
        sub.i_bar.value = current / one_c
        sub.lo.value = np.zeros(problem.n_intervals)
        sub.hi.value = np.full(problem.n_intervals, 4.0)
        sub.log_q.value = np.log(q / sens.q_loss_Ah)
        sub.set_causal(sub.G, sens.d_q_steps * one_c / q[:, None])
        for j, (o, sign, off) in enumerate(rows):
            sub.y[j].value = (sign * sens.outputs[:, o] + off) / 0.01
            sub.set_causal(sub.J[j], sign * sens.d_outputs[:, o, :] * one_c / 0.01)
        sub.s_gap.value = (sens.final_soc - problem.soc_final) / 0.001
        sub.g_s.value = sens.d_final_soc * one_c / 0.001
        sub.trust.value = 0.5
        sub.solve()  # the first solve compiles the DPP problem: not timed
        times[causal], _ = median_time(sub.solve, args.repeats)
        solutions[causal] = np.array(sub.d.value)
    gap = float(np.max(np.abs(solutions[True] - solutions[False])))
    print("the SCP subproblem (Clarabel), median solve:")
    print(f"  causal (sparse) Jacobians {1e3 * times[True]:6.0f} ms")
    print(f"  dense Jacobians           {1e3 * times[False]:6.0f} ms")
    print(f"  ratio {times[True] / times[False]:.2f}, largest step difference {gap:.1e} C")

    print(f"offline_dfn, median of {args.repeats}:")
    for minutes in args.minutes:
        pb = ChargingProblem(minutes * 60.0)
        t, result = median_time(lambda pb=pb: offline_dfn(plant, pb), args.repeats)
        print(
            f"  {minutes:5.0f} min: {t:6.1f} s, {result.info['iterations']} SCP iterations, "
            f"DFN Q_l {1e3 * result.q_loss_Ah:.4f} mAh"
        )


if __name__ == "__main__":
    main()
