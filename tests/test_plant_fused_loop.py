"""The compiled plant's step in one call, and ``simulate`` as one loop of them.

``CompiledResidual.compiled_steps`` (the default) against the stepwise compiled path
(``compiled_steps = False``: the chord iteration compiled, driven from Python), which it
must equal bit for bit: every output, the final state and its warm start (factors,
rates, curvature), and the same PlantError at the same time. Profiles: constant-current
charges, a dynamic profile with rests and sign changes, voltage holds, other step
lengths, steps that are halved, failing steps, PyBaMM's mesh and other cells.
"""

import dataclasses

import numpy as np
import pytest
from scipy.linalg import lu_factor

import agecharge_edu.plant.stepping as stepping
from agecharge_edu.plant.ageing import aged_cell, cell_at_temperature
from agecharge_edu.plant.bench import VoltageCutoff
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.kernel import _kernels
from agecharge_edu.plant.mesh import PYBAMM_MESH, Mesh
from agecharge_edu.plant.trajectory import PlantError, PlantOutputs

TRAJECTORY = ("time", "current", "voltage", "soc", "eta2", "sn_surf", "sp_surf", "ce0", "ceL")
TRAJECTORY += ("j2", "q_loss", "temperature_K")


def _pair(cell=None, mesh=None):
    """The compiled steps (default) and the stepwise compiled path, on the same cell."""
    fast, stepwise = DFN(cell, mesh, kernel="numba"), DFN(cell, mesh, kernel="numba")
    stepwise.fused.compiled_steps = False
    assert fast.fused.compiled_steps
    return fast, stepwise


def _bits(value):
    return np.asarray(value).tobytes(), np.asarray(value).dtype, type(value)


def _assert_same_state(a, b):
    for name in ("time_s", "current_A", "q_loss_Ah", "soc", "c_s_n", "c_s_p", "z"):
        assert _bits(getattr(a, name)) == _bits(getattr(b, name)), name
    wa, wb = a.warm_start, b.warm_start
    assert (wa is None) == (wb is None)
    if wa is None:
        return
    assert wa.hold == wb.hold and wa.dt == wb.dt and wa.factors[0] == wb.factors[0]
    for part in ("rates", "curvature"):
        pa, pb = getattr(wa, part), getattr(wb, part)
        assert (pa is None) == (pb is None), part
        if pa is not None:
            assert [_bits(v) for v in pa] == [_bits(v) for v in pb], part
    la, lb = wa.factors[1], wb.factors[1]
    assert (la is None) == (lb is None)
    if la is not None:
        assert [_bits(v) for v in la] == [_bits(v) for v in lb], "factors"


def _assert_same_outputs(a, b):
    assert len(a) == len(b)
    for oa, ob in zip(a, b, strict=True):
        assert [_bits(v) for v in dataclasses.astuple(oa)] == [
            _bits(v) for v in dataclasses.astuple(ob)
        ]


def _drive(plant, soc0, moves):
    """``(outputs, final state, error)`` of ``step``/``step_voltage`` through ``moves``."""
    state, outs = plant.initial_state(soc0), []
    try:
        for kind, value, dt in moves:
            step = plant.step if kind == "I" else plant.step_voltage
            state, out = step(state, value, dt)
            outs.append(out)
    except PlantError as err:
        return outs, state, (str(err), err.time_s, err.quantity)
    return outs, state, None


def _dynamic(steps=1500, seed=3):
    """Holds of 1-60 s at currents with rests and sign changes (some held for 1 s)."""
    rng = np.random.default_rng(seed)
    levels = [0.0, -3.0, 2.5, 5.0, 8.0, -6.0, 11.0]
    out = []
    while len(out) < steps:
        out += [float(rng.choice(levels)) + 0.3 * rng.normal()] * int(rng.integers(1, 60))
    return np.array(out[:steps])


