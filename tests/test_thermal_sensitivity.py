"""The exact sensitivities of the thermal plant against finite differences.

Each analytic piece (``plant.thermal_tangent``: the particle step's ``d/dT``, the
residual's ``dR/dT`` and ``d i_2/dT``, the gradient of every heat source) is checked
against central differences of the function it differentiates; then one step's tangent
(``plant.sensitivity.step_tangent``: the temperature a state) against differences of
``DFN.step``; then a charge's gradients (``charging.offline_dfn.sensitivities``) against
differences of the thermal plant's own ``simulate``; and the offline DFN optimum runs on
a thermal plant.
"""

from dataclasses import replace

import numpy as np
import pytest

from agecharge_edu.charging.offline_dfn import offline_dfn, sensitivities
from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.mesh import Mesh
from agecharge_edu.plant.sensitivity import output_names, state_size, step_tangent
from agecharge_edu.plant.thermal import LumpedThermal
from agecharge_edu.plant.thermal_tangent import (
    HeatGradient,
    heat_gradient,
    particle_step_slopes,
    temperature_slopes,
)
from agecharge_edu.plant.trajectory import OUTPUT_NAMES

MESH = Mesh(6, 4, 6, 6, 6)
#: Entropic coefficients, so that the reversible heat is not zero (Chen2020 gives none).
ENTROPIC = (-2e-4, 1e-4)
TERMS = ("ohmic_solid", "ohmic_electrolyte", "reaction", "reversible", "mixing")


def thermal_plant(heat_of_mixing=True, **kwargs):
    th = LumpedThermal(
        ambient_K=303.15,
        h_W_m2K=5.0,
        initial_K=300.0,
        entropic_V_K=ENTROPIC,
        heat_of_mixing=heat_of_mixing,
    )
    return DFN(mesh=MESH, thermal=th, kernel="numpy", newton_tol=1e-12, **kwargs)


@pytest.fixture(scope="module", params=[True, False], ids=["mixing", "no-mixing"])
def charged(request):
    """A thermal plant 2 min into a 2C charge, and a step of 12 A from there."""
    plant = thermal_plant(request.param)
    start = replace(plant.simulate(np.full(120, 10.0), soc0=0.3).final_state, warm_start=None)
    new, _ = plant.step(start, 12.0, 1.0)
    plant.set_temperature(start.temperature_K)
    return plant, start, new, plant.step_context(start, 1.0)


def central(f, x, h):
    return (np.asarray(f(x + h)) - np.asarray(f(x - h))) / (2.0 * h)


def at_temperature(plant, T, f):
    """``f()`` with the plant's parameters held at ``T``, then back where they were."""
    T0 = plant.cell.temperature_K
    plant.set_temperature(T)
    try:
        return f()
    finally:
        plant.set_temperature(T0)


def test_the_particle_step_slopes_are_its_temperature_derivative(charged):
    plant, start, _, _ = charged
    T, h = start.temperature_K, 1e-3
    slopes = particle_step_slopes(plant, 1.0)
    for e in range(2):
        for k, name in enumerate(("G_T", "g", "p", "q")):

            def part(T, e=e, k=k):
                return np.asarray(at_temperature(plant, T, lambda: plant.particle_step(1.0))[e][k])

            fd = central(part, T, h)
            err = np.max(np.abs(np.asarray(slopes[e][k]) - fd)) / np.max(np.abs(fd))
            assert err < 1e-7, (e, name, err)


def test_the_residual_and_side_reaction_slopes_are_their_temperature_derivatives(charged):
    plant, start, new, ctx = charged
    i_cell = -12.0 / plant.cell.electrode_area_m2
    d_res, d_i2 = temperature_slopes(plant, new.z, ctx)

    def residual(T):
        return at_temperature(plant, T, lambda: plant.residual(new.z, ctx, i_cell))

    def i2(T):
        return at_temperature(plant, T, lambda: plant.reactions(plant.unknowns(new.z), ctx).i2)

    fd = central(residual, start.temperature_K, 1e-3)
    blocks = ("ce", "pe", "psn", "psp", "i_n", "i_p")
    for name, a, b in zip(blocks, plant.unknowns(d_res), plant.unknowns(fd), strict=True):
        assert np.max(np.abs(a - b)) <= 1e-9 * (np.max(np.abs(b)) + 1.0), name
    assert np.max(np.abs(plant.unknowns(fd).i_n)) > 1e-3  # T moves the kinetics
    np.testing.assert_allclose(d_i2, central(i2, start.temperature_K, 1e-3), rtol=1e-7)


