"""The DFN's Newton residual fused for speed: eqs. (2)-(6) in a few array operations.

:class:`FusedResidual` computes the numbers of ``DFNEquations.residual`` (the
readable reference in :mod:`agecharge_edu.plant.dfn`), operation for operation,
with both electrodes in one array (negative nodes first) and both electrolyte
equations as the rows of one array; the time stepping uses it (or its compiled
twin, :class:`agecharge_edu.plant.kernel.CompiledResidual`, with ``DFN(kernel="numba")``).
``# eq. (N)`` marks the code of equation N of the paper.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from agecharge_edu.constants import F, R
from agecharge_edu.plant.cells import Cell
from agecharge_edu.plant.mesh import Mesh

if TYPE_CHECKING:  # pragma: no cover
    from agecharge_edu.plant.stepping import StepContext

__all__ = ["Sandwich", "FusedResidual"]


@dataclass(frozen=True, eq=False)
class Sandwich:
    """The finite-volume geometry of one cell on one mesh, and its constant coefficients.

    Attributes
    ----------
    nn, np_, n : int
        Cells across the negative electrode, the positive electrode, and all regions.
    dxn, dxp : float
        Cell widths of the electrodes [m].
    dx, eps, tor, a : ndarray, (n,)
        Width [m], porosity, ``eps ** bruggeman`` and specific surface area
        [m^2/m^3] (0 in the separator) of every cell.
    d : ndarray, (n - 1,)
        Distances between neighbouring cell centres [m].
    f : float
        ``F / RT`` [1/V].
    chi : float
        ``2 RT/F (1 - t+)`` [V], eq. (4)'s diffusion-potential coefficient.
    sig_n, sig_p : float
        Effective solid conductivities [S/m] (Bruggeman), eq. (3).
    """

    nn: int
    np_: int
    n: int
    dxn: float
    dxp: float
    dx: np.ndarray
    eps: np.ndarray
    tor: np.ndarray
    a: np.ndarray
    d: np.ndarray
    f: float
    chi: float
    sig_n: float
    sig_p: float


def _sandwich(cell: Cell, mesh: Mesh) -> Sandwich:
    """The :class:`Sandwich` of ``cell`` on ``mesh``."""
    neg, sep, pos, el = cell.negative, cell.separator, cell.positive, cell.electrolyte
    nn, ns, np_ = mesh.negative, mesh.separator, mesh.positive
    dxn, dxs, dxp = neg.thickness_m / nn, sep.thickness_m / ns, pos.thickness_m / np_

    def regions(negative, separator, positive):
        return np.concatenate(
            [np.full(nn, negative), np.full(ns, separator), np.full(np_, positive)]
        )

    dx = regions(dxn, dxs, dxp)
    eps = regions(neg.porosity, sep.porosity, pos.porosity)
    brug = regions(neg.bruggeman_electrolyte, sep.bruggeman_electrolyte, pos.bruggeman_electrolyte)
    f = F / (R * cell.temperature_K)
    return Sandwich(
        nn=nn,
        np_=np_,
        n=nn + ns + np_,
        dxn=dxn,
        dxp=dxp,
        dx=dx,
        eps=eps,
        tor=eps**brug,
        a=regions(neg.surface_area_m2_m3, 0.0, pos.surface_area_m2_m3),
        d=0.5 * (dx[:-1] + dx[1:]),  # distances between cell centres
        f=f,
        chi=2.0 * (1.0 - el.transference_number) / f,  # 2RT/F (1 - t+)
        sig_n=neg.conductivity_S_m * neg.active_fraction**neg.bruggeman_electrode,
        sig_p=pos.conductivity_S_m * pos.active_fraction**pos.bruggeman_electrode,
    )


class FusedResidual:
    """The Newton residual of one cell on one mesh, and the reactions at its solution.

    Parameters
    ----------
    cell : Cell
    mesh : Mesh

    Attributes
    ----------
    geometry : Sandwich
        The mesh's geometry and constant coefficients.
    size : int
        Newton unknowns of a current-controlled step.
    n_electrolyte : int
        Electrolyte cells: the first ``n_electrolyte`` unknowns are ``c_e``.
    n_negative : int
        Negative-electrode nodes (the first entries of the electrode arrays).
    c_max : ndarray
        Maximum particle concentration of each electrode node [mol/m^3].
    """

    def __init__(self, cell: Cell, mesh: Mesh):
        neg, pos, el = cell.negative, cell.positive, cell.electrolyte
        self.geometry = g = _sandwich(cell, mesh)
        nn, np_, n, ne = g.nn, g.np_, g.n, g.nn + g.np_
        self._nn, self._n, self._ne = nn, n, ne
        self.n_negative = nn
        self.n_electrolyte = n
        # layout of the Newton vector: ce, phi_e (n each), phi_s (ne), i (ne)
        self._o2, self._o4 = 2 * n, 2 * n + ne
        self.size = 2 * n + 2 * ne
        dxn, dxp, dx = g.dxn, g.dxp, g.dx

        def electrodes(negative, positive):
            return np.concatenate([np.full(nn, negative), np.full(np_, positive)])

        a = g.a
        self._tor = g.tor
        self._faraday_volume = F * g.eps * dx  # eq. (2)'s accumulation coefficient times dt
        self._d = g.d
        self._one_tp = 1.0 - el.transference_number
        # the electrode nodes in the electrolyte's numbering, and c_e, phi_e there
        nodes = np.r_[0:nn, n - np_ : n]
        self._gather = np.concatenate([nodes, n + nodes])
        self._nodes = nodes
        self._srcw = electrodes(float((dx * a)[0]), float((dx * a)[-1]))  # dx a per node
        side = cell.side_reaction
        self._u2 = side.U2_V
        self._rf = electrodes(side.R_f_Ohm_m2, 0.0)  # the film: negative electrode only
        self.c_max = electrodes(neg.c_max_mol_m3, pos.c_max_mol_m3)
        self._temperature_coefficients(cell)
        self._ocp_n, self._ocp_p = neg.ocp, pos.ocp
        sig_n, sig_p = g.sig_n, g.sig_p
        # eq. (3)'s faces in both electrodes, no current through the separator's faces
        kface = np.concatenate(
            [np.full(nn - 1, -sig_n / dxn), [0.0], np.full(np_ - 1, -sig_p / dxp)]
        )
        self._kface, self._k0 = kface, -2.0 * sig_n / dxn  # phi_s(0) = 0

    def _temperature_coefficients(self, cell: Cell) -> None:
        """Set what depends on the cell's temperature: ``F / RT`` and the Arrhenius constants."""
        g, side = self.geometry, cell.side_reaction
        f = F / (R * cell.temperature_K)
        if f != g.f:  # (a retarget: the geometry's F / RT and eq. (4)'s coefficient)
            chi = 2.0 * (1.0 - cell.electrolyte.transference_number) / f
            self.geometry = g = replace(g, f=f, chi=chi)
        self._per_dt: dict[float, tuple] = {}
        self._half_f = 0.5 * g.f
        self._chi = g.chi
        self._diffusivity = cell.electrolyte.diffusivity
        self._conductivity = cell.electrolyte.conductivity
        self._neg_i02, self._neg_beta2 = -side.i02_A_m2, -2.0 * side.alpha_c2 * g.f
        nn, np_ = self._nn, self._ne - self._nn
        self._k2 = np.concatenate(
            [
                np.full(nn, 2.0 * cell.negative.rate_constant),
                np.full(np_, 2.0 * cell.positive.rate_constant),
            ]
        )

    def retarget(self, cell: Cell) -> FusedResidual:
        """This residual for ``cell``, the same cell at another temperature (a copy).

        Parameters
        ----------
        cell : Cell
            ``cell_at_temperature(T, reference)`` of the cell this residual was built for.

        Returns
        -------
        FusedResidual
            Its temperature-dependent coefficients those of ``cell``; the rest shared.
        """
        new = copy.copy(self)
        new._temperature_coefficients(cell)
        return new

    def step_arrays(self, dt: float, qn: float, qp: float):
        """``StepContext.capacity`` and ``surface_gain`` of a step of ``dt`` [s] (cached).

        Parameters
        ----------
        dt : float
            Step length [s].
        qn, qp : float
            The particles' ``ParticleStep.q`` for that ``dt``.

        Returns
        -------
        capacity : ndarray, (n_electrolyte,)
            ``F eps dx / dt`` per electrolyte cell [A m/mol] (read-only).
        surface_gain : ndarray, (ne,)
            ``qn`` at each negative node, ``qp`` at each positive node (read-only).
        """
        hit = self._per_dt.get(dt)
        if hit is None:
            gain = np.concatenate([np.full(self._nn, qn), np.full(self._ne - self._nn, qp)])
            hit = self._per_dt[dt] = (self._faraday_volume / dt, gain)
            for shared in hit:  # every step of this dt shares them
                shared.flags.writeable = False
        return hit

    def reactions(self, z, ctx: StepContext):
        """The interfacial reactions at Newton unknowns ``z``, both electrodes at once.

        Parameters
        ----------
        z : ndarray
            Newton unknowns (entries past ``size`` are ignored).
        ctx : StepContext

        Returns
        -------
        dphi : ndarray, (ne,)
            ``phi_s - phi_e - R_f i_n`` (negative nodes) and ``phi_s - phi_e``
            (positive nodes) [V].
        i2 : ndarray, (n_negative,)
            Side-reaction current density ``F j_2`` [A/m^2], eq. (5).
        i1 : ndarray, (ne,)
            Main-reaction (intercalation) current density [A/m^2].
        css : ndarray, (ne,)
            Surface concentrations at the end of the step [mol/m^3], eq. (1).
        """
        return self._reactions(z, ctx)[1:]

    def _reactions(self, z, ctx):
        """``c_e`` at the electrode nodes, then :meth:`reactions`."""
        nn, ne, o2, o4 = self._nn, self._ne, self._o2, self._o4
        i_el = z[o4 : o4 + ne]
        ce_el, pe_el = z[self._gather].reshape(2, ne)
        dphi = z[o2:o4] - pe_el - self._rf * i_el
        i2 = self._neg_i02 * np.exp(self._neg_beta2 * (dphi[:nn] - self._u2))  # eqs. (5)-(6)
        i1 = i_el.copy()
        i1[:nn] -= i2
        css = ctx.surface_old + ctx.surface_gain * i1  # eq. (1): surface value after the step
        return ce_el, dphi, i2, i1, css

    def residual(self, z, ctx: StepContext, i_cell, out=None):
        """Residuals of eqs. (2)-(6) at ``z``: ``DFNEquations.residual``'s numbers.

        Parameters
        ----------
        z : ndarray
            Newton unknowns; entries past ``size`` (voltage control) are ignored.
        ctx : StepContext
        i_cell : float
            Cell current density [A/m^2], positive on discharge.
        out : ndarray, optional
            Where to write the residual (its first ``size`` entries); default new.

        Returns
        -------
        ndarray
            ``out``.
        """
        n, nn, ne, o2, o4 = self._n, self._nn, self._ne, self._o2, self._o4
        if out is None:
            out = np.empty(self.size)
        ce = z[:n]
        i_el = z[o4 : o4 + ne]
        # Butler-Volmer, with the side reaction, eqs. (5)-(6), inside i_n
        ce_el, dphi, _, i1, css = self._reactions(z, ctx)
        sto = css / self.c_max
        ocp = np.empty(ne)  # (scratch arrays are the call's own: the residual is reentrant)
        ocp[:nn] = self._ocp_n(sto[:nn])
        ocp[nn:] = self._ocp_p(sto[nn:])
        j0 = self._k2 * np.sqrt(ce_el * css * (self.c_max - css))  # 2 j_0
        np.subtract(i1, j0 * np.sinh(self._half_f * (dphi - ocp)), out=out[o4 : o4 + ne])
        # interfacial current per unit plate area, dx a i
        src = np.zeros(n)
        src_el = self._srcw * i_el
        src[self._nodes] = src_el
        # eq. (3): solid-phase charge in both electrodes
        solid = np.empty(ne + 1)
        s = z[o2:o4]
        np.multiply(self._kface, s[1:] - s[:-1], out=solid[1:ne])
        solid[0] = self._k0 * s[0]
        solid[ne] = i_cell
        np.add(solid[1:] - solid[:-1], src_el, out=out[o2:o4])  # eq. (3)
        # eqs. (2) and (4): the electrolyte's flux and current as rows of one array
        props = np.empty((2, n))  # effective diffusivity and conductivity
        np.multiply(self._diffusivity(ce), self._tor, out=props[0])
        np.multiply(self._conductivity(ce), self._tor, out=props[1])
        left, right = props[:, :-1], props[:, 1:]
        mean = 2.0 * left * right / (left + right)  # harmonic means at the faces
        x = z[: 2 * n].reshape(2, n)
        drive = x[:, 1:] - x[:, :-1]  # d c_e, d phi_e
        log_ce = np.log(ce)
        np.subtract(self._chi * (log_ce[1:] - log_ce[:-1]), drive[1], out=drive[1])
        faces = np.zeros((2, n + 1))  # no flux through x = 0 and x = L
        np.divide(mean * drive, self._d, out=faces[:, 1:-1])
        div = faces[:, 1:] - faces[:, :-1]
        accumulation = ctx.capacity * (ce - ctx.ce_old)
        np.subtract(accumulation - F * div[0], self._one_tp * src, out=out[:n])  # eq. (2)
        np.subtract(div[1], src, out=out[n : 2 * n])  # eq. (4)
        return out
