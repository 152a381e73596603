"""The surrogate: a static SOC map ``h(s)`` plus linear dynamics, eq. (12) (paper §2.2).

A :class:`Surrogate` predicts the DFN's six outputs from the current::

    x_{k+1} = A x_k + B(s_k) phi(I_k)                 s_{k+1} = s_k + dt I_k / C_b  (eq. 9)
    y_k     = h(s_k) + C(s_k) x_k + D(s_k) phi(I_k)

``h`` is a cubic spline of the equilibrium outputs and ``(A, B, C, D)`` are local models
at the SOC points :attr:`Surrogate.schedule`, blended between them: one MIMO ARX model
for kind ``"paper"`` (eqs. 10-12, 24), the model of
:mod:`agecharge_edu.surrogate.scheduled` for ``"scheduled"``. ``I_k`` is held over
``(t_k, t_k + dt]``, ``s_k`` is the SOC at ``t_k`` and ``y_k`` the output at the end of
the step. :data:`LOSSES` are the loss models: eq. (13) (``"paper"``), its constants
fitted to the DFN (``"calibrated"``), and eq. (13) times ``exp(c_0 + c_I I + c_s s)``
(``"corrected"``).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from functools import cached_property

import control
import numpy as np
from scipy.interpolate import CubicSpline
from scipy.signal import lfilter

from agecharge_edu.plant.trajectory import OUTPUT_NAMES, PlantTrajectory
from agecharge_edu.surrogate.arx import ARXModel, lsim
from agecharge_edu.surrogate.scheduled import (
    ScheduledDesign,
    blend_curvatures,
    blend_slopes,
    blend_weights,
    input_features,
    input_slopes,
)

__all__ = [
    "LOSSES",
    "PAPER_ORDERS",
    "SURROGATE_KINDS",
    "ARXOrders",
    "LossModel",
    "Surrogate",
    "pulse_profile",
    "validation_profile",
]

#: The two surrogates: the paper's ARX and the SOC-scheduled model.
SURROGATE_KINDS = ("scheduled", "paper")
#: The loss models of :meth:`Surrogate.loss_per_step_C` (module docstring).
LOSSES = ("paper", "calibrated", "corrected")


@dataclass(frozen=True)
class ARXOrders:
    """Order matrices of the paper surrogate's ARX part (``nk = 0``: direct feed-through).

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


@dataclass(frozen=True)
class LossModel:
    r"""A model of the charge the side reaction takes per step: eq. (13), corrected.

    .. math::

       \mathrm{loss}_k = \alpha_1 \exp(\alpha_2 \eta_{2,k} + c_0 + c_I I_k + c_s s_k)

    [C per step], with :math:`\eta_{2,k}` at the end of step :math:`k`, :math:`I_k` its
    current and :math:`s_k` the SOC at its start; eq. (13) is ``c0 = c_current = c_soc = 0``.

    Attributes
    ----------
    name : str
        One of :data:`LOSSES`.
    alpha1, alpha2 : float
        [C per step], [1/V].
    c0, c_current, c_soc : float
        The correction: [-], [1/A], [-].
    dt : float
        The step [s].
    """

    name: str
    alpha1: float
    alpha2: float
    c0: float = 0.0
    c_current: float = 0.0
    c_soc: float = 0.0
    dt: float = 1.0

    def exponent(self, eta2, current=0.0, soc=0.0):
        """``alpha2 eta2 + c0 + c_current I + c_soc s``."""
        exponent = self.alpha2 * np.asarray(eta2, dtype=float) + self.c0
        if self.c_current or self.c_soc:
            exponent = (
                exponent
                + self.c_current * np.asarray(current, float)
                + self.c_soc * np.asarray(soc, float)
            )
        return exponent

    def per_step_C(self, eta2, current=0.0, soc=0.0):
        """The charge lost per step of ``dt`` [C]."""
        return self.alpha1 * np.exp(self.exponent(eta2, current, soc))


def validation_profile(plant, dt: float = 1.0) -> np.ndarray:
    """A 100-min charging current from SOC 0.2 to 0.9, unlike the excitation (Fig. 3).

    ``I(t) = I0 (0.35 + 0.65 exp(-t / 40 min))``, ``I0`` to deliver the charge exactly.
    """
    n = int(round(6000.0 / dt))
    t = np.arange(n) * dt
    shape = 0.35 + 0.65 * np.exp(-t / 2400.0)
    charge = 0.7 * plant.capacity_Ah * 3600.0
    return shape * charge / (shape.sum() * dt)


