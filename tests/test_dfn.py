"""The plant: interface, physics checks and bad input."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agecharge_edu.plant.cells import SideReaction, chen2020
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.mesh import PYBAMM_MESH, Mesh
from agecharge_edu.plant.trajectory import OUTPUT_NAMES, PlantError
from agecharge_edu.studies.discretisation import dynamic_profile


def test_trajectory_fields(plant):
    traj = plant.simulate(np.full(120, 5.0), soc0=0.3)
    for name in ("time", "current", "voltage", "soc", *OUTPUT_NAMES, "j2", "q_loss"):
        arr = getattr(traj, name)
        assert arr.shape == (121,), name
        assert np.all(np.isfinite(arr)), name
    assert traj.outputs.shape == (121, 6)
    np.testing.assert_array_equal(traj.outputs[:, 0], traj.voltage)
    np.testing.assert_array_equal(traj.time, np.arange(121.0))
    assert traj.current[0] == 0.0 and np.all(traj.current[1:] == 5.0)
    assert traj.soc[0] == pytest.approx(0.3)
    # charging: voltage, SOC and lithiation rise; the side reaction consumes lithium
    assert traj.voltage[-1] > traj.voltage[0]
    assert np.all(np.diff(traj.q_loss) > 0)
    assert np.all(traj.j2[1:] < 0) and np.all(traj.eta2[1:] < 0)


def test_soc_follows_coulomb_counting(plant):
    """SOC rises by I dt / C, less the lithium the side reaction takes."""
    traj = plant.simulate(np.full(1800, 5.0), soc0=0.2)
    charge = 5.0 * 1800 / 3600
    expected = 0.2 + (charge - traj.q_loss[-1]) / plant.capacity_Ah
    assert traj.soc[-1] == pytest.approx(expected, abs=1e-9)


def test_rest_is_equilibrium_without_side_reaction():
    """(c) At zero current and no side reaction nothing moves: V = OCV(SOC)."""
    cell = chen2020(SideReaction(i02_A_m2=0.0))
    plant = DFN(cell)
    for soc in (0.05, 0.2, 0.5, 0.9):
        traj = plant.simulate(np.zeros(300), soc0=soc)
        assert np.max(np.abs(traj.voltage - cell.ocv(soc))) < 1e-9
        assert np.max(np.abs(traj.soc - soc)) < 1e-12
        assert np.max(np.abs(traj.ce0 - 1.0)) < 1e-12
        assert traj.q_loss[-1] == 0.0


def test_rest_with_side_reaction_only_self_discharges(plant):
    """(c) With the side reaction, rest stays at OCV up to its tiny self-discharge."""
    traj = plant.simulate(np.zeros(600), soc0=0.5)
    ocv = plant.cell.ocv(traj.soc)
    assert np.max(np.abs(traj.voltage - ocv)) < 2e-6
    # known answer: at rest phi_s - phi_e = U_n, so eq. (5) gives a uniform j2
    cell = plant.cell
    x, _ = cell.window.stoichiometries(0.5)
    beta = 2 * cell.side_reaction.alpha_c2 * 96485.33212 / (8.314462618 * cell.temperature_K)
    i2 = cell.side_reaction.i02_A_m2 * np.exp(
        -beta * (cell.negative.ocp(x) - cell.side_reaction.U2_V)
    )
    rate = (
        i2 * cell.negative.surface_area_m2_m3 * cell.negative.thickness_m * cell.electrode_area_m2
    )
    assert traj.q_loss[-1] == pytest.approx(rate * 600 / 3600, rel=1e-3)


def _conservation_defect(plant, current, soc0=0.2):
    state = plant.initial_state(soc0)
    li0 = plant.lithium_mol(state)
    traj = plant.simulate(current, soc0=soc0)
    li1 = plant.lithium_mol(traj.final_state)
    lost = traj.q_loss[-1] * 3600 / 96485.33212
    return li0, li1, lost


def test_lithium_conservation(plant):
    """(b) Solid + electrolyte lithium changes only by the side-reaction loss."""
    li0, li1, lost = _conservation_defect(plant, dynamic_profile())
    assert lost > 0
    assert abs(li0 - li1 - lost) < 1e-10 * li0


@settings(max_examples=8, deadline=None)
@given(
    st.lists(st.floats(min_value=-10.0, max_value=10.0), min_size=1, max_size=4),
    st.floats(min_value=0.3, max_value=0.7),
)
def test_lithium_conservation_property(levels, soc0):
    plant = DFN()
    current = np.repeat(np.asarray(levels), 60)
    li0, li1, lost = _conservation_defect(plant, current, soc0)
    assert abs(li0 - li1 - lost) < 1e-10 * li0


def test_voltage_controlled_step_holds_voltage(plant):
    state = plant.initial_state(0.5)
    for _ in range(60):
        state, out = plant.step(state, 10.0)
    v_hold = out.voltage - 0.02
    for _ in range(30):
        state, out = plant.step_voltage(state, v_hold)
        assert out.voltage == pytest.approx(v_hold, abs=1e-9)
    assert 0 < out.current_A < 10.0
    # the same step driven by that current reproduces the voltage (one system)
    prev = plant.initial_state(0.5)
    for _ in range(60):
        prev, _ = plant.step(prev, 10.0)
    for _ in range(29):
        prev, _ = plant.step_voltage(prev, v_hold)
    _, check = plant.step(prev, out.current_A)
    assert check.voltage == pytest.approx(v_hold, abs=1e-7)


def test_any_dt_converges_to_small_steps(plant):
    """Implicit Euler is first order: halving dt halves the error."""
    errs = []
    ref = plant.simulate(np.full(2400, 5.0), dt=0.25).voltage[-1]
    for dt in (4.0, 2.0, 1.0):
        n = int(600 / dt)
        errs.append(abs(plant.simulate(np.full(n, 5.0), dt=dt).voltage[-1] - ref))
    assert errs[0] > errs[1] > errs[2]
    assert errs[0] / errs[1] == pytest.approx(2.0, rel=0.35)


def test_results_are_reproducible_bit_for_bit(plant):
    a = plant.simulate(dynamic_profile()[:900])
    b = DFN().simulate(dynamic_profile()[:900])
    np.testing.assert_array_equal(a.outputs, b.outputs)
    np.testing.assert_array_equal(a.q_loss, b.q_loss)


def test_jacobian_matches_finite_differences(plant):
    state = plant.initial_state(0.4)
    for _ in range(30):
        state, _ = plant.step(state, 7.0)
    ctx = plant.step_context(state, 1.0)
    z = state.z
    i_cell = -7.0 / plant.cell.electrode_area_m2
    J = plant.jacobian(z, ctx)
    fd = np.empty_like(J)
    for k in range(z.size):
        h = 1e-6 * max(1.0, abs(z[k]))
        zp, zm = z.copy(), z.copy()
        zp[k] += h
        zm[k] -= h
        fd[:, k] = (plant.residual(zp, ctx, i_cell) - plant.residual(zm, ctx, i_cell)) / (2 * h)
    scale = np.abs(fd).max(axis=1, keepdims=True)
    assert np.max(np.abs(J - fd) / scale) < 1e-6


def test_results_depend_on_the_warm_start_only_to_the_newton_tolerance(plant):
    """A state's warm start (factors, predictor) speeds the next step up, nothing more."""
    state = plant.initial_state(0.4)
    for _ in range(20):
        state, _ = plant.step(state, 7.0)
    assert state.warm_start is not None
    cold = dataclasses.replace(state, warm_start=None)
    (a, out_a), (b, out_b) = plant.step(state, 7.0), plant.step(cold, 7.0)
    assert abs(out_a.voltage - out_b.voltage) < 1e-8
    np.testing.assert_allclose(a.z, b.z, rtol=1e-8, atol=1e-12)
    # and the same state sequence is reproduced bit for bit
    again, out_again = plant.step(state, 7.0)
    np.testing.assert_array_equal(again.z, a.z)
    assert out_again == out_a


