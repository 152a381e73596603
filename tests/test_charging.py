"""Charging the DFN: the strategies' registry, closed loop (Fig. 2) and open loop (§4.4)."""

import inspect
import json
from dataclasses import fields

import numpy as np
import pytest

from agecharge_edu.charging.charger import ChargerSettings, Sensors
from agecharge_edu.charging.margins import MarginPolicy, MarginSettings
from agecharge_edu.charging.mpc import Plan, ShrinkingHorizonMPC
from agecharge_edu.charging.problem import ChargingProblem, InfeasibleProblemError
from agecharge_edu.charging.result import ChargeResult
from agecharge_edu.charging.strategies import (
    STRATEGIES,
    STRATEGY_KINDS,
    Strategy,
    charge,
    closed_loop,
    interactive_strategies,
    offline_surrogate,
    protocol_charge,
    strategies_of,
)
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.storage import CacheEntryWarning


@pytest.fixture(scope="module")
def problem():
    return ChargingProblem(67 * 60.0)


@pytest.fixture(scope="module")
def cccv(plant, problem):
    return protocol_charge(plant, problem, "cccv")


@pytest.fixture(scope="module")
def offline(plant, surrogate, problem):
    return charge("offline-surrogate", plant, problem, surrogate=surrogate)


@pytest.fixture(scope="module")
def closed(plant, surrogate, problem):
    return charge("closed-loop", plant, problem, surrogate=surrogate, gamma=0.999)


def test_offline_plan_charges_the_dfn_with_less_loss_than_cccv(offline, cccv, plant):
    assert offline.final_soc == pytest.approx(0.9, abs=0.005)
    assert offline.charge_time_s == pytest.approx(67 * 60.0)
    assert offline.q_loss_Ah < 0.95 * cccv.q_loss_Ah
    # the plan respects its (backed-off) bounds on the surrogate at the quadrature samples,
    # so on the 1-s prediction to within the between-sample variation (about 1 mV)
    assert offline.first_plan.violation["soc_final"] < 1e-3
    assert max(offline.first_plan.violation.values()) < 2e-3
    assert max(offline.max_violation.values()) < 1e-3  # and the DFN's, thanks to the back-off


def test_closed_loop_charges_the_dfn(closed, cccv, problem):
    traj = closed.trajectory
    assert closed.fallbacks == 0
    assert closed.plan_times_s.size == problem.n_intervals
    assert traj.time[-1] == pytest.approx(problem.t_final_s)
    assert closed.final_soc == pytest.approx(0.9, abs=2e-3)  # the charge is delivered
    assert closed.status == "ok"
    assert closed.q_loss_Ah < 0.95 * cccv.q_loss_Ah
    # the applied current is piecewise constant over the intervals (zero-order hold)
    steps = problem.interval_steps()
    per_interval = np.split(traj.current[1:], np.cumsum(steps)[:-1])
    assert all(np.ptp(c) == 0.0 for c in per_interval)
    # the observer tracks the DFN's SOC
    assert closed.soc_rmse < 0.03
    assert closed.voltage_rmse < 5e-3
    # violations of the DFN's bounds are reported, small, and positive only when real
    assert set(closed.max_violation) == set(problem.output_bounds)
    assert closed.max_violation["voltage"] == pytest.approx(
        max(0.0, traj.voltage.max() - 4.2), abs=1e-12
    )
    assert closed.max_violation["voltage"] < 0.03


def test_closed_loop_summary_and_json(closed, plant, tmp_path):
    path = tmp_path / "cl.json"
    closed.to_json(path, plant.capacity_Ah)
    data = json.loads(path.read_text())
    assert data["summary"]["strategy"] == "closed-loop"
    assert data["summary"]["q_loss_Ah"] == pytest.approx(closed.q_loss_Ah)
    assert len(data["current_A"]) == closed.trajectory.time.size
    assert not list(tmp_path.glob("*.tmp"))


class _FlakyMPC(ShrinkingHorizonMPC):
    """Fails (returns an unsolved plan, or raises) at chosen intervals."""

    fail_at = {2: "status", 3: "status"}

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.plans = {}

    def plan(self, x0, k=0, warm=None, **kwargs):
        mode = self.fail_at.get(k)
        if mode == "raise":
            raise ArithmeticError("solver blew up")
        result = super().plan(x0, k, warm, **kwargs)
        self.plans[k] = result
        if mode == "status":
            fields = {f: getattr(result, f) for f in Plan.__dataclass_fields__}
            fields["status"] = "infeasible"
            return Plan(**fields)
        return result


