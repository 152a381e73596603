"""Derivatives of the DFN plant's implicit-Euler step, and its linearisation.

A step solves ``R(z, x_k, I_k) = 0`` for its Newton unknowns ``z`` and sets
``x_{k+1} = f(x_k, z)`` for the differential states (negative shells, positive
shells, then ``c_e``). The implicit function theorem with the analytical Jacobian
gives ``dz = -J^-1 (R_x dx + R_I dI)``, and the chain rule the derivatives of the
next state, the six outputs and the capacity loss (eq. 7): :func:`step_tangent`.
:func:`linearize` is the plant linearised at rest (the surrogate's eq. (12)).

On a thermal plant (``DFN(thermal=LumpedThermal(...))``) the state ends with the cell
temperature ``T`` and the outputs with the temperature after the step
(:func:`state_size`, :func:`output_names`): ``dz = -J^-1 (R_x dx + R_I dI + R_T dT)``
with ``R_T`` from :mod:`agecharge_edu.plant.thermal_tangent`, and
``dT_{k+1} = a dT_k + b dQ_k`` (``LumpedThermal.advance_gain``), ``dQ_k`` the heat's
exact derivative. The isothermal plant's tangent is untouched.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from agecharge_edu.plant.mesh import at_delta_n, at_delta_p
from agecharge_edu.plant.stepping import newton
from agecharge_edu.plant.thermal_tangent import (
    heat_gradient,
    particle_step_slopes,
    temperature_slopes,
)
from agecharge_edu.plant.trajectory import OUTPUT_NAMES, PlantError, PlantState

if TYPE_CHECKING:  # pragma: no cover
    from agecharge_edu.plant.dfn import DFN
    from agecharge_edu.plant.stepping import StepContext

__all__ = ["linearize", "output_names", "state_size", "step_tangent"]

#: The heat sources of a plant without the heat of mixing (``LumpedThermal.heat_of_mixing``).
_WITHOUT_MIXING = ("ohmic_solid", "ohmic_electrolyte", "reaction", "reversible")


def state_size(model: DFN) -> int:
    """The differential states of :func:`step_tangent`: ``model.n_states``, plus ``T`` if thermal.

    Parameters
    ----------
    model : DFN

    Returns
    -------
    int
        The negative shells, the positive shells, ``c_e``, then (on a thermal plant,
        ``DFN(thermal=...)``) the cell temperature ``T``, last.
    """
    return model.n_states + (0 if model.thermal is None else 1)


def output_names(model: DFN) -> tuple:
    """The outputs of :func:`step_tangent` and :func:`linearize`.

    Parameters
    ----------
    model : DFN

    Returns
    -------
    tuple of str
        ``OUTPUT_NAMES``, plus ``"temperature_K"`` (the temperature after the step) on a
        thermal plant.
    """
    return OUTPUT_NAMES if model.thermal is None else (*OUTPUT_NAMES, "temperature_K")


def step_tangent(model: DFN, z, ctx: StepContext, dx, d_current, start: PlantState | None = None):
    """One implicit-Euler step's derivative applied to perturbations.

    On a thermal plant the state gains the temperature ``T`` (last, :func:`state_size`)
    and the step's map is: the parameters held at ``T_k``, the Newton solve, the
    particles, the heat ``Q_k`` of the end-of-step solution and
    ``T_{k+1} = a T_k + b Q_k + c`` (``LumpedThermal.advance_gain``). ``T_k`` enters
    the residual, the context (``sn_old = c @ p(T)``, ``q(T)``), the particle update,
    ``i_2`` and the heat (:mod:`agecharge_edu.plant.thermal_tangent`).

    Parameters
    ----------
    model : DFN
    z : ndarray
        The step's converged Newton unknowns (current control).
    ctx : StepContext
        The step's context (on a thermal plant rebuilt from ``start`` at its temperature).
    dx : ndarray, (state_size(model), m)
        Perturbations of the differential states at the start of the step.
    d_current : ndarray, (m,)
        Perturbations of the step's current [A].
    start : PlantState, optional
        The state the step started at: required on a thermal plant (its shells and
        temperature), ignored on an isothermal one.

    Returns
    -------
    dx_new : ndarray, (state_size(model), m)
        Of the states at the end of the step.
    dy : ndarray, (len(output_names(model)), m)
        Of the outputs (``OUTPUT_NAMES``, then the temperature on a thermal plant) at
        the end of the step.
    dq : ndarray, (m,)
        Of the step's capacity loss increment [A h] (eq. 7).
    """
    thermal = model.thermal is not None
    if thermal:
        if start is None or start.temperature_K is None:
            raise ValueError("start: a thermal plant's step_tangent needs the step's start state")
        model.set_temperature(start.temperature_K)  # the step's parameters, and its context
        ctx = model.step_context(start, ctx.dt)
        dT, dx = dx[-1], dx[:-1]
    J = model.jacobian(z, ctx)
    dt, mesh, cell = ctx.dt, model.mesh, model.cell
    neg, pos = model.particle_step(dt)
    nn, np_ = mesh.negative, mesh.positive
    off_p = nn * mesh.particle_negative
    off_e = off_p + np_ * mesh.particle_positive
    m = dx.shape[1]
    u = model.unknowns(z)
    rx = model.reactions(u, ctx)

    # R_x dx + R_I dI: the old shells through their share of the surface values
    shells_n = dx[:off_p].reshape(nn, mesh.particle_negative, m)
    shells_p = dx[off_p:off_e].reshape(np_, mesh.particle_positive, m)
    surf_n = np.einsum("r,krm->km", neg.p, shells_n)
    surf_p = np.einsum("r,krm->km", pos.p, shells_p)
    slope_n, slope_p = model.butler_volmer_surface_slopes(u, rx)
    rhs = np.zeros((model.newton_size, m))
    rows = model.unknowns(rhs)  # one block of residual rows per block of unknowns
    rows.i_n[:] = slope_n[:, None] * surf_n
    rows.i_p[:] = slope_p[:, None] * surf_p
    rows.ce[:] = -ctx.capacity[:, None] * dx[off_e:]  # eq. (2)'s accumulation term
    rows.psp[-1] -= d_current / cell.electrode_area_m2  # i_s(L) = i_cell = -I / A
    if thermal:  # R_T dT: the parameters, and the context's surface share and gain
        slopes = particle_step_slopes(model, dt)
        r_T, d_i2 = temperature_slopes(model, z, ctx)
        # the context's own: sn_old = c @ p(T), sp_old likewise, and q(T) (eq. 1)
        d_old = (start.c_s_n @ slopes[0].p, start.c_s_p @ slopes[1].p)
        ctx_T = (d_old[0] + slopes[0].q * rx.i1, d_old[1] + slopes[1].q * u.i_p)  # d c_ss/dT
        rhs += np.outer(r_T, dT)
        rows.i_n[:] += np.outer(slope_n * ctx_T[0], dT)
        rows.i_p[:] += np.outer(slope_p * ctx_T[1], dT)
    dz = -np.linalg.solve(J, rhs)

    # x_{k+1} = f(x_k, z): the particle update (eq. 1) and c_e itself
    g2 = model.side_reaction_slope(rx.i2)  # d i2 / d dphi
    du = model.unknowns(dz)
    d_dphi = model.potential_differences(du)[0]
    di1 = du.i_n - g2[:, None] * d_dphi
    if thermal:  # i_2's own temperature dependence
        di1 = di1 - np.outer(d_i2, dT)
    dx_new = np.empty_like(dx, dtype=float)
    dx_new[:off_p] = (
        np.einsum("ij,kjm->kim", neg.G_T.T, shells_n) + neg.g[None, :, None] * di1[:, None, :]
    ).reshape(off_p, m)
    dx_new[off_p:off_e] = (
        np.einsum("ij,kjm->kim", pos.G_T.T, shells_p) + pos.g[None, :, None] * du.i_p[:, None, :]
    ).reshape(off_e - off_p, m)
    dx_new[off_e:] = du.ce

    # the outputs at the end of the step (DFN.outputs) and eq. (7)
    dcss_n = neg.q * di1 + surf_n
    dcss_p = pos.q * du.i_p + surf_p
    if thermal:
        shells_T = _shells_temperature_slope(model, start, slopes, rx.i1, u.i_p)
        dx_new[:off_e] += np.outer(shells_T, dT)
        dcss_n += np.outer(ctx_T[0], dT)  # (i_2's own share is inside di1)
        dcss_p += np.outer(ctx_T[1], dT)
    c_avg = model.mean_electrolyte(u.ce)
    dy = np.empty((len(OUTPUT_NAMES), m))
    dy[0] = model.terminal_voltage_tangent(dz, d_current)
    dy[1] = at_delta_n(d_dphi)
    dy[2] = at_delta_n(dcss_n) / cell.negative.c_max_mol_m3
    dy[3] = at_delta_p(dcss_p) / cell.positive.c_max_mol_m3
    dy[4] = du.ce[0] / c_avg
    dy[5] = du.ce[-1] / c_avg
    dq = model.capacity_loss_tangent(g2, d_dphi, dt)
    if not thermal:
        return dx_new, dy, dq
    dq = dq + model.capacity_loss_Ah(d_i2, dt) * dT
    d_surface = (surf_n + np.outer(d_old[0], dT), surf_p + np.outer(d_old[1], dT))
    dQ = _heat_tangent(model, (z, ctx, start, slopes), dz, dx_new[:off_e], d_surface, d_current, dT)
    a, b = model.thermal.advance_gain(dt)
    dT_new = a * dT + b * dQ  # implicit Euler of the lumped balance, linear in (T_k, Q_k)
    return np.vstack([dx_new, dT_new]), np.vstack([dy, dT_new]), dq


def _shells_temperature_slope(model: DFN, start: PlantState, slopes, i1_n, i1_p):
    """``d c_{k+1} / dT_k`` at fixed ``z`` and old shells: ``c @ dG_T + outer(i_1, dg)`` (eq. 1)."""
    neg, pos = slopes
    c_n = start.c_s_n @ neg.G_T + i1_n[:, None] * neg.g
    c_p = start.c_s_p @ pos.G_T + i1_p[:, None] * pos.g
    return np.concatenate([c_n.ravel(), c_p.ravel()])


def _heat_tangent(model: DFN, step, dz, d_shells, d_surface, d_current, dT):
    """``dQ_k``: the heat of the step's solution, perturbed (:func:`heat_gradient`'s chain).

    ``step`` is ``(z, ctx, start, particle_step_slopes)``; ``d_surface`` the perturbations
    of the context's ``sn_old`` and ``sp_old``, ``d_shells`` of the shells after the step.
    """
    z, ctx, start, slopes = step
    th, mesh = model.thermal, model.mesh
    u = model.unknowns(z)
    i1_n = model.reactions(u, ctx).i1
    c_n, c_p = model.update_particles(start, ctx.dt, i1_n, u.i_p)  # the shells after the step
    terms = None if th.heat_of_mixing else _WITHOUT_MIXING
    # i_cell from the solution: eq. (3) summed over the positive electrode, i_cell = -dx a sum i_p
    geo = model.fused.geometry
    i_cell = -float(geo.dx[-1] * geo.a[-1]) * float(np.sum(u.i_p))
    hg = heat_gradient(model, z, ctx, c_n, c_p, i_cell, th.entropic_V_K, terms)
    off_p = mesh.negative * mesh.particle_negative
    dQ = hg.z @ dz + hg.surface_n @ d_surface[0] + hg.surface_p @ d_surface[1]
    dQ += (hg.gain_n * slopes[0].q + hg.gain_p * slopes[1].q + hg.temperature) * dT
    dQ += hg.c_s_n.ravel() @ d_shells[:off_p] + hg.c_s_p.ravel() @ d_shells[off_p:]
    return dQ - hg.i_cell / model.cell.electrode_area_m2 * d_current


def _step_matrices(model: DFN, z, ctx: StepContext, start: PlantState):
    """``(AB, CD, dq)``: :func:`step_tangent` applied to the identity (states, then current)."""
    n_x = state_size(model)
    d_current = np.zeros(n_x + 1)
    d_current[-1] = 1.0
    return step_tangent(model, z, ctx, np.eye(n_x, n_x + 1), d_current, start)


def linearize(model: DFN, state: PlantState, dt: float):
    """The discretised plant linearised at the rest state ``state``, as a ``control.StateSpace``.

    ``x_{k+1} = A x_k + B I_k``, ``y_k = C x_k + D I_k`` (outputs at the end of the step, eq. 12).
    On a thermal plant ``x`` ends with the temperature and ``y`` with the temperature
    after the step (:func:`state_size`, :func:`output_names`).

    Parameters
    ----------
    model : DFN
    state : PlantState
        A rest state (:meth:`~agecharge_edu.plant.dfn.DFN.initial_state`).
    dt : float
        Step [s].

    Returns
    -------
    control.StateSpace

    Raises
    ------
    PlantError
        No rest solution (Newton fails).
    """
    import control

    if model.thermal is not None:  # the step's parameters at the state's temperature
        model.set_temperature(state.temperature_K)
    ctx = model.step_context(state, dt)
    z, info = newton(model, state.z, ctx, 0.0, None, None)
    if z is None:
        raise PlantError(f"no rest solution at SOC {state.soc}: {info}", 0.0, "Newton iteration")
    AB, CD, _ = _step_matrices(model, z, ctx, state)
    return control.ss(
        AB[:, :-1],
        AB[:, -1:],
        CD[:, :-1],
        CD[:, -1:],
        dt,
        inputs=["current"],
        outputs=list(output_names(model)),
    )