@pytest.mark.parametrize("term", TERMS)
def test_each_heat_source_gradient_matches_finite_differences(charged, term):
    """Every argument of DFN.heat_sources: z, the context's surface share and gain, the
    shells after the step, the cell current and the temperature the parameters are held at."""
    plant, start, new, ctx = charged
    ic = -12.0 / plant.cell.electrode_area_m2
    c_n, c_p = new.c_s_n, new.c_s_p
    g = heat_gradient(plant, new.z, ctx, c_n, c_p, ic, ENTROPIC, terms=[term])
    assert isinstance(g, HeatGradient)

    def Q(z=new.z, ctx=ctx, c_n=c_n, c_p=c_p, ic=ic):
        return getattr(plant.heat_sources(z, ctx, c_n, c_p, ic, ENTROPIC), term)

    def fd_vector(base, make, rel=1e-6, floor=1e-3):
        out = np.zeros(base.shape)
        for idx in np.ndindex(base.shape):
            h = rel * max(abs(base[idx]), floor)
            e = np.zeros(base.shape)
            e[idx] = h
            out[idx] = (Q(**make(base + e)) - Q(**make(base - e))) / (2 * h)
        return out

    def close(analytic, fd):
        analytic, fd = np.atleast_1d(analytic), np.atleast_1d(fd)
        scale = np.max(np.abs(fd))
        assert np.max(np.abs(analytic - fd)) <= 1e-5 * scale + 1e-12, (term, analytic, fd)

    close(g.z, fd_vector(new.z, lambda z: dict(z=z)))
    close(g.c_s_n, fd_vector(c_n, lambda c: dict(c_n=c), rel=1e-4))
    close(g.c_s_p, fd_vector(c_p, lambda c: dict(c_p=c), rel=1e-4))
    close(g.surface_n, fd_vector(ctx.sn_old, lambda s: dict(ctx=replace(ctx, sn_old=s)), 1e-7))
    close(g.surface_p, fd_vector(ctx.sp_old, lambda s: dict(ctx=replace(ctx, sp_old=s)), 1e-7))
    close(
        g.gain_n, fd_vector(np.array(ctx.qn), lambda q: dict(ctx=replace(ctx, qn=float(q))), 1e-5)
    )
    close(
        g.gain_p, fd_vector(np.array(ctx.qp), lambda q: dict(ctx=replace(ctx, qp=float(q))), 1e-5)
    )
    close(g.i_cell, fd_vector(np.array(ic), lambda i: dict(ic=float(i)), 1e-5))
    close(g.temperature, central(lambda T: at_temperature(plant, T, Q), start.temperature_K, 1e-3))
    assert np.max(np.abs(g.z)) > 0  # every source depends on the solution


def test_the_heat_gradient_refuses_an_unknown_term(charged):
    plant, _, new, ctx = charged
    with pytest.raises(ValueError, match="terms must be names among"):
        heat_gradient(plant, new.z, ctx, new.c_s_n, new.c_s_p, 0.0, terms=["joule"])


def _state_vector(plant, state):
    n_e = plant.n_states - state.c_s_n.size - state.c_s_p.size
    return np.concatenate(
        [state.c_s_n.ravel(), state.c_s_p.ravel(), state.z[:n_e], [state.temperature_K]]
    )


