"""Temperature as a measurement, and surrogates blended on it (surrogate.thermal).

The blend's properties are checked on synthetic local models (fast); one real
identification away from 25 °C, at 10 °C, is shared by the slow tests.
"""

import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from agecharge_edu.constants import F, R
from agecharge_edu.plant.ageing import ACTIVATION_J_MOL, cell_at_temperature
from agecharge_edu.plant.cells import chen2020
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.mesh import DEFAULT_MESH
from agecharge_edu.plant.trajectory import OUTPUT_NAMES
from agecharge_edu.surrogate import thermal
from agecharge_edu.surrogate.identification import _cache_key
from agecharge_edu.surrogate.model import Surrogate
from agecharge_edu.surrogate.scheduled import ScheduledDesign
from agecharge_edu.surrogate.thermal import (
    REFERENCE_K,
    TEMPERATURES_C,
    ThermalSurrogate,
    thermal_surrogate,
)

COLD = 283.15
GRID = (273.15, 283.15, 298.15, 313.15)


def _alpha2(T):
    return -2.0 * chen2020().side_reaction.alpha_c2 * F / (R * T)


def _fake(T, seed=0, kind="scheduled") -> Surrogate:
    """A synthetic scheduled surrogate 'identified' at ``T``: arrays that change with
    the temperature, the loss constants of the cell's Arrhenius law."""
    rng = np.random.default_rng(seed)
    design = ScheduledDesign()
    G, n, m = len(design.soc_grid), 3, 4
    s = 298.15 / T
    soc = np.linspace(0.0, 1.0, 11)
    arr = math.exp(ACTIVATION_J_MOL["sei_rate"] / R * (1 / 298.15 - 1 / T))
    return Surrogate(
        kind=kind,
        soc_grid=soc,
        h_grid=np.column_stack([3.0 + soc + 0.01 * s * k for k in range(6)]),
        A=np.diag([0.8, 0.95, 0.999]),
        schedule=np.asarray(design.soc_grid),
        B=s * rng.uniform(0.5, 1.0, (G, n, m)),
        C=s**2 * rng.uniform(-1.0, 1.0, (G, 6, n)),
        D=s * rng.uniform(0.0, 0.1, (G, 6, m)),
        input_scales_A=(0.5, 2.0, 8.0),
        capacity_Ah=4.9 + 0.01 * s,
        dt=1.0,
        alpha1=1e-9 * arr,
        alpha2=_alpha2(T),
        alpha1_fit=3e-9 * arr,
        alpha2_fit=0.9 * _alpha2(T),
        loss_correction=(0.1 * s, 0.02 * s, -0.3 * s),
        j2_scale=1e-6 * arr,
        residual_std=s * np.linspace(1e-3, 6e-3, 6),
        design=design,
        description=f"fake at {T} K",
        temperature_K=T,
    )


@pytest.fixture(scope="module")
def fake():
    return ThermalSurrogate.from_models({T: _fake(T, seed=k) for k, T in enumerate(GRID)})


# -- the plant reports its temperature ----------------------------------------------------
def test_the_plant_reports_its_temperature():
    cold = DFN(cell_at_temperature(COLD))
    assert cold.rest_outputs(cold.initial_state(0.3)).temperature_K == COLD
    traj = cold.simulate(np.full(5, 2.0), soc0=0.3)
    assert traj.temperature_K.shape == traj.time.shape
    assert np.all(traj.temperature_K == COLD)
    assert np.all(DFN().simulate(np.full(3, 1.0), soc0=0.3).temperature_K == REFERENCE_K)


def test_a_surrogate_prediction_carries_its_temperature(fake, tmp_path):
    pred = fake.at(290.0).simulate(np.full(4, 1.0), soc0=0.3)
    assert np.all(pred.temperature_K == 290.0)
    pred.to_csv(tmp_path / "p.csv")
    header = (tmp_path / "p.csv").read_text().splitlines()[0]
    assert header.endswith(",q_loss_Ah,temperature_K")
    unknown = replace(fake.local(REFERENCE_K), temperature_K=None)
    assert unknown.simulate(np.full(4, 1.0), soc0=0.3).temperature_K is None


