"""(b) The thermal plant against PyBaMM's lumped thermal DFN (issue 32's goals).

``DFN(thermal=LumpedThermal(...))`` at PyBaMM's mesh against ``run_pybamm(...,
thermal=...)`` (PyBaMM's DFN with ``{"thermal": "lumped"}``, the same Chen2020 cell,
side reaction, thermal values and Arrhenius-scaled transport), on a 1.5C CC charge
(7.5 A for 1500 s from SOC 0.1) and the dynamic profile with rests, at ambient 10 and
25 °C and h = 10 (Chen2020's natural convection) and 50 W/(m^2 K) (forced air). The
settings keep the cell inside the property functions' 263.15-333.15 K (the warmest
case peaks near 51 °C; at 40 °C ambient the CC charge with h = 10 would pass 60 °C).

Goals: voltage RMSE <= 5 mV, temperature RMSE <= 0.3 K, peak temperature within
0.5 K, the final Q_l within 2 %. The RMSEs skip sample 0, a convention rather than
an error (``references.pybamm.thermal_agreement``): the plant's row 0 is the rest
state before the first step, PyBaMM's ``t = 0`` point already has the current on.

Q_l misses 2 % in three of the four 10 °C cases (-2.5 to -2.6 %; ``Q_L_MISSES``,
strict xfails), a discretisation difference rather than a thermal one. The side
reaction's rate moves about 4 % per millivolt of ``eta_2`` (``2 alpha_c2 F / RT``),
and at PyBaMM's mesh the two discretisations differ by about half a millivolt: the
particles' surface concentration (the plant's from the boundary flux, PyBaMM's
extrapolated linearly from the last two shells; 34 mV apart in voltage one second
after a current step, a few after a minute) and the discretisation across the cell.
The same surface value closes the plant's mixing heat (its outer half shell), so for
a minute after each current step the plant's mixing heat leads PyBaMM's and the plant
runs up to 0.16 K warmer. On a finer mesh common to both (``FINE_MESH``) every goal holds
with room (``benchmarks/thermal_pybamm.py --diagnose``).
"""

import dataclasses

import numpy as np
import pytest

from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.mesh import PYBAMM_MESH, Mesh
from agecharge_edu.plant.thermal import LumpedThermal
from agecharge_edu.studies.discretisation import dynamic_profile

pytest.importorskip("pybamm")
from agecharge_edu.references.pybamm import (
    PYBAMM_HEAT_SOURCES,
    ThermalAgreement,
    build_pybamm_simulation,
    run_pybamm,
    thermal_agreement,
)

pytestmark = pytest.mark.pybamm

#: ``{name: (current [A] per 1-s step, initial SOC)}``.
PROFILES = {"cc-1.5C": (np.full(1500, 7.5), 0.1), "dynamic": (dynamic_profile(), 0.2)}
AMBIENTS_K = (283.15, 298.15)
H_W_M2K = (10.0, 50.0)
CASES = [(p, a, h) for p in PROFILES for a in AMBIENTS_K for h in H_W_M2K]
#: A finer mesh common to both models, on which the Q_l misses are met.
FINE_MESH = Mesh(40, 20, 40, 40, 40)
#: The cases whose Q_l misses the 2 % goal (the module docstring says why).
Q_L_MISSES = {("dynamic", 283.15, 10.0), ("cc-1.5C", 283.15, 50.0), ("dynamic", 283.15, 50.0)}


@pytest.fixture(scope="module")
def runs():
    """``runs(profile, ambient, h)``: (ours, PyBaMM's) trajectories, each computed once."""
    cache = {}

    def get(profile, ambient, h):
        key = (profile, ambient, h)
        if key not in cache:
            current, soc0 = PROFILES[profile]
            thermal = LumpedThermal(ambient_K=ambient, h_W_m2K=h)
            ours = DFN(mesh=PYBAMM_MESH, thermal=thermal).simulate(current, soc0=soc0)
            cache[key] = ours, run_pybamm(current, soc0=soc0, thermal=thermal)
        return cache[key]

    return get


