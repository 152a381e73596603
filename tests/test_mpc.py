"""The shrinking-horizon MPC (paper §3.1): problem checks, DPP, optimality against IPOPT."""

import cvxpy as cp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agecharge_edu.charging import cvxpy_subproblem
from agecharge_edu.charging.margins import Margins
from agecharge_edu.charging.mpc import CLARABEL_OPTIONS, MPCSettings, ShrinkingHorizonMPC
from agecharge_edu.charging.problem import (
    ChargingProblem,
    InfeasibleProblemError,
    default_output_bounds,
    paper_output_bounds,
    quadrature,
)
from agecharge_edu.references.ipopt import IpoptOCP, _casadi_h, _sample_maps, evaluate

NOMINAL_AH = 5.0  # the Chen2020 cell's nominal capacity: 1C = 5 A


@pytest.fixture(scope="module")
def planners(surrogate):
    """The two settings of the optimality check, each planned once from rest."""
    out = {}
    for key, i_max in (("67min", None), ("90min-1C", NOMINAL_AH)):
        t_f = 67 * 60.0 if i_max is None else 90 * 60.0
        problem = ChargingProblem(t_f, i_max_A=i_max)
        mpc = ShrinkingHorizonMPC(surrogate, problem)
        out[key] = (problem, mpc, mpc.plan(surrogate.rest_state(problem.soc0)))
    return out


# --- the problem ---------------------------------------------------------------
def test_soc_final_below_soc0_fails_before_any_solve():
    with pytest.raises(InfeasibleProblemError, match="soc_final"):
        ChargingProblem(3600.0, soc0=0.5, soc_final=0.5)


def test_unreachable_soc_final_names_the_minimum_time(surrogate):
    # 0.7 of 5.15 Ah at 1C (5 A) needs 43.3 min
    problem = ChargingProblem(40 * 60.0, i_max_A=NOMINAL_AH)
    with pytest.raises(InfeasibleProblemError, match=r"minimum time is 43\.\d min"):
        ShrinkingHorizonMPC(surrogate, problem)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(t_final_s=float("nan")), "t_final_s"),
        (dict(t_final_s=3600.0, soc0=-0.1), "soc0"),
        (dict(t_final_s=3600.0, n_intervals=0), "n_intervals"),
        (dict(t_final_s=50.0), "t_final_s"),
        (dict(t_final_s=3600.0, i_min_A=2.0, i_max_A=1.0), "i_max_A"),
        (dict(t_final_s=3600.0, output_bounds={"temperature": (None, 1.0)}), "temperature"),
        (dict(t_final_s=3600.0, output_bounds={"ce0": (1.2, 0.8)}), "ce0"),
        (dict(t_final_s=3600.0, samples_per_interval=0), "samples_per_interval"),
        (dict(t_final_s=3600.0, dt=0.0), "dt"),
        (dict(t_final_s=-60.0), "t_final_s"),
    ],
)
def test_bad_problem_arguments_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ChargingProblem(**kwargs)


def test_a_problem_refuses_more_than_a_day_or_absurdly_many_intervals():
    ChargingProblem(86400.0)  # the bound itself is accepted
    with pytest.raises(
        ValueError,
        match=r"t_final_s = 86401.0 s is outside the accepted range \(0, 86400\] s.*24 h",
    ):
        ChargingProblem(86400.0 + 1.0)
    with pytest.raises(ValueError, match=r"t_final_s = 6000000.0 s .*\(0, 86400\]"):
        ChargingProblem.from_minutes(1e5)  # minutes given where seconds were meant
    ChargingProblem(86400.0, n_intervals=10_000)
    with pytest.raises(
        ValueError,
        match=r"n_intervals = 10001 is outside .*1\.\.10000",
    ):
        ChargingProblem(86400.0, n_intervals=10_000 + 1)


@settings(max_examples=60, deadline=None)
@given(
    t_final=st.integers(min_value=600, max_value=9000),
    n=st.integers(min_value=1, max_value=150),
    q=st.integers(min_value=1, max_value=4),
)
def test_intervals_and_quadrature_partition_the_charge(t_final, n, q):
    if t_final < n:
        return
    problem = ChargingProblem(float(t_final), n_intervals=n, samples_per_interval=q)
    steps = problem.interval_steps()
    assert steps.sum() == t_final and steps.min() >= 1 and steps.max() - steps.min() <= 1
    interval, offset, weight = quadrature(problem)
    assert weight.sum() == pytest.approx(t_final)
    assert np.all(offset >= 0) and np.all(offset < steps[interval])


