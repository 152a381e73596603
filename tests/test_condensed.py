"""The condensed Newton-SQP backend (``backend="daqp"``) against the cvxpy reference.

Every SCP subproblem a fast plan poses is solved again by the cvxpy problem with
Clarabel at tight tolerances (an independent solver of the same convex program). Where
that reference reports ``optimal`` and kept the hard rows (the box and the trust region),
the two objectives agree to 1e-6 and the currents to 1e-4 A; where it only almost solved
it, the fast objective is at most 1e-6 above its; the fast path is never worse than the reference at its default tolerances by
more than their gap, 1e-5.
"""

import numpy as np
import pytest

from agecharge_edu.charging.condensed import elastic_qp
from agecharge_edu.charging.margins import Margins
from agecharge_edu.charging.mpc import MPCSettings, ShrinkingHorizonMPC
from agecharge_edu.charging.problem import ChargingProblem, paper_output_bounds

#: Clarabel near its limits: the reference optimum to ~1e-12.
TIGHT = {"tol_gap_rel": 1e-12, "tol_gap_abs": 1e-13, "tol_feas": 1e-13, "tol_ktratio": 1e-12}

#: (name, problem, start SOC, first interval, margins, options, currents compared)
CASES = [
    ("30 min: plating bounds broken, elastic QPs", ChargingProblem.from_minutes(30), 0.2, 0,
     None, {}, True),
    ("67 min: the default", ChargingProblem.from_minutes(67), 0.2, 0, None, {}, True),
    ("67 min from k = 40, a voltage back-off", ChargingProblem.from_minutes(67), 0.5, 40,
     Margins(backoff={"voltage": 0.02}), {}, True),
    ("100 min, i_max 5 A: the current bound active",
     ChargingProblem.from_minutes(100, i_max_A=5.0), 0.2, 0, None, {}, True),
    ("60 min, the paper's sn_surf bound",
     ChargingProblem.from_minutes(60, output_bounds=paper_output_bounds()), 0.2, 0, None,
     {}, False),
    ("45 min, the quadratic loss model", ChargingProblem.from_minutes(45), 0.2, 0, None,
     {"loss_model": "quadratic"}, False),
]  # fmt: skip


def _subproblems(surrogate, problem, soc, k, margins, options):
    """Every subproblem a fast plan poses, with the fast planner."""
    fast = ShrinkingHorizonMPC(surrogate, problem, backend="daqp", **options)
    posed, solve = [], fast.solve_subproblem
    fast.solve_subproblem = lambda data: (posed.append(data), solve(data))[1]
    fast.plan(surrogate.rest_state(soc), k, margins=margins)
    del fast.solve_subproblem
    return fast, posed


@pytest.mark.slow  # identifies a surrogate (through getfixturevalue, unseen by the tiers)
@pytest.mark.parametrize("which", ["paper", "scheduled"])
@pytest.mark.parametrize(("name", "problem", "soc", "k", "margins", "options", "currents"), CASES)
def test_fast_subproblems_equal_the_cvxpy_optimum(
    request, which, name, problem, soc, k, margins, options, currents
):
    surrogate = request.getfixturevalue("surrogate" if which == "paper" else "scheduled")
    fast, posed = _subproblems(surrogate, problem, soc, k, margins, options)
    reference = ShrinkingHorizonMPC(surrogate, problem, backend="cvxpy", **options)
    tight = ShrinkingHorizonMPC(
        surrogate, problem, backend="cvxpy", solver_options=TIGHT, **options
    )
    compared = 0
    for data in posed:
        ours, status, _ = fast.solve_subproblem(data)
        assert status == "optimal", name
        lo, hi = data.box
        assert np.all(ours >= lo - 1e-9) and np.all(ours <= hi + 1e-9)
        f_ours = fast._fast.objective(data, ours)
        assert fast._fast.hard_violation(data, ours) <= 1e-9, name
        theirs, ref_status, _ = reference.solve_subproblem(data)
        # a reference that breaks the hard rows (Clarabel's feasibility tolerance) can buy
        # a lower objective with the slack it took: compared only where it kept them
        solved = ("optimal", "optimal_inaccurate")
        if ref_status in solved and fast._fast.hard_violation(data, theirs) <= 1e-9:
            assert f_ours <= fast._fast.objective(data, theirs) * (1 + 1e-5), name
        exact, exact_status, _ = tight.solve_subproblem(data)
        # at 1e-12 Clarabel often reports "almost solved" (optimal_inaccurate): compared
        # where it kept the hard rows
        if exact_status not in solved or fast._fast.hard_violation(data, exact) > 1e-9:
            continue
        compared += 1
        f_exact = fast._fast.objective(data, exact)
        if exact_status != "optimal":  # almost solved: ours at least as good
            assert f_ours <= f_exact * (1 + 1e-6), name
            continue
        assert f_ours == pytest.approx(f_exact, rel=1e-6), name
        if currents:
            np.testing.assert_allclose(ours, exact, rtol=0, atol=1e-4, err_msg=name)
    assert compared >= 1, f"{name}: no subproblem the tight reference solved"


def test_a_fast_plan_keeps_its_bounds_and_reaches_the_target(scheduled):
    problem = ChargingProblem.from_minutes(67)
    plan = ShrinkingHorizonMPC(scheduled, problem, backend="daqp").plan(scheduled.rest_state(0.2))
    assert plan.ok
    assert plan.violation["soc_final"] < 1e-3
    assert plan.violation["voltage"] < 5e-3 and plan.violation["eta2"] < 5e-3


def test_elastic_qp_equals_the_exact_l1_optimum():
    # min 0.5 |d|^2 - d1 + 2 |d1 + d2 - 1|_+ ... one soft row and one hard row, by hand:
    # the soft row d1 + d2 <= 0.5 costs 2 per unit; the hard row d1 - d2 <= 0.2.
    H = np.eye(2)
    g = np.array([-1.0, -1.0])
    A = np.array([[1.0, 1.0], [1.0, -1.0]])
    bl = np.array([-1e30, -1e30])
    bu = np.array([0.5, 0.2])
    w = np.array([2.0, 0.0])
    d, converged = elastic_qp(H, g, (A, bl, bu, w), (np.full(2, -5.0), np.full(2, 5.0)))
    assert converged
    # unconstrained d = (1, 1) breaks the soft row by 1.5 at a marginal cost 2 > 1: the
    # optimum keeps it, d1 + d2 = 0.5 by symmetry d = (0.25, 0.25) (multiplier 0.75 < 2)
    np.testing.assert_allclose(d, [0.25, 0.25], atol=1e-7)
    # at a weight below the multiplier the row breaks: d = (1, 1) - 0.5 (1, 1) = (0.5, 0.5)
    box = (np.full(2, -5.0), np.full(2, 5.0))
    d, converged = elastic_qp(H, g, (A, bl, bu, np.array([0.5, 0.0])), box)
    assert converged
    np.testing.assert_allclose(d, [0.5, 0.5], atol=1e-7)


def test_backend_is_checked():
    with pytest.raises(ValueError, match="backend must be one of"):
        MPCSettings(backend="osqp")
    with pytest.raises(ValueError, match="give them with backend='cvxpy'"):
        MPCSettings(solver_options={"max_iter": 10})  # the default backend has no cvxpy solver
    assert MPCSettings().backend == "daqp"