def test_one_steps_tangent_matches_finite_differences_in_temperature_shells_and_current(charged):
    """The thermal columns of step_tangent: perturb T_k, a negative shell, a positive shell
    and the current; the states (T last), the seven outputs and the loss increment."""
    plant, start, new, ctx = charged
    n, current0 = state_size(plant), 12.0
    assert n == plant.n_states + 1 and output_names(plant)[-1] == "temperature_K"
    shell_n, shell_p = 3 * MESH.particle_negative + 5, start.c_s_n.size + 2 * MESH.particle_positive
    dx = np.zeros((n, 4))
    dx[[n - 1, shell_n, shell_p], [0, 1, 2]] = 1.0
    d_current = np.array([0.0, 0.0, 0.0, 1.0])
    DX, DY, DQ = step_tangent(plant, new.z, ctx, dx, d_current, start)
    assert DX.shape == (n, 4) and DY.shape == (7, 4)

    def perturbed(j, s):
        if j == 0:
            return replace(start, temperature_K=start.temperature_K + s), current0
        if j == 3:
            return start, current0 + s
        c_n, c_p = start.c_s_n.copy(), start.c_s_p.copy()
        if j == 1:
            c_n.reshape(-1)[shell_n] += s
        else:
            c_p.reshape(-1)[shell_p - c_n.size] += s
        return replace(start, c_s_n=c_n, c_s_p=c_p), current0

    def run(j, s):
        state, current = perturbed(j, s)
        after, out = plant.step(state, current, 1.0)
        y = np.append(out.vector, out.temperature_K)
        return _state_vector(plant, after), y, after.q_loss_Ah - state.q_loss_Ah

    y0 = run(3, 0.0)[1]
    for j, h in enumerate((1e-3, 1.0, 1.0, 1e-4)):
        up, down = run(j, h), run(j, -h)
        fx, fy, fq = ((a - b) / (2 * h) for a, b in zip(up, down, strict=True))
        assert np.max(np.abs(DX[:, j] - fx)) <= 1e-7 * np.max(np.abs(fx)), j
        assert DX[-1, j] == pytest.approx(fx[-1], rel=1e-5, abs=1e-12)  # the temperature
        tol = 1e-5 * np.abs(fy) + 1e-12 * np.abs(y0) / h  # rounding of the outputs over h
        np.testing.assert_array_less(np.abs(DY[:, j] - fy), tol)
        assert DQ[j] == pytest.approx(fq, rel=1e-5)
    assert DX[-1, 0] == pytest.approx(1.0, abs=0.01)  # T_{k+1} mostly follows T_k ...
    assert abs(DX[-1, 0] - plant.thermal.advance_gain(1.0)[0]) > 1e-6  # ... and its heat


def test_a_thermal_step_tangent_needs_the_start_state(charged):
    plant, _, new, ctx = charged
    with pytest.raises(ValueError, match="start"):
        step_tangent(plant, new.z, ctx, np.zeros((state_size(plant), 1)), np.zeros(1))


def test_the_isothermal_tangent_keeps_its_states_and_outputs():
    plant = DFN(mesh=MESH, kernel="numpy")
    assert state_size(plant) == plant.n_states and output_names(plant) == OUTPUT_NAMES
    start = plant.initial_state(0.4)
    new, _ = plant.step(start, 5.0, 1.0)
    ctx = plant.step_context(start, 1.0)
    dx, dI = np.eye(plant.n_states, 3), np.ones(3)
    a = step_tangent(plant, new.z, ctx, dx, dI)
    b = step_tangent(plant, new.z, ctx, dx, dI, start)  # start is ignored
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x, y)
    assert a[1].shape == (6, 3)


CURRENTS = np.array([15.0, 8.0, 12.0, 5.0, 10.0])  # A, held 10 s each: 50 steps of 1 s


@pytest.fixture(scope="module")
def charge():
    plant = thermal_plant()
    return plant, sensitivities(plant, CURRENTS, np.full(5, 10.0), soc0=0.3, substeps=10)