# --- the side reaction's output j2 (eqs. 5 and 7) -----------------------------

#: The Chen2020 cell's side reaction, written out (cells.chen2020 and the paper's eq. 5).
F_, R_, T_ = 96485.33212, 8.314462618, 298.15
I02, ALPHA_C2, U2, R_F = 1.5e-10, 0.5, 0.4, 1e-3
A_N, L_N, AREA = 383959.0443686007, 8.52e-5, 0.1027  # a_s [1/m], delta_n [m], A [m^2]


def test_side_reaction_parameters_are_the_cells(plant):
    cell = plant.cell
    assert (cell.temperature_K, cell.side_reaction.i02_A_m2) == (T_, I02)
    assert (cell.side_reaction.alpha_c2, cell.side_reaction.U2_V) == (ALPHA_C2, U2)
    assert cell.side_reaction.R_f_Ohm_m2 == R_F
    assert cell.negative.surface_area_m2_m3 == pytest.approx(A_N, rel=1e-12)
    assert (cell.negative.thickness_m, cell.electrode_area_m2) == pytest.approx((L_N, AREA))


def _j2_of(eta2):
    """eq. (5): j_2 = -i_02 / F exp(-2 alpha_c2 F eta_2 / RT) [mol/(m^2 s)]."""
    return -I02 / F_ * np.exp(-2.0 * ALPHA_C2 * F_ / (R_ * T_) * np.asarray(eta2))