def test_default_bounds_are_the_cut_off_voltage_and_the_plating_condition(plant):
    """``voltage <= v_max_V``, the cell's charging limit (its OCV at SOC 1), and no
    plating: ``eta2 = phi_s - phi_e - R_f i_n - U2``, so the graphite surface stays above
    the potential of lithium metal (``phi_s - phi_e - R_f i_n >= 0``) iff ``eta2 >= -U2``."""
    cell = plant.cell
    U2 = cell.side_reaction.U2_V
    bounds = default_output_bounds()
    assert bounds == {"voltage": (None, cell.v_max_V), "eta2": (-U2, None)}
    assert cell.ocv(1.0) == pytest.approx(cell.v_max_V, abs=1e-9)
    # at rest i_n = 0 and phi_s - phi_e is the graphite's OCP at its surface: eta2 + U2 is
    # the surface's potential against lithium, which the bound keeps >= 0
    for soc in (0.1, 0.5, 0.9):
        rest = plant.rest_outputs(plant.initial_state(soc))
        assert rest.eta2 + U2 == pytest.approx(cell.negative.ocp(rest.sn_surf), abs=1e-12)
    # the paper's §4.1 bounds that this cell can take
    assert paper_output_bounds() == {"voltage": (None, cell.v_max_V), "sn_surf": (None, 0.93)}


# --- the convex subproblem --------------------------------------------------------
def test_subproblem_is_dpp_and_never_rebuilt(surrogate, planners, monkeypatch):
    problem, _, _ = planners["67min"]
    mpc = ShrinkingHorizonMPC(surrogate, problem, backend="cvxpy")  # the reference backend
    first = mpc.plan(surrogate.rest_state(problem.soc0))
    built = mpc.subproblem  # the problem as the constructor built it
    assert built.is_dpp() and built.is_dcp(dpp=True)
    assert cp.exp in built.objective.atoms()  # the exponential cost is kept exact
    assert built.size_metrics.num_scalar_variables > problem.n_intervals
    # count every cvxpy Problem the MPC constructs from here on
    constructed = []

    class Counting(cp.Problem):
        def __init__(self, *args, **kwargs):
            constructed.append(self)
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(cvxpy_subproblem.cp, "Problem", Counting)  # (the reference backend's)
    # a re-plan later in the charge, from the plan's own prediction, on the same problem
    k = 50
    x_k = _state_at(surrogate, first, int(first.steps[:k].sum()))
    again = mpc.plan(x_k, k, warm=first.currents)
    assert mpc.subproblem is built and constructed == []
    assert np.all(again.currents[:k] == 0.0)
    assert again.predicted.soc[-1] >= problem.soc_final - 1e-6
    # ... and no solve of the re-plan compiled: cvxpy only re-applied the cached DPP map,
    # while the planner's first solve compiled the problem
    first_compile = first.history[1]["compile_s"]
    replan = [h["compile_s"] for h in again.history[1:]]
    assert replan and max(replan) < 0.25 * first_compile, (first_compile, replan)
    # the counter sees a build: a new planner constructs exactly one problem ...
    ShrinkingHorizonMPC(surrogate, problem, backend="cvxpy")
    assert len(constructed) == 1
    # ... and the condensed backend none
    ShrinkingHorizonMPC(surrogate, problem, backend="daqp")
    assert len(constructed) == 1


def test_the_default_solver_options_are_the_documented_ones(planners):
    _, mpc, _ = planners["67min"]
    assert mpc.settings.solver == "CLARABEL" and mpc.solver_options == CLARABEL_OPTIONS
    assert mpc.solver_options is not CLARABEL_OPTIONS  # a copy: the module's stays put
    assert CLARABEL_OPTIONS["tol_gap_rel"] == 1e-5 and CLARABEL_OPTIONS["tol_gap_abs"] == 1e-6


def _state_at(surrogate, plan, row):
    """The surrogate state after ``row`` steps of ``plan`` (exact 1-s recursion)."""
    currents = np.repeat(plan.currents, plan.steps)[:row]
    return surrogate.propagate(currents, surrogate.rest_state(plan.predicted.soc[0]))[-1]


