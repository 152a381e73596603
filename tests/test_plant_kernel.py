"""The compiled plant kernel (agecharge_edu.plant.kernel) against the numpy reference.

The residual and the Jacobian on several states, at the default mesh and PyBaMM's, and
whole charges (current and voltage control): the two kernels agree to rounding.
"""

import dataclasses
import os
import subprocess
import sys

import numpy as np
import pytest

from agecharge_edu.plant.ageing import aged_cell, cell_at_temperature
from agecharge_edu.plant.cells import chen2020
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.kernel import CompiledResidual, compiled_properties
from agecharge_edu.plant.mesh import DEFAULT_MESH, PYBAMM_MESH
from agecharge_edu.plant.trajectory import PlantError

MESHES = pytest.mark.parametrize("mesh", [DEFAULT_MESH, PYBAMM_MESH], ids=["default", "pybamm"])


def _pair(cell=None, mesh=DEFAULT_MESH):
    return DFN(cell, mesh, kernel="numpy"), DFN(cell, mesh, kernel="numba")


def _states(plant, currents=(7.0, -3.0, 12.0, 0.0)):
    """States after a few steps at each current (charge, discharge, fast charge, rest)."""
    state = plant.initial_state(0.3)
    out = []
    for current in currents:
        for _ in range(30):
            state, _ = plant.step(state, current)
        out.append((state, current))
    return out


def _size(plant, z, ctx, i_cell):
    """The scale of each residual row: the sum of its terms' magnitudes."""
    return np.abs(plant.jacobian(z, ctx)) @ np.abs(z) + abs(i_cell)


def test_the_kernel_is_chosen_by_the_cell():
    assert DFN(kernel="numpy").kernel == "numpy"  # the reference, on request
    auto = DFN()  # the default: "auto"
    assert auto.kernel == "numba" and isinstance(auto.fused, CompiledResidual)
    assert DFN(cell_at_temperature(283.15), kernel="auto").kernel == "numba"  # Arrhenius
    assert DFN(aged_cell(lithium_loss_Ah=0.25), kernel="auto").kernel == "numba"
    el = chen2020().electrolyte
    custom = dataclasses.replace(
        chen2020(),
        electrolyte=dataclasses.replace(el, conductivity=lambda c: 1.01 * el.conductivity(c)),
    )
    assert compiled_properties(custom) is None
    assert DFN(custom, kernel="auto").kernel == "numpy"  # the reference: unknown functions
    with pytest.raises(ValueError, match="kernel='numpy'"):
        DFN(custom, kernel="numba")
    with pytest.raises(ValueError, match="kernel"):
        DFN(kernel="fortran")


@MESHES
@pytest.mark.parametrize("cell", [chen2020, lambda: cell_at_temperature(283.15)])
def test_residual_and_jacobian_agree_with_numpy(mesh, cell):
    ref, fast = _pair(cell(), mesh)
    area = ref.cell.electrode_area_m2
    for state, current in _states(ref):
        ctx = ref.step_context(state, 1.0)
        for z in (state.z, state.z * (1 + 1e-3 * np.sin(np.arange(state.z.size)))):
            i_cell = -current / area
            a = ref.fused.residual(z, ctx, i_cell)
            b = fast.fused.residual(z, ctx, i_cell)
            assert np.all(np.abs(a - b) <= 1e-13 * _size(ref, z, ctx, i_cell))
            assert np.all(
                np.abs(ref.residual(z, ctx, i_cell) - b) <= 1e-13 * _size(ref, z, ctx, i_cell)
            )
            for zz in (z, np.append(z, i_cell)):  # current and voltage control
                Ja, Jb = ref.jacobian(zz, ctx), fast.newton_jacobian(zz, ctx)
                assert np.array_equal(Ja != 0, Jb != 0)
                tol = 1e-12 * np.abs(Ja) + 1e-15 * np.abs(Ja).max(axis=1, keepdims=True)
                assert np.all(np.abs(Ja - Jb) <= tol)
        out = fast.fused.residual(np.append(z, 0.1), ctx, i_cell, np.full(z.size + 1, 7.0))
        assert out.shape == (z.size + 1,) and out[-1] == 7.0  # only its first entries