def pulse_profile(plant, dt: float = 1.0) -> np.ndarray:
    """A pulsed three-stage charge from SOC 0.2 to 0.9: the second validation profile.

    Pulses of 50 s with 10-s rests, at 1.5C up to SOC 0.45, 1C up to 0.7 and 0.5C up
    to 0.9.
    """
    c_nom, cap_As = plant.cell.nominal_capacity_Ah, plant.capacity_Ah * 3600.0
    on, off = int(round(50.0 / dt)), int(round(10.0 / dt))
    out, soc = [], 0.2
    for rate, stop in ((1.5, 0.45), (1.0, 0.7), (0.5, 0.9)):
        while soc < stop - 1e-12:
            pulse = min(on, int(np.ceil((stop - soc) * cap_As / (rate * c_nom * dt))))
            out += [rate * c_nom] * pulse + [0.0] * off
            soc += rate * c_nom * pulse * dt / cap_As
    return np.array(out[:-off])


def _blend_apply(W, M, v) -> np.ndarray:
    """``M(s_k) v_k`` for every ``k``: weights ``W`` (N, G), ``M`` (G, p, q), ``v`` (N, q)."""
    G, p, q = M.shape
    blended = (W @ M.reshape(G, p * q)).reshape(-1, p, q)
    return np.einsum("kpq,kq->kp", blended, v)