def test_j2_is_the_side_reaction_kinetics_at_the_reported_eta2(plant):
    traj = plant.simulate(np.r_[np.full(300, 10.0), np.zeros(60), np.full(60, -5.0)], soc0=0.3)
    np.testing.assert_allclose(traj.j2, _j2_of(traj.eta2), rtol=1e-12)


def test_q_loss_is_the_side_reaction_flux_integrated_over_the_negative_electrode(plant):
    """eq. (7): each step's Q_l increment is -a_s A F int_0^delta_n j_2 dx dt, with j_2
    from eq. (5) at the step's own potentials; at rest j_2 is uniform, so the increment is
    the reported j2 times a_s A F delta_n dt."""
    rest = plant.simulate(np.zeros(30), soc0=0.5)
    np.testing.assert_allclose(
        np.diff(rest.q_loss), -A_N * AREA * F_ * L_N * rest.j2[1:] / 3600.0, rtol=1e-9
    )
    nn = plant.mesh.negative
    state = plant.initial_state(0.2)
    for _ in range(120):
        new, out = plant.step(state, 5.0)
        u = plant.unknowns(new.z)
        eta2 = u.psn - u.pe[:nn] - R_F * u.i_n - U2  # eq. (6) at every negative node
        flux = F_ * _j2_of(eta2)
        expected = -A_N * AREA * np.sum(flux * L_N / nn) / 3600.0
        assert new.q_loss_Ah - state.q_loss_Ah == pytest.approx(expected, rel=1e-10)
        # the side reaction is fastest at delta_n, where j2 is reported
        assert 0.0 < expected < -A_N * AREA * F_ * L_N * out.j2 / 3600.0
        state = new


