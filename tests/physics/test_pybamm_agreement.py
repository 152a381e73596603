"""(a) The plant against PyBaMM's DFN (Chen2020 + asymmetric reaction-limited SEI).

Limits from the plant issue: at PyBaMM's default mesh, voltage RMSE <= 5 mV and
Q_l within 3 %; at the reduced default mesh (against PyBaMM's default mesh),
voltage RMSE <= 10 mV, Q_l within 10 %, sn_surf RMSE <= 0.01 and ce0/ceL RMSE
<= 0.02.
"""

import numpy as np
import pytest

from agecharge_edu.charging.protocols import CCCV
from agecharge_edu.metrics import rmse
from agecharge_edu.studies.discretisation import dynamic_profile

pytest.importorskip("pybamm")
from agecharge_edu.references.pybamm import run_pybamm

pytestmark = pytest.mark.pybamm


def _profiles(capacity):
    return {"cc-60min": np.full(3600, 0.7 * capacity), "dynamic": dynamic_profile()}


@pytest.fixture(scope="module")
def references(plant):
    return {name: run_pybamm(cur) for name, cur in _profiles(plant.capacity_Ah).items()}


@pytest.mark.parametrize("profile", ["cc-60min", "dynamic"])
def test_equal_mesh(plant_pybamm_mesh, references, profile):
    ref = references[profile]
    ours = plant_pybamm_mesh.simulate(_profiles(plant_pybamm_mesh.capacity_Ah)[profile])
    np.testing.assert_allclose(ours.time, ref.time)
    assert rmse(ours.voltage, ref.voltage) <= 5e-3
    assert ours.q_loss[-1] == pytest.approx(ref.q_loss[-1], rel=0.03)
    assert rmse(ours.soc, ref.soc) < 1e-4


@pytest.mark.parametrize("profile", ["cc-60min", "dynamic"])
def test_reduced_default_mesh(plant, references, profile):
    ref = references[profile]
    ours = plant.simulate(_profiles(plant.capacity_Ah)[profile])
    assert rmse(ours.voltage, ref.voltage) <= 10e-3
    assert ours.q_loss[-1] == pytest.approx(ref.q_loss[-1], rel=0.10)
    assert rmse(ours.sn_surf, ref.sn_surf) <= 0.01
    assert rmse(ours.ce0, ref.ce0) <= 0.02
    assert rmse(ours.ceL, ref.ceL) <= 0.02
    assert rmse(ours.eta2, ref.eta2) <= 5e-3


def test_the_reference_discretises_the_particles_as_the_plant_unless_told(plant_pybamm_mesh):
    """By default PyBaMM's particles are uniform finite volumes, as the plant's shells; with
    ``particles="polynomial"`` (PyBaMM's own default since 26.12, closer to the converged
    solution) the plant at PyBaMM's mesh still agrees within the same limits."""
    import pybamm

    from agecharge_edu.references.pybamm import build_pybamm_simulation

    fv = build_pybamm_simulation()
    for domain in ("negative particle", "positive particle"):
        assert fv.submesh_types[domain] is pybamm.Uniform1DSubMesh
        assert isinstance(fv.spatial_methods[domain], pybamm.FiniteVolume)
    with pytest.raises(ValueError, match="particles must be one of"):
        build_pybamm_simulation(particles="spectral")
    if not hasattr(pybamm, "SymmetricPolynomialGalerkin"):
        pytest.skip("PyBaMM before 26.12 has no polynomial particle method")
    current = dynamic_profile()
    ref = run_pybamm(current, particles="polynomial")
    ours = plant_pybamm_mesh.simulate(current)
    assert rmse(ours.voltage, ref.voltage) <= 5e-3
    assert ours.q_loss[-1] == pytest.approx(ref.q_loss[-1], rel=0.03)
    # and the two PyBaMM discretisations differ, or this test compared nothing new
    assert rmse(run_pybamm(current).voltage, ref.voltage) > 1e-4


def test_cccv_time_matches_pybamm_experiment(plant):
    """A 0.7C CC-CV to SOC 0.9 (stoichiometric SOC) takes as long as in PyBaMM."""
    import pybamm

    from agecharge_edu.references.pybamm import build_pybamm_simulation

    base = build_pybamm_simulation()
    pv = base.parameter_values
    pv.update({"Current function [A]": 3.5})
    exp = pybamm.Experiment(
        ["Charge at 3.5 A until 4.2 V", "Hold at 4.2 V for 30 minutes"], period="1 second"
    )
    sol = pybamm.Simulation(
        base.model,
        parameter_values=pv,
        experiment=exp,
        var_pts=base.var_pts,  # the reference's mesh and discretisation
        submesh_types=base.submesh_types,
        spatial_methods=base.spatial_methods,
        solver=pybamm.IDAKLUSolver(),
    ).solve()
    w = plant.cell.window
    soc = (sol["Average negative particle stoichiometry"].entries - w.x0) / (w.x100 - w.x0)
    t_ref = np.interp(0.9, soc, sol["Time [s]"].entries)
    ours = CCCV(3.5, 4.2, 0.9).run(plant)
    assert ours.charge_time_s == pytest.approx(t_ref, abs=30.0)


def test_j2_matches_pybamm_sei_current(plant, plant_pybamm_mesh):
    """j2 at delta_n against PyBaMM's own SEI interfacial current density (not through
    our eq. (5)): within 2 % at PyBaMM's mesh and 4 % at the reduced default, 0.7C."""
    from agecharge_edu.constants import F
    from agecharge_edu.references.pybamm import build_pybamm_simulation

    current = 0.7 * plant.capacity_Ah
    sim = build_pybamm_simulation()
    sim.step(
        dt=3600.0,
        t_interp=np.linspace(0.0, 3600.0, 3601),
        inputs={"Current function [A]": -current},  # PyBaMM: + discharge
    )
    j_sei = sim.solution["Negative electrode SEI interfacial current density [A.m-2]"].entries
    ref = (1.5 * j_sei[-1] - 0.5 * j_sei[-2]) / F  # at x = delta_n, as DFN reports it
    for ours, rtol in ((plant_pybamm_mesh, 0.02), (plant, 0.04)):
        j2 = ours.simulate(np.full(3600, current)).j2
        np.testing.assert_allclose(j2[1:], ref[1:], rtol=rtol)