@pytest.mark.parametrize("profile, ambient, h", CASES)
def test_voltage_and_temperature_follow_pybamm(runs, profile, ambient, h):
    ours, ref = runs(profile, ambient, h)
    np.testing.assert_allclose(ours.time, ref.time)
    assert ref.temperature_K.max() > ambient + 8.0  # the cell did warm: a real check
    a = thermal_agreement(ours, ref)
    assert a.voltage_rmse_V <= 5e-3
    assert a.temperature_rmse_K <= 0.3
    assert abs(a.peak_difference_K) <= 0.5


@pytest.mark.parametrize(
    "profile, ambient, h",
    [
        pytest.param(
            *case, marks=pytest.mark.xfail(strict=True, reason="Q_l -2.5 %: see docstring")
        )
        if case in Q_L_MISSES
        else case
        for case in CASES
    ],
)
def test_capacity_loss_follows_pybamm(runs, profile, ambient, h):
    ours, ref = runs(profile, ambient, h)
    assert abs(thermal_agreement(ours, ref).q_loss_error) <= 0.02


def test_on_a_finer_common_mesh_the_capacity_loss_meets_the_goal():
    """The 1.5C CC charge at 10 °C, h = 50 (Q_l -2.5 % at PyBaMM's mesh): with both
    models on ``FINE_MESH`` Q_l agrees within 1 % and the voltage within 1.5 mV."""
    current, soc0 = PROFILES["cc-1.5C"]
    thermal = LumpedThermal(ambient_K=283.15, h_W_m2K=50.0)
    ours = DFN(mesh=FINE_MESH, thermal=thermal).simulate(current, soc0=soc0)
    a = thermal_agreement(ours, run_pybamm(current, soc0=soc0, thermal=thermal, mesh=FINE_MESH))
    assert abs(a.q_loss_error) <= 0.01
    assert a.voltage_rmse_V <= 1.5e-3
    assert a.temperature_rmse_K <= 0.05


def test_the_comparison_skips_only_the_first_sample_a_convention(runs):
    """Sample 0: the plant's rest voltage, PyBaMM's with the current on (the IR jump);
    changing it changes nothing, changing sample 1 does; mismatched times are refused."""
    ours, ref = runs("cc-1.5C", 283.15, 10.0)
    assert ref.voltage[0] - ours.voltage[0] > 0.1
    a = thermal_agreement(ours, ref)
    assert isinstance(a, ThermalAgreement)
    assert a.peak_difference_K == a.peak_K - a.peak_reference_K
    moved = np.r_[ref.voltage[0] + 1.0, ref.voltage[1:]]
    assert thermal_agreement(ours, dataclasses.replace(ref, voltage=moved)) == a
    moved = ref.voltage.copy()
    moved[1] += 0.1
    b = thermal_agreement(ours, dataclasses.replace(ref, voltage=moved))
    assert b.voltage_rmse_V > a.voltage_rmse_V
    with pytest.raises(ValueError, match="same times"):
        thermal_agreement(ours, dataclasses.replace(ref, time=ref.time + 1.0))


def test_the_heat_sources_match_pybamms_at_the_end_of_the_cc_charge():
    """Ohmic, irreversible and mixing heat after 1500 s of 1.5C from SOC 0.1 at 10 °C,
    h = 10, each within 2 % of PyBaMM's, their sum within 0.5 %; reversible both 0."""
    current, soc0 = PROFILES["cc-1.5C"]
    thermal = LumpedThermal(ambient_K=283.15, h_W_m2K=10.0)
    plant = DFN(mesh=PYBAMM_MESH, thermal=thermal)
    start = plant.simulate(current[:-1], soc0=soc0).final_state
    new, _ = plant.step(start, float(current[-1]))
    ours = plant.heat_of(start, new)
    sim = build_pybamm_simulation(soc0=soc0, thermal=thermal)
    n = current.size
    sim.step(
        dt=float(n),
        t_interp=np.linspace(0.0, n, n + 1),
        inputs={"Current function [A]": -float(current[-1])},
    )
    total = 0.0
    for name, fields in PYBAMM_HEAT_SOURCES.items():
        q_ref = float(sim.solution[name].entries[-1])
        total += q_ref
        q = sum(getattr(ours, f) for f in fields)
        if name == "Reversible heating [W]":
            assert q == 0.0 and abs(q_ref) < 1e-12
        else:
            assert q == pytest.approx(q_ref, rel=0.02), name
    assert ours.total == pytest.approx(total, rel=5e-3)
    assert total > 1.5  # W: the sources are not all small
