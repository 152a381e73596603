"""The output margins of the plans (agecharge_edu.charging.margins): one policy turns what
is known of the surrogate's error into each plan's back-off and offsets."""

from types import SimpleNamespace

import numpy as np
import pytest

from agecharge_edu.charging.margins import (
    PLATING_MARGIN,
    MarginPolicy,
    Margins,
    MarginSettings,
)
from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.estimation.designs import DESIGNS, design_of

PROBLEM = ChargingProblem.from_minutes(20, soc0=0.2, soc_final=0.55, n_intervals=6)
SECONDS = int(PROBLEM.interval_steps().sum())

#: A validation error of round numbers, ``{name: (over, under)}``: the DFN's voltage
#: 20 mV above the surrogate's at worst, its eta2 30 mV below.
ERRORS = {
    "voltage": (0.02, 0.005),
    "eta2": (0.004, 0.03),
    "sn_surf": (0.01, 0.01),
    "sp_surf": (0.01, 0.01),
    "ce0": (0.05, 0.05),
    "ceL": (0.05, 0.05),
}

#: All the policy reads of a surrogate: the validation error it carries
#: (:attr:`agecharge_edu.surrogate.model.Surrogate.error_range`), so no DFN run.
VALIDATED = SimpleNamespace(error_range=ERRORS)


def _policy(design, **settings):
    design = None if design is None else design_of(design)
    return MarginPolicy(VALIDATED, PROBLEM, design, MarginSettings(**settings))


@pytest.mark.parametrize(
    "design, backoff",
    [
        (None, {"voltage": 0.02}),  # the offline plan: the voltage's error, not eta2's
        ("paper", {}),  # the paper's planner has none
        ("arx-forgetting", {"voltage": 0.02}),
        ("coulomb", {"voltage": 0.02}),
        ("disturbance", {}),  # offset-free: the measured disturbance takes its place
    ],
)
def test_the_back_off_follows_the_design(design, backoff):
    policy = _policy(design)
    assert policy.backoff == backoff
    margins = policy.margins()
    assert margins.backoff == backoff
    if design != "disturbance":  # only an offset-free design corrects the prediction
        assert margins.offset == {}
        assert policy.margins(disturbance=0.01).offset == {}


def test_every_registered_design_is_covered_above():
    assert set(DESIGNS) == {"paper", "arx-forgetting", "coulomb", "disturbance"}


@pytest.mark.parametrize("d", [0.012, -0.008, 0.0])
@pytest.mark.parametrize("fade_s", [600.0, 60.0])
def test_the_voltage_correction_fades_from_the_disturbance_into_the_back_off(d, fade_s):
    """``b + (d - b) exp(-tau / fade_s)`` at ``tau`` seconds ahead: the disturbance
    measured now, the validation back-off ``b`` for the far future."""
    policy = _policy("disturbance", fade_s=fade_s)
    b = ERRORS["voltage"][0]
    for remaining in (SECONDS, 400, 1):
        offset = policy.margins(remaining, d).offset["voltage"]
        tau = np.arange(remaining) * PROBLEM.dt  # from the start of the plan's interval
        np.testing.assert_allclose(offset, b + (d - b) * np.exp(-tau / fade_s), rtol=1e-13)
        assert offset[0] == pytest.approx(d, abs=1e-15)
    assert policy.margins(disturbance=d).offset["voltage"].size == SECONDS


def test_the_plating_margin_follows_a_positive_disturbance_only():
    """A cell whose voltage runs above the surrogate's (``d > 0``) keeps eta2
    ``plating_margin * d`` above its bound, fading as the voltage correction does."""
    d = 0.01
    fade = np.exp(-np.arange(SECONDS) * PROBLEM.dt / 600.0)
    policy = _policy("disturbance")
    eta2 = policy.margins(disturbance=d).offset["eta2"]
    np.testing.assert_allclose(eta2, -PLATING_MARGIN * d * fade, rtol=1e-13)
    for negative in (0.0, -d):  # the surrogate's voltage too high, or exact: no margin
        assert "eta2" not in policy.margins(disturbance=negative).offset
    tripled = _policy("disturbance", plating_margin=3 * PLATING_MARGIN)
    np.testing.assert_allclose(tripled.margins(disturbance=d).offset["eta2"], 3 * eta2, rtol=1e-13)
    assert "eta2" not in _policy("disturbance", plating_margin=0.0).margins(disturbance=d).offset
    # without a voltage bound there is nothing to correct, and no plating margin either
    no_voltage = ChargingProblem.from_minutes(
        20, soc0=0.2, soc_final=0.55, n_intervals=6, output_bounds={"eta2": (-0.4, None)}
    )
    plain = MarginPolicy(VALIDATED, no_voltage, design_of("disturbance"))
    assert plain.margins(disturbance=d).offset == {}


def test_the_last_plans_dip_tightens_the_plating_bound_where_this_plan_starts():
    """The dip is per second from the previous plan's start; a plan with ``remaining``
    seconds to go takes its last ``remaining`` seconds, added to the plating margin."""
    dip = -np.linspace(0.0, 2e-3, SECONDS)  # <= 0: how far eta2 fell between samples
    policy = _policy("disturbance")
    assert policy.intersample  # the offset-free design's choice
    remaining = 800
    np.testing.assert_array_equal(
        policy.margins(remaining, 0.0, dip).offset["eta2"], dip[-remaining:]
    )
    d = 0.01
    both = policy.margins(remaining, d, dip).offset["eta2"]
    margin = policy.margins(remaining, d).offset["eta2"]
    np.testing.assert_allclose(both, margin + dip[-remaining:], rtol=1e-13)
    # the dip is ignored where the bound is only kept at the samples
    for quiet in (
        _policy("disturbance", intersample=False),
        _policy("paper"),  # the paper's loop
        _policy(None),  # one offline plan: no previous plan
    ):
        assert not quiet.intersample
        assert "eta2" not in quiet.margins(remaining, 0.0, dip).offset
    assert _policy("paper", intersample=True).intersample  # a setting overrides the design
    tightened = Margins({"voltage": 0.01}, {"eta2": -0.001}).tightened("eta2", dip)
    assert tightened.backoff == {"voltage": 0.01}
    np.testing.assert_array_equal(tightened.offset["eta2"], -0.001 + dip)


@pytest.mark.parametrize(
    "settings, match",
    [
        ({"fade_s": 0.0}, r"fade_s must be a positive number of seconds, got 0.0"),
        ({"fade_s": -600.0}, "fade_s must be a positive number"),
        ({"fade_s": "600"}, "fade_s must be a positive number"),
        ({"plating_margin": -0.1}, r"plating_margin must lie in \[0, 10\] V/V"),
        ({"plating_margin": 10.5}, r"plating_margin must lie in \[0, 10\] V/V"),
        ({"plating_margin": None}, "plating_margin must lie in"),
        ({"intersample": "yes"}, "intersample must be True, False or None, got 'yes'"),
        ({"intersample": 1}, "intersample must be True, False or None"),
    ],
)
def test_bad_margin_settings_are_named(settings, match):
    with pytest.raises(ValueError, match=match):
        MarginSettings(**settings)