def test_principle_of_optimality_the_tail_of_a_plan_is_the_replan(surrogate, planners):
    """Re-planning at k from the predicted state gives the remaining plan back."""
    problem, mpc, first = planners["67min"]
    k = 40
    x_k = _state_at(surrogate, first, int(first.steps[:k].sum()))
    tail = mpc.plan(x_k, k)  # cold: from a constant current, not from the answer
    full = evaluate(surrogate, problem, first.currents, x0=x_k, k=k)
    again = evaluate(surrogate, problem, tail.currents, x0=x_k, k=k)
    assert again["cost_Ah"] == pytest.approx(full["cost_Ah"], rel=2e-3)
    assert np.max(np.abs(tail.currents[k:] - first.currents[k:])) < 0.1  # A, of ~5 A


def test_lifting_matches_the_one_second_simulation(surrogate, planners):
    """The plan's sampled cost (lifted matrices) equals an independent evaluation."""
    problem, mpc, plan = planners["67min"]
    check = evaluate(surrogate, problem, plan.currents)
    assert plan.cost == pytest.approx(check["cost_Ah"], rel=1e-9)
    # and the sampled cost is a good quadrature of the 1-s loss of eq. (13)
    assert plan.cost == pytest.approx(plan.q_loss_Ah, rel=2e-3)


def test_casadi_h_is_the_surrogate_spline(surrogate):
    h = _casadi_h(surrogate)
    for s in np.linspace(0.0, 1.0, 57):
        np.testing.assert_allclose(np.array(h(s)).ravel(), surrogate.h(s), atol=1e-12)


def test_sample_maps_reproduce_a_simulation(surrogate):
    problem = ChargingProblem(1200.0, n_intervals=12, samples_per_interval=3)
    rng = np.random.default_rng(3)
    currents = rng.uniform(0.0, 10.0, 12)
    x0 = surrogate.rest_state(0.4)
    x0[1:] = rng.normal(0, 1e-3, x0.size - 1)
    k = 4
    maps = _sample_maps(surrogate, problem, x0, k)
    live = maps["live"]
    soc = maps["soc_lin"][live] @ currents + maps["soc_off"][live]
    eta2 = maps["lin"][live][:, 1] @ currents + maps["off"][live][:, 1] + surrogate.h(soc)[:, 1]
    direct = evaluate(surrogate, problem, currents, x0=x0, k=k)
    np.testing.assert_allclose(eta2, direct["outputs"]["eta2"], atol=1e-12)


# --- optimality: SCP against IPOPT on the same OCP -----------------------------------
@pytest.mark.parametrize("key", ["67min", "90min-1C"])
def test_scp_reaches_the_ipopt_optimum(surrogate, planners, key):
    problem, mpc, plan = planners[key]
    reference = IpoptOCP(surrogate, problem).solve()
    assert reference.ok, reference.status
    ours, theirs = (evaluate(surrogate, problem, c) for c in (plan.currents, reference.currents))
    assert ours["cost_Ah"] == pytest.approx(theirs["cost_Ah"], rel=5e-3)
    assert ours["cost_Ah"] >= theirs["cost_Ah"] * (1 - 1e-6)  # IPOPT is tight
    for name, value in ours["violation"].items():
        assert value <= 1e-6, (name, value)
    for name, value in theirs["violation"].items():
        assert value <= 1e-6, (name, value)
    if problem.i_max_A is not None:  # the cap is active in the 90-min, 1C optimum
        assert plan.currents.max() == pytest.approx(problem.i_max_A, abs=1e-4)


def test_scp_reaches_the_ipopt_optimum_on_the_scheduled_surrogate(scheduled):
    """IPOPT simulates the scheduled surrogate step by step (its blend and its asinh inputs
    are nonlinear in the currents); the SCP linearises the interval model. A short charge
    keeps IPOPT quick."""
    problem = ChargingProblem(1800.0, soc_final=0.55, n_intervals=30)
    plan = ShrinkingHorizonMPC(scheduled, problem).plan(scheduled.rest_state(0.2))
    reference = IpoptOCP(scheduled, problem).solve()
    assert reference.ok, reference.status
    ours, theirs = (evaluate(scheduled, problem, c) for c in (plan.currents, reference.currents))
    assert ours["cost_Ah"] == pytest.approx(theirs["cost_Ah"], rel=1e-4)
    assert ours["cost_Ah"] >= theirs["cost_Ah"] * (1 - 1e-6)  # IPOPT is tight
    assert max(ours["violation"].values()) <= 1e-6
    assert max(theirs["violation"].values()) <= 1e-6
    # the SCP prices its plan on the interval model, which expands the blend to first
    # order across each interval (eta2 within 0.3 mV of the 1-s surrogate, test_scheduled):
    # here 5e-4 relative from the exact price of the same currents
    assert plan.cost == pytest.approx(ours["cost_Ah"], rel=1e-3)