@pytest.mark.slow
def test_mesh_refinement_reduces_error():
    """(d) Errors against a fine mesh fall as the mesh refines."""
    current = dynamic_profile()[:1800]
    fine = DFN(mesh=Mesh(30, 15, 30, 30, 30)).simulate(current)
    errors = []
    for n in (4, 8, 16):
        traj = DFN(mesh=Mesh(n, max(2, n // 2), n, n, n)).simulate(current)
        errors.append(
            (
                np.sqrt(np.mean((traj.voltage - fine.voltage) ** 2)),
                abs(traj.q_loss[-1] / fine.q_loss[-1] - 1),
                np.sqrt(np.mean((traj.sn_surf - fine.sn_surf) ** 2)),
            )
        )
    errors = np.array(errors)
    assert np.all(np.diff(errors, axis=0) < 0), errors


@pytest.mark.slow
def test_capacity_loss_falls_with_charge_time(plant):
    """(e) The trade-off: CC charges 0.2 -> 0.9 lose less the slower they are."""
    losses = []
    for minutes in (60, 80, 100, 120, 140):
        n = minutes * 60
        current = np.full(n, 0.7 * plant.capacity_Ah * 3600 / n)
        traj = plant.simulate(current)
        assert traj.soc[-1] == pytest.approx(0.9, abs=2e-3)
        losses.append(traj.q_loss[-1])
    assert np.all(np.diff(losses) < 0), losses
    # PyBaMM's DFN (measured once, 26.10): 1.31e-4 at 60 min and 6.5e-5 at 140 min of 5 Ah, for the
    # nominal 0.7 x 5 Ah; ours charges 0.7 x the window capacity, 3 % more charge.
    assert losses[0] / 5.0 == pytest.approx(1.31e-4 * 1.16, rel=0.1)
    assert losses[0] / losses[-1] == pytest.approx(1.31e-4 / 6.5e-5, rel=0.15)


# --- bad input -------------------------------------------------------------


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_current_is_rejected(plant, bad):
    with pytest.raises(ValueError, match="current"):
        plant.simulate(np.array([1.0, bad, 1.0]))
    with pytest.raises(ValueError, match="current"):
        plant.step(plant.initial_state(0.5), bad)


@pytest.mark.parametrize("dt", [0.0, -1.0, np.nan])
def test_bad_dt_is_rejected(plant, dt):
    with pytest.raises(ValueError, match="dt"):
        plant.step(plant.initial_state(0.5), 1.0, dt)
    with pytest.raises(ValueError, match="dt"):
        plant.simulate(np.ones(3), dt=dt)


@pytest.mark.parametrize("soc", [-0.1, 1.1, np.nan])
def test_bad_soc_is_rejected(plant, soc):
    with pytest.raises(ValueError, match="soc"):
        plant.initial_state(soc)
    with pytest.raises(ValueError, match="soc"):
        plant.simulate(np.ones(3), soc0=soc)


@pytest.mark.parametrize("field", ["negative", "separator", "positive", "particle_negative"])
def test_coarse_mesh_is_rejected(field):
    with pytest.raises(ValueError, match=field):
        Mesh(**{field: 1})


def test_overcharge_raises_plant_error_with_time_and_quantity(plant):
    """1C from SOC 0.9: past SOC 1 the negative particles' surface fills, the side
    reaction takes over the current, and the step fails once every particle is full."""
    with pytest.raises(PlantError) as info:
        plant.simulate(np.full(3600, 5.0), soc0=0.9)
    err = info.value
    assert err.quantity == "negative surface stoichiometry"
    assert f"t = {err.time_s:.1f} s" in str(err) and "+5 A" in str(err)
    w = plant.cell.window
    soc_full = (1.0 - w.x0) / (w.x100 - w.x0)  # every negative particle at stoichiometry 1
    assert err.time_s > (1.0 - 0.9) * plant.capacity_Ah * 3600.0 / 5.0  # after SOC 1
    before = plant.simulate(np.full(int(err.time_s), 5.0), soc0=0.9)
    assert before.sn_surf[-1] == pytest.approx(1.0, abs=1e-4)
    assert before.soc[-1] == pytest.approx(soc_full, abs=1e-3)
    assert before.q_loss[-1] > 0.1  # the side reaction took the charge the particles could not


def test_electrolyte_depletion_raises_plant_error(plant):
    """12C: the electrolyte next to the negative collector runs out within seconds."""
    with pytest.raises(PlantError) as info:
        plant.simulate(np.full(600, 60.0), soc0=0.3)
    err = info.value
    assert err.quantity == "electrolyte concentration"
    assert 1.0 < err.time_s < 30.0
    assert "electrolyte concentration reached" in str(err) and "+60 A" in str(err)
    # just before, c_e at x = 0 is nearly gone while it piles up at x = L
    before = plant.simulate(np.full(int(err.time_s), 60.0), soc0=0.3)
    assert before.ce0[-1] < 0.2 and before.ceL[-1] > 2.0


def test_cell_and_mesh_types_are_checked():
    with pytest.raises(ValueError, match="cell"):
        DFN(cell="Chen2020")
    with pytest.raises(ValueError, match="mesh"):
        DFN(mesh=(10, 5, 10))
    with pytest.raises(ValueError, match="v_max_V"):
        dataclasses.replace(chen2020(), v_max_V=1.0)


def test_a_converged_step_needs_about_two_residual_evaluations(monkeypatch):
    """The chord iteration with its quadratic predictor: a 1C charge converges in about
    two corrections per step, and the last (tiny) one needs no residual evaluation.
    (The numpy kernel's Newton calls ``fused.residual``; the compiled one runs the same
    iteration inside numba, checked against it in tests/test_plant_kernel.py.)"""
    plant = DFN(kernel="numpy")
    calls = [0]
    residual = plant.fused.residual  # the stepping's (fused) residual

    def counted(*args, **kwargs):
        calls[0] += 1
        return residual(*args, **kwargs)

    monkeypatch.setattr(plant.fused, "residual", counted)
    plant.simulate(np.full(600, 5.0))
    assert 2.0 <= calls[0] / 600 < 2.6  # 2.8 with the linear predictor


# --- the fused residual (agecharge_edu.plant.fused) against the readable reference -------


def _states(plant, currents=(7.0, -3.0, 12.0)):
    """Physical states along a charge, a discharge and a fast charge."""
    state = plant.initial_state(0.3)
    for current in currents:
        for _ in range(40):
            state, _ = plant.step(state, current)
            yield state, current


#: A cell with other side-reaction and film constants, on an uneven mesh.
_OTHER_CELL = chen2020(SideReaction(alpha_c2=0.6, i02_A_m2=1e-8, U2_V=0.3, R_f_Ohm_m2=0.02))
_OTHER_MESH = Mesh(6, 3, 8, 5, 7)


@pytest.mark.parametrize(
    ("cell", "mesh"),
    [(None, None), (None, PYBAMM_MESH), (_OTHER_CELL, _OTHER_MESH)],
    ids=["default", "pybamm", "other"],
)
def test_fused_residual_equals_the_reference(cell, mesh):
    """FusedResidual.residual is DFNEquations.residual's arithmetic, fused: same numbers
    at perturbed physical states (the Newton iterates), to rounding."""
    plant = DFN(cell, mesh)
    rng = np.random.default_rng(1)
    for k, (state, current) in enumerate(_states(plant)):
        if k % 10:
            continue
        for dt in (1.0, 0.25):
            ctx = plant.step_context(state, dt)
            z = state.z * (1.0 + 1e-3 * rng.standard_normal(state.z.size))
            i_cell = -current / plant.cell.electrode_area_m2
            ref = plant.residual(z, ctx, i_cell)
            fast = plant.fused.residual(z, ctx, i_cell)
            # per row, relative to the size of its terms (the residual cancels them)
            size = np.abs(plant.jacobian(z, ctx)) @ np.abs(z) + abs(i_cell)
            assert np.max(np.abs(fast - ref) / size) < 1e-13
            # voltage control: the first newton_size rows of a longer buffer
            out = plant.fused.residual(np.append(z, i_cell), ctx, i_cell, np.full(z.size + 1, 7.0))
            np.testing.assert_array_equal(out[:-1], fast)
            assert out[-1] == 7.0


def test_fused_reactions_equal_the_reference(plant):
    for state, _ in _states(plant):
        ctx = plant.step_context(state, 1.0)
        rx = plant.reactions(plant.unknowns(state.z), ctx)
        dphi, i2, i1, css = plant.fused.reactions(state.z, ctx)
        nn = plant.fused.n_negative
        for fast, ref in (
            (dphi, np.r_[rx.dphi_n, rx.dphi_p]),
            (i2, rx.i2),
            (i1, np.r_[rx.i1, plant.unknowns(state.z).i_p]),
            (css, np.r_[rx.css_n, rx.css_p]),
        ):
            np.testing.assert_allclose(fast, ref, rtol=1e-14, atol=1e-14 * np.abs(ref).max())
        np.testing.assert_array_equal(
            plant.fused.c_max[[0, nn]],
            [plant.cell.negative.c_max_mol_m3, plant.cell.positive.c_max_mol_m3],
        )


def _reference_step(plant, state, current, dt=1.0):
    """One step written with the readable methods only: full Newton on
    DFNEquations.residual to 1e-13, then eqs. (1) and (7) and the outputs."""
    ctx = plant.step_context(state, dt)
    i_cell = -current / plant.cell.electrode_area_m2
    z = state.z.copy()
    for _ in range(30):
        dz = np.linalg.solve(plant.jacobian(z, ctx), -plant.residual(z, ctx, i_cell))
        z = z + dz
        if np.max(np.abs(dz) / plant.newton_scale) < 1e-13:
            break
    u = plant.unknowns(z)
    rx = plant.reactions(u, ctx)
    c_n, c_p = plant.update_particles(state, dt, rx.i1, u.i_p)
    q_loss = state.q_loss_Ah + plant.capacity_loss_Ah(rx.i2, dt)
    new = dataclasses.replace(
        state,
        time_s=state.time_s + dt,
        current_A=current,
        c_s_n=c_n,
        c_s_p=c_p,
        z=z,
        q_loss_Ah=q_loss,
        soc=plant.soc_of(c_n),
        warm_start=None,
    )
    return new, plant.outputs(new, z, rx.css_n, rx.css_p)


@pytest.mark.slow
@pytest.mark.parametrize("mesh", [None, PYBAMM_MESH], ids=["default", "pybamm"])
def test_steps_equal_a_reference_step_to_the_newton_tolerance(mesh):
    """The fast step (fused residual, chord iteration, quadratic predictor) lands where
    a plain full-Newton step on the reference residual does, step after step."""
    plant = DFN(mesh=mesh)
    state = plant.initial_state(0.3)
    for k in range(150):
        current = 5.0 if k < 100 else (-2.0 if k < 130 else 9.0)
        ref, ref_out = _reference_step(plant, state, current)
        state, out = plant.step(state, current)
        np.testing.assert_allclose(
            state.z / plant.newton_scale, ref.z / plant.newton_scale, atol=1e-8
        )
        for name in ("voltage", "eta2", "sn_surf", "sp_surf", "ce0", "ceL", "soc"):
            assert getattr(out, name) == pytest.approx(getattr(ref_out, name), rel=1e-9, abs=1e-12)
        assert out.q_loss_Ah == pytest.approx(ref_out.q_loss_Ah, rel=1e-9)
        np.testing.assert_allclose(state.c_s_n, ref.c_s_n, rtol=1e-10)
        np.testing.assert_allclose(state.c_s_p, ref.c_s_p, rtol=1e-10)
        # from the reference's own state next time: the error does not accumulate unseen
        state = dataclasses.replace(ref, warm_start=state.warm_start)


def test_voltage_steps_are_reproducible_bit_for_bit(plant):
    def run():
        state = plant.initial_state(0.4)
        outs = []
        for k in range(80):
            state, out = plant.step(state, 8.0) if k < 40 else plant.step_voltage(state, 4.0)
            outs.append(out)
        return outs

    first = run()
    assert first == run()
    # voltage control holds the voltage to the Newton tolerance, and the current falls
    assert all(abs(out.voltage - 4.0) < 1e-9 for out in first[40:])
    assert np.all(np.diff([out.current_A for out in first[40:]]) < 0)


@pytest.mark.slow
def test_a_charge_into_surface_saturation_keeps_stepping(monkeypatch):
    """At 1C past SOC 1 the negative surface saturates: the quadratic predictor
    overshoots c_max there, and the step falls back to the line, then the last state,
    without halving a step (counted on the numpy kernel, whose Newton calls
    ``fused.residual``)."""
    import agecharge_edu.plant.stepping as stepping

    plant = DFN(kernel="numpy")

    outside, depths = [], []
    residual, advance = plant.fused.residual, stepping.advance

    def counting_residual(z, ctx, i_cell, out=None):
        r = residual(z, ctx, i_cell, out)
        outside.append(not np.all(np.isfinite(r)))
        return r

    def counting_advance(model, state, dt, current=None, voltage=None, depth=0):
        depths.append(depth)
        return advance(model, state, dt, current, voltage, depth)

    monkeypatch.setattr(plant.fused, "residual", counting_residual)
    monkeypatch.setattr(stepping, "advance", counting_advance)
    traj = plant.simulate(np.full(3600, 5.0), soc0=0.2)
    assert sum(outside) > 10 and max(depths) == 0  # guesses outside, caught, no halving
    assert traj.time[-1] == 3600.0 and traj.soc[-1] > 1.09
    assert np.all(np.isfinite(traj.voltage)) and np.all(np.diff(traj.soc) > 0)
    c_max = plant.cell.negative.c_max_mol_m3
    assert 0.999 * c_max < traj.final_state.c_s_n.max() < c_max  # saturated, inside
    depths.clear()  # the compiled kernel takes the same path
    fast = DFN(kernel="numba").simulate(np.full(3600, 5.0), soc0=0.2)
    assert max(depths) == 0 and fast.time[-1] == 3600.0
    np.testing.assert_allclose(fast.soc, traj.soc, rtol=1e-12)
    np.testing.assert_allclose(fast.q_loss, traj.q_loss, rtol=1e-9)