def test_failed_plans_fall_back_to_the_previous_plan(plant, surrogate):
    problem = ChargingProblem(10 * 60.0, soc0=0.3, soc_final=0.4, n_intervals=6)
    mpc = _FlakyMPC(surrogate, problem)
    result = closed_loop(plant, mpc)
    assert result.fallbacks == 2
    assert result.info["fallback_reasons"] == ("interval 2: infeasible", "interval 3: infeasible")
    assert result.final_soc == pytest.approx(0.4, abs=0.005)  # fallbacks cost some accuracy
    current = result.trajectory.current[1:]
    steps = problem.interval_steps()
    starts = np.concatenate([[0], np.cumsum(steps)])
    # intervals 2 and 3 apply what the plan of interval 1 said for them
    for i in (2, 3):
        assert current[starts[i]] == mpc.plans[1].currents[i]
    assert current[starts[4]] == mpc.plans[4].currents[4]


def test_an_error_of_the_planner_leaves_the_loop(plant, surrogate):
    """Only a plan the solver could not solve falls back; an exception is a bug, not a
    failed plan, and the loop does not hide it."""
    problem = ChargingProblem(10 * 60.0, soc0=0.3, soc_final=0.4, n_intervals=6)
    mpc = _FlakyMPC(surrogate, problem)
    mpc.fail_at = {2: "raise"}
    with pytest.raises(ArithmeticError, match="solver blew up"):
        closed_loop(plant, mpc)


SMALL = ChargingProblem(10 * 60.0, soc0=0.3, soc_final=0.4, n_intervals=6)


def test_charge_is_the_strategy_itself(plant, surrogate):
    """charge() adds nothing to the strategy: the same planner and loop, bit for bit."""
    via_charge = charge("closed-loop", plant, SMALL, surrogate=surrogate, gamma=0.995)
    direct = closed_loop(plant, ShrinkingHorizonMPC(surrogate, SMALL), gamma=0.995)
    assert np.array_equal(via_charge.trajectory.current, direct.trajectory.current)
    assert np.array_equal(via_charge.soc_est, direct.soc_est)
    assert via_charge.q_loss_Ah == direct.q_loss_Ah
    open_loop = offline_surrogate(plant, ShrinkingHorizonMPC(surrogate, SMALL))
    assert charge("offline-surrogate", plant, SMALL, surrogate=surrogate).q_loss_Ah == (
        open_loop.q_loss_Ah
    )


def test_the_registry_is_fig4s_legend_and_names_what_each_strategy_takes():
    assert list(STRATEGIES) == [
        "cccv",
        "mscc",
        "offline-surrogate",
        "closed-loop",
        "offline-dfn",
        "offline-dfn-star",
    ]
    assert [s for s, e in STRATEGIES.items() if e.interactive] == list(STRATEGIES)[:4]
    assert [s for s, e in STRATEGIES.items() if e.needs_surrogate] == [
        "offline-surrogate",
        "closed-loop",
        "offline-dfn-star",
    ]
    assert all(e.name == s and e.description for s, e in STRATEGIES.items())


def test_each_strategy_has_a_kind_and_the_groups_are_read_off_the_registry():
    assert {e.kind for e in STRATEGIES.values()} == set(STRATEGY_KINDS)
    assert strategies_of("protocol") == ("cccv", "mscc")
    assert strategies_of("surrogate") == ("offline-surrogate", "closed-loop")
    assert strategies_of("dfn") == ("offline-dfn", "offline-dfn-star")
    assert strategies_of(*STRATEGY_KINDS) == tuple(STRATEGIES)
    assert interactive_strategies() == strategies_of("protocol", "surrogate")
    with pytest.raises(ValueError, match="kinds must be of"):
        strategies_of("pulse")
    with pytest.raises(ValueError, match=r"kind must be one of \('protocol', 'surrogate', 'dfn'\)"):
        Strategy("pulse", "pulsed charging", "fast", lambda plant, problem: None)


def _keywords(function, drop=2):
    """The parameters of ``function`` after its first ``drop`` (plant and problem/mpc)."""
    params = inspect.signature(function).parameters.values()
    return {p.name for p in list(params)[drop:] if p.kind is not p.VAR_KEYWORD}