def test_a_bound_is_active_at_60_min(surrogate):
    problem = ChargingProblem(60 * 60.0)
    plan = ShrinkingHorizonMPC(surrogate, problem).plan(surrogate.rest_state(0.2))
    out = evaluate(surrogate, problem, plan.currents)
    margins = {
        name: hi - out["outputs"][name].max() if hi is not None else out["outputs"][name].min() - lo
        for name, (lo, hi) in problem.output_bounds.items()
    }
    assert min(margins.values()) < 1e-4, margins
    assert max(out["violation"].values()) <= 1e-6


@pytest.mark.parametrize("minutes", [60, 80, 100, 120, 140])
def test_every_charge_time_from_60_to_140_min_is_feasible(surrogate, minutes):
    problem = ChargingProblem(minutes * 60.0)
    plan = ShrinkingHorizonMPC(surrogate, problem).plan(surrogate.rest_state(0.2))
    assert plan.ok
    out = evaluate(surrogate, problem, plan.currents)
    assert max(out["violation"].values()) <= 1e-6, out["violation"]


def test_longer_charges_lose_less(planners, surrogate):
    losses = [
        ShrinkingHorizonMPC(surrogate, ChargingProblem(m * 60.0))
        .plan(surrogate.rest_state(0.2))
        .cost
        for m in (60, 90, 120)
    ]
    assert losses[0] > losses[1] > losses[2]


def test_an_impossible_state_is_softened_and_reported(surrogate):
    """Mid-charge at SOC 0.5 with 10 intervals left at 1C: SOC 0.9 is out of reach."""
    problem = ChargingProblem(90 * 60.0, i_max_A=NOMINAL_AH)
    mpc = ShrinkingHorizonMPC(surrogate, problem)
    plan = mpc.plan(surrogate.rest_state(0.5), k=90)
    assert plan.ok
    assert plan.violation["soc_final"] > 0.2
    np.testing.assert_allclose(plan.currents[90:], NOMINAL_AH, atol=1e-3)


def test_plan_rejects_bad_input(surrogate, planners):
    _, mpc, _ = planners["67min"]
    x0 = np.zeros(surrogate.model.nstates)
    with pytest.raises(ValueError, match="k must be"):
        mpc.plan(x0, k=100)
    with pytest.raises(ValueError, match="x0 must be"):
        mpc.plan(np.full(x0.size, np.nan))
    with pytest.raises(ValueError, match="x0 must be"):
        mpc.plan(x0[:3])


@pytest.mark.parametrize(
    "options, match",
    [
        ({"max_iterations": 0}, "max_iterations must be an integer >= 1, got 0"),
        ({"max_iterations": 2.5}, "max_iterations must be an integer >= 1"),
        ({"tol_soc": 0.0}, "tol_soc must be a positive number, got 0.0"),
        ({"tol_merit": -1e-4}, "tol_merit must be a positive number"),
        ({"trust_soc": "wide"}, "trust_soc must be a positive number"),
        ({"penalty": 0}, "penalty must be a positive number"),
        ({"solver_options": "fast"}, "solver_options must be a dict or None"),
        ({"loss": "mine"}, r"loss must be one of \("),
        ({"backoff": {"voltage": 0.01}}, r"\['backoff'\] is not a planner setting; use \["),
    ],
)
def test_bad_planner_settings_are_named(surrogate, options, match):
    problem = ChargingProblem(67 * 60.0)
    with pytest.raises(ValueError, match=match):
        ShrinkingHorizonMPC(surrogate, problem, **options)
    with pytest.raises(ValueError, match=match):
        MPCSettings.of(options)