MOVES = {
    "cc": (0.2, [("I", 8.0, 1.0)] * 900),
    "dynamic": (0.3, [("I", float(c), 1.0) for c in _dynamic()]),
    "every-second": (0.2, [("I", 3.5 + 1.5 * np.sin(k / 50), 1.0) for k in range(600)]),
    "cccv": (0.2, [("I", 7.0, 1.0)] * 700 + [("V", 4.1, 1.0)] * 300 + [("I", 0.0, 1.0)] * 30),
    "voltage-moves": (0.4, [("V", 3.9 + 0.05 * np.sin(k / 7), 1.0) for k in range(200)]),
    "step-lengths": (0.5, [("I", 5.0, (1.0, 0.5, 2.0, 1.0)[k % 4]) for k in range(200)]),
    "halved-voltage": (0.6, [("V", 2.8, 1.0)] * 40 + [("I", -5.0, 1.0)] * 20),
    "halved-then-fails": (0.2, [("I", 30.0, 1.0)] * 40),
    "fails-at-once": (0.2, [("I", -80.0, 1.0)] * 5),
    "voltage-fails": (0.2, [("V", 6.0, 1.0)] * 30),
    "12C": (0.3, [("I", 60.0, 1.0)] * 600),
}


@pytest.mark.parametrize("name", list(MOVES))
def test_a_compiled_step_is_the_stepwise_step_bit_for_bit(name):
    soc0, moves = MOVES[name]
    (oa, sa, ea), (ob, sb, eb) = (_drive(plant, soc0, moves) for plant in _pair())
    assert ea == eb  # the same PlantError (message, time, quantity), or none
    _assert_same_outputs(oa, ob)
    _assert_same_state(sa, sb)


def test_the_profiles_take_the_rare_paths(monkeypatch):
    """The profiles above halve steps (and then go on), and fail; the compiled steps take
    the same halvings."""
    depths = {}
    advance = stepping.advance

    def counting(model, state, dt, current=None, voltage=None, depth=0):
        key = (model.fused.compiled_steps, depth > 0)
        depths[key] = depths.get(key, 0) + 1
        return advance(model, state, dt, current, voltage, depth)

    monkeypatch.setattr(stepping, "advance", counting)
    for name in ("halved-voltage", "halved-then-fails"):
        soc0, moves = MOVES[name]
        for plant in _pair():
            _drive(plant, soc0, moves)
    assert depths[True, True] == depths[False, True] > 0
    outs, _, error = _drive(DFN(), *MOVES["halved-voltage"])
    assert error is None and len(outs) == 60


@pytest.mark.parametrize(
    "cell, mesh",
    [
        (None, PYBAMM_MESH),
        (cell_at_temperature(283.15), None),
        (aged_cell(lithium_loss_Ah=0.25), None),
    ],
    ids=["pybamm-mesh", "10C", "aged"],
)
def test_other_cells_and_meshes_step_bit_for_bit(cell, mesh):
    moves = [("I", float(c), 1.0) for c in _dynamic(400)] + [("V", 4.0, 1.0)] * 40
    (oa, sa, ea), (ob, sb, eb) = (_drive(plant, 0.3, moves) for plant in _pair(cell, mesh))
    assert ea == eb
    _assert_same_outputs(oa, ob)
    _assert_same_state(sa, sb)


def _same_trajectory(a, b):
    for name in TRAJECTORY:
        assert _bits(getattr(a, name)) == _bits(getattr(b, name)), name
    _assert_same_state(a.final_state, b.final_state)


