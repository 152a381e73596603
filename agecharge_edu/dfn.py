"""The Doyle-Fuller-Newman plant with a capacity-loss side reaction (paper §2.1).

This is the "real battery" of every experiment: the paper's eqs. (1)-(7),
discretised with finite volumes and stepped with implicit Euler. One Newton system
per step holds the electrolyte concentration, both potentials and the interfacial
current densities; the particles are linear, so their implicit-Euler update is
solved once per time step size and their surface concentration enters the Newton
system as an exact affine function of the intercalation current.

Conventions (the paper's eq. 9): the applied current ``I`` is positive
when charging. Inside this module the literature's cell current density
``i_cell = -I / A_surf`` (positive on discharge) is used, and interfacial current
densities ``i = F j`` [A/m^2] are positive for lithium leaving the particles.

Reading guide, with the equation each block implements:

* particles, eq. (1): ``_particle_operator``;
* electrolyte diffusion, eq. (2), electrolyte charge, eq. (4), solid charge,
  eq. (3), Butler-Volmer main reaction, side reaction eqs. (5)-(6):
  :meth:`DFN._residual` (its Jacobian beside it in :meth:`DFN._jacobian`);
* capacity loss, eq. (7): :meth:`DFN._finish_step`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.linalg import LinAlgWarning, lu_factor
from scipy.linalg.lapack import dgetrs

from .cells import Cell, chen2020
from .constants import F, R
from .mesh import DEFAULT_MESH, Mesh

__all__ = [
    "DFN",
    "OUTPUT_NAMES",
    "PlantError",
    "PlantOutputs",
    "PlantState",
    "PlantTrajectory",
]

#: The surrogate's output vector. The order follows the paper: §3.1 makes ``eta2`` the
#: second row of ``C``, ``D`` and ``h``, and the all-zero first column of ``N_A`` in eq. (24)
#: says output 1 feeds no other output, a read-out of the states, as the voltage is.
OUTPUT_NAMES = ("voltage", "eta2", "sn_surf", "sp_surf", "ce0", "ceL")


class PlantError(RuntimeError):
    """The plant cannot take the requested step.

    Attributes
    ----------
    time_s : float
        Time at the start of the failed step [s].
    quantity : str
        The quantity that went wrong (e.g. ``"negative surface stoichiometry"``).
    """

    def __init__(self, message: str, time_s: float, quantity: str):
        super().__init__(f"t = {time_s:.1f} s: {message}")
        self.time_s = time_s
        self.quantity = quantity


@dataclass(frozen=True, eq=False)
class PlantState:
    """Everything the plant needs to take the next step.

    Attributes
    ----------
    time_s : float
        Time [s].
    current_A : float
        Current of the step that ended here [A] (0 at an initial rest state).
    c_s_n, c_s_p : ndarray
        Particle concentrations, one row per electrode cell, one column per
        radial shell from the centre outwards [mol/m^3].
    z : ndarray
        Newton unknowns of the last step: electrolyte concentration, electrolyte
        potential, solid potentials, interfacial current densities.
    q_loss_Ah : float
        Cumulative capacity lost to the side reaction [A h], eq. (7).
    soc : float
        State of charge from the negative electrode's lithium content.
    """

    time_s: float
    current_A: float
    c_s_n: np.ndarray
    c_s_p: np.ndarray
    z: np.ndarray
    q_loss_Ah: float
    soc: float
    # LU factors of the last Newton Jacobian (a warm start; results do not
    # depend on it beyond the Newton tolerance, and it travels with the state so
    # that the same state sequence gives bit-identical results).
    _lu: tuple | None = field(default=None, repr=False)
    # What the last step held fixed, ("I", amperes) or ("V", volts), and the rates
    # of change of z and of the current over it: a predictor for the next step.
    _hold: tuple | None = field(default=None, repr=False)
    _rates: tuple | None = field(default=None, repr=False)


@dataclass(frozen=True)
class PlantOutputs:
    """Measured and virtual outputs after one step (SI units).

    ``eta2``, ``sn_surf`` and ``j2`` are taken at the negative electrode /
    separator boundary ``x = delta_n``, ``sp_surf`` at ``x = L - delta_p`` (linear
    extrapolation of the two nearest cell values); ``ce0`` and ``ceL`` are the
    electrolyte concentrations next to the current collectors divided by the
    average electrolyte concentration.
    """

    time_s: float
    current_A: float
    voltage: float
    eta2: float
    sn_surf: float
    sp_surf: float
    ce0: float
    ceL: float
    j2: float
    soc: float
    q_loss_Ah: float

    @property
    def vector(self) -> np.ndarray:
        """The six outputs ``[voltage, eta2, sn_surf, sp_surf, ce0, ceL]``."""
        return np.array([getattr(self, name) for name in OUTPUT_NAMES])


@dataclass(frozen=True, eq=False)
class PlantTrajectory:
    """A simulated charge: arrays of length N+1 starting at the initial state.

    ``current[k]`` is the current applied over ``(time[k-1], time[k]]`` (zero-order
    hold), so the outputs at ``time[k]`` are those produced by ``current[k]``;
    ``current[0]`` is the current of the initial state (0 at rest).

    Attributes
    ----------
    time, current, voltage, soc, eta2, sn_surf, sp_surf, ce0, ceL, j2, q_loss : ndarray
        Time [s], current [A, + charging], terminal voltage [V], SOC [-],
        side-reaction overpotential at ``delta_n`` [V], surface stoichiometries [-],
        normalised electrolyte concentrations [-], side-reaction flux at
        ``delta_n`` [mol/(m^2 s)] and cumulative capacity loss [A h].
    final_state : PlantState
        The state at ``time[-1]``, to continue from.
    """

    time: np.ndarray
    current: np.ndarray
    voltage: np.ndarray
    soc: np.ndarray
    eta2: np.ndarray
    sn_surf: np.ndarray
    sp_surf: np.ndarray
    ce0: np.ndarray
    ceL: np.ndarray
    j2: np.ndarray
    q_loss: np.ndarray
    final_state: PlantState = field(repr=False)

    @property
    def outputs(self) -> np.ndarray:
        """(N+1) x 6 array ``[voltage, eta2, sn_surf, sp_surf, ce0, ceL]``."""
        return np.column_stack([getattr(self, name) for name in OUTPUT_NAMES])

    def __len__(self) -> int:
        return len(self.time)

    @classmethod
    def from_outputs(cls, outputs: list[PlantOutputs], final_state: PlantState):
        """Stack a list of :class:`PlantOutputs` into a trajectory."""
        names = ("time_s", "current_A", *OUTPUT_NAMES, "j2", "soc", "q_loss_Ah")
        cols = {name: np.array([getattr(o, name) for o in outputs]) for name in names}
        return cls(
            time=cols.pop("time_s"),
            current=cols.pop("current_A"),
            q_loss=cols.pop("q_loss_Ah"),
            final_state=final_state,
            **cols,
        )

    def to_csv(self, path) -> None:
        """Write the trajectory as CSV (atomically: a temporary file, then rename)."""
        import os
        import tempfile

        names = ("time", "current", "soc", *OUTPUT_NAMES, "j2", "q_loss")
        header = ",".join(
            ["time_s", "current_A", "soc", "voltage_V", "eta2_V", "sn_surf", "sp_surf"]
            + ["ce0", "ceL", "j2_mol_m2_s", "q_loss_Ah"]
        )
        data = np.column_stack([getattr(self, n) for n in names])
        path = os.fspath(path)
        folder = os.path.dirname(os.path.abspath(path))
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
        try:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)  # mkstemp's 0600 is not what a user expects
            with os.fdopen(fd, "w") as fh:
                np.savetxt(fh, data, delimiter=",", header=header, comments="", fmt="%.10g")
            os.replace(tmp, path)
        except BaseException:
            os.unlink(tmp)
            raise


def _particle_operator(n_r: int, radius: float, diffusivity: float):
    """Finite-volume Fick's law in a sphere, eq. (1).

    Returns the shell volumes ``V`` (divided by ``4 pi``), the stiffness matrix
    ``K`` with ``V dc/dt = K c + b j`` and the boundary vector ``b`` for an
    outward molar surface flux ``j``.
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