@dataclass(frozen=True, eq=False)
class Surrogate:
    """An identified surrogate: ``h(s)`` plus SOC-blended local models (module docstring).

    Attributes
    ----------
    kind : str
        One of :data:`SURROGATE_KINDS`.
    soc_grid, h_grid : ndarray
        Equilibrium outputs (rows) at each SOC of the grid.
    A : ndarray, (n, n)
        The state matrix of every local model.
    schedule : ndarray, (G,)
        SOC of each local model.
    B, C, D : ndarray
        The local models: ``B`` (G, n, m), ``C`` (G, 6, n), ``D`` (G, 6, m).
    input_scales_A : tuple of float
        The scales ``a`` of the ``asinh(I / a)`` inputs [A]; empty: ``phi(I) = I``.
    capacity_Ah, dt : float
        ``C_b`` of eq. (9) [A h]; the sampling time [s].
    alpha1, alpha2 : float
        Eq. (13): ``i02 a_s A_surf dt delta_n`` [C per step], ``-2 alpha_c2 F / (R T)`` [1/V].
    alpha1_fit, alpha2_fit : float
        The ``"calibrated"`` constants.
    loss_correction : tuple of float
        ``(c_0, c_I [1/A], c_s)`` of the ``"corrected"`` loss.
    j2_scale : float
        ``i02 / F`` [mol/(m^2 s)], so ``j2 = -j2_scale exp(alpha2 eta2)``.
    residual_std : ndarray, (6,)
        Standard deviation of the fit's residuals per output.
    arx, orders : ARXModel, ARXOrders or None
        The paper's ARX model and its orders (``kind="paper"``).
    design : ScheduledDesign or None
        The scheduled model's structure.
    description : str
        Cell, mesh and seed the surrogate was identified on.
    temperature_K : float or None
        The cell temperature it was identified (or blended) at [K]; None: unknown.
    error_range : dict or None
        ``{name: (over, under)}`` a planner backs off by, for a surrogate derived from
        validated ones; None: measured on demand
        (:func:`agecharge_edu.surrogate.validation.validation_error`).
    """

    kind: str
    soc_grid: np.ndarray
    h_grid: np.ndarray
    A: np.ndarray
    schedule: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    input_scales_A: tuple
    capacity_Ah: float
    dt: float
    alpha1: float
    alpha2: float
    alpha1_fit: float
    alpha2_fit: float
    loss_correction: tuple
    j2_scale: float
    residual_std: np.ndarray
    arx: ARXModel | None = None
    orders: ARXOrders | None = None
    design: ScheduledDesign | None = None
    description: str = ""
    temperature_K: float | None = None
    error_range: dict | None = field(default=None, repr=False)
    _spline: CubicSpline = field(init=False, repr=False)
    _schedule_key: tuple = field(init=False, repr=False)

    def __post_init__(self):
        if self.kind not in SURROGATE_KINDS:
            raise ValueError(f"kind must be one of {SURROGATE_KINDS}, got {self.kind!r}")
        G, n, m = np.shape(self.B)
        if np.shape(self.A) != (n, n) or np.shape(self.C) != (G, len(OUTPUT_NAMES), n):
            raise ValueError("A, B, C must be (n, n), (G, n, m) and (G, 6, n)")
        if np.shape(self.D) != (G, len(OUTPUT_NAMES), m) or np.shape(self.schedule) != (G,):
            raise ValueError("D must be (G, 6, m) and schedule (G,)")
        if m != 1 + len(self.input_scales_A):
            raise ValueError("the local models need one input per phi(I): 1 + len(input_scales_A)")
        T = self.temperature_K
        if T is not None and not (isinstance(T, (int, float)) and np.isfinite(T) and T > 0):
            raise ValueError(f"temperature_K must be a positive finite kelvin or None, got {T!r}")
        object.__setattr__(self, "_spline", CubicSpline(self.soc_grid, self.h_grid, axis=0))
        object.__setattr__(self, "_schedule_key", tuple(float(s) for s in self.schedule))

    @property
    def spline(self) -> CubicSpline:
        """The cubic spline through ``(soc_grid, h_grid)`` (read it, do not change it)."""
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
            1 for ``dh/ds``, 2 for the curvature ``h''(s)``, 3 and up as the spline's.

        Returns
        -------
        ndarray
            (6,) or (N, 6).
        """
        if not (isinstance(order, (int, np.integer)) and order >= 1):
            raise ValueError(f"order must be a positive integer, got {order!r}")
        return self._spline(np.asarray(soc, dtype=float), int(order))

    @property
    def scheduled(self) -> bool:
        """Whether the dynamics change with the SOC (more than one local model)."""
        return self.schedule.size > 1

    @property
    def nstates(self) -> int:
        """States of eq. (12): the SOC and the ``n`` states of the dynamics."""
        return 1 + self.A.shape[0]

    @property
    def input_names(self) -> tuple:
        """Names of the local models' inputs ``phi(I)``."""
        return ("current",) + tuple(f"asinh(I/{1e3 * a:.0f}mA)" for a in self.input_scales_A)

    def inputs(self, current) -> np.ndarray:
        """``phi(I)`` for each current (N, m)."""
        return input_features(current, self.input_scales_A)

    def input_slopes(self, current) -> np.ndarray:
        """``d phi / dI`` for each current (N, m)."""
        return input_slopes(current, self.input_scales_A)

    def weights(self, soc) -> np.ndarray:
        """The local models' blending weights at each SOC (N, G)."""
        if not self.scheduled:
            return np.ones((np.size(soc), 1))
        return blend_weights(soc, self._schedule_key)

    def weight_slopes(self, soc) -> np.ndarray:
        """The derivative of :meth:`weights` with respect to the SOC (N, G)."""
        if not self.scheduled:
            return np.zeros((np.size(soc), 1))
        return blend_slopes(soc, self._schedule_key)

    def weight_curvatures(self, soc) -> np.ndarray:
        """The second derivative of :meth:`weights` with respect to the SOC (N, G)."""
        if not self.scheduled:
            return np.zeros((np.size(soc), 1))
        return blend_curvatures(soc, self._schedule_key)

    def blend(self, soc) -> tuple:
        """``B(s), C(s), D(s)`` at one SOC: the blend of the local models there."""
        w = self.weights(float(soc))[0]
        return tuple(np.tensordot(w, M, axes=1) for M in (self.B, self.C, self.D))

    @cached_property
    def local_models(self) -> tuple:
        """Each local model's dynamics as a discrete ``control.StateSpace`` (output ``y - h``)."""
        return tuple(
            control.ss(
                self.A,
                self.B[g],
                self.C[g],
                self.D[g],
                self.dt,
                inputs=list(self.input_names),
                outputs=list(OUTPUT_NAMES),
            )
            for g in range(self.schedule.size)
        )

    @cached_property
    def lti(self) -> control.StateSpace:
        """The paper's FD-LTI part: the one local model of an unscheduled surrogate."""
        if self.scheduled:
            raise ValueError("a scheduled surrogate has one LTI model per SOC: use local_models")
        return self.local_models[0]

    @cached_property
    def model(self) -> control.StateSpace:
        """Eq. (12): state ``[s; x_bar]``, ``A = diag(1, A_bar)``, ``B = [dt/C_b; B_bar]``.

        Its output is ``y - h(s)``; the paper's surrogate only.
        """
        if self.scheduled or len(self.input_scales_A):
            raise ValueError(
                "eq. (12) is the paper's LTI surrogate; this one is scheduled on the SOC: "
                "use linearize(soc) or local_models"
            )
        return self._with_soc(self.B[0], np.zeros((len(OUTPUT_NAMES), 1)), self.C[0], self.D[0])

    def _with_soc(self, B_bar, C_soc, C_bar, D) -> control.StateSpace:
        """The state space of state ``[s; x_bar]``, input the current."""
        n = self.A.shape[0]
        A = np.zeros((n + 1, n + 1))
        A[0, 0] = 1.0
        A[1:, 1:] = self.A
        B = np.vstack([[[self.dt / (self.capacity_Ah * 3600.0)]], B_bar])
        C = np.hstack([C_soc, C_bar])
        return control.ss(
            A,
            B,
            C,
            D,
            self.dt,
            inputs=["current"],
            outputs=list(OUTPUT_NAMES),
            states=["soc"] + [f"x{k + 1}" for k in range(n)],
        )

    def linearize(self, soc: float) -> control.StateSpace:
        """The whole surrogate linearised at rest at ``soc``, input the current.

        State ``[s; x_bar]``, output matrix ``[dh/ds(soc), C(soc)]``, input gains
        ``B(soc) phi'(0)`` and ``D(soc) phi'(0)``.
        """
        if not (np.isfinite(soc) and 0.0 <= soc <= 1.0):
            raise ValueError(f"soc must lie in [0, 1], got {soc!r}")
        Bs, Cs, Ds = self.blend(soc)
        slope = self.input_slopes(0.0)[0]
        return self._with_soc(
            (Bs @ slope)[:, None], self.dh(float(soc))[:, None], Cs, (Ds @ slope)[:, None]
        )

    def relevant_states(self, outputs) -> np.ndarray:
        """The states (indices into ``[s; x_bar]``) that move any of ``outputs``.

        The SOC, every state an output reads, and every state those depend on through ``A``.
        """
        rows = [OUTPUT_NAMES.index(o) for o in outputs]
        need = np.any(np.abs(self.C[:, rows, :]) > 0, axis=(0, 1))
        coupled = np.abs(self.A) > 0
        while True:
            more = need | np.any(coupled[need], axis=0)
            if np.array_equal(more, need):
                break
            need = more
        return np.r_[0, 1 + np.flatnonzero(need)]

    @cached_property
    def fingerprint(self) -> str:
        """A hash of the surrogate's numbers (cache keys of what is computed from it)."""
        digest = hashlib.sha256(self.kind.encode() + self.description.encode())
        for arr in (self.A, self.B, self.C, self.D, self.h_grid, self.soc_grid, self.schedule):
            digest.update(np.ascontiguousarray(arr, dtype=float).tobytes())
        digest.update(np.array([self.capacity_Ah, *self.input_scales_A], dtype=float).tobytes())
        return digest.hexdigest()[:20]

    def rest_state(self, soc: float) -> np.ndarray:
        """The state ``[s; x_bar]`` of a cell at rest at ``soc`` (outputs ``h(soc)``).

        Parameters
        ----------
        soc : float
            State of charge in [0, 1].

        Returns
        -------
        ndarray, (n,)
            ``[soc, 0, ..., 0]`` with ``n = nstates``.
        """
        if not (np.isfinite(soc) and 0.0 <= soc <= 1.0):
            raise ValueError(f"soc must lie in [0, 1], got {soc!r}")
        x = np.zeros(self.nstates)
        x[0] = soc
        return x

    def _checked(self, current, x0, allow_empty):
        current = np.asarray(current, dtype=float)
        if (
            current.ndim != 1
            or not np.all(np.isfinite(current))
            or (current.size == 0 and not allow_empty)
        ):
            kind = "1-D array" if allow_empty else "non-empty 1-D array"
            raise ValueError(f"current must be a {kind} of finite amperes")
        x = np.asarray(x0, dtype=float)
        if x.shape != (self.nstates,) or not np.all(np.isfinite(x)):
            raise ValueError(f"x0 must be {self.nstates} finite numbers, got shape {x.shape}")
        return current, x

    def _run(self, current, x0, only=None):
        """States at every step start (N+1, nstates) and ``phi``, the blend weights.

        ``only`` (indices into ``x_bar``), with a diagonal ``A``: those states alone, the
        others zero (each state is its own recursion, so theirs are the same numbers).
        """
        soc = x0[0] + np.concatenate([[0.0], np.cumsum(current)]) * self.dt / (
            self.capacity_Ah * 3600.0
        )  # eq. (9)
        phi = self.inputs(current)
        W = self.weights(soc[:-1])
        poles = np.diag(self.A)
        diagonal = np.array_equal(self.A, np.diag(poles))
        dyn = np.arange(poles.size) if only is None or not diagonal else np.asarray(only)
        drive = _blend_apply(W, self.B[:, dyn], phi)  # B(s_k) phi(I_k), its rows dyn
        states = np.zeros((current.size + 1, self.nstates))
        states[:, 0] = soc
        states[0, 1:] = x0[1:]
        if diagonal:  # one first-order recursion per state
            # the states that share a pole, filtered as one array (the same recursion each)
            for p in np.unique(poles[dyn]):
                cols = np.flatnonzero(poles[dyn] == p)  # in drive's columns
                decay = np.cumprod(np.full(current.size, p))[:, None]
                filtered = lfilter([1.0], [1.0, -p], drive[:, cols], axis=0)
                states[1:, 1 + dyn[cols]] = filtered + decay * x0[1 + dyn[cols]]
        else:  # the recursion itself, step by step (the paper's ARX: a handful of states)
            x = states[0, 1:]
            for k in range(current.size):
                x = self.A @ x + drive[k]
                states[k + 1, 1:] = x
        return states, phi, W

    def propagate(self, current, x0) -> np.ndarray:
        """The states ``[s; x_bar]`` from ``x0`` under a current profile, step by step.

        Parameters
        ----------
        current : array_like
            One current per step [A], positive = charging; may be empty.
        x0 : array_like, (n,)
            The state ``[s; x_bar]`` at the start, e.g. :meth:`rest_state`.

        Returns
        -------
        ndarray, (N+1, n)
            Row ``k`` is the state at ``t_k`` (row 0 is ``x0``).
        """
        current, x = self._checked(current, x0, allow_empty=True)
        if current.size == 0:
            return x[None, :].copy()
        return self._run(current, x)[0]

    def loss_model(self, loss: str = "paper") -> LossModel:
        """The loss model ``loss`` of :data:`LOSSES` with this surrogate's constants."""
        if loss == "paper":
            return LossModel("paper", self.alpha1, self.alpha2, dt=self.dt)
        if loss == "calibrated":
            return LossModel("calibrated", self.alpha1_fit, self.alpha2_fit, dt=self.dt)
        if loss == "corrected":
            c0, c_i, c_s = self.loss_correction
            return LossModel("corrected", self.alpha1, self.alpha2, c0, c_i, c_s, dt=self.dt)
        raise ValueError(f"loss must be one of {LOSSES}, got {loss!r}")

    def loss_per_step_C(self, eta2, loss: str = "paper", current=0.0, soc=0.0):
        """Charge lost per step [C] at overpotentials ``eta2`` (eq. 13's summand).

        Parameters
        ----------
        eta2 : array_like
            ``eta2`` at the end of each step [V].
        loss : {"paper", "calibrated", "corrected"}
            The loss model (:meth:`loss_model`).
        current, soc : array_like
            The step's current [A] and SOC at its start.
        """
        return self.loss_model(loss).per_step_C(eta2, current, soc)

    def simulate(self, current, soc0: float = 0.2, loss: str = "paper", x0=None):
        """Open-loop prediction of a current profile, aligned like the plant's.

        Parameters
        ----------
        current : array_like
            One current per step [A], positive = charging.
        soc0 : float
            Initial SOC of a start from rest (``x_bar = 0``).
        loss : str
            Which of :data:`LOSSES` gives ``q_loss`` (default the paper's eq. 13).
        x0 : array_like, optional
            Start from this state ``[s; x_bar]`` instead (``soc0`` is then ignored).

        Returns
        -------
        PlantTrajectory
            Row 0 is the initial state; row ``k`` the prediction at the end of step ``k``.
        """
        if x0 is None:
            if not 0.0 <= soc0 <= 1.0:
                raise ValueError(f"soc0 must lie in [0, 1], got {soc0!r}")
            x0 = self.rest_state(soc0)
        current, x = self._checked(current, x0, allow_empty=False)
        if loss not in LOSSES:
            raise ValueError(f"loss must be one of {LOSSES}, got {loss!r}")
        soc, cols = self._outputs(current, x, OUTPUT_NAMES)
        y_eta2 = cols["eta2"]
        return PlantTrajectory(
            time=np.arange(current.size + 1) * self.dt,
            current=np.concatenate([[0.0], current]),
            soc=soc,
            j2=-self.j2_scale * np.exp(self.alpha2 * y_eta2),
            q_loss=self._q_loss(y_eta2, loss, current, soc),
            temperature_K=None
            if self.temperature_K is None
            else np.full(current.size + 1, float(self.temperature_K)),
            final_state=None,
            **cols,
        )

    def simulate_outputs(self, current, x0, names, loss: str = "paper") -> tuple:
        """Some outputs of :meth:`simulate`, the same numbers, the others not computed.

        Parameters
        ----------
        current : array_like
            One current per step [A], positive = charging.
        x0 : array_like
            The state ``[s; x_bar]`` at the start.
        names : sequence of str
            Outputs of :data:`~agecharge_edu.plant.trajectory.OUTPUT_NAMES`.
        loss : str
            Which of :data:`LOSSES` gives ``q_loss``.

        Returns
        -------
        soc : ndarray, (N+1,)
        outputs : dict
            ``{name: (N+1,)}`` for ``names`` and ``"eta2"``.
        q_loss : ndarray, (N+1,)
            The cumulative loss [Ah], as :meth:`simulate`'s.
        """
        names = tuple(dict.fromkeys(("eta2", *names)))
        unknown = [n for n in names if n not in OUTPUT_NAMES]
        if unknown:
            raise ValueError(f"names: {unknown} are not among {OUTPUT_NAMES}")
        current, x = self._checked(current, x0, allow_empty=False)
        if loss not in LOSSES:
            raise ValueError(f"loss must be one of {LOSSES}, got {loss!r}")
        soc, cols = self._outputs(current, x, names)
        return soc, cols, self._q_loss(cols["eta2"], loss, current, soc)

    def _outputs(self, current, x, names) -> tuple:
        """The SOC and the outputs ``names`` of a simulation (eq. 12), row 0 the initial one.

        A subset of the local models' output rows gives the same numbers in its columns
        as all of them (each column is its own blend and sum).
        """
        rows = [OUTPUT_NAMES.index(name) for name in names]
        y = np.empty((current.size + 1, len(rows)))
        if not self.scheduled and not self.input_scales_A:  # eq. (12) as one LTI model
            m = self.model
            A, B, C, D = (np.asarray(M, dtype=float) for M in (m.A, m.B, m.C, m.D))
            y[0] = (C @ x)[rows]
            y[1:] = lsim(A, B, C, D, current[:, None], x0=x)[0][:, rows]  # y_k = C x_k + D I_k
            soc = x[0] + np.concatenate([[0.0], np.cumsum(B[0, 0] * current)])
        else:
            only = None  # the states these outputs read (all for every output)
            if len(rows) < len(OUTPUT_NAMES):
                only = self.relevant_states(names)[1:] - 1
            states, phi, W = self._run(current, x, only)
            soc = states[:, 0]
            C, D = self.C[:, rows], self.D[:, rows]
            y[0] = _blend_apply(self.weights(soc[:1]), C, x[None, 1:])[0]
            y[1:] = _blend_apply(W, C, states[:-1, 1:]) + _blend_apply(W, D, phi)
        y[0] += self.h(soc[0])[rows]  # ... + h(s_k)
        y[1:] += self.h(soc[:-1])[:, rows]
        return soc, {name: y[:, k] for k, name in enumerate(names)}

    def _q_loss(self, eta2, loss, current, soc) -> np.ndarray:
        """The cumulative loss [Ah] of eq. (13) along a simulation's ``eta2``."""
        per_step = self.loss_per_step_C(eta2[1:], loss, current, soc[:-1])
        return np.concatenate([[0.0], np.cumsum(per_step / 3600.0)])

    def __str__(self) -> str:
        head = (
            f"Surrogate, {self.kind} ({self.description}): C_b = {self.capacity_Ah:.4f} Ah, "
            f"dt = {self.dt} s, {self.A.shape[0]} states + SOC"
        )
        if self.arx is not None:
            return f"{head}\n{self.arx}"
        taus = ", ".join(f"{t:g}" for t in self.design.time_constants_s)
        return (
            f"{head}\n{self.schedule.size} local models at SOC {self.schedule.min():g}..."
            f"{self.schedule.max():g}, poles at time constants {taus} s, inputs "
            f"{', '.join(self.input_names)}\nsimulation residual std: "
            + ", ".join(
                f"{n} {s:.3g}" for n, s in zip(OUTPUT_NAMES, self.residual_std, strict=True)
            )
        )