def test_planner_settings_are_a_record_and_its_changes():
    assert MPCSettings.of(None) == MPCSettings() == MPCSettings.of({})
    base = MPCSettings(max_iterations=3)
    changed = MPCSettings.of({"real_time": True}, base)
    assert changed.max_iterations == 3 and changed.real_time and not base.real_time
    with pytest.raises(ValueError, match="planner_options must be a dict"):
        MPCSettings.of("fast")
    assert MPCSettings().solver_kwargs == CLARABEL_OPTIONS
    assert MPCSettings(solver="SCS").solver_kwargs == {}


def test_a_plan_records_the_bounds_its_margins_imposed(surrogate):
    """The back-off is a plan's, not the planner's: each plan sets the bounds' parameter
    values and reports them (:attr:`Plan.bounds`)."""
    problem = ChargingProblem(60 * 60.0, n_intervals=20)
    mpc = ShrinkingHorizonMPC(surrogate, problem)
    x0 = surrogate.rest_state(0.2)
    hi, lo = problem.output_bounds["voltage"][1], problem.output_bounds["eta2"][0]
    backed = mpc.plan(x0, margins=Margins(backoff={"voltage": 0.01, "eta2": 0.002}))
    assert backed.bounds == {"voltage": (None, hi - 0.01), "eta2": (lo + 0.002, None)}
    plain = mpc.plan(x0)  # the same planner, no margins: the problem's own bounds
    assert plain.bounds == problem.output_bounds
    assert backed.bounds["voltage"] == (None, hi - 0.01)  # the earlier plan's, unchanged
    # the voltage bound binds at 60 min: the backed-off plan keeps 10 mV further from it
    assert backed.predicted.voltage.max() < plain.predicted.voltage.max() - 0.005
    # and its violations are measured against the bounds it imposed
    for plan, bound in ((backed, hi - 0.01), (plain, hi)):
        over = max(0.0, float(plan.predicted.voltage[1:].max()) - bound)
        assert plan.violation["voltage"] == pytest.approx(over, abs=1e-12)


def test_history_records_accepted_descent(planners):
    _, _, plan = planners["67min"]
    merits = [h["merit"] for h in plan.history if h["accepted"]]
    assert len(plan.history) == plan.iterations + 1
    assert all(b <= a * (1 + 1e-9) for a, b in zip(merits, merits[1:], strict=False))


def test_only_the_voltage_rows_of_h_are_curved(surrogate):
    """The bound behind the SCP's stopping rule (mpc.py): |h''| <= 41 V on the voltage and
    eta2 rows, and the stoichiometry rows affine in the SOC."""
    soc = np.linspace(0.15, 0.95, 4001)
    curvature = np.max(np.abs(surrogate.dh(soc, order=2)), axis=0)
    assert curvature[0] < 45.0 and curvature[1] < 45.0
    assert np.all(curvature[2:4] < 1e-6)


# --- the real-time iteration ------------------------------------------------------------
@pytest.mark.parametrize("value", [1, 0, "yes", None, 1.0])
def test_real_time_must_be_a_bool(surrogate, value):
    with pytest.raises(ValueError, match="real_time"):
        ShrinkingHorizonMPC(surrogate, ChargingProblem(67 * 60.0), real_time=value)


def _counting_solves(mpc, monkeypatch):
    """Count the convex subproblems ``mpc`` solves from here on."""
    solves = []
    solve = mpc.solve_subproblem

    def counting(data):
        solves.append(1)
        return solve(data)

    monkeypatch.setattr(mpc, "solve_subproblem", counting)
    return solves


