"""Derivatives of the DFN plant's implicit-Euler step, and its linearisation.

A step solves ``R(z, x_k, I_k) = 0`` for its Newton unknowns ``z`` and sets
``x_{k+1} = f(x_k, z)`` for the differential states (negative shells, positive
shells, then ``c_e``). The implicit function theorem with the analytical Jacobian
gives ``dz = -J^-1 (R_x dx + R_I dI)``, and the chain rule the derivatives of the
next state, the six outputs and the capacity loss (eq. 7): :func:`step_tangent`.
:func:`linearize` is the plant linearised at rest (the surrogate's eq. (12)).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from agecharge_edu.plant.mesh import at_delta_n, at_delta_p
from agecharge_edu.plant.stepping import newton
from agecharge_edu.plant.trajectory import OUTPUT_NAMES, PlantError, PlantState

if TYPE_CHECKING:  # pragma: no cover
    from agecharge_edu.plant.dfn import DFN
    from agecharge_edu.plant.stepping import StepContext

__all__ = ["linearize", "step_tangent"]


def step_tangent(model: DFN, z, ctx: StepContext, dx, d_current):
    """One implicit-Euler step's derivative applied to perturbations.

    Parameters
    ----------
    model : DFN
    z : ndarray
        The step's converged Newton unknowns (current control).
    ctx : StepContext
    dx : ndarray, (n_states, m)
        Perturbations of the differential states at the start of the step.
    d_current : ndarray, (m,)
        Perturbations of the step's current [A].

    Returns
    -------
    dx_new : ndarray, (n_states, m)
        Of the states at the end of the step.
    dy : ndarray, (6, m)
        Of the six outputs (``OUTPUT_NAMES``) at the end of the step.
    dq : ndarray, (m,)
        Of the step's capacity loss increment [A h] (eq. 7).
    """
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
    dz = -np.linalg.solve(J, rhs)

    # x_{k+1} = f(x_k, z): the particle update (eq. 1) and c_e itself
    g2 = model.side_reaction_slope(rx.i2)  # d i2 / d dphi
    du = model.unknowns(dz)
    d_dphi = model.potential_differences(du)[0]
    di1 = du.i_n - g2[:, None] * d_dphi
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
    c_avg = model.mean_electrolyte(u.ce)
    dy = np.empty((len(OUTPUT_NAMES), m))
    dy[0] = model.terminal_voltage_tangent(dz, d_current)
    dy[1] = at_delta_n(d_dphi)
    dy[2] = at_delta_n(dcss_n) / cell.negative.c_max_mol_m3
    dy[3] = at_delta_p(dcss_p) / cell.positive.c_max_mol_m3
    dy[4] = du.ce[0] / c_avg
    dy[5] = du.ce[-1] / c_avg
    return dx_new, dy, model.capacity_loss_tangent(g2, d_dphi, dt)


def _step_matrices(model: DFN, z, ctx: StepContext):
    """``(AB, CD, dq)``: :func:`step_tangent` applied to the identity (states, then current)."""
    n_x = model.n_states
    d_current = np.zeros(n_x + 1)
    d_current[-1] = 1.0
    return step_tangent(model, z, ctx, np.eye(n_x, n_x + 1), d_current)


def linearize(model: DFN, state: PlantState, dt: float):
    """The discretised plant linearised at the rest state ``state``, as a ``control.StateSpace``.

    ``x_{k+1} = A x_k + B I_k``, ``y_k = C x_k + D I_k`` (outputs at the end of the step, eq. 12).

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

    ctx = model.step_context(state, dt)
    z, info = newton(model, state.z, ctx, 0.0, None, None)
    if z is None:
        raise PlantError(f"no rest solution at SOC {state.soc}: {info}", 0.0, "Newton iteration")
    AB, CD, _ = _step_matrices(model, z, ctx)
    return control.ss(
        AB[:, :-1],
        AB[:, -1:],
        CD[:, :-1],
        CD[:, -1:],
        dt,
        inputs=["current"],
        outputs=list(OUTPUT_NAMES),
    )