# -- the cache key ------------------------------------------------------------------------
def _old_key(plant, kind, structure, dt, seed):
    """The key as it was before the temperature: functions named by module.qualname."""
    import hashlib

    from agecharge_edu._version import __version__
    from agecharge_edu.surrogate import identification

    cell = plant.cell
    fns = [
        f"{f.__module__}.{f.__qualname__}"
        for f in (
            cell.negative.ocp,
            cell.positive.ocp,
            cell.electrolyte.diffusivity,
            cell.electrolyte.conductivity,
        )
    ]
    text = repr(
        (
            kind,
            cell,
            fns,
            plant.mesh,
            structure,
            float(dt),
            int(seed),
            identification._CACHE_FORMAT,
            __version__,
        )
    )
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def test_the_fresh_cells_cache_key_is_unchanged():
    design = ScheduledDesign()
    assert _cache_key(DFN(), "scheduled", design, 1.0, 0) == _old_key(
        DFN(), "scheduled", design, 1.0, 0
    )


def test_cache_keys_at_two_temperatures_differ_and_are_stable():
    design = ScheduledDesign()
    keys = [_cache_key(DFN(cell_at_temperature(T)), "scheduled", design, 1.0, 0) for T in GRID]
    assert len(set(keys)) == len(keys)
    again = _cache_key(DFN(cell_at_temperature(COLD)), "scheduled", design, 1.0, 0)
    assert again == keys[1]
    code = (
        "from agecharge_edu.plant.ageing import cell_at_temperature\n"
        "from agecharge_edu.plant.dfn import DFN\n"
        "from agecharge_edu.surrogate.identification import _cache_key\n"
        "from agecharge_edu.surrogate.scheduled import ScheduledDesign\n"
        f"print(_cache_key(DFN(cell_at_temperature({COLD})), 'scheduled', ScheduledDesign(), 1.0, 0))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == keys[1]


def test_a_scaled_property_function_has_a_stable_name():
    fn = cell_at_temperature(COLD).electrolyte.conductivity
    assert "0x" not in repr(fn) and "conductivity" in repr(fn)
    assert repr(fn) != repr(cell_at_temperature(313.15).electrolyte.conductivity)


# -- the blend ------------------------------------------------------------------------------
_ARRAYS = ("h_grid", "B", "C", "D", "residual_std")
_SCALARS = ("alpha1", "alpha2", "alpha1_fit", "alpha2_fit", "j2_scale", "capacity_Ah")


def test_the_blend_at_a_grid_temperature_is_the_local_model(fake):
    for T in GRID:
        local = fake.local(T)
        assert fake.at(T) is local
        assert fake.weights(T) == {T: 1.0}
        for name in _ARRAYS:
            np.testing.assert_array_equal(getattr(fake.at(T), name), getattr(local, name))


def test_between_grid_points_the_blend_lies_between_its_neighbours(fake):
    for lo, hi in zip(GRID, GRID[1:], strict=False):
        for T in np.linspace(lo, hi, 7)[1:-1]:
            weights = fake.weights(T)
            assert set(weights) == {lo, hi} and sum(weights.values()) == pytest.approx(1.0)
            w = (1 / T - 1 / lo) / (1 / hi - 1 / lo)
            assert weights[hi] == pytest.approx(w, rel=1e-12) and 0 < w < 1
            blend, a, b = fake.at(T), fake.local(lo), fake.local(hi)
            assert blend.temperature_K == T and f"{T - 273.15:.2f} °C" in blend.description
            assert blend.fingerprint not in (a.fingerprint, b.fingerprint)
            for name in _ARRAYS + _SCALARS + ("loss_correction",):
                x, y, z = (np.asarray(getattr(m, name)) for m in (blend, a, b))
                tol = 1e-15 + 1e-14 * np.maximum(np.abs(y), np.abs(z))
                assert np.all(x >= np.minimum(y, z) - tol), name
                assert np.all(x <= np.maximum(y, z) + tol), name
            for name in ("alpha1", "alpha1_fit", "j2_scale"):  # geometric in the weight
                assert getattr(blend, name) == pytest.approx(
                    getattr(a, name) ** (1 - w) * getattr(b, name) ** w, rel=1e-12
                )
            np.testing.assert_array_equal(blend.A, a.A)


def test_the_blend_is_continuous_at_the_grid(fake):
    for k, T in enumerate(GRID):
        local = fake.local(T)
        for eps in (-1e-12, 1e-12):
            if not GRID[0] < T + eps < GRID[-1]:
                continue
            near = fake.at(T + eps)
            assert near is not local
            other = fake.local(GRID[k + (1 if eps > 0 else -1)])
            for name in _ARRAYS:
                x, y, z = (np.asarray(getattr(m, name)) for m in (near, local, other))
                assert np.max(np.abs(x - y)) <= 1e-10 * np.max(np.abs(z - y))
                assert np.max(np.abs(x - y)) < 1e-12


def test_alpha2_of_the_blend_is_exact_in_inverse_temperature(fake):
    for T in (273.15, 275.0, 290.0, 298.15, 300.5, 313.15):
        assert fake.at(T).alpha2 == pytest.approx(_alpha2(T), rel=1e-12)


def test_outside_the_grid_the_end_model_is_served(fake):
    assert fake.at(263.15) is fake.local(273.15)
    assert fake.at(333.15) is fake.local(313.15)
    assert fake.weights(265.0) == {273.15: 1.0}


def test_the_error_range_is_the_weighted_neighbours(fake, monkeypatch):
    def fake_range(surrogate, plant=None):
        T = surrogate.temperature_K  # the default plant (None) at 25 °C, its own elsewhere
        assert (plant is None) if T == REFERENCE_K else plant.cell.temperature_K == T
        return {name: (T / 1000.0, k * T / 1000.0) for k, name in enumerate(OUTPUT_NAMES)}

    monkeypatch.setattr(thermal, "cached_error_range", fake_range)
    assert fake.error_range(COLD) == fake_range(fake.local(COLD), fake.plant(COLD))
    weights = fake.weights(290.0)
    blended = fake.error_range(290.0)
    for k, name in enumerate(OUTPUT_NAMES):
        want = sum(w * T / 1000.0 for T, w in weights.items())
        assert blended[name] == pytest.approx((want, k * want), rel=1e-12)


def test_models_that_share_no_basis_are_not_blended():
    models = {T: _fake(T) for T in (COLD, REFERENCE_K)}
    models[COLD] = replace(models[COLD], A=np.diag([0.7, 0.95, 0.999]))
    with pytest.raises(ValueError, match="share A"):
        ThermalSurrogate.from_models(models).at(290.0)
    paper = ThermalSurrogate.from_models({T: _fake(T, kind="paper") for T in (COLD, REFERENCE_K)})
    assert paper.at(COLD) is paper.local(COLD)
    with pytest.raises(ValueError, match="shared state basis"):
        paper.at(290.0)


# -- bad inputs --------------------------------------------------------------------------
@pytest.mark.parametrize("bad", [float("nan"), float("inf"), 250.0, 340.0, "300", True, None])
def test_a_bad_temperature_is_a_clear_error(fake, bad):
    for method in (fake.at, fake.weights, fake.error_range, fake.plant):
        with pytest.raises(ValueError, match="temperature_K"):
            method(bad)


def test_bad_grids_and_settings_are_clear_errors():
    cell, mesh = chen2020(), DEFAULT_MESH
    with pytest.raises(ValueError, match="temperature_K must be one of the grid"):
        ThermalSurrogate(cell, mesh, GRID).local(290.0)
    for grid in ((298.15,), (298.15, 283.15), (250.0, 298.15), (283.15, float("nan"))):
        with pytest.raises(ValueError, match="temperatures_K"):
            ThermalSurrogate(cell, mesh, grid)
    with pytest.raises(ValueError, match="cell must be a Cell at 298.15 K"):
        ThermalSurrogate(cell_at_temperature(COLD), mesh, GRID)
    with pytest.raises(ValueError, match="kind"):
        ThermalSurrogate(cell, mesh, GRID, kind="arx")
    with pytest.raises(ValueError, match="dt"):
        ThermalSurrogate(cell, mesh, GRID, dt=0.0)
    with pytest.raises(ValueError, match="models"):
        ThermalSurrogate(cell, mesh, GRID, models={290.0: _fake(290.0)})
    with pytest.raises(ValueError, match="plant must be at the reference temperature"):
        thermal_surrogate(DFN(cell_at_temperature(COLD)))
    with pytest.raises(ValueError, match="temperatures_C"):
        thermal_surrogate(temperatures_C=(10.0, 70.0))


def test_the_factory_builds_the_default_grid_in_kelvin():
    th = thermal_surrogate()
    assert th.temperatures_K == GRID and TEMPERATURES_C == (0.0, 10.0, 25.0, 40.0)
    assert th.models == {} and th.kind == "scheduled"
    assert th.plant(REFERENCE_K).cell is th.cell  # the 25 °C model is the default surrogate's


# -- one real identification away from 25 °C ------------------------------------------------
@pytest.fixture(scope="module")
def real(scheduled, scheduled_10c):
    """The default family with its 25 °C and 10 °C models (the session's, from the
    cache)."""
    th = thermal_surrogate()
    th.local(REFERENCE_K)
    th.local(COLD)
    return th


@pytest.mark.slow
def test_identify_works_at_10_degrees_and_fits_that_plant_better(real, scheduled):
    from agecharge_edu.surrogate.identification import identify
    from agecharge_edu.surrogate.validation import validate

    cold = real.local(COLD)
    assert cold.temperature_K == COLD and "10 °C" in cold.description
    assert identify(DFN(cell_at_temperature(COLD))).fingerprint == cold.fingerprint  # cached
    assert identify(DFN()).fingerprint == scheduled.fingerprint  # the 25 °C model, unchanged
    plant = real.plant(COLD)
    own = validate(cold, plant)
    other = validate(scheduled, plant, dfn=own.dfn)
    assert own.table.loc["voltage", "rmse"] < other.table.loc["voltage", "rmse"]
    assert np.all(own.dfn.temperature_K == COLD) and np.all(own.surrogate.temperature_K == COLD)


@pytest.mark.slow
def test_the_real_blend_between_10_and_25_degrees(real, scheduled):
    from agecharge_edu.surrogate.validation import cached_error_range

    assert real.at(REFERENCE_K).fingerprint == scheduled.fingerprint  # the default surrogate
    assert real.at(COLD) is real.local(COLD)
    blend = real.at(290.0)
    assert blend.alpha2 == pytest.approx(_alpha2(290.0), rel=1e-12)
    np.testing.assert_array_equal(blend.A, scheduled.A)
    assert np.all(blend.simulate(np.full(3, 1.0), soc0=0.3).temperature_K == 290.0)
    assert real.error_range(COLD) == cached_error_range(real.local(COLD), real.plant(COLD))
    assert real.error_range(REFERENCE_K) == cached_error_range(scheduled)
    w = real.weights(290.0)[REFERENCE_K]
    lo, hi = real.error_range(COLD), real.error_range(REFERENCE_K)
    for name, (over, under) in real.error_range(290.0).items():
        assert over == pytest.approx((1 - w) * lo[name][0] + w * hi[name][0], rel=1e-12)
        assert under == pytest.approx((1 - w) * lo[name][1] + w * hi[name][1], rel=1e-12)