def test_a_thermal_charges_gradients_match_central_differences_of_simulate(charge):
    """d Q_l, d T(t_f), d V(t), d sn_surf(t), d SOC(t_f) / d I_j against the plant's simulate."""
    plant, r = charge
    assert r.outputs.shape == (50, 7) and r.d_outputs.shape == (50, 7, 5)
    traj = plant.simulate(np.repeat(CURRENTS, 10), dt=1.0, soc0=0.3)
    np.testing.assert_allclose(r.outputs[:, 6], traj.temperature_K[1:], rtol=1e-13)
    h = 1e-4
    for j in range(CURRENTS.size):
        e = np.zeros(CURRENTS.size)
        e[j] = h
        up = plant.simulate(np.repeat(CURRENTS + e, 10), dt=1.0, soc0=0.3)
        down = plant.simulate(np.repeat(CURRENTS - e, 10), dt=1.0, soc0=0.3)
        assert r.d_q_loss[j] == pytest.approx((up.q_loss[-1] - down.q_loss[-1]) / (2 * h), rel=1e-6)
        fd_T = (up.temperature_K[-1] - down.temperature_K[-1]) / (2 * h)
        assert r.d_outputs[-1, 6, j] == pytest.approx(fd_T, rel=1e-6)
        assert r.d_final_soc[j] == pytest.approx((up.soc[-1] - down.soc[-1]) / (2 * h), rel=1e-6)
        for o in ("voltage", "sn_surf"):
            k = OUTPUT_NAMES.index(o)
            fd = (getattr(up, o)[1:] - getattr(down, o)[1:]) / (2 * h)
            err = np.max(np.abs(r.d_outputs[:, k, j] - fd))
            assert err <= 1e-6 * np.max(np.abs(fd)), (o, j, err)
    assert np.all(r.d_outputs[-1, 6] > 0)  # more current, more heat, a warmer cell


def test_the_thermal_plant_linearised_at_rest_matches_one_step():
    plant = thermal_plant()
    lin = plant.linearize(0.5)
    n = state_size(plant)
    assert lin.A.shape == (n, n) and lin.C.shape == (7, n)
    assert list(lin.output_labels) == [*OUTPUT_NAMES, "temperature_K"]
    start = plant.initial_state(0.5)

    def step(current, dT=0.0):
        state = replace(start, temperature_K=start.temperature_K + dT)
        new, out = plant.step(state, current, 1.0)
        return _state_vector(plant, new), np.append(out.vector, out.temperature_K)

    h = 1e-3
    fx = (step(h)[0] - step(-h)[0]) / (2 * h)
    fy = (step(h)[1] - step(-h)[1]) / (2 * h)
    assert np.max(np.abs(lin.B[:, 0] - fx)) <= 1e-6 * np.max(np.abs(fx))
    np.testing.assert_allclose(lin.D[:, 0], fy, rtol=1e-6)
    fT = (step(0.0, h)[0] - step(0.0, -h)[0]) / (2 * h)
    assert np.max(np.abs(lin.A[:, -1] - fT)) <= 1e-6 * np.max(np.abs(fT))
    assert lin.A[-1, -1] == pytest.approx(plant.thermal.advance_gain(1.0)[0], rel=1e-6)


def test_the_offline_dfn_optimum_runs_on_a_thermal_plant():
    """A 12-min charge 0.5 -> 0.7 with the voltage and sn_surf bounds: a feasible plan,
    cheaper than the constant current on the same thermal plant, and a warmer cell."""
    plant = DFN(mesh=MESH, thermal=LumpedThermal(h_W_m2K=5.0), kernel="numpy")
    bounds = {"voltage": (None, 4.2), "sn_surf": (None, 0.76)}
    problem = ChargingProblem.from_minutes(
        12, soc0=0.5, soc_final=0.7, n_intervals=8, output_bounds=bounds
    )
    opt = offline_dfn(plant, problem)
    info, traj = opt.info, opt.trajectory
    assert info["converged"] and info["violation_opt"] < 1e-6
    assert opt.final_soc == pytest.approx(0.7, abs=2e-3)
    assert traj.voltage.max() < 4.2 + 5e-3 and traj.sn_surf.max() < 0.76 + 2e-3
    assert traj.temperature_K[-1] > plant.thermal.ambient_K + 5.0
    cc = np.full(8, 0.2 * plant.capacity_Ah * 3600.0 / problem.t_final_s)
    flat = sensitivities(plant, cc, problem.interval_steps() * 1.0, 0.5, 2)
    assert info["q_loss_opt_Ah"] < flat.q_loss_Ah
    assert np.all(np.diff(info["merit_history"]) < 0)