@pytest.mark.parametrize(
    "current, dt, soc0",
    [
        (np.full(1200, 8.0), 1.0, 0.2),
        (_dynamic(2000), 1.0, 0.3),
        (_dynamic(500), 0.5, 0.3),
        (_dynamic(300), 2.0, 0.3),
        (np.full(3600, 5.0), 1.0, 0.2),  # past SOC 1: guesses outside, their fallbacks
    ],
    ids=["cc", "dynamic", "dt-0.5", "dt-2", "saturation"],
)
def test_simulate_in_one_loop_is_the_stepwise_simulate_bit_for_bit(current, dt, soc0):
    fast, stepwise = _pair()
    _same_trajectory(fast.simulate(current, dt, soc0), stepwise.simulate(current, dt, soc0))
    # from a state that carries a warm start, and a trajectory is its outputs row by row
    start = fast.simulate(np.full(30, 4.0), soc0=soc0).final_state
    a = fast.simulate(current[:200], dt, state=start)
    b = stepwise.simulate(current[:200], dt, state=start)
    _same_trajectory(a, b)
    outs, state = [], start
    for value in current[:200]:
        state, out = fast.step(state, float(value), dt)
        outs.append(out)
    rows = np.array([dataclasses.astuple(o) for o in outs])
    names = [f.name for f in dataclasses.fields(PlantOutputs)]
    for col, name in enumerate(names):
        key = {"time_s": "time", "current_A": "current", "q_loss_Ah": "q_loss"}.get(name, name)
        assert _bits(getattr(a, key)[1:]) == _bits(rows[:, col]), name


@pytest.mark.parametrize(
    "current, soc0",
    [(np.full(40, 30.0), 0.2), (np.full(3600, 5.0), 0.9), (np.full(600, 60.0), 0.3)],
    ids=["halved-then-fails", "overcharge", "12C"],
)
def test_simulate_fails_where_the_stepwise_simulate_fails(current, soc0):
    errors = []
    for plant in _pair():
        with pytest.raises(PlantError) as info:
            plant.simulate(current, soc0=soc0)
        errors.append((str(info.value), info.value.time_s, info.value.quantity))
    assert errors[0] == errors[1]


def test_a_state_of_one_path_continues_on_the_other():
    fast, stepwise = _pair()
    moves = [("I", float(c), 1.0) for c in _dynamic(300)]
    _, mid_fast, _ = _drive(fast, 0.3, moves)
    _, mid_step, _ = _drive(stepwise, 0.3, moves)
    _assert_same_state(mid_fast, mid_step)
    for first, second in ((fast, stepwise), (stepwise, fast)):
        a = first.simulate(np.full(100, 6.0), state=mid_fast)
        b = second.simulate(np.full(100, 6.0), state=mid_step)
        _same_trajectory(a, b)


def test_wrappers_that_override_step_simulate_through_it():
    plant = DFN()

    class Doubled(DFN):
        def step(self, state, current, dt=1.0):
            return super().step(state, 2.0 * current, dt)

    doubled = Doubled().simulate(np.full(60, 3.0))
    assert np.array_equal(doubled.current[1:], np.full(60, 6.0))
    _same_trajectory(doubled, plant.simulate(np.full(60, 6.0)))
    cutoff = VoltageCutoff(plant, 3.8).simulate(np.full(900, 8.0))
    opened = np.flatnonzero(cutoff.voltage >= 3.8)[0]
    assert opened < 900 and np.all(cutoff.current[opened + 1 :] == 0.0)


def test_the_compiled_factors_and_sum_are_scipys_and_numpys():
    loops = _kernels()
    plant = DFN()
    state = plant.simulate(_dynamic(200), soc0=0.3).final_state
    ctx = plant.step_context(state, 1.0)
    fused = plant.fused
    for z in (state.z, np.append(state.z, -2.0 / plant.cell.electrode_area_m2)):
        template = np.asfortranarray(fused._template(z.size))
        args = (ctx.capacity, ctx.surface_old, ctx.surface_gain, fused._params, fused._n)
        lu, piv, regular = loops.refactor(z, *args, fused._nn, template)
        expected = lu_factor(plant.newton_jacobian(z, ctx), check_finite=False)
        assert regular and _bits(lu) == _bits(expected[0]) and _bits(piv) == _bits(expected[1])
        assert np.array_equal(template, fused._template(z.size))  # the template is copied
    rng = np.random.default_rng(0)
    for size in range(1, 129):
        values = rng.standard_normal(size) * np.exp(3 * rng.standard_normal(size))
        assert _bits(loops.numpy_sum(values)) == _bits(float(np.sum(values)))
    assert DFN(mesh=Mesh(60, 20, 60)).fused.compiled_steps is False  # past numpy's block
