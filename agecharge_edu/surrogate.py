"""The surrogate: a static SOC map ``h(s)`` plus a MIMO ARX model (paper §2.2).

Two-phase identification on the DFN plant (Khalik et al. 2021):

1. ``h(s)``: the equilibrium (zero-current) value of each of the six outputs
   ``[voltage, eta2, sn_surf, sp_surf, ce0, ceL]`` over the SOC range, as a cubic
   spline, so that both ``h`` and ``dh/ds`` are smooth;
2. an ARX model, eqs. (10)-(11), fitted to ``y - h(s)`` from a seeded, designed
   excitation of charging currents over the SOC range.

Time indexing follows eqs. (9) and (12): at sample ``k`` the current ``I_k`` is
held over ``(t_k, t_k + dt]``, ``s_k`` is the SOC at ``t_k``, and ``y_k`` is the
plant's output at the end of that interval (implicit Euler puts the ohmic response
to ``I_k`` there), so ``y_k = C x_k + D I_k + h(s_k)``.

The paper's loss model, eq. (13), ``alpha1 exp(alpha2 eta2_k)`` per step, replaces
the integral of ``j2`` over the negative electrode by ``j2(delta_n) delta_n``. On
this cell that over-predicts the DFN's loss by a factor of 1.7 (0.5C) to 3 (1.6C),
because ``j2`` peaks at the separator. The surrogate therefore also carries a
calibrated pair (``alpha1_fit``, ``alpha2_fit``) of the same exponential form,
least-squares fitted to the DFN's loss rate against its ``eta2(delta_n)`` on the
identification data. Predictions use the paper's pair by default (it is what the
paper's optimal control problem minimises); ``loss_model="calibrated"`` selects
the other. Lecture 02 compares both.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass, field
from functools import cached_property

import control
import numpy as np
from scipy.interpolate import CubicSpline

from ._version import __version__
from .arx import ARXModel, fit_arx, lsim
from .constants import F, R
from .dfn import DFN
from .plant import OUTPUT_NAMES, PlantError, PlantTrajectory
from .storage import atomic_write, cache_dir

__all__ = [
    "PAPER_ORDERS",
    "ARXOrders",
    "IdentificationData",
    "Surrogate",
    "collect_data",
    "excitation",
    "identify",
    "validation_profile",
]

_CACHE_FORMAT = 1


@dataclass(frozen=True)
class ARXOrders:
    """Order matrices of the surrogate's ARX part (``nk = 0``: direct feed-through).

    Parameters
    ----------
    na : tuple of tuples of int, 6 x 6
    nb : tuple of int, length 6
    """

    na: tuple
    nb: tuple

    def __post_init__(self):
        na = np.asarray(self.na)
        nb = np.asarray(self.nb)
        ny = len(OUTPUT_NAMES)
        if na.shape != (ny, ny):
            raise ValueError(f"na must be {ny} x {ny}, got shape {na.shape}")
        if nb.shape != (ny,):
            raise ValueError(f"nb must have {ny} entries, got shape {nb.shape}")
        for name, arr in (("na", na), ("nb", nb)):
            if np.any(arr < 0) or not np.all(np.mod(arr, 1) == 0):
                raise ValueError(f"{name} must hold integers >= 0, got {arr.tolist()}")
        object.__setattr__(self, "na", tuple(tuple(int(v) for v in row) for row in na))
        object.__setattr__(self, "nb", tuple(int(v) for v in nb))


#: The paper's eq. (24), rows and columns ordered as ``OUTPUT_NAMES``.
PAPER_ORDERS = ARXOrders(
    na=(
        (0, 1, 1, 1, 1, 1),
        (0, 1, 1, 1, 0, 1),
        (0, 1, 1, 0, 1, 0),
        (0, 1, 0, 2, 1, 0),
        (0, 1, 1, 0, 1, 1),
        (0, 1, 0, 1, 1, 1),
    ),
    nb=(2, 2, 2, 2, 1, 1),
)


def excitation(plant: DFN, seed: int = 0, dt: float = 1.0, n_experiments: int = 4):
    """The designed identification input: seeded random charging staircases.

    Each experiment starts at rest at a random SOC in [0.1, 0.3] and holds random
    current levels for 20-240 s until the SOC reaches 0.95. Levels are uniform up
    to 2C below SOC 0.6, with the ceiling falling to 0.3C at SOC 0.95 (as fast
    charges do near full), and one level in six is a rest. :func:`identify` cuts
    an experiment short if it drives the plant to a physical limit.

    Returns
    -------
    soc0 : list of float
    currents : list of ndarray
        One current per step [A], per experiment.
    """
    rng = np.random.default_rng(seed)
    c_nom = plant.cell.nominal_capacity_Ah
    cap_As = plant.capacity_Ah * 3600.0
    socs, currents = [], []
    for _ in range(n_experiments):
        s0 = float(rng.uniform(0.1, 0.3))
        s, segs = s0, []
        while s < 0.95:
            hold = int(rng.integers(20, 241))
            ceiling = 2.0 - 1.7 * min(1.0, max(0.0, (s - 0.6) / 0.35))
            level = 0.0 if rng.random() < 1 / 6 else float(rng.uniform(0.05, ceiling)) * c_nom
            segs.append(np.full(max(1, int(round(hold / dt))), level))
            s += level * hold / cap_As
        socs.append(s0)
        currents.append(np.concatenate(segs))
    return socs, currents


def validation_profile(plant: DFN, dt: float = 1.0) -> np.ndarray:
    """A 100-min charging current from SOC 0.2 to 0.9, unlike the excitation.

    A smooth, decaying current ``I(t) = I0 (0.35 + 0.65 exp(-t / 40 min))`` scaled to
    deliver the charge exactly: the shape of an ageing-aware optimal profile, not
    a staircase.
    """
    n = int(round(6000.0 / dt))
    t = np.arange(n) * dt
    shape = 0.35 + 0.65 * np.exp(-t / 2400.0)
    charge = 0.7 * plant.capacity_Ah * 3600.0
    return shape * charge / (shape.sum() * dt)


def _coulomb(soc0, current, dt, capacity_Ah):
    """SOC at the start of each sample, eq. (9)."""
    return soc0 + np.concatenate([[0.0], np.cumsum(current)[:-1]]) * dt / (capacity_Ah * 3600.0)


@dataclass(frozen=True, eq=False)
class Surrogate:
    """The identified surrogate model of eq. (12) plus ``h(s)``.

    Attributes
    ----------
    arx : ARXModel
        The FD-LTI part, fitted on ``y - h(s)``.
    soc_grid, h_grid : ndarray
        Equilibrium outputs (rows) at each SOC of the grid.
    capacity_Ah : float
        ``C_b`` of eq. (9) [A h].
    dt : float
        Sampling time [s].
    alpha1, alpha2 : float
        The paper's loss constants: ``alpha1 = i02 a_s A_surf dt delta_n`` [C per
        step] and ``alpha2 = -2 alpha_c2 F / (R T)`` [1/V].
    alpha1_fit, alpha2_fit : float
        The same form fitted to the DFN's loss rate on the identification data.
    j2_scale : float
        ``i02 / F`` [mol/(m^2 s)], so ``j2 = -j2_scale exp(alpha2 eta2)``.
    orders : ARXOrders
    description : str
        Cell, mesh and seed the surrogate was identified on.
    """

    arx: ARXModel
    soc_grid: np.ndarray
    h_grid: np.ndarray
    capacity_Ah: float
    dt: float
    alpha1: float
    alpha2: float
    alpha1_fit: float
    alpha2_fit: float
    j2_scale: float
    orders: ARXOrders
    description: str = ""
    _spline: CubicSpline = field(init=False, repr=False)

    def __post_init__(self):
        object.__setattr__(self, "_spline", CubicSpline(self.soc_grid, self.h_grid, axis=0))

    # -- the static map -------------------------------------------------------
    @property
    def spline(self) -> CubicSpline:
        """The cubic spline through ``(soc_grid, h_grid)`` that :meth:`h` and :meth:`dh`
        evaluate (read it, do not change it)."""
        return self._spline

    def h(self, soc):
        """Equilibrium outputs at ``soc``: shape (6,) for a scalar, (N, 6) for an array."""
        return self._spline(np.asarray(soc, dtype=float))

    def dh(self, soc, order: int = 1):
        """The derivative ``d^order h / ds^order`` at ``soc`` (same shapes as :meth:`h`).

        Parameters
        ----------
        soc : float or array_like
        order : int
            1 (default) for ``dh/ds``, the EKF's and the MPC's linearisation; 2 for
            the curvature ``h''(s)`` that bounds the MPC's linearisation error; 3 is
            piecewise constant (``h`` is a cubic spline) and higher orders are zero.

        Returns
        -------
        ndarray
            Shape (6,) for a scalar ``soc``, (N, 6) for an array.
        """
        if not (isinstance(order, (int, np.integer)) and order >= 1):
            raise ValueError(f"order must be a positive integer, got {order!r}")
        return self._spline(np.asarray(soc, dtype=float), int(order))

    # -- linear parts -----------------------------------------------------------
    def rest_state(self, soc: float) -> np.ndarray:
        """The state ``[s; x_bar]`` of eq. (12) of a cell at rest at ``soc``.

        At rest the ARX part is empty (``x_bar = 0``) and the outputs are ``h(soc)``
        exactly: the state a charge from rest starts from, for :meth:`simulate`,
        :meth:`propagate` and the MPC.

        Parameters
        ----------
        soc : float
            State of charge in [0, 1].

        Returns
        -------
        ndarray, (n,)
            ``[soc, 0, ..., 0]`` with ``n = model.nstates``.
        """
        if not (np.isfinite(soc) and 0.0 <= soc <= 1.0):
            raise ValueError(f"soc must lie in [0, 1], got {soc!r}")
        x = np.zeros(self.model.nstates)
        x[0] = soc
        return x

    def propagate(self, current, x0) -> np.ndarray:
        """The states of eq. (12) from ``x0`` under a current profile, step by step.

        The exact 1-s recursion ``x_{k+1} = A x_k + B I_k`` (the SOC row is eq. (9),
        Coulomb counting), e.g. to take a plan's own prediction to the state at a
        later interval. :meth:`simulate` gives the outputs of the same run.

        Parameters
        ----------
        current : array_like
            One current per step [A], positive = charging; may be empty.
        x0 : array_like, (n,)
            The state ``[s; x_bar]`` at the start, e.g. :meth:`rest_state`.

        Returns
        -------
        ndarray, (N+1, n)
            Row ``k`` is the state at ``t_k`` (row 0 is ``x0``, the last row the
            state after the last step).
        """
        current = np.asarray(current, dtype=float)
        if current.ndim != 1 or not np.all(np.isfinite(current)):
            raise ValueError("current must be a 1-D array of finite amperes")
        m = self.model
        A, B = np.asarray(m.A), np.asarray(m.B)[:, 0]
        x = np.asarray(x0, dtype=float)
        if x.shape != (A.shape[0],) or not np.all(np.isfinite(x)):
            raise ValueError(f"x0 must be {A.shape[0]} finite numbers, got shape {x.shape}")
        states = np.empty((current.size + 1, A.shape[0]))
        states[0] = x
        for k, cur in enumerate(current):
            x = A @ x + B * cur
            states[k + 1] = x
        return states

    @cached_property
    def lti(self) -> control.StateSpace:
        """The FD-LTI part (ARX realisation) as a discrete ``control.StateSpace``."""
        return self.arx.to_statespace(self.dt)

    @cached_property
    def model(self) -> control.StateSpace:
        """Eq. (12): state ``[s; x_bar]``, ``A = diag(1, A_bar)``, ``B = [dt/C_b; B_bar]``.

        Its output is ``y - h(s)``: add :meth:`h` of the first state to get ``y``.
        """
        lti = self.lti
        n = lti.nstates
        A = np.zeros((n + 1, n + 1))
        A[0, 0] = 1.0
        A[1:, 1:] = lti.A
        B = np.vstack([[[self.dt / (self.capacity_Ah * 3600.0)]], lti.B])
        C = np.hstack([np.zeros((lti.noutputs, 1)), lti.C])
        return control.ss(
            A,
            B,
            C,
            lti.D,
            self.dt,
            inputs=["current"],
            outputs=list(OUTPUT_NAMES),
            states=["soc"] + [f"x{k + 1}" for k in range(n)],
        )

    def linearize(self, soc: float) -> control.StateSpace:
        """Eq. (12) linearised at ``soc``: output matrix ``[dh/ds(soc), C_bar]``.

        The small-signal model of the whole surrogate around a rest state, the
        matrix the EKF uses; compare it with :meth:`agecharge_edu.dfn.DFN.linearize`.
        """
        m = self.model
        C = m.C.copy()
        C[:, 0] = self.dh(float(soc))
        return control.ss(m.A, m.B, C, m.D, self.dt, inputs=m.input_labels, outputs=m.output_labels)

    def loss_per_step_C(self, eta2, loss_model: str = "paper"):
        """Charge lost per step [C] for overpotentials ``eta2`` (eq. 13's summand)."""
        if loss_model == "paper":
            a1, a2 = self.alpha1, self.alpha2
        elif loss_model == "calibrated":
            a1, a2 = self.alpha1_fit, self.alpha2_fit
        else:
            raise ValueError(f"loss_model must be 'paper' or 'calibrated', got {loss_model!r}")
        return a1 * np.exp(a2 * np.asarray(eta2))

    def simulate(self, current, soc0: float = 0.2, loss_model: str = "paper", x0=None):
        """Open-loop prediction of a current profile, aligned like the plant's.

        Parameters
        ----------
        current : array_like
            One current per step [A], positive = charging.
        soc0 : float
            Initial SOC of a start from rest (``x_bar = 0``).
        loss_model : {"paper", "calibrated"}
            Which loss constants give ``q_loss`` (default the paper's eq. 13).
        x0 : array_like, optional
            Start from this state ``[s; x_bar]`` of eq. (12) instead (``soc0`` is
            then ignored), e.g. an observer's estimate.

        Returns
        -------
        PlantTrajectory
            Row 0 is the initial state (``h(soc0)`` at rest); row ``k`` is the
            prediction at the end of step ``k``; ``j2`` and ``q_loss`` are
            predicted from ``eta2``.
        """
        current = np.asarray(current, dtype=float)
        if current.ndim != 1 or current.size == 0 or not np.all(np.isfinite(current)):
            raise ValueError("current must be a non-empty 1-D array of finite amperes")
        m = self.model
        A, B, C, D = (np.asarray(M, dtype=float) for M in (m.A, m.B, m.C, m.D))
        if x0 is None:
            if not 0.0 <= soc0 <= 1.0:
                raise ValueError(f"soc0 must lie in [0, 1], got {soc0!r}")
            x = self.rest_state(soc0)
        else:
            x = np.asarray(x0, dtype=float).copy()
            if x.shape != (A.shape[0],) or not np.all(np.isfinite(x)):
                raise ValueError(f"x0 must be {A.shape[0]} finite numbers, got shape {x.shape}")
        self.loss_per_step_C(0.0, loss_model)  # validates loss_model before the loop
        y = np.empty((current.size + 1, C.shape[0]))
        y[0] = C @ x
        y[1:] = lsim(A, B, C, D, current[:, None], x0=x)[0]  # eq. (12): y_k = C x_k + D I_k
        soc = x[0] + np.concatenate([[0.0], np.cumsum(B[0, 0] * current)])
        y[0] += self.h(soc[0])  # ... + h(s_k)
        y[1:] += self.h(soc[:-1])
        loss = self.loss_per_step_C(y[1:, 1], loss_model) / 3600.0
        cols = {name: y[:, k] for k, name in enumerate(OUTPUT_NAMES)}
        return PlantTrajectory(
            time=np.arange(current.size + 1) * self.dt,
            current=np.concatenate([[0.0], current]),
            soc=soc,
            j2=-self.j2_scale * np.exp(self.alpha2 * y[:, 1]),
            q_loss=np.concatenate([[0.0], np.cumsum(loss)]),
            final_state=None,
            **cols,
        )

    def __str__(self) -> str:
        return (
            f"Surrogate ({self.description}): C_b = {self.capacity_Ah:.4f} Ah, dt = {self.dt} s, "
            f"{self.lti.nstates} ARX states + SOC\n{self.arx}"
        )


# ---------------------------------------------------------------------------
# Identification
# ---------------------------------------------------------------------------


def _equilibrium_map(plant: DFN, n: int = 201):
    """Phase 1: the six outputs at rest over SOC 0..1."""
    soc = np.linspace(0.0, 1.0, n)
    rows = [plant.rest_outputs(plant.initial_state(float(s))).vector for s in soc]
    return soc, np.array(rows)


def _cache_key(plant: DFN, orders: ARXOrders, dt: float, seed: int) -> str:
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
    text = repr((cell, fns, plant.mesh, orders, float(dt), int(seed), _CACHE_FORMAT, __version__))
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def _save(path, **arrays):
    """Write the identified surrogate's arrays (atomically, into the cache folder)."""
    os.makedirs(os.path.dirname(path), exist_ok=True)
    atomic_write(path, lambda tmp: np.savez(tmp, **arrays), suffix=".tmp.npz")


@dataclass(frozen=True, eq=False)
class IdentificationData:
    """Plant data for identification: phase 1's equilibrium map, phase 2's runs.

    Attributes
    ----------
    soc_grid, h_grid : ndarray
        SOC grid and the six equilibrium outputs at each point.
    soc0 : list of float
    currents : list of ndarray
        ``I_k`` of each experiment [A].
    residual_outputs : list of ndarray
        ``y_k - h(s_k)``, (N, 6) per experiment.
    eta2, loss_C : list of ndarray
        The DFN's ``eta2(delta_n)`` and its loss per step [C] (true integral).
    """

    soc_grid: np.ndarray
    h_grid: np.ndarray
    soc0: list
    currents: list
    residual_outputs: list
    eta2: list
    loss_C: list


def collect_data(plant: DFN, seed: int = 0, dt: float = 1.0) -> IdentificationData:
    """Run the two identification phases' experiments on ``plant``.

    Returns
    -------
    IdentificationData
    """
    soc_grid, h_grid = _equilibrium_map(plant)
    spline = CubicSpline(soc_grid, h_grid, axis=0)
    socs, currents = excitation(plant, seed, dt)
    us, ys, eta, rate = [], [], [], []
    for s0, cur in zip(socs, currents, strict=True):
        try:
            traj = plant.simulate(cur, dt=dt, soc0=s0)
        except PlantError as err:  # a limit (e.g. a full graphite surface): stop a minute early
            cur = cur[: max(60, int(err.time_s / dt) - 60)]
            traj = plant.simulate(cur, dt=dt, soc0=s0)
        s = _coulomb(s0, cur, dt, plant.capacity_Ah)
        us.append(cur)
        ys.append(traj.outputs[1:] - spline(s))
        eta.append(traj.eta2[1:])
        rate.append(np.diff(traj.q_loss) * 3600.0)
    return IdentificationData(soc_grid, h_grid, socs, us, ys, eta, rate)


def identify(
    plant: DFN | None = None,
    orders: ARXOrders = PAPER_ORDERS,
    dt: float = 1.0,
    seed: int = 0,
    cache: bool = True,
    data: IdentificationData | None = None,
) -> Surrogate:
    """Identify the surrogate of ``plant`` in two phases (``h(s)``, then the ARX).

    Parameters
    ----------
    plant : DFN, optional
        Default: ``DFN()`` (Chen2020 on the reduced default mesh).
    orders : ARXOrders
        Default: the paper's eq. (24).
    dt : float
        Sampling time [s].
    seed : int
        Seed of the excitation (:func:`excitation`).
    cache : bool
        Reuse (or store) the result in the cache folder
        (:func:`agecharge_edu.storage.cache_dir`: ``$AGECHARGE_CACHE``), keyed by cell, mesh,
        orders, dt, seed and package version.
    data : IdentificationData, optional
        Plant data from :func:`collect_data` (to fit several orders on one set).

    Returns
    -------
    Surrogate
    """
    plant = plant if plant is not None else DFN()
    if not isinstance(orders, ARXOrders):
        raise ValueError(f"orders must be an ARXOrders, got {type(orders).__name__}")
    path = os.path.join(cache_dir(), f"surrogate-{_cache_key(plant, orders, dt, seed)}.npz")
    cache = cache and data is None  # data from elsewhere is not what the key describes
    if cache and os.path.exists(path):
        try:
            return _load(path, plant, orders, dt, seed)
        except (OSError, KeyError, ValueError):
            pass  # a stale or damaged file: identify again and overwrite it
    data = data if data is not None else collect_data(plant, seed, dt)
    arx = fit_arx(
        data.currents,
        data.residual_outputs,
        np.array(orders.na),
        np.array(orders.nb),
        0,
        output_names=OUTPUT_NAMES,
        input_names=("current",),
    )
    soc_grid, h_grid = data.soc_grid, data.h_grid
    eta, rate = np.concatenate(data.eta2), np.concatenate(data.loss_C)
    keep = np.concatenate(data.currents) > 0
    # log(loss per step) = log(alpha1_fit) + alpha2_fit * eta2(delta_n): linear least squares
    slope, intercept = np.polyfit(eta[keep], np.log(rate[keep]), 1)
    if cache:
        _save(
            path,
            a=arx.a,
            b=arx.b,
            na=arx.na,
            nb=arx.nb,
            nk=arx.nk,
            residual_std=arx.residual_std,
            residuals=np.array(arx.residuals),
            n_samples=arx.n_samples,
            soc_grid=soc_grid,
            h_grid=h_grid,
            fit=np.array([np.exp(intercept), slope]),
        )
    return _build(plant, orders, dt, seed, arx, soc_grid, h_grid, np.exp(intercept), slope)


def _load(path, plant, orders, dt, seed):
    with np.load(path) as d:
        arx = ARXModel(
            d["na"],
            d["nb"],
            d["nk"],
            d["a"],
            d["b"],
            d["residual_std"],
            int(d["n_samples"]),
            OUTPUT_NAMES,
            ("current",),
            list(d["residuals"]),
        )
        a1, a2 = d["fit"]
        return _build(plant, orders, dt, seed, arx, d["soc_grid"], d["h_grid"], a1, a2)


def _build(plant, orders, dt, seed, arx, soc_grid, h_grid, a1_fit, a2_fit):
    cell = plant.cell
    side, neg = cell.side_reaction, cell.negative
    alpha1 = side.i02_A_m2 * neg.surface_area_m2_m3 * cell.electrode_area_m2 * dt * neg.thickness_m
    alpha2 = -2.0 * side.alpha_c2 * F / (R * cell.temperature_K)
    return Surrogate(
        arx=arx,
        soc_grid=np.asarray(soc_grid),
        h_grid=np.asarray(h_grid),
        capacity_Ah=plant.capacity_Ah,
        dt=float(dt),
        alpha1=float(alpha1),
        alpha2=float(alpha2),
        alpha1_fit=float(a1_fit),
        alpha2_fit=float(a2_fit),
        j2_scale=side.i02_A_m2 / F,
        orders=orders,
        description=f"{cell.name}, mesh {plant.mesh.negative}/{plant.mesh.separator}/"
        f"{plant.mesh.positive} r {plant.mesh.particle_negative}, seed {seed}",
    )