def _charge(plant, minutes=40, current=7.0, v_hold=4.1):
    """A CC-CV charge (current control, then voltage control) and a rest, step by step."""
    state = plant.initial_state(0.2)
    rows = []
    for k in range(60 * minutes):
        if k < 60 * minutes // 2:
            state, out = plant.step(state, current)
            if out.voltage >= v_hold:
                break
        else:
            break
    while len(rows) < 600:
        state, out = plant.step_voltage(state, v_hold)
        rows.append(out)
    for _ in range(60):
        state, out = plant.step(state, 0.0)
        rows.append(out)
    return np.array([[o.voltage, o.current_A, o.soc, o.q_loss_Ah, o.eta2] for o in rows]), state


@MESHES
def test_a_whole_charge_agrees_with_numpy(mesh):
    ref, fast = _pair(mesh=mesh)
    traj_a = ref.simulate(np.full(1800, 8.0), soc0=0.2)
    traj_b = fast.simulate(np.full(1800, 8.0), soc0=0.2)
    np.testing.assert_allclose(traj_b.voltage, traj_a.voltage, rtol=1e-12)
    np.testing.assert_allclose(traj_b.soc, traj_a.soc, rtol=1e-12)
    np.testing.assert_allclose(traj_b.q_loss, traj_a.q_loss, rtol=1e-10)
    np.testing.assert_allclose(traj_b.eta2, traj_a.eta2, rtol=1e-10)
    (a, sa), (b, sb) = _charge(ref), _charge(fast)
    np.testing.assert_allclose(b[:, 0], a[:, 0], rtol=1e-12)  # voltage
    np.testing.assert_allclose(b[:, 1], a[:, 1], rtol=1e-8, atol=1e-10)  # current held
    np.testing.assert_allclose(b[:, 2:], a[:, 2:], rtol=1e-10)  # SOC, loss, eta2
    assert sb.time_s == sa.time_s
    np.testing.assert_allclose(sb.z, sa.z, rtol=1e-9, atol=1e-9 * np.abs(sa.z).max())


def test_the_compiled_kernel_is_bit_for_bit_reproducible():
    plant = DFN(kernel="numba")
    first = plant.simulate(np.full(300, 9.0))
    second = plant.simulate(np.full(300, 9.0))
    assert np.array_equal(first.voltage, second.voltage)
    assert np.array_equal(first.q_loss, second.q_loss)


@pytest.mark.slow
def test_numba_is_imported_lazily_and_caches_in_the_package_cache(tmp_path):
    """``import agecharge_edu`` imports no numba; the first compiled plant compiles into
    ``$AGECHARGE_CACHE/numba`` (a fresh process, a cold cache)."""
    code = (
        "import sys, agecharge_edu, agecharge_edu.plant.dfn as d\n"
        "assert 'numba' not in sys.modules\n"
        "d.DFN(kernel='numpy').simulate([5.0] * 3)\n"
        "assert 'numba' not in sys.modules\n"
        "d.DFN(kernel='numba').simulate([5.0] * 3)\n"
        "import numba\n"
        "print(numba.config.CACHE_DIR)\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["AGECHARGE_CACHE"] = str(tmp_path)
    done = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    assert done.stdout.strip() == str(tmp_path / "numba")
    assert any((tmp_path / "numba").rglob("*.nbi"))  # numba's cache index files


def test_a_compiled_plant_pickles():
    import pickle

    plant = DFN(kernel="numba")
    copy = pickle.loads(pickle.dumps(plant))
    assert copy.kernel == "numba"
    a, b = plant.simulate(np.full(60, 5.0)), copy.simulate(np.full(60, 5.0))
    assert np.array_equal(a.voltage, b.voltage)


@pytest.mark.parametrize(
    "current, soc0, steps", [(5.0, 0.9, 3600), (60.0, 0.3, 600)], ids=["overcharge", "12C"]
)
def test_the_compiled_kernel_fails_where_numpy_fails(current, soc0, steps):
    """Past the physical range (a full negative surface; electrolyte depletion) both
    kernels raise the same PlantError at the same time (their halvings, fallbacks and
    refreshed factors on the way agree)."""
    errors = []
    for plant in _pair():
        with pytest.raises(PlantError) as info:
            plant.simulate(np.full(steps, current), soc0=soc0)
        errors.append(info.value)
    assert errors[0].quantity == errors[1].quantity
    assert errors[0].time_s == errors[1].time_s
