"""The Doyle-Fuller-Newman plant with a capacity-loss side reaction: its equations.

Eqs. (1)-(7) of the paper (§2.1) on the LG M50 cell of Chen et al. (2020), laid
out like PyBaMM's ``BasicDFN``: one section per equation, its residual beside its
analytical Jacobian (``# eq. (N)`` marks the code of equation N). Finite volumes
and implicit Euler; one Newton system per step holds ``c_e``, both potentials and
the interfacial current densities (``Unknowns``), while the linear particles
enter it as an exact affine function of the intercalation current.
:class:`DFNEquations` is that system, :class:`DFN` the plant. Sign convention
(eq. 9): the applied current ``I`` is positive when charging; inside, the cell
current density ``i_cell = -I / A_surf`` and the interfacial current densities
``i = F j`` are positive on discharge, and ``i_n = i_1 + i_2`` (main plus side).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from agecharge_edu.constants import F
from agecharge_edu.plant import sensitivity
from agecharge_edu.plant.cells import Cell, chen2020
from agecharge_edu.plant.fused import FusedResidual
from agecharge_edu.plant.heat import HeatBalance
from agecharge_edu.plant.mesh import DEFAULT_MESH, Mesh, at_delta_n, at_delta_p
from agecharge_edu.plant.stepping import StepContext, SteppedPlant, check_dt
from agecharge_edu.plant.thermal import REFERENCE_K, LumpedThermal
from agecharge_edu.plant.trajectory import PlantOutputs, PlantState

__all__ = ["DFN", "DFNEquations"]


class Unknowns(NamedTuple):
    """Views of the blocks of a Newton vector (or of residual rows), in their order.

    ``ce`` [mol/m^3] (eq. 2), ``pe`` [V] (eq. 4), ``psn``, ``psp`` [V] (eq. 3),
    ``i_n``, ``i_p`` [A/m^2] (Butler-Volmer; ``i_n`` includes the side reaction).
    """

    ce: np.ndarray
    pe: np.ndarray
    psn: np.ndarray
    psp: np.ndarray
    i_n: np.ndarray
    i_p: np.ndarray


class ParticleStep(NamedTuple):
    """One electrode's implicit-Euler particle update for one step length, eq. (1).

    Shells after the step ``c @ G_T + outer(i_1, g)``, surface ``c @ p + q i_1``.
    """

    G_T: np.ndarray
    g: np.ndarray
    p: np.ndarray
    q: float


class Reactions(NamedTuple):
    """The interfacial reactions at a Newton vector (:meth:`DFNEquations.reactions`).

    ``dphi_n``, ``dphi_p`` [V]; ``i2 = F j_2`` (eq. 5), ``i1 = i_n - i2`` [A/m^2];
    end-of-step surface concentrations ``css_n``, ``css_p`` [mol/m^3].
    """

    dphi_n: np.ndarray
    dphi_p: np.ndarray
    i2: np.ndarray
    i1: np.ndarray
    css_n: np.ndarray
    css_p: np.ndarray


def _particle_operator(n_r: int, radius: float, diffusivity: float):
    """Finite-volume Fick's law in a sphere, eq. (1): ``V dc/dt = K c + b j``.

    Returns the shell volumes ``V`` (over ``4 pi``), ``K`` and ``b`` (outward flux ``j``).
    """
    dr = radius / n_r
    faces = np.arange(n_r + 1) * dr
    volumes = (faces[1:] ** 3 - faces[:-1] ** 3) / 3.0
    k = diffusivity * faces[1:-1] ** 2 / dr  # interior faces
    K = np.zeros((n_r, n_r))
    idx = np.arange(n_r - 1)
    K[idx, idx] -= k
    K[idx + 1, idx + 1] -= k
    K[idx, idx + 1] += k
    K[idx + 1, idx] += k
    b = np.zeros(n_r)
    b[-1] = -(radius**2)
    return volumes, K, b


def _harmonic(v, partials=False):
    """Harmonic means of neighbouring node values ``v`` (face values), and their partials."""
    a, b = v[:-1], v[1:]
    s = a + b
    h = 2.0 * a * b / s
    return (h, 2.0 * b * b / (s * s), 2.0 * a * a / (s * s)) if partials else h


def _add_diagonal(J, r0, c0, vals):
    """``J[r0 + k, c0 + k] += vals[k]``: one diagonal band of the Jacobian."""
    m = J.shape[1]
    start = r0 * m + c0
    J.reshape(-1)[start : start + (len(vals) - 1) * (m + 1) + 1 : m + 1] += vals


class DFNEquations:
    """The discretised DFN of one cell on one mesh: an implicit-Euler step, eqs. (1)-(6).

    Parameters
    ----------
    cell : Cell, optional
        Cell parameters; default :func:`agecharge_edu.plant.cells.chen2020`.
    mesh : Mesh, optional
        Finite-volume mesh; default :data:`agecharge_edu.plant.mesh.DEFAULT_MESH`.
    """

    def __init__(self, cell: Cell | None = None, mesh: Mesh | None = None):
        self.cell = cell if cell is not None else chen2020()
        self.mesh = mesh if mesh is not None else DEFAULT_MESH
        if not isinstance(self.cell, Cell):
            raise ValueError(f"cell must be a Cell, got {type(self.cell).__name__}")
        if not isinstance(self.mesh, Mesh):
            raise ValueError(f"mesh must be a Mesh, got {type(self.mesh).__name__}")
        self._setup()

    # ------------------------------------------------------------------
    # Geometry, parameters and the unknowns
    # ------------------------------------------------------------------
    def _setup(self):
        cell, mesh = self.cell, self.mesh
        neg, pos, el = cell.negative, cell.positive, cell.electrolyte
        self.fused = FusedResidual(cell, mesh)  #: :meth:`residual`, fused (the stepping's)
        g = self.fused.geometry  # the geometry, derived once (agecharge_edu.plant.fused.sandwich)
        nn, np_, n = g.nn, g.np_, g.n
        self._nn, self._np, self._nx = nn, np_, n
        self._dxn, self._dxp = g.dxn, g.dxp
        dx, eps = g.dx, g.eps
        self._dx, self._eps, self._tor, self._a = dx, eps, g.tor, g.a
        self._srcw_n, self._srcw_p = float((dx * self._a)[0]), float((dx * self._a)[-1])
        self._one_tp = 1.0 - el.transference_number
        self._d, self._f, self._chi = g.d, g.f, g.chi
        self._tp = el.transference_number
        self._sig_n, self._sig_p = g.sig_n, g.sig_p
        self._r_half = 0.5 * self._dxp / self._sig_p  # last node to the collector [Ohm m^2]
        side = cell.side_reaction
        self._beta2 = 2.0 * side.alpha_c2 * self._f  # so alpha2 = -beta2 (paper)
        self._i02, self._U2, self._Rf = side.i02_A_m2, side.U2_V, side.R_f_Ohm_m2
        # Unknowns: ce (n), phi_e (n), phi_s_n (nn), phi_s_p (np), i_n (nn), i_p (np)
        o = np.cumsum([0, n, n, nn, np_, nn, np_])
        self._slices = tuple(slice(o[k], o[k + 1]) for k in range(6))
        self._nz, self._o = int(o[6]), o
        self._scale = np.concatenate(
            [np.full(n, el.c0_mol_m3), np.full(n + nn + np_, 1.0 / self._f), np.ones(nn + np_)]
        )
        self._vol_n, self._K_n, self._b_n = _particle_operator(
            mesh.particle_negative, neg.particle_radius_m, neg.diffusivity_m2_s
        )
        self._vol_p, self._K_p, self._b_p = _particle_operator(
            mesh.particle_positive, pos.particle_radius_m, pos.diffusivity_m2_s
        )
        self._w_n = self._vol_n / self._vol_n.sum()  # shell weights for averages
        self._w_p = self._vol_p / self._vol_p.sum()
        self._particle_cache: dict[float, tuple] = {}
        self._jac_cache: dict[int, np.ndarray] = {}
        self._ce_weights, self._ce_volume = eps * dx, np.sum(eps * dx)  # electrolyte volumes
        self._loss_weights = self._a[:nn] * dx[:nn]  # eq. (7)'s quadrature
        self._delta_n_entries = np.add.outer(o[[2, 1, 4]], [nn - 2, nn - 1]).ravel()

    def unknowns(self, z) -> Unknowns:
        """The blocks of ``z`` (unknowns, a residual, or perturbations: rows), as views."""
        return Unknowns(*(z[s] for s in self._slices))

    @property
    def newton_size(self) -> int:
        """Newton unknowns of a current-controlled step (one more in voltage control)."""
        return self._nz

    @property
    def newton_scale(self) -> np.ndarray:
        """Units of the Newton unknowns for convergence tests (``c0``, ``RT/F``, 1 A/m^2)."""
        return self._scale

    @property
    def n_unknowns(self) -> int:
        """Unknowns per time step: the Newton system plus every particle shell."""
        m = self.mesh
        return self._nz + m.negative * m.particle_negative + m.positive * m.particle_positive

    @property
    def n_states(self) -> int:
        """Differential states: the negative shells, the positive shells, then ``c_e``."""
        return self.n_unknowns - self._nz + self._nx

    def step_context(self, state: PlantState, dt: float) -> StepContext:
        """What a step of ``dt`` seconds [s] from ``state`` keeps fixed (its old values)."""
        neg, pos = self.particle_step(dt)
        surface = np.concatenate([state.c_s_n @ neg.p, state.c_s_p @ pos.p])
        capacity, gain = self.fused.step_arrays(dt, neg.q, pos.q)  # F eps dx / dt; q per node
        return StepContext(
            dt=dt,
            capacity=capacity,
            ce_old=state.z[: self._nx],
            sn_old=surface[: self._nn],
            sp_old=surface[self._nn :],
            qn=neg.q,
            qp=pos.q,
            surface_old=surface,
            surface_gain=gain,
        )

    # ------------------------------------------------------------------
    # Interfacial reactions: side reaction, eqs. (5)-(6), and Butler-Volmer
    # ------------------------------------------------------------------
    def potential_differences(self, u: Unknowns):
        """``phi_s - phi_e - R_f i_n`` (negative) and ``phi_s - phi_e`` (positive) [V]."""
        return u.psn - u.pe[: self._nn] - self._Rf * u.i_n, u.psp - u.pe[-self._np :]

    def side_reaction_overpotential(self, dphi_n):
        """``eta_2 = phi_s - phi_e - U_2 - R_f i_n`` [V] from ``dphi_n``, eq. (6)."""
        return dphi_n - self._U2  # eq. (6)

    def side_reaction_current(self, eta2):
        """``i_2 = F j_2 = -i_02 exp(-2 alpha_c2 F eta_2 / RT)`` [A/m^2], eq. (5)."""
        return -self._i02 * np.exp(-self._beta2 * eta2)  # eq. (5)

    def side_reaction_slope(self, i2):
        """``d i_2 / d eta_2`` [A/(m^2 V)] at the side-reaction current ``i2``."""
        return -self._beta2 * i2

    def reactions(self, u: Unknowns, ctx: StepContext) -> Reactions:
        """The reaction currents and end-of-step surface concentrations at ``u``."""
        dphi_n, dphi_p = self.potential_differences(u)
        i2 = self.side_reaction_current(self.side_reaction_overpotential(dphi_n))
        i1 = u.i_n - i2
        css_n = ctx.sn_old + ctx.qn * i1  # eq. (1): surface value after the step
        return Reactions(dphi_n, dphi_p, i2, i1, css_n, ctx.sp_old + ctx.qp * u.i_p)

    def _electrodes(self, u: Unknowns, rx: Reactions):
        """Per electrode: parameters, main-reaction current, ``dphi``, ``c_ss``, ``c_e``."""
        nn, np_ = self._nn, self._np
        return (
            (self.cell.negative, rx.i1, rx.dphi_n, rx.css_n, u.ce[:nn]),
            (self.cell.positive, u.i_p, rx.dphi_p, rx.css_p, u.ce[-np_:]),
        )

    def _exchange_current(self, el, ce, css):
        """Butler-Volmer exchange current density ``j_0`` [A/m^2]."""
        return el.rate_constant * np.sqrt(ce * css * (el.c_max_mol_m3 - css))

    def _dj0_dcss(self, j0, css, cmax):
        """``d j_0 / d c_ss``."""
        return 0.5 * j0 * (1.0 / css - 1.0 / (cmax - css))

    def _overpotential(self, el, dphi, css):
        """Main-reaction overpotential ``dphi - U(c_ss / c_max)`` [V]."""
        return dphi - el.ocp(css / el.c_max_mol_m3)

    def _butler_volmer(self, u: Unknowns, rx: Reactions):
        """Residuals ``i_1 - 2 j_0 sinh(F eta / 2RT)`` of each electrode's main reaction."""
        return [  # Butler-Volmer; the side reaction, eqs. (5)-(6), is in rx
            i1
            - 2.0
            * self._exchange_current(el, ce, css)
            * np.sinh(0.5 * self._f * self._overpotential(el, dphi, css))
            for el, i1, dphi, css, ce in self._electrodes(u, rx)
        ]

    def _butler_volmer_jacobian(self, u: Unknowns, rx: Reactions, ctx: StepContext, J):
        """Add the Butler-Volmer rows of :meth:`jacobian` to ``J``."""
        o, nn, np_, n, f = self._o, self._nn, self._np, self._nx, self._f
        neg, pos = self.cell.negative, self.cell.positive
        # negative electrode, the side reaction inside i_n
        cmax, ctx_q, css = neg.c_max_mol_m3, ctx.qn, rx.css_n
        g2 = self.side_reaction_slope(rx.i2)  # d i2 / d dphi
        j0 = self._exchange_current(neg, u.ce[:nn], css)
        dj0_dcss = self._dj0_dcss(j0, css, cmax)
        eta = self._overpotential(neg, rx.dphi_n, css)
        dU_dcss = neg.docp(css / cmax) / cmax
        sh, ch = np.sinh(0.5 * f * eta), np.cosh(0.5 * f * eta) * j0 * f

        def bv_row(ddphi, di1_direct, dj0_direct):
            di1 = di1_direct - g2 * ddphi
            dcss = ctx_q * di1
            return di1 - 2.0 * sh * (dj0_dcss * dcss + dj0_direct) - ch * (ddphi - dU_dcss * dcss)

        r0 = o[4]
        _add_diagonal(J, r0, o[2], bv_row(1.0, 0.0, 0.0))  # d/d phi_s
        _add_diagonal(J, r0, o[1], bv_row(-1.0, 0.0, 0.0))  # d/d phi_e
        _add_diagonal(J, r0, o[4], bv_row(-self._Rf, 1.0, 0.0))  # d/d i_n
        _add_diagonal(J, r0, 0, bv_row(0.0, np.zeros(nn), 0.5 * j0 / u.ce[:nn]))  # d/d c_e
        # positive electrode
        cmax, dcss, cssp = pos.c_max_mol_m3, ctx.qp, rx.css_p
        j0p = self._exchange_current(pos, u.ce[-np_:], cssp)
        etap = self._overpotential(pos, rx.dphi_p, cssp)
        shp, chp = np.sinh(0.5 * f * etap), np.cosh(0.5 * f * etap) * j0p * f
        dj0 = self._dj0_dcss(j0p, cssp, cmax) * dcss
        r0 = o[5]
        _add_diagonal(J, r0, o[3], -chp)
        _add_diagonal(J, r0, o[1] + n - np_, chp)
        _add_diagonal(
            J, r0, o[5], 1.0 - 2.0 * shp * dj0 + chp * pos.docp(cssp / cmax) / cmax * dcss
        )
        _add_diagonal(J, r0, n - np_, -2.0 * shp * 0.5 * j0p / u.ce[-np_:])

    def butler_volmer_surface_slopes(self, u: Unknowns, rx: Reactions):
        """``d r_BV / d c_ss`` of each electrode's main-reaction residual (all else fixed)."""
        out = []
        for el, _, dphi, css, ce in self._electrodes(u, rx):
            cmax = el.c_max_mol_m3
            j0 = self._exchange_current(el, ce, css)
            eta = self._overpotential(el, dphi, css)
            out.append(
                -2.0 * np.sinh(0.5 * self._f * eta) * self._dj0_dcss(j0, css, cmax)
                + j0 * self._f * np.cosh(0.5 * self._f * eta) * el.docp(css / cmax) / cmax
            )
        return out

    # ------------------------------------------------------------------
    # Particles: eq. (1)
    # ------------------------------------------------------------------
    def particle_step(self, dt: float) -> tuple[ParticleStep, ParticleStep]:
        """The implicit-Euler particle update (negative, positive) for a step ``dt``, eq. (1)."""
        hit = self._particle_cache.get(dt)
        if hit is not None:
            return hit
        out = []
        for vol, K, b, el in (
            (self._vol_n, self._K_n, self._b_n, self.cell.negative),
            (self._vol_p, self._K_p, self._b_p, self.cell.positive),
        ):
            M = np.diag(vol / dt) - K  # eq. (1), implicit Euler
            G = np.linalg.solve(M, np.diag(vol / dt))
            g = np.linalg.solve(M, b) / F  # per unit current density [A/m^2]
            dr = el.particle_radius_m / len(vol)
            q = g[-1] - 0.5 * dr / (F * el.diffusivity_m2_s)
            out.append(ParticleStep(G.T.copy(), g, G[-1].copy(), q))
        self._particle_cache[dt] = tuple(out)
        return self._particle_cache[dt]

    def update_particles(self, state: PlantState, dt: float, i1_n, i1_p):
        """The shells ``(c_s_n, c_s_p)`` after a step of ``dt`` at intercalation ``i1_n``, ``i1_p``, eq. (1)."""
        neg, pos = self.particle_step(dt)
        c_n = state.c_s_n @ neg.G_T + i1_n[:, None] * neg.g  # eq. (1)
        return c_n, state.c_s_p @ pos.G_T + i1_p[:, None] * pos.g

    # ------------------------------------------------------------------
    # Current in the solid: eq. (3)
    # ------------------------------------------------------------------
    def _solid_charge(self, u: Unknowns, src, i_cell):
        """eq. (3): i_s = -sigma dphi_s/dx, di_s/dx = -a F j; phi_s(0) = 0, i_s(L) = i_cell."""
        nn, np_, psn, psp = self._nn, self._np, u.psn, u.psp
        isn = np.zeros(nn + 1)
        isn[0] = -2.0 * self._sig_n / self._dxn * psn[0]
        isn[1:-1] = -self._sig_n / self._dxn * (psn[1:] - psn[:-1])
        isp = np.zeros(np_ + 1)
        isp[1:-1] = -self._sig_p / self._dxp * (psp[1:] - psp[:-1])
        isp[-1] = i_cell
        return isn[1:] - isn[:-1] + src[:nn], isp[1:] - isp[:-1] + src[-np_:]  # eq. (3)

    # ------------------------------------------------------------------
    # Current in the electrolyte: eq. (4)
    # ------------------------------------------------------------------
    def _driving_force(self, u: Unknowns):
        """``2RT/F (1 - t+) d ln c_e - d phi_e`` across each interior face [V]."""
        return self._chi * np.diff(np.log(u.ce)) - np.diff(u.pe)

    def _electrolyte_charge(self, u: Unknowns, src):
        """eq. (4): i_e = -kappa_eff (dphi_e/dx - 2RT/F (1 - t+) dln(c_e)/dx); di_e/dx = a F j."""
        ie = np.zeros(self._nx + 1)
        kappa = self._tor * self.cell.electrolyte.conductivity(u.ce)
        ie[1:-1] = _harmonic(kappa) * self._driving_force(u) / self._d
        return ie[1:] - ie[:-1] - src  # eq. (4)

    def _electrolyte_charge_jacobian(self, u: Unknowns, J):
        """Add eq. (4)'s nonlinear part of :meth:`jacobian` to ``J``."""
        o, d, chi, ce = self._o, self._d, self._chi, u.ce
        Kn = self._tor * self.cell.electrolyte.conductivity(ce)
        dKn = self._tor * self.cell.electrolyte.dconductivity(ce)
        Kf, gL, gR = _harmonic(Kn, partials=True)
        G = self._driving_force(u)
        bL = (gL * dKn[:-1] * G - Kf * chi / ce[:-1]) / d
        bR = (gR * dKn[1:] * G + Kf * chi / ce[1:]) / d
        kd, r0 = Kf / d, o[1]
        bands = [(r0, 0, bL), (r0 + 1, 1, -bR), (r0, 1, bR), (r0 + 1, 0, -bL)]  # d/d c_e
        bands += [(r0, o[1], kd), (r0 + 1, o[1] + 1, kd), (r0, o[1] + 1, -kd), (r0 + 1, o[1], -kd)]
        for row, col, vals in bands:
            _add_diagonal(J, row, col, vals)

    # ------------------------------------------------------------------
    # Electrolyte concentration: eq. (2)
    # ------------------------------------------------------------------
    def _electrolyte_diffusion(self, u: Unknowns, src, ctx: StepContext):
        """eq. (2): eps dc/dt = d/dx(D_eff dc/dx) + a (1 - t+) j, no flux at x = 0, L."""
        ce = u.ce
        flux = np.zeros(self._nx + 1)
        D = self._tor * self.cell.electrolyte.diffusivity(ce)
        flux[1:-1] = _harmonic(D) * np.diff(ce) / self._d
        # eq. (2), implicit Euler
        return ctx.capacity * (ce - ctx.ce_old) - F * (flux[1:] - flux[:-1]) - self._one_tp * src

    def _electrolyte_diffusion_jacobian(self, u: Unknowns, ctx: StepContext, J):
        """Add eq. (2)'s nonlinear part of :meth:`jacobian` to ``J``."""
        ce, d = u.ce, self._d
        Dn = self._tor * self.cell.electrolyte.diffusivity(ce)
        dDn = self._tor * self.cell.electrolyte.ddiffusivity(ce)
        Df, hL, hR = _harmonic(Dn, partials=True)
        dce = np.diff(ce)
        aL = (-Df + hL * dDn[:-1] * dce) / d  # d flux_f / d ce_left
        aR = (Df + hR * dDn[1:] * dce) / d  # d flux_f / d ce_right
        _add_diagonal(J, 0, 0, ctx.capacity)
        _add_diagonal(J, 0, 0, -F * aL)  # rows 0..n-2 (face on the right of the row)
        _add_diagonal(J, 1, 1, F * aR)  # rows 1..n-1 (face on the left)
        _add_diagonal(J, 0, 1, -F * aR)
        _add_diagonal(J, 1, 0, F * aL)

    # ------------------------------------------------------------------
    # Another temperature (the thermal plant, agecharge_edu.plant.heat)
    # ------------------------------------------------------------------
    def _retarget(self, cell: Cell) -> None:
        """Hold the equations' temperature-dependent coefficients at ``cell``'s (in place)."""
        self.cell = cell
        self.fused = self.fused.retarget(cell)
        g = self.fused.geometry
        self._f, self._chi = g.f, g.chi
        self._beta2 = 2.0 * cell.side_reaction.alpha_c2 * self._f
        self._i02 = cell.side_reaction.i02_A_m2
        self._vol_n, self._K_n, self._b_n = _particle_operator(
            self.mesh.particle_negative,
            cell.negative.particle_radius_m,
            cell.negative.diffusivity_m2_s,
        )
        self._vol_p, self._K_p, self._b_p = _particle_operator(
            self.mesh.particle_positive,
            cell.positive.particle_radius_m,
            cell.positive.diffusivity_m2_s,
        )
        self._particle_cache = {}

    # ------------------------------------------------------------------
    # The Newton system: eqs. (2)-(6), their Jacobian, the terminal voltage
    # ------------------------------------------------------------------
    def residual(self, z, ctx: StepContext, i_cell):
        """Residuals [A/m^2] of the discretised eqs. (2)-(6) at unknowns ``z``.

        Parameters
        ----------
        z : ndarray, (newton_size,)
        ctx : StepContext
        i_cell : float
            Cell current density [A/m^2], positive on discharge (``-I / A``).

        Returns
        -------
        ndarray, (newton_size,)
        """
        u = self.unknowns(z)
        rx = self.reactions(u, ctx)
        src = np.zeros(self._nx)  # dx a i: interfacial current per unit plate area
        src[: self._nn] = self._srcw_n * u.i_n
        src[-self._np :] = self._srcw_p * u.i_p
        r_bn, r_bp = self._butler_volmer(u, rx)  # eqs. (5)-(6)
        r_sn, r_sp = self._solid_charge(u, src, i_cell)  # eq. (3)
        r_pe = self._electrolyte_charge(u, src)  # eq. (4)
        r_ce = self._electrolyte_diffusion(u, src, ctx)  # eq. (2)
        return np.concatenate([r_ce, r_pe, r_sn, r_sp, r_bn, r_bp])

    def terminal_voltage(self, z, i_cell):
        """``V = phi_s(L) - (dx_p / 2 sigma_p) i_cell`` [V] from the Newton unknowns."""
        return z[self._o[4] - 1] - self._r_half * i_cell

    def terminal_voltage_tangent(self, dz, d_current):
        """:meth:`terminal_voltage`'s perturbation for ``dz`` and ``d_current`` [A]."""
        return dz[self._o[4] - 1] + self._r_half / self.cell.electrode_area_m2 * d_current

    def _jacobian_template(self, n_unknowns: int) -> np.ndarray:
        """The constant part of the Jacobian (solid phase and source couplings)."""
        if n_unknowns in self._jac_cache:
            return self._jac_cache[n_unknowns]
        J = np.zeros((n_unknowns, n_unknowns))
        o, nn, np_, n = self._o, self._nn, self._np, self._nx
        src = self._dx * self._a
        ce_rows = np.r_[0:nn, n - np_ : n]
        i_cols = np.r_[o[4] : o[5], o[5] : o[6]]
        J[ce_rows, i_cols] = -(1.0 - self._tp) * src[ce_rows]  # eq. (2)'s source
        J[o[1] + ce_rows, i_cols] = -src[ce_rows]  # eq. (4)'s source
        for r0, m, dxe, sig, cols in (  # eq. (3)
            (o[2], nn, self._dxn, self._sig_n, np.r_[o[4] : o[5]]),
            (o[3], np_, self._dxp, self._sig_p, np.r_[o[5] : o[6]]),
        ):
            k = sig / dxe
            idx = np.arange(m - 1)
            J[r0 + idx, r0 + idx] += k
            J[r0 + idx + 1, r0 + idx + 1] += k
            J[r0 + idx, r0 + idx + 1] -= k
            J[r0 + idx + 1, r0 + idx] -= k
            J[r0 + np.arange(m), cols] = src[0] if r0 == o[2] else src[-1]
        J[o[2], o[2]] += self._sig_n / (0.5 * self._dxn)  # Dirichlet phi_s(0) = 0
        if n_unknowns > self._nz:  # voltage control: i_cell is the last unknown
            J[o[4] - 1, -1] = 1.0
            J[-1, o[4] - 1] = 1.0
            J[-1, -1] = -self._r_half  # the terminal voltage's
        self._jac_cache[n_unknowns] = J
        return J

    def jacobian(self, z, ctx: StepContext) -> np.ndarray:
        """Analytical Jacobian of :meth:`residual`.

        Parameters
        ----------
        z : ndarray
            Newton unknowns (plus ``i_cell`` in voltage control).
        ctx : StepContext

        Returns
        -------
        ndarray, (len(z), len(z))
        """
        J = self._jacobian_template(len(z)).copy()
        u = self.unknowns(z)
        self._electrolyte_diffusion_jacobian(u, ctx, J)  # eq. (2)
        self._electrolyte_charge_jacobian(u, J)  # eq. (4)
        self._butler_volmer_jacobian(u, self.reactions(u, ctx), ctx, J)  # eqs. (5)-(6)
        return J