def test_a_strategys_declared_options_are_taken_by_what_runs_it():
    for entry in STRATEGIES.values():
        takes = _keywords(entry.run)
        if entry.name == "closed-loop":  # its run passes the rest on to closed_loop
            takes |= _keywords(closed_loop) - {"problem"}
            settings = (ChargerSettings, MarginSettings, Sensors)
            takes |= {f.name for s in settings for f in fields(s)} - {"margins"}
        assert entry.options <= takes, (entry.name, sorted(entry.options - takes))
        assert entry.case_fields <= entry.options
    loop = STRATEGIES["closed-loop"]
    settings = {f.name for s in (ChargerSettings, MarginSettings, Sensors) for f in fields(s)}
    loop_takes = _keywords(loop.run) | (_keywords(closed_loop) - {"problem"}) | settings
    assert loop.options == loop_takes - {"margins"}  # every setting of the loop, no more
    assert "problem" not in loop.options  # charge's own argument
    assert {"fade_s", "voltage_noise_V", "planner_options", "surrogate"} <= loop.options
    assert STRATEGIES["offline-surrogate"].options == {"surrogate", "soc0_guess", "planner_options"}
    assert STRATEGIES["cccv"].options == frozenset()
    with pytest.raises(ValueError, match="case_fields"):
        Strategy("x", "y", "surrogate", lambda plant, problem: None, case_fields={"gamma"})
    with pytest.raises(ValueError, match="options must be a set"):
        Strategy("x", "y", "surrogate", lambda plant, problem: None, options=("gamma",))


def test_an_option_a_strategy_does_not_take_names_what_it_takes(plant):
    with pytest.raises(
        ValueError,
        match=r"'offline-surrogate' does not take \['gamma'\]; it takes planner_options, "
        r"soc0_guess, surrogate",
    ):
        charge("offline-surrogate", plant, SMALL, gamma=0.99)
    with pytest.raises(ValueError, match=r"'offline-dfn' does not take \['seed'\]; it takes no"):
        charge("offline-dfn", plant, SMALL, seed=1)


def test_charge_rejects_what_it_cannot_do(plant):
    with pytest.raises(ValueError, match="strategy must be one of"):
        charge("pulse", plant, SMALL)
    with pytest.raises(ValueError, match=r"'cccv' does not take \['gamma'\]"):
        charge("cccv", plant, SMALL, gamma=0.99)
    with pytest.raises(ValueError, match="problem must be a ChargingProblem"):
        charge("cccv", plant, 600.0)
    capped = ChargingProblem(10 * 60.0, i_max_A=1.0)  # 0.2 -> 0.9 needs far more than 1 A
    with pytest.raises(InfeasibleProblemError, match="minimum time"):
        charge("cccv", plant, capped)


def test_a_result_read_back_from_its_series_is_the_same_charge(closed):
    back = ChargeResult.from_series(
        "closed-loop", closed.problem, closed.series(), gamma=closed.gamma, observer="disturbance"
    )
    assert back.status == closed.status and back.label == closed.label
    assert back.q_loss_Ah == closed.q_loss_Ah and back.charge_time_s == closed.charge_time_s
    assert back.soc_rmse == closed.soc_rmse and back.voltage_rmse == closed.voltage_rmse
    assert back.max_violation == closed.max_violation
    assert back.trajectory.final_state is None
    series = closed.series()
    del series["j2"]
    with pytest.raises(ValueError, match="lacks"):
        ChargeResult.from_series("closed-loop", closed.problem, series)


def test_a_protocol_has_no_estimate_to_judge(cccv):
    with pytest.raises(ValueError, match="cccv has no soc_est"):
        _ = cccv.soc_rmse


def test_protocol_charge_rejects_unknown_protocols(plant, problem):
    with pytest.raises(ValueError, match="protocol"):
        protocol_charge(plant, problem, "pulse")


def test_the_validation_errors_are_computed_once_then_read_back(surrogate, tmp_path, monkeypatch):
    """The planner's back-off comes from a validation run cached on disk: the same
    numbers as validating afresh, without the 100-min DFN run in the next process."""
    from agecharge_edu.surrogate import validation

    monkeypatch.setenv("AGECHARGE_CACHE", str(tmp_path))
    fresh = validation.validate(surrogate, DFN())
    first = validation.cached_error_range(surrogate)
    assert first == fresh.error_range()
    bounds = {"voltage": (None, 4.2), "eta2": (-0.4, None)}
    assert validation.backoff_from(first, bounds) == fresh.backoff(bounds)
    (path,) = (tmp_path / "validation").glob("errors-*.json")  # beside its .version

    def no_run(*args, **kwargs):
        raise AssertionError("validated again")

    monkeypatch.setattr(validation, "validate", no_run)  # as in a new process
    assert validation.cached_error_range(surrogate) == first  # bit for bit, from JSON
    path.write_text("{not json")
    monkeypatch.setattr(validation, "validate", lambda s, p: fresh)
    with pytest.warns(CacheEntryWarning, match="errors-"):
        assert validation.cached_error_range(surrogate) == first  # damaged: recomputed