def test_real_time_iteration_solves_once_per_replan_and_stays_feasible(
    surrogate, planners, monkeypatch
):
    """RTI: the full SCP at k = 0, then one solve per plan from the previous plan; its
    plan keeps the bounds and lands within 1e-3 of the converged re-plan's cost."""
    problem, exact, first = planners["67min"]
    rti = ShrinkingHorizonMPC(surrogate, problem, real_time=True)
    assert rti.settings.real_time and not exact.settings.real_time
    start = rti.plan(surrogate.rest_state(problem.soc0))
    assert start.iterations == first.iterations > 1  # k = 0: the full SCP ...
    assert start.cost == pytest.approx(first.cost, rel=1e-9)  # ... the default's plan
    solves = _counting_solves(rti, monkeypatch)
    for k in (10, 40, 80):
        x_k = _state_at(surrogate, first, int(first.steps[:k].sum()))
        # a disturbed previous plan, so that one iteration has something to correct
        warm = first.currents * (1 + 0.05 * np.sin(np.arange(first.currents.size)))
        before = len(solves)
        plan = rti.plan(x_k, k, warm=warm)
        assert len(solves) - before == 1 and plan.iterations == 1 and len(plan.history) == 2
        assert plan.ok and np.all(plan.currents[:k] == 0.0)
        assert np.all(plan.currents[k:] >= problem.i_min_A - 1e-9)
        out = evaluate(surrogate, problem, plan.currents, x0=x_k, k=k)
        assert max(out["violation"].values()) <= 1e-6, out["violation"]
        converged = exact.plan(x_k, k, warm=warm)
        ref = evaluate(surrogate, problem, converged.currents, x0=x_k, k=k)
        assert out["cost_Ah"] == pytest.approx(ref["cost_Ah"], rel=1e-3)
        assert out["cost_Ah"] >= ref["cost_Ah"] * (1 - 1e-5)  # never better than converged


# --- the quadratic (SQP-style) model of the loss ----------------------------------------
@pytest.mark.parametrize("value", ["Exp", "qp", None, 1])
def test_loss_model_must_be_named(surrogate, value):
    with pytest.raises(ValueError, match=r"loss_model must be one of \('exp', 'quadratic'\)"):
        ShrinkingHorizonMPC(surrogate, ChargingProblem(67 * 60.0), loss_model=value)


@pytest.fixture(scope="module")
def quadratic_planners(surrogate, planners):
    """The optimality settings of ``planners``, planned with the quadratic loss model."""
    out = {}
    for key, (problem, _, _) in planners.items():
        mpc = ShrinkingHorizonMPC(surrogate, problem, loss_model="quadratic")
        out[key] = (mpc, mpc.plan(surrogate.rest_state(problem.soc0)))
    return out


def test_quadratic_subproblem_is_a_dpp_qp(planners, quadratic_planners):
    """No exponential cone in the quadratic model's subproblem (the exact model has one
    per sample), and it stays DPP."""
    problem, _, _ = planners["67min"]
    _, plan = quadratic_planners["67min"]
    exact = ShrinkingHorizonMPC(quadratic_planners["67min"][0].surrogate, problem, backend="cvxpy")
    mpc = ShrinkingHorizonMPC(
        exact.surrogate, problem, backend="cvxpy", loss_model="quadratic"
    )  # the reference backend's problems
    assert mpc.settings.loss_model == "quadratic" and exact.settings.loss_model == "exp"
    assert mpc.subproblem.is_dpp() and mpc.subproblem.is_qp() and not exact.subproblem.is_qp()
    cones = {
        name: sub.get_problem_data(cp.CLARABEL)[0]["dims"].exp
        for name, sub in (("exp", exact.subproblem), ("quadratic", mpc.subproblem))
    }
    assert cones == {"exp": problem.n_intervals * problem.samples_per_interval, "quadratic": 0}
    assert plan.ok and plan.iterations > 1


@pytest.mark.parametrize("key", ["67min", "90min-1C"])
def test_quadratic_model_reaches_the_same_optimum(surrogate, planners, quadratic_planners, key):
    """The SCP's acceptance test prices the true merit, so the quadratic model converges
    to the same plan: measured 2e-6 (67 min) and 3e-5 (90 min, 1C) from the exact
    model's cost, 4e-6 and 6e-5 above IPOPT's (``python benchmarks/mpc_accuracy.py``)."""
    problem, _, exact = planners[key]
    _, plan = quadratic_planners[key]
    reference = IpoptOCP(surrogate, problem).solve()
    assert reference.ok, reference.status
    ours, theirs, exp_model = (
        evaluate(surrogate, problem, c) for c in (plan.currents, reference.currents, exact.currents)
    )
    assert ours["cost_Ah"] == pytest.approx(exp_model["cost_Ah"], rel=5e-4)
    assert ours["cost_Ah"] == pytest.approx(theirs["cost_Ah"], rel=5e-4)
    assert ours["cost_Ah"] >= theirs["cost_Ah"] * (1 - 1e-6)  # IPOPT is tight
    for name, value in ours["violation"].items():
        assert value <= 1e-6, (name, value)