class DFN(HeatBalance, DFNEquations, SteppedPlant):
    """The DFN plant for one cell on one mesh.

    Parameters
    ----------
    cell : Cell, optional
        Cell parameters; default :func:`agecharge_edu.plant.cells.chen2020`.
    mesh : Mesh, optional
        Finite-volume mesh; default :data:`agecharge_edu.plant.mesh.DEFAULT_MESH`.
    newton_tol : float, optional
        Newton stops when the scaled update (:attr:`newton_scale`) is below this.
    kernel : {"numpy", "numba", "auto"}, optional
        The residual, Jacobian and Newton iteration the time stepping uses:
        ``"numpy"`` the reference
        (:class:`~agecharge_edu.plant.fused.FusedResidual` and :meth:`jacobian`),
        ``"numba"`` the compiled :class:`~agecharge_edu.plant.kernel.CompiledResidual`
        (for the cells :func:`~agecharge_edu.plant.kernel.compiled_properties` knows;
        several times faster a step), ``"auto"`` (default) the compiled one where the
        cell allows, else the reference. The two agree to rounding, not bit for bit, and a
        closed loop near a bound carries rounding into its loss (see the kernel's module).

    thermal : LumpedThermal, optional
        A lumped energy balance (:mod:`agecharge_edu.plant.thermal`): the cell's
        temperature is a state, its parameters follow it. Default None: isothermal at
        ``cell.temperature_K``. ``cell`` must then be at its reference 298.15 K.

    Attributes
    ----------
    kernel : str
        The kernel chosen: ``"numba"`` or ``"numpy"``.
    thermal : LumpedThermal or None
    reference_cell : Cell
        The cell the plant was built with (on a thermal plant, ``cell`` is the cell at
        the temperature of the step in hand).

    Examples
    --------
    >>> import numpy as np
    >>> from agecharge_edu.plant.dfn import DFN
    >>> plant = DFN()
    >>> traj = plant.simulate(np.full(600, 5.0), soc0=0.2)   # 10 min at 1C
    >>> round(float(traj.soc[-1]), 3)
    0.362
    """

    def __init__(
        self,
        cell: Cell | None = None,
        mesh: Mesh | None = None,
        newton_tol=1e-9,
        kernel="auto",
        thermal: LumpedThermal | None = None,
    ):
        super().__init__(cell, mesh)
        if thermal is not None:
            if not isinstance(thermal, LumpedThermal):
                raise ValueError(
                    f"thermal must be a LumpedThermal or None, got {type(thermal).__name__}"
                )
            if self.cell.temperature_K != REFERENCE_K:
                raise ValueError(
                    f"cell: a thermal plant takes the cell at its reference {REFERENCE_K} K "
                    f"(the temperature follows from thermal), got {self.cell.temperature_K} K"
                )
        self.thermal = thermal
        self.reference_cell = self.cell  #: the cell at its reference temperature
        if not 0 < newton_tol < 1e-3:
            raise ValueError(f"newton_tol must lie in (0, 1e-3), got {newton_tol!r}")
        self.newton_tol = float(newton_tol)
        if kernel not in ("auto", "numba", "numpy"):
            raise ValueError(f"kernel must be 'numpy', 'numba' or 'auto', got {kernel!r}")
        if kernel != "numpy":
            from agecharge_edu.plant import kernel as compiled

            if kernel == "numba" or compiled.compiled_properties(self.cell) is not None:
                self.fused = compiled.CompiledResidual(
                    self.cell, self.mesh, self._jacobian_template, self._w_n
                )
                kernel = "numba"
        self.kernel = "numba" if kernel == "numba" else "numpy"
        self._temperature_now = float(self.cell.temperature_K)

    def newton_jacobian(self, z, ctx: StepContext) -> np.ndarray:
        """The Jacobian the time stepping factors: the kernel's, or :meth:`jacobian`'s numbers."""
        if self.kernel == "numba":
            return self.fused.jacobian(z, ctx)
        return self.jacobian(z, ctx)

    @property
    def capacity_Ah(self) -> float:
        """Capacity between SOC 0 and SOC 1 (the OCV window) [A h]."""
        return self.cell.window.capacity_Ah

    # ------------------------------------------------------------------
    # Capacity loss: eq. (7)
    # ------------------------------------------------------------------
    def capacity_loss_Ah(self, i2, dt: float) -> float:
        """``Q_l``'s increment [A h] over a step of ``dt`` at side-reaction current ``i2``, eq. (7)."""
        dq = -dt * self.cell.electrode_area_m2 * float((self._loss_weights * i2).sum())
        return dq / 3600.0  # eq. (7)

    def capacity_loss_tangent(self, g2, d_dphi, dt: float):
        """:meth:`capacity_loss_Ah`'s perturbation for ``d_dphi`` at slope ``g2`` (eq. 7)."""
        w = self.cell.electrode_area_m2 * self._a[: self._nn] * self._dx[: self._nn]
        return -dt * (w * g2) @ d_dphi / 3600.0

    # ------------------------------------------------------------------
    # Outputs
    # ------------------------------------------------------------------
    def mean_electrolyte(self, ce) -> float:
        """Volume-averaged electrolyte concentration [mol/m^3]."""
        return float((self._ce_weights * ce).sum() / self._ce_volume)

    def outputs(self, state: PlantState, z, css_n, css_p) -> PlantOutputs:
        """The outputs at ``state`` from its Newton unknowns ``z`` and surface concentrations."""
        neg, pos = self.cell.negative, self.cell.positive
        n, (psn, pe, i_n) = self._nx, z[self._delta_n_entries].reshape(3, 2).tolist()
        eta2 = [psn[k] - pe[k] - self._Rf * i_n[k] - self._U2 for k in (0, 1)]  # eq. (6)
        eta2_b = at_delta_n(eta2)
        c_avg = self.mean_electrolyte(z[:n])
        i_cell = -state.current_A / self.cell.electrode_area_m2
        return PlantOutputs(
            time_s=state.time_s,
            current_A=state.current_A,
            voltage=float(self.terminal_voltage(z, i_cell)),
            eta2=eta2_b,
            sn_surf=float(at_delta_n(css_n)) / neg.c_max_mol_m3,
            sp_surf=float(at_delta_p(css_p)) / pos.c_max_mol_m3,
            ce0=float(z[0]) / c_avg,
            ceL=float(z[n - 1]) / c_avg,
            j2=float(self.side_reaction_current(eta2_b)) / F,  # eq. (5) at delta_n
            soc=state.soc,
            q_loss_Ah=state.q_loss_Ah,
            temperature_K=float(  # isothermal: the cell's own
                self.cell.temperature_K if state.temperature_K is None else state.temperature_K
            ),
        )

    def rest_outputs(self, state: PlantState) -> PlantOutputs:
        """Outputs of ``state`` itself (the first row of a trajectory)."""
        u = self.unknowns(state.z)
        # the surface value of each particle: outer shell plus half a shell of flux
        css = [
            c[:, -1] - 0.5 * el.particle_radius_m / n_r * (i / (F * el.diffusivity_m2_s))
            for c, el, n_r, i in (
                (state.c_s_n, self.cell.negative, self.mesh.particle_negative, u.i_n),
                (state.c_s_p, self.cell.positive, self.mesh.particle_positive, u.i_p),
            )
        ]
        return self.outputs(state, state.z, *css)

    # ------------------------------------------------------------------
    # States: rest, SOC, lithium inventory
    # ------------------------------------------------------------------
    def initial_state(self, soc: float) -> PlantState:
        """The equilibrium (rest) state at ``soc``.

        Parameters
        ----------
        soc : float
            State of charge in [0, 1].

        Returns
        -------
        PlantState
        """
        if not (isinstance(soc, (int, float, np.floating)) and 0.0 <= soc <= 1.0):
            raise ValueError(f"soc must be a number in [0, 1], got {soc!r}")
        cell = self.cell
        x, y = cell.window.stoichiometries(float(soc))
        c_n = np.full((self._nn, self.mesh.particle_negative), x * cell.negative.c_max_mol_m3)
        c_p = np.full((self._np, self.mesh.particle_positive), y * cell.positive.c_max_mol_m3)
        z = np.zeros(self._nz)
        u = self.unknowns(z)
        un, up = float(cell.negative.ocp(x)), float(cell.positive.ocp(y))
        u.ce[:] = cell.electrolyte.c0_mol_m3
        u.pe[:] = -un
        u.psp[:] = up - un
        if self.thermal is None:
            return PlantState(0.0, 0.0, c_n, c_p, z, 0.0, float(soc))
        return PlantState(
            0.0, 0.0, c_n, c_p, z, 0.0, float(soc), temperature_K=self.thermal.start_K
        )

    def soc_of(self, c_s_n: np.ndarray) -> float:
        """SOC from the lithium in the negative particles (``PlantState.c_s_n``)."""
        neg, w = self.cell.negative, self.cell.window
        x_avg = float((c_s_n @ self._w_n).sum() / self._nn) / neg.c_max_mol_m3  # the mean
        return (x_avg - w.x0) / (w.x100 - w.x0)

    def soc_gradient(self) -> np.ndarray:
        """The constant gradient of :meth:`soc_of` with respect to ``c_s_n.ravel()``."""
        neg, w = self.cell.negative, self.cell.window
        grad = np.tile(self._w_n, self._nn) / self._nn / neg.c_max_mol_m3
        grad /= w.x100 - w.x0
        return grad

    def lithium_mol(self, state: PlantState) -> float:
        """Cyclable lithium in particles and electrolyte [mol] (conservation checks)."""
        cell = self.cell
        A = cell.electrode_area_m2
        solid = cell.negative.active_fraction * self._dxn * np.sum(
            state.c_s_n @ self._w_n
        ) + cell.positive.active_fraction * self._dxp * np.sum(state.c_s_p @ self._w_p)
        electrolyte = np.sum(self._eps * self._dx * self.unknowns(state.z).ce)
        return float(A * (solid + electrolyte))

    def linearize(self, soc: float, dt: float = 1.0):
        """The discretised plant linearised at rest at ``soc``, as a ``control.StateSpace``.

        Parameters
        ----------
        soc : float
            SOC of the rest state.
        dt : float
            Step [s].

        Returns
        -------
        control.StateSpace
            Discrete, sampling time ``dt`` (:func:`agecharge_edu.plant.sensitivity.linearize`).
        """
        state = self.initial_state(soc)  # checks soc
        return sensitivity.linearize(self, state, check_dt(dt))