def test_every_back_off_is_computed_by_backoff_from(plant, surrogate, monkeypatch):
    """One function computes the back-off: the validation's method, the margin policy's
    back-off and its prior for the fading disturbance all call it."""
    from agecharge_edu.surrogate import validation

    assert not hasattr(validation, "validation_backoff")
    calls = []
    original = validation.backoff_from

    def recorded(error_range, bounds, exclude=()):
        calls.append((dict(bounds), tuple(exclude)))
        return original(error_range, bounds, exclude)

    monkeypatch.setattr(validation, "backoff_from", recorded)
    policy = MarginPolicy(surrogate, SMALL)  # the offline plan's
    assert calls == [(SMALL.output_bounds, ("eta2",))]
    expected = original(validation.validation_error(surrogate), SMALL.output_bounds, ("eta2",))
    assert policy.backoff == expected
    assert expected == original(
        validation.cached_error_range(surrogate), SMALL.output_bounds, ("eta2",)
    )
    calls.clear()
    closed_loop(plant, ShrinkingHorizonMPC(surrogate, SMALL))  # and the prior of d's fade
    assert calls == [
        (SMALL.output_bounds, ("eta2", "voltage")),
        ({"voltage": SMALL.output_bounds["voltage"]}, ()),
    ]


def test_planner_options_reach_the_planner_and_are_checked(plant, surrogate):
    problem = ChargingProblem(30 * 60.0, n_intervals=10)
    one = charge(
        "offline-surrogate",
        plant,
        problem,
        surrogate=surrogate,
        planner_options={"max_iterations": 1},
    )
    assert one.first_plan.iterations == 1  # the setting reached the planner
    default = charge("offline-surrogate", plant, problem, surrogate=surrogate)
    assert default.first_plan.iterations > 1
    quadratic = charge(
        "offline-surrogate",
        plant,
        problem,
        surrogate=surrogate,
        planner_options={"loss_model": "quadratic"},
    )
    # the QP model of the loss converges to the exact model's plan
    assert quadratic.q_loss_Ah == pytest.approx(default.q_loss_Ah, rel=1e-3)
    with pytest.raises(ValueError, match=r"\['backoff'\] is not a planner setting"):
        charge("closed-loop", plant, problem, surrogate=surrogate, planner_options={"backoff": {}})
    with pytest.raises(ValueError, match="planner_options must be a dict"):
        charge("offline-surrogate", plant, problem, surrogate=surrogate, planner_options="fast")
    with pytest.raises(ValueError, match=r"'cccv' does not take \['planner_options'\]"):
        charge("cccv", plant, problem, planner_options={})


def test_every_protocol_strategy_has_its_time_solver():
    from agecharge_edu.charging.protocols import TIME_SOLVERS
    from agecharge_edu.charging.strategies import strategies_of

    assert set(TIME_SOLVERS) == set(strategies_of("protocol"))


@pytest.mark.parametrize(
    "record, settings, match",
    [
        (ChargerSettings, {"observer": "kalman"}, "observer must be one of"),
        (ChargerSettings, {"rest_s": 0}, "rest_s must be a positive whole number of seconds"),
        (ChargerSettings, {"rest_s": 1.5}, "rest_s must be a positive whole number"),
        (Sensors, {"voltage_noise_V": -1e-3}, r"voltage_noise_V must lie in \[0, 0.1\) V"),
        (Sensors, {"voltage_noise_V": 0.1}, r"voltage_noise_V must lie in \[0, 0.1\) V"),
        (Sensors, {"voltage_noise_V": "1 mV"}, "voltage_noise_V must lie in"),
        (Sensors, {"current_bias_A": float("nan")}, "current_bias_A must be a finite current"),
        (Sensors, {"current_bias_A": float("inf")}, "current_bias_A must be a finite current"),
        (Sensors, {"current_bias_A": None}, "current_bias_A must be a finite current"),
    ],
)
def test_bad_charger_settings_and_sensors_are_named(record, settings, match):
    with pytest.raises(ValueError, match=match):
        record(**settings)


def test_the_charger_settings_name_the_default_design():
    from agecharge_edu.estimation.designs import DEFAULT_OBSERVER, DESIGNS

    settings = ChargerSettings()
    assert settings.observer == DEFAULT_OBSERVER and settings.design is DESIGNS[DEFAULT_OBSERVER]
    assert ChargerSettings(observer="paper").design is DESIGNS["paper"]
    assert settings.margins == MarginSettings()


def test_closed_loop_names_a_keyword_it_does_not_take(plant, surrogate):
    mpc = ShrinkingHorizonMPC(surrogate, SMALL)
    with pytest.raises(ValueError, match=r"closed_loop does not take \['backoff', 'gama'\]") as e:
        closed_loop(plant, mpc, gama=0.99, backoff={"voltage": 0.01})
    for name in ("gamma", "fade_s", "voltage_noise_V", "observer"):  # what it does take
        assert repr(name) in str(e.value)
    with pytest.raises(ValueError, match="voltage_noise_V must lie in"):  # a setting's own check
        closed_loop(plant, mpc, voltage_noise_V=0.5)