def _factor(J):
    """LU factors of ``J``; a singular Jacobian surfaces as a Newton failure."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", LinAlgWarning)
        try:
            return lu_factor(J, check_finite=False)
        except LinAlgWarning:
            return None


def _harmonic(a, b):
    """Harmonic mean of neighbouring node values and its two partial derivatives."""
    s = a + b
    h = 2.0 * a * b / s
    return h, 2.0 * b * b / (s * s), 2.0 * a * a / (s * s)


class DFN:
    """The DFN plant for one cell on one mesh.

    Parameters
    ----------
    cell : Cell, optional
        Cell parameters; default :func:`agecharge_edu.cells.chen2020`.
    mesh : Mesh, optional
        Finite-volume mesh; default :data:`agecharge_edu.mesh.DEFAULT_MESH`.
    newton_tol : float, optional
        Newton stops when the scaled update is below this (concentrations in
        units of ``c0``, potentials of ``RT/F``, current densities of 1 A/m^2).

    Examples
    --------
    >>> import numpy as np
    >>> from agecharge_edu.dfn import DFN
    >>> plant = DFN()
    >>> traj = plant.simulate(np.full(600, 5.0), soc0=0.2)   # 10 min at 1C
    >>> round(float(traj.soc[-1]), 3)
    0.362
    """

    def __init__(self, cell: Cell | None = None, mesh: Mesh | None = None, newton_tol=1e-9):
        self.cell = cell if cell is not None else chen2020()
        self.mesh = mesh if mesh is not None else DEFAULT_MESH
        if not isinstance(self.cell, Cell):
            raise ValueError(f"cell must be a Cell, got {type(self.cell).__name__}")
        if not isinstance(self.mesh, Mesh):
            raise ValueError(f"mesh must be a Mesh, got {type(self.mesh).__name__}")
        if not 0 < newton_tol < 1e-3:
            raise ValueError(f"newton_tol must lie in (0, 1e-3), got {newton_tol!r}")
        self.newton_tol = float(newton_tol)
        self._setup()

    # ------------------------------------------------------------------
    # Geometry and constant operators
    # ------------------------------------------------------------------
    def _setup(self):
        cell, mesh = self.cell, self.mesh
        neg, sep, pos, el = cell.negative, cell.separator, cell.positive, cell.electrolyte
        nn, ns, np_ = mesh.negative, mesh.separator, mesh.positive
        n = nn + ns + np_
        self._nn, self._np, self._nx = nn, np_, n
        self._dxn, self._dxs, self._dxp = (
            neg.thickness_m / nn,
            sep.thickness_m / ns,
            pos.thickness_m / np_,
        )
        dx = np.concatenate(
            [np.full(nn, self._dxn), np.full(ns, self._dxs), np.full(np_, self._dxp)]
        )
        eps = np.concatenate(
            [np.full(nn, neg.porosity), np.full(ns, sep.porosity), np.full(np_, pos.porosity)]
        )
        brug = np.concatenate(
            [
                np.full(nn, neg.bruggeman_electrolyte),
                np.full(ns, sep.bruggeman_electrolyte),
                np.full(np_, pos.bruggeman_electrolyte),
            ]
        )
        a = np.concatenate(
            [
                np.full(nn, neg.surface_area_m2_m3),
                np.zeros(ns),
                np.full(np_, pos.surface_area_m2_m3),
            ]
        )
        self._dx, self._eps, self._tor = dx, eps, eps**brug
        self._a = a
        self._srcw_n, self._srcw_p = float((dx * a)[0]), float((dx * a)[-1])
        self._one_tp = 1.0 - el.transference_number
        self._d = 0.5 * (dx[:-1] + dx[1:])  # distances between cell centres
        self._x = np.cumsum(dx) - 0.5 * dx  # cell centres [m]
        self._T = cell.temperature_K
        self._f = F / (R * self._T)
        self._chi = 2.0 * (1.0 - el.transference_number) / self._f  # 2RT/F (1 - t+)
        self._tp = el.transference_number
        self._sig_n = neg.conductivity_S_m * neg.active_fraction**neg.bruggeman_electrode
        self._sig_p = pos.conductivity_S_m * pos.active_fraction**pos.bruggeman_electrode
        side = cell.side_reaction
        self._beta2 = 2.0 * side.alpha_c2 * self._f  # so alpha2 = -beta2 (paper)
        self._i02, self._U2, self._Rf = side.i02_A_m2, side.U2_V, side.R_f_Ohm_m2
        # Unknowns: ce (n), phi_e (n), phi_s_n (nn), phi_s_p (np), i_n (nn), i_p (np)
        o = np.cumsum([0, n, n, nn, np_, nn, np_])
        self._sl = dict(
            ce=slice(o[0], o[1]),
            pe=slice(o[1], o[2]),
            psn=slice(o[2], o[3]),
            psp=slice(o[3], o[4]),
            in_=slice(o[4], o[5]),
            ip=slice(o[5], o[6]),
        )
        self._nz = int(o[6])
        self._o = o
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
        self._jac_cache: dict[tuple, np.ndarray] = {}

    def _particles(self, dt: float):
        """Implicit-Euler particle update ``c+ = G c + g i`` and its surface map.

        The surface concentration is ``c_ss = p . c + q i`` (the outer shell's value
        plus half a shell of the flux boundary condition), exact for each step.
        """
        hit = self._particle_cache.get(dt)
        if hit is not None:
            return hit
        out = []
        for vol, K, b, el in (
            (self._vol_n, self._K_n, self._b_n, self.cell.negative),
            (self._vol_p, self._K_p, self._b_p, self.cell.positive),
        ):
            M = np.diag(vol / dt) - K
            G = np.linalg.solve(M, np.diag(vol / dt))
            g = np.linalg.solve(M, b) / F  # per unit current density [A/m^2]
            dr = el.particle_radius_m / len(vol)
            p = G[-1].copy()
            q = g[-1] - 0.5 * dr / (F * el.diffusivity_m2_s)
            out.append((G.T.copy(), g, p, q))
        self._particle_cache[dt] = tuple(out)
        return self._particle_cache[dt]

    # ------------------------------------------------------------------
    # States
    # ------------------------------------------------------------------
    @property
    def n_unknowns(self) -> int:
        """Unknowns per time step: the Newton system plus every particle shell."""
        m = self.mesh
        return self._nz + m.negative * m.particle_negative + m.positive * m.particle_positive

    @property
    def capacity_Ah(self) -> float:
        """Capacity between SOC 0 and SOC 1 (the OCV window) [A h]."""
        return self.cell.window.capacity_Ah

    def _check_soc(self, soc, name="soc"):
        if not (isinstance(soc, (int, float, np.floating)) and 0.0 <= soc <= 1.0):
            raise ValueError(f"{name} must be a number in [0, 1], got {soc!r}")

    def initial_state(self, soc: float) -> PlantState:
        """The equilibrium (rest) state at ``soc``.

        Parameters
        ----------
        soc : float
            State of charge in [0, 1].

        Returns
        -------
        PlantState
            Uniform particle and electrolyte concentrations, zero current.
        """
        self._check_soc(soc)
        cell = self.cell
        x, y = cell.window.stoichiometries(float(soc))
        c_n = np.full((self._nn, self.mesh.particle_negative), x * cell.negative.c_max_mol_m3)
        c_p = np.full((self._np, self.mesh.particle_positive), y * cell.positive.c_max_mol_m3)
        z = np.zeros(self._nz)
        sl = self._sl
        un, up = float(cell.negative.ocp(x)), float(cell.positive.ocp(y))
        z[sl["ce"]] = cell.electrolyte.c0_mol_m3
        z[sl["pe"]] = -un
        z[sl["psp"]] = up - un
        return PlantState(0.0, 0.0, c_n, c_p, z, 0.0, float(soc))

    def soc_of(self, c_s_n: np.ndarray) -> float:
        """SOC from the lithium in the negative particles."""
        neg, w = self.cell.negative, self.cell.window
        x_avg = float(np.mean(c_s_n @ self._w_n)) / neg.c_max_mol_m3
        return (x_avg - w.x0) / (w.x100 - w.x0)

    def lithium_mol(self, state: PlantState) -> float:
        """Cyclable lithium in particles and electrolyte [mol] (conservation checks)."""
        cell = self.cell
        A = cell.electrode_area_m2
        solid = cell.negative.active_fraction * self._dxn * np.sum(
            state.c_s_n @ self._w_n
        ) + cell.positive.active_fraction * self._dxp * np.sum(state.c_s_p @ self._w_p)
        electrolyte = np.sum(self._eps * self._dx * state.z[self._sl["ce"]])
        return float(A * (solid + electrolyte))

    # ------------------------------------------------------------------
    # The Newton system: eqs. (2)-(6)
    # ------------------------------------------------------------------
    def _residual(self, z, ctx, i_cell):
        """Residuals [A/m^2] of the discretised eqs. (2)-(6) at unknowns ``z``.

        ``i_cell`` is the cell current density (positive = discharge); in voltage
        control it is ``z[-1]`` and one more equation fixes the terminal voltage.
        """
        sl, nn, np_ = self._sl, self._nn, self._np
        el = self.cell.electrolyte
        ce, pe = z[sl["ce"]], z[sl["pe"]]
        psn, psp, i_n, i_p = z[sl["psn"]], z[sl["psp"]], z[sl["in_"]], z[sl["ip"]]
        src = np.zeros(self._nx)  # dx a i: interfacial current per unit plate area
        src[:nn] = self._srcw_n * i_n
        src[-np_:] = self._srcw_p * i_p

        # eq. (2): eps dc/dt = d/dx(D_eff dc/dx) + a (1 - t+) j, zero flux at x = 0, L
        Dn = self._tor * el.diffusivity(ce)
        flux = np.zeros(self._nx + 1)
        flux[1:-1] = 2.0 * Dn[:-1] * Dn[1:] / (Dn[:-1] + Dn[1:]) * (ce[1:] - ce[:-1]) / self._d
        r_ce = ctx["capF"] * (ce - ctx["ce_old"]) - F * (flux[1:] - flux[:-1]) - self._one_tp * src

        # eq. (4): i_e = -kappa_eff (dphi_e/dx - 2RT/F (1 - t+) dln(c_e)/dx); di_e/dx = a F j
        Kn = self._tor * el.conductivity(ce)
        lnc = np.log(ce)
        ie = np.zeros(self._nx + 1)
        ie[1:-1] = (
            2.0
            * Kn[:-1]
            * Kn[1:]
            / (Kn[:-1] + Kn[1:])
            * (self._chi * (lnc[1:] - lnc[:-1]) - (pe[1:] - pe[:-1]))
            / self._d
        )
        r_pe = ie[1:] - ie[:-1] - src

        # eq. (3): i_s = -sigma dphi_s/dx; di_s/dx = -a F j.  phi_s(0) = 0 (reference),
        # i_s = 0 at both electrode/separator faces, i_s(L) = i_cell.
        isn = np.zeros(nn + 1)
        isn[0] = -2.0 * self._sig_n / self._dxn * psn[0]
        isn[1:-1] = -self._sig_n / self._dxn * (psn[1:] - psn[:-1])
        isp = np.zeros(np_ + 1)
        isp[1:-1] = -self._sig_p / self._dxp * (psp[1:] - psp[:-1])
        isp[-1] = i_cell

        # eqs. (5)-(6): side reaction and Butler-Volmer main reaction, negative electrode
        neg, pos = self.cell.negative, self.cell.positive
        dphi_n = psn - pe[:nn] - self._Rf * i_n
        i2 = -self._i02 * np.exp(-self._beta2 * (dphi_n - self._U2))  # F j2, eq. (5)
        i1 = i_n - i2
        css_n = ctx["sn_old"] + ctx["qn"] * i1
        j0n = neg.rate_constant * np.sqrt(ce[:nn] * css_n * (neg.c_max_mol_m3 - css_n))
        eta_n = dphi_n - neg.ocp(css_n / neg.c_max_mol_m3)

        css_p = ctx["sp_old"] + ctx["qp"] * i_p
        j0p = pos.rate_constant * np.sqrt(ce[-np_:] * css_p * (pos.c_max_mol_m3 - css_p))
        eta_p = psp - pe[-np_:] - pos.ocp(css_p / pos.c_max_mol_m3)
        r_sn = isn[1:] - isn[:-1] + src[:nn]
        r_sp = isp[1:] - isp[:-1] + src[-np_:]
        r_bn = i1 - 2.0 * j0n * np.sinh(0.5 * self._f * eta_n)
        r_bp = i_p - 2.0 * j0p * np.sinh(0.5 * self._f * eta_p)
        return np.concatenate([r_ce, r_pe, r_sn, r_sp, r_bn, r_bp])

    def _jacobian_template(self, n_unknowns: int) -> np.ndarray:
        """The constant part of the Jacobian (solid phase and source couplings)."""
        key = n_unknowns
        if key in self._jac_cache:
            return self._jac_cache[key]
        J = np.zeros((n_unknowns, n_unknowns))
        o, nn, np_, n = self._o, self._nn, self._np, self._nx
        src = self._dx * self._a
        ce_rows = np.r_[0:nn, n - np_ : n]
        i_cols = np.r_[o[4] : o[5], o[5] : o[6]]
        J[ce_rows, i_cols] = -(1.0 - self._tp) * src[ce_rows]
        J[o[1] + ce_rows, i_cols] = -src[ce_rows]
        for r0, m, dxe, sig, cols in (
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
            J[-1, -1] = -0.5 * self._dxp / self._sig_p
        self._jac_cache[key] = J
        return J

    def _jacobian(self, z, ctx):
        """Analytical Jacobian of :meth:`_residual` (plus the voltage row if any)."""
        sl, nn, np_, n, o = self._sl, self._nn, self._np, self._nx, self._o
        el, neg, pos = self.cell.electrolyte, self.cell.negative, self.cell.positive
        J = self._jacobian_template(len(z)).copy()
        Jf = J.reshape(-1)
        m = len(z)
        ce, pe = z[sl["ce"]], z[sl["pe"]]
        d = self._d

        def diag(r0, c0, vals, k=0):
            """Add ``vals`` on the diagonal starting at (r0, c0 + k)."""
            start = r0 * m + c0 + k
            Jf[start : start + (len(vals) - 1) * (m + 1) + 1 : m + 1] += vals

        # electrolyte diffusion, eq. (2)
        Dn = self._tor * el.diffusivity(ce)
        dDn = self._tor * el.ddiffusivity(ce)
        Df, hL, hR = _harmonic(Dn[:-1], Dn[1:])
        dce = np.diff(ce)
        aL = (-Df + hL * dDn[:-1] * dce) / d  # d flux_f / d ce_left
        aR = (Df + hR * dDn[1:] * dce) / d  # d flux_f / d ce_right
        diag(0, 0, F * self._eps * self._dx / ctx["dt"])
        diag(0, 0, -F * aL)  # rows 0..n-2 (face on the right of the row)
        diag(1, 1, F * aR)  # rows 1..n-1 (face on the left)
        diag(0, 1, -F * aR)
        diag(1, 0, F * aL)

        # electrolyte potential, eq. (4)
        Kn = self._tor * el.conductivity(ce)
        dKn = self._tor * el.dconductivity(ce)
        Kf, gL, gR = _harmonic(Kn[:-1], Kn[1:])
        G = self._chi * np.diff(np.log(ce)) - np.diff(pe)
        bL = (gL * dKn[:-1] * G - Kf * self._chi / ce[:-1]) / d
        bR = (gR * dKn[1:] * G + Kf * self._chi / ce[1:]) / d
        kd = Kf / d
        r0 = o[1]
        diag(r0, 0, bL)
        diag(r0 + 1, 1, -bR)
        diag(r0, 1, bR)
        diag(r0 + 1, 0, -bL)
        diag(r0, o[1], kd)
        diag(r0 + 1, o[1] + 1, kd)
        diag(r0, o[1] + 1, -kd)
        diag(r0 + 1, o[1], -kd)

        # Butler-Volmer with side reaction, negative electrode
        psn, i_n, ctx_q = z[sl["psn"]], z[sl["in_"]], ctx["qn"]
        cmax = neg.c_max_mol_m3
        dphi = psn - pe[:nn] - self._Rf * i_n
        i2 = -self._i02 * np.exp(-self._beta2 * (dphi - self._U2))
        g2 = -self._beta2 * i2  # d i2 / d dphi
        i1 = i_n - i2
        css = ctx["sn_old"] + ctx_q * i1
        j0 = neg.rate_constant * np.sqrt(ce[:nn] * css * (cmax - css))
        dj0_dcss = 0.5 * j0 * (1.0 / css - 1.0 / (cmax - css))
        eta = dphi - neg.ocp(css / cmax)
        dU_dcss = neg.docp(css / cmax) / cmax
        sh, ch = np.sinh(0.5 * self._f * eta), np.cosh(0.5 * self._f * eta) * j0 * self._f

        def bv_row(ddphi, di1_direct, dj0_direct):
            di1 = di1_direct - g2 * ddphi
            dcss = ctx_q * di1
            return di1 - 2.0 * sh * (dj0_dcss * dcss + dj0_direct) - ch * (ddphi - dU_dcss * dcss)

        r0 = o[4]
        zero = np.zeros(nn)
        diag(r0, o[2], bv_row(1.0, 0.0, 0.0))  # d/d phi_s
        diag(r0, o[1], bv_row(-1.0, 0.0, 0.0))  # d/d phi_e
        diag(r0, o[4], bv_row(-self._Rf, 1.0, 0.0))  # d/d i_n
        diag(r0, 0, bv_row(0.0, zero, 0.5 * j0 / ce[:nn]))  # d/d c_e

        # Butler-Volmer, positive electrode
        psp, i_p, qp = z[sl["psp"]], z[sl["ip"]], ctx["qp"]
        cmax = pos.c_max_mol_m3
        cssp = ctx["sp_old"] + qp * i_p
        j0p = pos.rate_constant * np.sqrt(ce[-np_:] * cssp * (cmax - cssp))
        etap = psp - pe[-np_:] - pos.ocp(cssp / cmax)
        shp = np.sinh(0.5 * self._f * etap)
        chp = np.cosh(0.5 * self._f * etap) * j0p * self._f
        dcss = qp
        dj0 = 0.5 * j0p * (1.0 / cssp - 1.0 / (cmax - cssp)) * dcss
        r0 = o[5]
        diag(r0, o[3], -chp)
        diag(r0, o[1] + n - np_, chp)
        diag(r0, o[5], 1.0 - 2.0 * shp * dj0 + chp * pos.docp(cssp / cmax) / cmax * dcss)
        diag(r0, n - np_, -2.0 * shp * 0.5 * j0p / ce[-np_:])
        return J

    # ------------------------------------------------------------------
    # Time stepping
    # ------------------------------------------------------------------
    def _context(self, state: PlantState, dt: float):
        (GnT, gn, pn, qn), (GpT, gp, pp, qp) = self._particles(dt)
        return dict(
            dt=dt,
            capF=F * self._eps * self._dx / dt,
            ce_old=state.z[self._sl["ce"]],
            sn_old=state.c_s_n @ pn,
            sp_old=state.c_s_p @ pp,
            qn=qn,
            qp=qp,
        )

    def _newton(self, z, ctx, i_cell, target_v, lu, z_fallback=None):
        """Solve one implicit step. Returns ``(z, lu)`` or ``(None, reason)``."""
        voltage_mode = target_v is not None
        scale = self._scale if not voltage_mode else np.append(self._scale, 1.0)

        def residual(zz):
            ic = zz[-1] if voltage_mode else i_cell
            r = self._residual(zz[: self._nz] if voltage_mode else zz, ctx, ic)
            if voltage_mode:
                v = zz[self._o[4] - 1] - 0.5 * self._dxp / self._sig_p * ic
                r = np.append(r, v - target_v)
            return r

        # A chord iteration on the previous step's factors, refreshed (full Newton)
        # whenever the contraction is slower than 0.3 per iteration.
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            if lu is None:
                lu = _factor(self._jacobian(z, ctx))
                if lu is None:
                    return None, "the Newton Jacobian is singular"
            r = residual(z)
            if not np.all(np.isfinite(r)) and z_fallback is not None:
                z = z_fallback
                r = residual(z)
            if not np.all(np.isfinite(r)):
                return None, "the initial guess is outside the physical range"
            err_prev, refreshed = np.inf, False
            for iteration in range(40):
                dz = dgetrs(lu[0], lu[1], -r)[0]  # = lu_solve, without its checks
                err = float(np.max(np.abs(dz) / scale))
                rho = err / err_prev
                if err < 1e-6 and (err if not 0.0 < rho < 0.5 else err * rho / (1.0 - rho)) < (
                    self.newton_tol
                ):
                    # converged: a correction this small keeps z physical, so the
                    # residual at the new point (the line search's test) is not needed
                    z = z + dz
                    if iteration >= 3 and not refreshed:
                        lu = _factor(self._jacobian(z, ctx))
                    return z, lu
                lam = 1.0
                while True:
                    z_new = z + lam * dz
                    r_new = residual(z_new)
                    if np.all(np.isfinite(r_new)) or lam < 1e-6:
                        break
                    lam *= 0.5
                if lam < 1e-6:
                    if refreshed:
                        return None, "no Newton step stays in the physical range"
                    lu = _factor(self._jacobian(z, ctx))
                    if lu is None:
                        return None, "the Newton Jacobian is singular"
                    err_prev, refreshed = np.inf, True
                    continue
                err = float(np.max(np.abs(lam * dz) / scale))
                z, r = z_new, r_new
                # error left after this update, from the observed contraction rate
                rho = err / err_prev
                left = err if not 0.0 < rho < 0.5 else err * rho / (1.0 - rho)
                if left < self.newton_tol:
                    if iteration >= 3 and not refreshed:
                        # slow chord convergence: hand the next step fresh factors
                        lu = _factor(self._jacobian(z, ctx))
                    return z, lu
                refreshed = False
                if err > 1e-3 or err > 0.3 * err_prev or lam < 1.0:
                    lu = _factor(self._jacobian(z, ctx))
                    if lu is None:
                        return None, "the Newton Jacobian is singular"
                    err, refreshed = np.inf, True
                err_prev = err
        return None, "Newton did not converge"

    def _finish_step(self, state, z, ctx, dt, current, lu):
        """Particle update, eq. (7) and the outputs, after a converged solve."""
        sl, nn = self._sl, self._nn
        neg, pos = self.cell.negative, self.cell.positive
        (GnT, gn, _, qn), (GpT, gp, _, qp) = self._particles(dt)
        i_n, i_p = z[sl["in_"]], z[sl["ip"]]
        psn, pe, ce = z[sl["psn"]], z[sl["pe"]], z[sl["ce"]]
        dphi = psn - pe[:nn] - self._Rf * i_n
        eta2 = dphi - self._U2  # eq. (6)
        i2 = -self._i02 * np.exp(-self._beta2 * eta2)
        i1 = i_n - i2
        c_n = state.c_s_n @ GnT + np.outer(i1, gn)
        c_p = state.c_s_p @ GpT + np.outer(i_p, gp)
        css_n = ctx["sn_old"] + qn * i1
        css_p = ctx["sp_old"] + qp * i_p
        t_new = state.time_s + dt
        for label, ok in (
            ("negative particle concentration", np.all((c_n > 0) & (c_n < neg.c_max_mol_m3))),
            ("negative surface stoichiometry", np.all((css_n > 0) & (css_n < neg.c_max_mol_m3))),
            ("positive particle concentration", np.all((c_p > 0) & (c_p < pos.c_max_mol_m3))),
            ("positive surface stoichiometry", np.all((css_p > 0) & (css_p < pos.c_max_mol_m3))),
            ("electrolyte concentration", np.all(ce > 0)),
        ):
            if not ok:
                raise PlantError(
                    f"the {label} left its physical range during a step of {current:+.4g} A",
                    state.time_s,
                    label,
                )
        # eq. (7): dQ_l/dt = -a A F int_0^delta_n j2 dx (implicit Euler, like the rest)
        dq = -dt * self.cell.electrode_area_m2 * float(np.sum(self._a[:nn] * self._dx[:nn] * i2))
        q_loss = state.q_loss_Ah + dq / 3600.0
        soc = self.soc_of(c_n)
        new = PlantState(t_new, float(current), c_n, c_p, z[: self._nz].copy(), q_loss, soc, lu)
        return new, self._outputs(new, z, css_n, css_p)

    def _check_dt(self, dt):
        if not (isinstance(dt, (int, float, np.floating)) and math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a finite number of seconds > 0, got {dt!r}")
        return float(dt)

    def _step(self, state, dt, current=None, voltage=None, depth=0):
        ctx = self._context(state, dt)
        area = self.cell.electrode_area_m2
        hold = ("I", current) if voltage is None else ("V", voltage)
        z0, i0 = state.z, state.current_A
        fallback = None
        if state._hold == hold and state._rates is not None:
            fallback = z0 if voltage is None else np.append(z0, -i0 / area)
            # Same input as the last step: extrapolate linearly (a predictor that
            # usually leaves one or two chord iterations to do).
            z0 = z0 + dt * state._rates[0]
            i0 = i0 + dt * state._rates[1]
        lu = state._lu
        if lu is not None and lu[0] != (dt, voltage is not None):
            lu = None
        lu = None if lu is None else lu[1]
        if voltage is None:
            z, info = self._newton(z0, ctx, -current / area, None, lu, fallback)
        else:
            z, info = self._newton(np.append(z0, -i0 / area), ctx, None, voltage, lu, fallback)
        if z is None:
            if depth < 4:  # retry as two half steps before giving up
                half = 0.5 * dt
                mid, _ = self._step(state, half, current, voltage, depth + 1)
                return self._step(mid, half, current, voltage, depth + 1)
            what = f"{current:+.4g} A" if voltage is None else f"{voltage:.4g} V"
            quantity, why = self._limiting_quantity(state, ctx)
            raise PlantError(f"{why}{info} (step of {what})", state.time_s, quantity)
        if voltage is not None:
            current = -float(z[-1]) * area
        new, out = self._finish_step(state, z, ctx, dt, current, ((dt, voltage is not None), info))
        # rates across a change of input are jumps, not trends: keep them only when
        # this step continued the previous one's input
        rates = None
        if state._hold == hold:
            rates = ((new.z - state.z) / dt, (current - state.current_A) / dt)
        return replace(new, _hold=hold, _rates=rates), out

    def _limiting_quantity(self, state, ctx):
        """Which physical limit a failed step ran into, for the error message."""
        neg, pos = self.cell.negative, self.cell.positive
        sn = ctx["sn_old"] / neg.c_max_mol_m3
        sp = ctx["sp_old"] / pos.c_max_mol_m3
        ce = state.z[self._sl["ce"]] / self.cell.electrolyte.c0_mol_m3
        for quantity, value, bad in (
            ("negative surface stoichiometry", sn.max(), sn.max() > 0.999),
            ("negative surface stoichiometry", sn.min(), sn.min() < 0.001),
            ("positive surface stoichiometry", sp.max(), sp.max() > 0.999),
            ("positive surface stoichiometry", sp.min(), sp.min() < 0.001),
            ("electrolyte concentration", ce.min(), ce.min() < 0.01),
        ):
            if bad:
                return quantity, f"the {quantity} reached {value:.4f} (of its range 0-1); "
        return "Newton iteration", ""

    def step(self, state: PlantState, current: float, dt: float = 1.0):
        """Advance ``dt`` seconds at constant ``current`` (implicit Euler).

        Parameters
        ----------
        state : PlantState
        current : float
            Applied current [A], positive = charging.
        dt : float, optional
            Step length [s], default 1.

        Returns
        -------
        state : PlantState
            The state at ``state.time_s + dt``.
        outputs : PlantOutputs
            Voltage and virtual outputs at the new time.

        Raises
        ------
        ValueError
            ``current`` not finite, or ``dt <= 0``.
        PlantError
            A stoichiometry would leave (0, 1), the electrolyte would be depleted,
            or Newton fails even on sub-steps.
        """
        if not (isinstance(current, (int, float, np.floating)) and math.isfinite(current)):
            raise ValueError(f"current must be a finite number of amperes, got {current!r}")
        return self._step(state, self._check_dt(dt), current=float(current))

    def step_voltage(self, state: PlantState, voltage: float, dt: float = 1.0):
        """Advance ``dt`` seconds holding the terminal voltage at ``voltage``.

        The current is an unknown of the same Newton system as everything else, so
        the voltage is met exactly (to the Newton tolerance) at the end of the step.

        Parameters
        ----------
        state : PlantState
        voltage : float
            Terminal voltage to hold [V].
        dt : float, optional
            Step length [s], default 1.

        Returns
        -------
        state, outputs
            As :meth:`step`; ``outputs.current_A`` is the current that was needed.
        """
        if not (isinstance(voltage, (int, float, np.floating)) and 0 < voltage < 10):
            raise ValueError(f"voltage must be a number of volts in (0, 10), got {voltage!r}")
        return self._step(state, self._check_dt(dt), voltage=float(voltage))

    def _outputs(self, state: PlantState, z, css_n, css_p) -> PlantOutputs:
        """The outputs at ``state`` from its Newton unknowns and surface values."""
        sl, nn = self._sl, self._nn
        neg, pos = self.cell.negative, self.cell.positive
        ce = z[sl["ce"]]
        eta2 = z[sl["psn"]] - z[sl["pe"]][:nn] - self._Rf * z[sl["in_"]] - self._U2  # eq. (6)
        eta2_b = float(1.5 * eta2[-1] - 0.5 * eta2[-2])  # at x = delta_n
        i_cell = -state.current_A / self.cell.electrode_area_m2
        c_avg = float(np.sum(self._eps * self._dx * ce) / np.sum(self._eps * self._dx))
        return PlantOutputs(
            time_s=state.time_s,
            current_A=state.current_A,
            voltage=float(z[self._o[4] - 1] - 0.5 * self._dxp / self._sig_p * i_cell),
            eta2=eta2_b,
            sn_surf=float(1.5 * css_n[-1] - 0.5 * css_n[-2]) / neg.c_max_mol_m3,
            sp_surf=float(1.5 * css_p[0] - 0.5 * css_p[1]) / pos.c_max_mol_m3,
            ce0=float(ce[0]) / c_avg,
            ceL=float(ce[-1]) / c_avg,
            j2=-self._i02 / F * math.exp(-self._beta2 * eta2_b),  # eq. (5) at delta_n
            soc=state.soc,
            q_loss_Ah=state.q_loss_Ah,
        )

    def rest_outputs(self, state: PlantState) -> PlantOutputs:
        """Outputs of ``state`` itself (the first row of a trajectory).

        At an initial (rest) state these are the open-circuit voltage and the
        equilibrium values.
        """
        sl, neg, pos = self._sl, self.cell.negative, self.cell.positive
        # the surface value of each particle: outer shell plus half a shell of flux
        css_n = state.c_s_n[:, -1] - 0.5 * neg.particle_radius_m / self.mesh.particle_negative * (
            state.z[sl["in_"]] / (F * neg.diffusivity_m2_s)
        )
        css_p = state.c_s_p[:, -1] - 0.5 * pos.particle_radius_m / self.mesh.particle_positive * (
            state.z[sl["ip"]] / (F * pos.diffusivity_m2_s)
        )
        return self._outputs(state, state.z, css_n, css_p)

    def _tangent(self, z, ctx):
        """Derivatives of one implicit-Euler step at its converged unknowns ``z``.

        :meth:`_tangent_apply` applied to the identity: the dense step matrices.

        Returns
        -------
        AB : ndarray, (n_x, n_x + 1)
            ``[dx_{k+1}/dx_k, dx_{k+1}/dI_k]``.
        CD : ndarray, (6, n_x + 1)
            Derivatives of the six outputs at the end of the step.
        dq : ndarray, (n_x + 1,)
            Derivative of the step's capacity loss increment [A h] (eq. 7).
        """
        n_x = self.n_unknowns - self._nz + self._nx
        eye = np.eye(n_x, n_x + 1)
        d_current = np.zeros(n_x + 1)
        d_current[-1] = 1.0
        return self._tangent_apply(z, ctx, eye, d_current)

    def _tangent_apply(self, z, ctx, dx, d_current):
        """One implicit-Euler step's derivative applied to perturbations.

        The step is ``R(z, x_k, I_k) = 0`` for the Newton unknowns, then
        ``x_{k+1} = f(x_k, z)`` for the differential states ``x`` (negative shells,
        positive shells, ``c_e``). The implicit function theorem with the analytic
        Jacobian gives ``dz = -J^-1 (R_x dx + R_I dI)``. ``R_x`` and ``f`` are applied
        through their structure (each node's surface value is ``p . (its shells)``),
        so ``m`` perturbations cost one factorisation and ``m`` solves.

        Parameters
        ----------
        z : ndarray
            The step's converged unknowns.
        ctx : dict
            The step's context (:meth:`_context`).
        dx : ndarray, (n_x, m)
            Perturbations of the differential states at the start of the step.
        d_current : ndarray, (m,)
            Perturbations of the step's current [A].

        Returns
        -------
        dx_new : ndarray, (n_x, m)
            The perturbations of the states at the end of the step.
        dy : ndarray, (6, m)
            Those of the six outputs at the end of the step.
        dq : ndarray, (m,)
            Those of the step's capacity loss increment [A h] (eq. 7).
        """
        J = self._jacobian(z, ctx)
        dt = ctx["dt"]
        sl, nn, np_, n, o = self._sl, self._nn, self._np, self._nx, self._o
        neg, pos = self.cell.negative, self.cell.positive
        (GnT, gn, pn, qn), (GpT, gp, pp, qp) = self._particles(dt)
        rn, rp = self.mesh.particle_negative, self.mesh.particle_positive
        off_p, off_e = nn * rn, nn * rn + np_ * rp
        m = dx.shape[1]
        ce, pe, psn, i_n, i_p = z[sl["ce"]], z[sl["pe"]], z[sl["psn"]], z[sl["in_"]], z[sl["ip"]]

        def dbv_dsurface(el, dphi, i1, s_old, q, ce_el):
            """d(Butler-Volmer residual)/d(surface value carried from the last step)."""
            cmax = el.c_max_mol_m3
            css = s_old + q * i1
            j0 = el.rate_constant * np.sqrt(ce_el * css * (cmax - css))
            eta = dphi - el.ocp(css / cmax)
            dj0 = 0.5 * j0 * (1.0 / css - 1.0 / (cmax - css))
            return (
                -2.0 * np.sinh(0.5 * self._f * eta) * dj0
                + j0 * self._f * np.cosh(0.5 * self._f * eta) * el.docp(css / cmax) / cmax
            )

        dphi = psn - pe[:nn] - self._Rf * i_n
        i2 = -self._i02 * np.exp(-self._beta2 * (dphi - self._U2))
        shells_n = dx[:off_p].reshape(nn, rn, m)
        shells_p = dx[off_p:off_e].reshape(np_, rp, m)
        surf_n = np.einsum("r,krm->km", pn, shells_n)  # the old surface values' share
        surf_p = np.einsum("r,krm->km", pp, shells_p)
        rhs = np.zeros((self._nz, m))  # R_x dx + R_I dI
        rhs[o[4] : o[5]] = (
            dbv_dsurface(neg, dphi, i_n - i2, ctx["sn_old"], qn, ce[:nn])[:, None] * surf_n
        )
        rhs[o[5] : o[6]] = (
            dbv_dsurface(pos, z[sl["psp"]] - pe[-np_:], i_p, ctx["sp_old"], qp, ce[-np_:])[:, None]
            * surf_p
        )
        rhs[:n] = -ctx["capF"][:, None] * dx[off_e:]
        rhs[o[4] - 1] -= d_current / self.cell.electrode_area_m2  # i_s(L) = i_cell = -I / A
        dz = -np.linalg.solve(J, rhs)

        g2 = -self._beta2 * i2  # d i2 / d dphi
        d_dphi = dz[sl["psn"]] - dz[sl["pe"]][:nn] - self._Rf * dz[sl["in_"]]
        di1 = dz[sl["in_"]] - g2[:, None] * d_dphi
        di_p = dz[sl["ip"]]
        dx_new = np.empty_like(dx, dtype=float)
        dx_new[:off_p] = (
            np.einsum("ij,kjm->kim", GnT.T, shells_n) + gn[None, :, None] * di1[:, None, :]
        ).reshape(off_p, m)
        dx_new[off_p:off_e] = (
            np.einsum("ij,kjm->kim", GpT.T, shells_p) + gp[None, :, None] * di_p[:, None, :]
        ).reshape(off_e - off_p, m)
        dx_new[off_e:] = dz[sl["ce"]]

        dy = np.empty((len(OUTPUT_NAMES), m))
        dy[0] = dz[o[4] - 1] + 0.5 * self._dxp / self._sig_p / self.cell.electrode_area_m2 * (
            d_current
        )
        dy[1] = 1.5 * d_dphi[-1] - 0.5 * d_dphi[-2]
        dcss_n = qn * di1 + surf_n
        dy[2] = (1.5 * dcss_n[-1] - 0.5 * dcss_n[-2]) / neg.c_max_mol_m3
        dcss_p = qp * di_p + surf_p
        dy[3] = (1.5 * dcss_p[0] - 0.5 * dcss_p[1]) / pos.c_max_mol_m3
        c_avg = float(np.sum(self._eps * self._dx * ce) / np.sum(self._eps * self._dx))
        dy[4] = dz[0] / c_avg
        dy[5] = dz[n - 1] / c_avg
        # eq. (7): dq = -dt A sum(a dx i2) / 3600, with d i2 = g2 d dphi
        w = self.cell.electrode_area_m2 * self._a[:nn] * self._dx[:nn]
        dq = -dt * (w * g2) @ d_dphi / 3600.0
        return dx_new, dy, dq

    def linearize(self, soc: float, dt: float = 1.0):
        """The discretised plant linearised at rest at ``soc``, as a ``control.StateSpace``.

        The implicit-Euler step is ``R(z, x_k, I_k) = 0`` for the Newton unknowns
        ``z``, then ``x_{k+1} = f(x_k, z)`` for the differential states ``x``
        (particle shells and electrolyte). The implicit function theorem with the
        analytical Jacobian gives ``dz = -J^-1 (R_x dx + R_I dI)``, hence
        ``x_{k+1} = A x_k + B I_k`` and ``y_k = C x_k + D I_k`` for the six outputs
        at the end of the step: the time convention of the surrogate's eq. (12).

        Parameters
        ----------
        soc : float
            SOC of the rest state.
        dt : float
            Step [s].

        Returns
        -------
        control.StateSpace
            Discrete with sampling time ``dt``; states: the negative shells, the
            positive shells, then ``c_e``.
        """
        import control

        self._check_soc(soc)
        dt = self._check_dt(dt)
        state = self.initial_state(soc)
        ctx = self._context(state, dt)
        z, info = self._newton(state.z, ctx, 0.0, None, None)
        if z is None:
            raise PlantError(f"no rest solution at SOC {soc}: {info}", 0.0, "Newton iteration")
        AB, CD, _ = self._tangent(z, ctx)
        return control.ss(
            AB[:, :-1],
            AB[:, -1:],
            CD[:, :-1],
            CD[:, -1:],
            dt,
            inputs=["current"],
            outputs=list(OUTPUT_NAMES),
        )

    def simulate(
        self, current, dt: float = 1.0, soc0: float = 0.2, state: PlantState | None = None
    ):
        """Run a current profile with zero-order hold.

        Parameters
        ----------
        current : array_like
            One current per step [A], positive = charging.
        dt : float, optional
            Step length [s].
        soc0 : float, optional
            Initial SOC of the rest state (ignored when ``state`` is given).
        state : PlantState, optional
            Start from this state instead of rest at ``soc0``.

        Returns
        -------
        PlantTrajectory
        """
        current = np.asarray(current, dtype=float)
        if current.ndim != 1 or current.size == 0:
            raise ValueError(f"current must be a non-empty 1-D array, got shape {current.shape}")
        bad = np.flatnonzero(~np.isfinite(current))
        if bad.size:
            raise ValueError(f"current must be finite; entry {bad[0]} is {current[bad[0]]!r}")
        dt = self._check_dt(dt)
        if state is None:
            state = self.initial_state(soc0)
        outputs = [self.rest_outputs(state)]
        for value in current:
            state, out = self._step(state, dt, current=float(value))
            outputs.append(out)
        return PlantTrajectory.from_outputs(outputs, state)
