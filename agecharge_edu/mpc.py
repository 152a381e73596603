"""Shrinking-horizon MPC for ageing-aware charging, as a sequential convex program (§3.1).

The optimal control problem, eqs. (13)-(16), on the surrogate: choose ``n``
piecewise-constant currents over ``t_f`` to minimise the side-reaction loss

    sum_k alpha1 exp(alpha2 eta2_k)                                       (13)

subject to the surrogate's dynamics (12), current bounds (14), output bounds (15)
and the final SOC (16). The 1-s surrogate is lifted exactly over each interval
(``A^L``, ``sum_l A^l B``); the loss and the output bounds are evaluated at
``samples_per_interval`` midpoints of every interval, each standing for its share
of the interval's seconds (a midpoint quadrature of the 1-s sum).

Everything is affine in the decision variables except ``h(s)``. Each SCP iteration
linearises ``h`` around the previous SOC trajectory, keeps the exponential exact
(exponential cone; or, with ``loss_model="quadratic"``, takes its second-order model
around the previous ``eta2`` samples, a QP), limits the SOC change by a trust region, and solves the convex
subproblem with Clarabel. The problem is built once with ``cp.Parameter``s (DPP):
re-linearising, re-planning from a new state, and shrinking the horizon (the
elapsed intervals are masked out) only change parameter values.

Output bounds and the final SOC are soft, with an exact (l1) penalty, so that a
mismatch between plant and model never makes a plan infeasible; violations are
reported. A step is accepted only if it does not raise the true merit (the loss plus
the penalised violations, evaluated with the nonlinear ``h``), otherwise the trust
region shrinks. Stopping rule: an accepted step moves the SOC trajectory by less than
``tol_soc`` (default 1e-3), or lowers the merit by less than ``tol_merit`` (1e-4)
relative, or ``max_iterations`` is reached. Only the voltage and ``eta2`` rows of
``h`` are curved (``|h''| <= 41 V`` for this cell; the stoichiometries are affine in
``s``, ``tests/test_mpc.py``), so a final move of 1e-3 leaves at most 2e-5 V of
linearisation error, and the merit test has already priced it. Against IPOPT on the
same OCP the cost agrees to 1e-6-2e-4 relative with no constraint violated
(``python benchmarks/mpc_accuracy.py``; ``tests/test_mpc.py`` asserts 0.5 % and 1e-6).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
import scipy.sparse as sp

from .metrics import bound_violations
from .plant import OUTPUT_NAMES
from .problem import (
    ChargingProblem,
    quadrature,
    sample_offsets,
)
from .surrogate import Surrogate

__all__ = ["CLARABEL_OPTIONS", "LOSS_MODELS", "Plan", "ShrinkingHorizonMPC"]

#: The subproblem's models of the loss (eq. 13): ``"exp"`` exact (exponential cones),
#: ``"quadratic"`` its second-order Taylor model around the iterate (a QP, SQP-style).
LOSS_MODELS = ("exp", "quadratic")

#: Clarabel's settings for the SCP subproblems (:class:`ShrinkingHorizonMPC`'s default
#: ``solver_options``): the gap tolerances are looser than its defaults (1e-8), which
#: Clarabel approaches slowly on exponential cones. The static regularisation is
#: Clarabel's default (1e-8): at 1e-7, which the MPC used before, every KKT solve needed
#: many steps of iterative refinement, a third of a plan's time. On the 67-min plan from
#: rest ``python benchmarks/mpc_accuracy.py`` prints, for 1e-8 against 1e-7, a cost change
#: of -8e-10 relative and a median warm re-plan of 26.7 ms against 32.2 ms (-17 %; 3
#: repeats on a shared 2-core machine), and +5e-7 against Clarabel's default tolerances.
#: The MPC copies it: change a copy.
CLARABEL_OPTIONS = {
    "static_regularization_constant": 1e-8,
    "tol_gap_rel": 1e-5,
    "tol_gap_abs": 1e-6,
    "tol_feas": 1e-7,
    "tol_ktratio": 1e-5,
}


def _quadratic_loss(eta2, ns: int) -> dict:
    """The second-order model of eq. (13) in the eta2 samples, and its parameters.

    Around the iterate's samples ``ebar``, with ``E = exp(alpha2 ebar + log w)`` (0 for
    elapsed samples): ``exp(alpha2 e + log w) ~ E (1 + alpha2 (e - ebar)
    + alpha2^2 / 2 (e - ebar)^2)``, constants dropped: ``grad e + (root e - shift)^2``
    per sample with ``grad = alpha2 E``, ``root = sqrt(alpha2^2 E / 2)`` and
    ``shift = root ebar``, each a parameter times the variable (DPP).

    Parameters
    ----------
    eta2 : cvxpy.Variable, (ns,)
        The eta2 samples (tied to the outputs by equality rows).
    ns : int
        Number of samples.

    Returns
    -------
    dict
        ``loss`` (the expression) and the parameters ``grad``, ``root``, ``shift``.
    """
    grad = cp.Parameter(ns, name="loss_grad")
    root = cp.Parameter(ns, nonneg=True, name="loss_sqrt_curvature")
    shift = cp.Parameter(ns, name="loss_shift")
    loss = grad @ eta2 + cp.sum_squares(cp.multiply(root, eta2) - shift)
    return dict(loss=loss, grad=grad, root=root, shift=shift)


@dataclass(frozen=True, eq=False)
class Plan:
    """One MPC solution, from interval ``k`` to the end.

    Attributes
    ----------
    k : int
        First interval the plan decides (the elapsed ones are masked out).
    currents : ndarray, (n,)
        Planned current per interval [A]; entries before ``k`` are zero.
    steps : ndarray of int, (n,)
        Steps of ``dt`` per interval.
    predicted : PlantTrajectory
        The surrogate's 1-s prediction from the plan's initial state.
    q_loss_Ah : float
        Predicted loss over the remaining intervals (eq. 13 at every second).
    cost : float
        The sampled objective (eq. 13 at the quadrature points, nonlinear ``h``) of
        the accepted currents [A h].
    violation : dict
        Largest predicted bound violation per bounded output (and ``soc_final``).
    iterations : int
    status : str
        cvxpy's status of the last subproblem.
    solve_time_s : float
        Wall time of the whole plan.
    history : tuple of dict
        One entry per SCP iteration (0 is the initial guess): ``trust`` radius,
        SOC ``move``, true ``merit`` of the candidate, whether it was ``accepted``,
        the subproblem's ``status`` and ``compile_s``, cvxpy's compilation time of
        that solve [s] (0 for the guess): the first solve of a planner compiles
        :attr:`ShrinkingHorizonMPC.subproblem`, every later one only re-applies
        its parameters.
    """

    k: int
    currents: np.ndarray
    steps: np.ndarray
    predicted: object
    q_loss_Ah: float
    cost: float
    violation: dict
    iterations: int
    status: str
    solve_time_s: float
    history: tuple = ()

    @property
    def ok(self) -> bool:
        """True when the last subproblem was solved."""
        return self.status in ("optimal", "optimal_inaccurate")


class ShrinkingHorizonMPC:
    """The shrinking-horizon planner of eqs. (13)-(16) on a surrogate.

    Parameters
    ----------
    surrogate : Surrogate
    problem : ChargingProblem
    max_iterations : int
        SCP iterations per plan.
    tol_soc : float
        Stop when an accepted step moves the SOC trajectory by less than this.
    tol_merit : float
        Stop when an accepted step lowers the merit by less than this, relative.
    trust_soc : float
        Initial trust-region radius on the SOC trajectory.
    penalty : float
        Exact-penalty weight of bound and final-SOC violations, per sample and per
        0.01 of violation (0.001 for the final SOC), in units of the scaled loss
        (a typical charge's loss is about 1).
    solver : str
        cvxpy solver name (default Clarabel).
    solver_options : dict, optional
        Passed to the solver (default for Clarabel: :data:`CLARABEL_OPTIONS`).
    backoff : dict, optional
        ``{name: margin}``: the planner keeps each bounded output ``margin`` inside
        the problem's bound (a constraint back-off for the surrogate's error, e.g.
        :func:`agecharge_edu.validation.validation_backoff`); default none.
    real_time : bool
        False (default): every plan runs the full SCP to its stopping rule. True: the
        real-time iteration (Diehl, Bock & Schloeder 2005): a plan at ``k = 0`` (the
        start of a charge) runs the full SCP, every later plan exactly one SCP
        iteration, linearised around ``warm`` (the closed loop's previous plan, whose
        indices are absolute, so it is already shifted; without ``warm``, around the
        constant-current guess). The step is kept unless it
        raises the true merit (then ``warm`` is); the plan then is not converged, but
        the loop converges it over the following plans
        (``python benchmarks/rti.py`` measures the loss this costs).
    loss_model : {"exp", "quadratic"}
        The subproblem's model of the loss (eq. 13): ``"exp"`` (default) exact, one
        exponential cone per sample; ``"quadratic"`` its second-order Taylor model
        around the iterate's ``eta2`` samples (SQP-style), so each subproblem is a QP.
        The acceptance test prices the true merit either way, so both converge to the
        same plan (from rest 2e-6-6e-5 relative above IPOPT's cost at 60-140 min,
        ``python benchmarks/mpc_accuracy.py``); the QP takes 10-15 interior-point
        iterations instead of 16-26, a warm re-plan about 0.6 of the time, still
        about 20 ms (``python benchmarks/rti.py``).

    Attributes
    ----------
    bounds : dict
        The output bounds the planner imposes: the problem's, tightened by the
        back-off.
    subproblem : cvxpy.Problem
        The convex SCP subproblem, built once in the constructor with
        ``cp.Parameter``s (DPP, ``subproblem.is_dpp()``): every plan only sets
        parameter values and re-solves this object, so cvxpy compiles it on the
        first solve and afterwards only re-applies its cached parameter map
        (``subproblem.compilation_time``, and ``compile_s`` in :attr:`Plan.history`).
        Its ``size_metrics`` give the size of the problem.
    steps : ndarray of int
        Steps of ``dt`` per interval (``problem.interval_steps()``).
    real_time, loss_model : bool, str
        The constructor's settings.
    """

    def __init__(
        self,
        surrogate: Surrogate,
        problem: ChargingProblem,
        max_iterations: int = 8,
        tol_soc: float = 1e-3,
        tol_merit: float = 1e-4,
        trust_soc: float = 0.05,
        penalty: float = 100.0,
        solver: str = "CLARABEL",
        solver_options: dict | None = None,
        backoff: dict | None = None,
        real_time: bool = False,
        loss_model: str = "exp",
    ):
        if not isinstance(surrogate, Surrogate):
            raise ValueError("surrogate must be an agecharge_edu.surrogate.Surrogate")
        if not isinstance(problem, ChargingProblem):
            raise ValueError("problem must be a ChargingProblem")
        if abs(problem.dt - surrogate.dt) > 1e-12:
            raise ValueError(
                f"problem.dt ({problem.dt}) must equal the surrogate's dt ({surrogate.dt})"
            )
        if not isinstance(real_time, (bool, np.bool_)):
            raise ValueError(f"real_time must be True or False, got {real_time!r}")
        self.real_time = bool(real_time)
        if loss_model not in LOSS_MODELS:
            raise ValueError(f"loss_model must be one of {LOSS_MODELS}, got {loss_model!r}")
        self.loss_model = loss_model
        problem.check(surrogate.capacity_Ah)
        self.surrogate, self.problem = surrogate, problem
        self.backoff = dict(backoff or {})
        for name, margin in self.backoff.items():
            if name not in problem.output_bounds:
                raise ValueError(
                    f"backoff: {name!r} has no bound in the problem; use one of "
                    f"{tuple(problem.output_bounds)}"
                )
            if not (isinstance(margin, (int, float)) and 0.0 <= margin < 1.0):
                raise ValueError(f"backoff[{name!r}] must lie in [0, 1), got {margin!r}")
        self.bounds = {
            name: (
                None if lo is None else lo + self.backoff.get(name, 0.0),
                None if hi is None else hi - self.backoff.get(name, 0.0),
            )
            for name, (lo, hi) in problem.output_bounds.items()
        }
        self._offset, self._offset_1s = {}, {}
        self.max_iterations, self.tol_soc = int(max_iterations), float(tol_soc)
        self.tol_merit = float(tol_merit)
        if not (self.max_iterations >= 1 and self.tol_soc > 0 and self.tol_merit > 0):
            raise ValueError("max_iterations must be >= 1 and tol_soc, tol_merit > 0")
        self.trust_soc, self.penalty, self.solver = float(trust_soc), float(penalty), solver
        self.solver_options = (
            dict(CLARABEL_OPTIONS)
            if solver_options is None and solver == "CLARABEL"
            else dict(solver_options or {})
        )
        self._build()

    # ------------------------------------------------------------------
    def _build(self):
        sur, pb = self.surrogate, self.problem
        m = sur.model
        A, B, C, D = (np.asarray(M, float) for M in (m.A, m.B, m.C, m.D))
        nx, n, q = A.shape[0], pb.n_intervals, pb.samples_per_interval
        steps = pb.interval_steps()
        self.steps = steps
        cb = sur.capacity_Ah * 3600.0
        self._cb = cb
        # exact lifting over each distinct interval length, and the sample offsets
        lift = {}
        for L in np.unique(steps):
            powers = [np.eye(nx)]
            for _ in range(L):
                powers.append(A @ powers[-1])
            sums = [np.zeros((nx, 1))]
            for j in range(L):
                sums.append(sums[-1] + powers[j] @ B)
            offs = sample_offsets(L, q)
            lift[L] = dict(
                A=powers[L],
                B=sums[L],
                offs=offs,
                M=[C @ powers[j] for j in offs],
                N=[C @ sums[j] + D for j in offs],
            )
        self._lift = lift
        ns = n * q
        # sample bookkeeping: interval, offset, weight (seconds it stands for)
        self._s_int, self._s_off, self._s_w = quadrature(pb)
        # sample outputs are linear in (X[:, :n], I): constant sparse maps per output
        Mx = {name: sp.lil_matrix((ns, nx * n)) for name in OUTPUT_NAMES}
        Ni = {name: sp.lil_matrix((ns, n)) for name in OUTPUT_NAMES}
        Ps = sp.lil_matrix((ns, nx * n))
        Pi = sp.lil_matrix((ns, n))
        for s_idx in range(ns):
            i, r = self._s_int[s_idx], s_idx % q
            lf = lift[steps[i]]
            for o, name in enumerate(OUTPUT_NAMES):
                Mx[name][s_idx, i * nx : (i + 1) * nx] = lf["M"][r][o]
                Ni[name][s_idx, i] = lf["N"][r][o, 0]
            Ps[s_idx, i * nx] = 1.0  # SOC at the sample: interval start + charge so far
            Pi[s_idx, i] = lf["offs"][r] * pb.dt / cb
        self._Ps, self._Pi = Ps.tocsr(), Pi.tocsr()

        # --- variables and parameters -----------------------------------------
        Icur = cp.Variable(n, name="current")
        X = cp.Variable((nx, n + 1), name="state")
        # x0 placed in the column of interval k (zeros elsewhere): X[:, k] = x0
        self.x0_at = cp.Parameter((nx, n + 1), name="x0_at_k")
        self.live_x = cp.Parameter((nx, n), nonneg=True, name="live_states")
        self.live_s = cp.Parameter(ns, nonneg=True, name="live_samples")
        # masks the loss of elapsed samples inside the exponent: 0 live, -200 elapsed
        self.log_live_s = cp.Parameter(ns, name="log_live_samples")
        self.i_lo = cp.Parameter(n, name="i_lo")
        self.i_hi = cp.Parameter(n, name="i_hi")
        self.sbar = cp.Parameter(n, name="soc_ref")
        self.trust = cp.Parameter(nonneg=True, name="trust")
        used = ["eta2"] + [k for k in self.bounds if k != "eta2"]
        self.G = {k: cp.Parameter(ns, name=f"dh_{k}") for k in used}  # dh/ds at s_bar
        self.c = {k: cp.Parameter(ns, name=f"h0_{k}") for k in used}  # h(s_bar) - dh s_bar
        self._Mx = {k: v.tocsr() for k, v in Mx.items()}
        self._Ni = {k: v.tocsr() for k, v in Ni.items()}
        xs = cp.vec(X[:, :n], order="F")
        s_samp = self._Ps @ xs + self._Pi @ Icur

        def output(name):
            return (
                self._Mx[name] @ xs
                + self._Ni[name] @ Icur
                + self.c[name]
                + cp.multiply(self.G[name], s_samp)
            )

        # Eq. (12) lifted: X[:, i+1] = live_i (A_L X[:, i] + B_L I_i) + x0 [i+1 = k]. Before
        # interval k the states are pinned to zero, X[:, k] is the estimate, after it the
        # dynamics hold; no row is ever empty, so no recompiling and no degenerate rows.
        cons = [X[:, 0] == self.x0_at[:, 0], Icur >= self.i_lo, Icur <= self.i_hi]  # eq. (14)
        for L, lf in lift.items():
            idx = np.flatnonzero(steps == L)
            step = lf["A"] @ X[:, idx] + lf["B"] @ cp.reshape(Icur[idx], (1, idx.size), order="F")
            cons.append(
                X[:, idx + 1] == cp.multiply(self.live_x[:, idx], step) + self.x0_at[:, idx + 1]
            )
        cons.append(cp.abs(X[0, :n] - self.sbar) <= self.trust)  # trust region on the SOC
        # loss, eq. (13), scaled to order one: each sample stands for w seconds
        self._scale = sur.alpha1 * np.exp(sur.alpha2 * -0.35) * steps.sum()  # a typical total [C]
        log_w = np.log(sur.alpha1 * self._s_w / pb.dt / self._scale)
        self._log_w = log_w
        if self.loss_model == "exp":  # eq. (13), exact: one exponential cone per sample
            loss = cp.sum(cp.exp(sur.alpha2 * output("eta2") + log_w + self.log_live_s))
        else:  # eq. (13), its second-order model around the iterate's eta2 samples
            eta2 = cp.Variable(ns, name="eta2")
            cons.append(eta2 == output("eta2"))
            self._quad = _quadratic_loss(eta2, ns)
            loss = self._quad["loss"]
        slack_terms = []
        self._slacks = {}
        for name, (lo, hi) in self.bounds.items():
            y = output(name)
            # slacks in units of 0.01 of the output (10 mV, 1 % of a stoichiometry)
            if hi is not None:
                sl = cp.Variable(ns, nonneg=True, name=f"slack_{name}_hi")
                cons.append(y <= hi + 0.01 * sl)  # eq. (15), softened
                slack_terms.append(cp.sum(cp.multiply(self.live_s, sl)))
            if lo is not None:
                sl = cp.Variable(ns, nonneg=True, name=f"slack_{name}_lo")
                cons.append(y >= lo - 0.01 * sl)
                slack_terms.append(cp.sum(cp.multiply(self.live_s, sl)))
        soc_slack = cp.Variable(nonneg=True, name="slack_soc_final")
        cons.append(X[0, n] >= pb.soc_final - 0.001 * soc_slack)  # eq. (16), softened
        penalty = self.penalty * (sum(slack_terms) + soc_slack)
        self.subproblem = cp.Problem(cp.Minimize(loss + penalty), cons)
        if not self.subproblem.is_dpp():  # pragma: no cover - a programming error
            raise RuntimeError("the MPC subproblem is not DPP")
        self._I, self._X = Icur, X
        self._used = used

    # ------------------------------------------------------------------
    def _soc_samples(self, s_start, currents):
        """SOC at interval starts (n+1) and at samples, from Coulomb counting."""
        charge = np.concatenate([[0.0], np.cumsum(currents * self.steps * self.problem.dt)])
        s_int = s_start + charge / self._cb
        s_samp = (
            s_int[self._s_int] + self._s_off * self.problem.dt * currents[self._s_int] / self._cb
        )
        return s_int, s_samp

    def initial_guess(self, soc: float, k: int = 0) -> np.ndarray:
        """A constant current from interval ``k`` that just reaches ``soc_final``."""
        remaining = self.steps[k:].sum() * self.problem.dt
        current = max(0.0, (self.problem.soc_final - soc) * self._cb / remaining)
        if self.problem.i_max_A is not None:
            current = min(current, self.problem.i_max_A)
        out = np.zeros(self.problem.n_intervals)
        out[k:] = max(current, self.problem.i_min_A)
        return out

    def _set_masks(self, x0, k):
        pb, n = self.problem, self.problem.n_intervals
        live = (np.arange(n) >= k).astype(float)
        x0_at = np.zeros((self._X.shape[0], n + 1))
        x0_at[:, k] = np.asarray(x0, dtype=float)
        self.x0_at.value = x0_at
        self.live_x.value = np.tile(live, (self._X.shape[0], 1))
        self.live_s.value = live[self._s_int]
        self.log_live_s.value = np.where(live[self._s_int] > 0, 0.0, -200.0)
        # without i_max the solver still needs a finite box: 4C, far above any optimum
        hi = 4.0 * self.surrogate.capacity_Ah if pb.i_max_A is None else pb.i_max_A
        self.i_lo.value = np.where(live > 0, pb.i_min_A, 0.0)
        self.i_hi.value = np.where(live > 0, hi, 0.0)
        return live

    def _linearise(self, s_samp):
        h, dh = self.surrogate.h(s_samp), self.surrogate.dh(s_samp)
        for name in self._used:
            o = OUTPUT_NAMES.index(name)
            self.G[name].value = dh[:, o]
            self.c[name].value = h[:, o] - dh[:, o] * s_samp + self._offset.get(name, 0.0)

    def _set_quadratic(self, ebar, live_s):
        """The quadratic model's parameters around the iterate's eta2 samples ``ebar``."""
        a = self.surrogate.alpha2
        E = live_s * np.exp(a * ebar + self._log_w)  # elapsed samples: weight 0
        root = np.sqrt(0.5 * a * a * E)
        self._quad["grad"].value = a * E
        self._quad["root"].value = root
        self._quad["shift"].value = root * ebar

    def _evaluate(self, x0, k, currents):
        """The true (nonlinear-``h``) sampled objective and merit of ``currents``."""
        n, nx = self.problem.n_intervals, self._X.shape[0]
        X = np.zeros((nx, n + 1))
        X[:, k] = x0
        for i in range(k, n):
            lf = self._lift[self.steps[i]]
            X[:, i + 1] = lf["A"] @ X[:, i] + lf["B"][:, 0] * currents[i]
        xs = X[:, :n].reshape(-1, order="F")
        live = (self._s_int >= k).astype(float)
        s_samp = self._Ps @ xs + self._Pi @ currents
        h = self.surrogate.h(s_samp)

        def out(name):
            o = OUTPUT_NAMES.index(name)
            offset = self._offset.get(name, 0.0)
            return self._Mx[name] @ xs + self._Ni[name] @ currents + h[:, o] + offset

        loss = float(np.sum(live * np.exp(self.surrogate.alpha2 * out("eta2") + self._log_w)))
        viol = 0.0
        for name, (lo, hi) in self.bounds.items():
            y = out(name)
            if hi is not None:
                viol += float(np.sum(live * np.maximum(y - hi, 0.0))) / 0.01
            if lo is not None:
                viol += float(np.sum(live * np.maximum(lo - y, 0.0))) / 0.01
        viol += max(0.0, self.problem.soc_final - X[0, n]) / 0.001
        self._eta2_last = out("eta2")  # the iterate's samples, for the quadratic model
        return loss, loss + self.penalty * viol

    def plan(
        self, x0, k: int = 0, warm: np.ndarray | None = None, output_offset: dict | None = None
    ) -> Plan:
        """Plan the currents of intervals ``k..n-1`` from the surrogate state ``x0``.

        With ``real_time`` and ``k >= 1`` this is one SCP iteration from ``warm``
        (a single solve); otherwise the full SCP.

        Parameters
        ----------
        x0 : array_like
            Surrogate state ``[s; x_bar]`` at the start of interval ``k``.
        k : int
            First interval to decide (0 at the start of the charge).
        warm : ndarray, optional
            Currents to start the SCP from (e.g. the previous plan); default a
            constant current that just reaches ``soc_final``.
        output_offset : dict, optional
            ``{name: offset}`` added to the surrogate's prediction of an output: an
            observer's estimated output disturbance (offset-free MPC, Pannocchia &
            Rawlings 2003), e.g. ``{"voltage": d}``. A number holds over the whole
            horizon; an array gives the offset at each second from the start of
            interval ``k`` (at least as many entries as seconds remain), e.g. an
            estimate that fades into a prior. Only parameter values change: no rebuild.

        Returns
        -------
        Plan
        """
        start = time.perf_counter()
        n = self.problem.n_intervals
        if not (isinstance(k, (int, np.integer)) and 0 <= k < n):
            raise ValueError(f"k must be an interval index in [0, {n - 1}], got {k!r}")
        x0 = np.asarray(x0, dtype=float)
        if x0.shape != (self._X.shape[0],) or not np.all(np.isfinite(x0)):
            raise ValueError(f"x0 must be {self._X.shape[0]} finite numbers, got shape {x0.shape}")
        self._offset, self._offset_1s = self._offsets_at_samples(output_offset or {}, k)
        live = self._set_masks(x0, k)
        guess = self.initial_guess(x0[0], k) if warm is None else np.asarray(warm, float).copy()
        guess[:k] = 0.0
        trust = self.trust_soc
        status, iterations = "not solved", 0
        best = guess
        loss, merit = self._evaluate(x0, k, best)
        best_eta2 = self._eta2_last  # the iterate's eta2 samples (the quadratic model's)
        solved_once = False
        history = [
            dict(
                iteration=0,
                trust=trust,
                move=0.0,
                merit=merit,
                accepted=True,
                status="guess",
                compile_s=0.0,
            )
        ]
        one_step = self.real_time and k > 0  # the real-time iteration
        for iterations in range(1, 2 if one_step else self.max_iterations + 1):
            s_int, s_samp = self._soc_samples(x0[0], best)
            self._linearise(s_samp)
            if self.loss_model == "quadratic":
                self._set_quadratic(best_eta2, live[self._s_int])
            self.sbar.value = live * s_int[:n]
            self.trust.value = trust
            try:
                with warnings.catch_warnings():  # an inaccurate solve shows in `status`
                    warnings.simplefilter("ignore", UserWarning)
                    self.subproblem.solve(
                        solver=self.solver, warm_start=True, **self.solver_options
                    )
                status = self.subproblem.status
            except cp.SolverError:
                status = "solver_error"
            compile_s = self.subproblem.compilation_time
            compile_s = float("nan") if compile_s is None else float(compile_s)
            if status not in ("optimal", "optimal_inaccurate"):
                history.append(
                    dict(
                        iteration=iterations,
                        trust=trust,
                        move=0.0,
                        merit=merit,
                        accepted=False,
                        status=status,
                        compile_s=compile_s,
                    )
                )
                if one_step or trust <= 10 * self.tol_soc:
                    break
                trust *= 0.5  # a smaller step is an easier subproblem
                continue
            solved_once = True
            new = np.asarray(self._I.value, dtype=float)
            new[:k] = 0.0
            new_loss, new_merit = self._evaluate(x0, k, new)
            s_new, _ = self._soc_samples(x0[0], new)
            move = float(np.max(np.abs(s_new - s_int)))
            accepted = new_merit <= merit * (1 + 1e-9)
            history.append(
                dict(
                    iteration=iterations,
                    trust=trust,
                    move=move,
                    merit=new_merit,
                    accepted=bool(accepted),
                    status=status,
                    compile_s=compile_s,
                )
            )
            if accepted:  # the true merit did not rise
                gain = merit - new_merit
                best, loss, merit = new, new_loss, new_merit
                best_eta2 = self._eta2_last
                if move < self.tol_soc or gain < self.tol_merit * merit:
                    break
                trust = min(2.0 * trust, 0.25) if move > 0.5 * trust else trust
            else:  # reject: the linearisation was trusted too far
                trust = 0.5 * min(trust, move)
                if trust < self.tol_soc:
                    break
        if solved_once and status not in ("optimal", "optimal_inaccurate"):
            status = "optimal_inaccurate"  # the last accepted iterate came from a solve
        cost = loss * self._scale / 3600.0
        predicted = self._predict(x0, k, best)
        return Plan(
            k=int(k),
            currents=best,
            steps=self.steps.copy(),
            predicted=predicted,
            q_loss_Ah=float(predicted.q_loss[-1]),
            cost=cost,
            violation=self._violations(predicted),
            iterations=iterations,
            status=status,
            solve_time_s=time.perf_counter() - start,
            history=tuple(history),
        )

    def _offsets_at_samples(self, output_offset: dict, k: int):
        """The offsets at the quadrature samples (for the OCP) and at every remaining
        second (for the reported violations)."""
        remaining = int(self.steps[k:].sum())
        start = np.concatenate([[0], np.cumsum(self.steps)])
        # seconds from the start of interval k to each sample (elapsed samples: 0)
        second = np.maximum(start[self._s_int] + self._s_off - start[k], 0)
        at_samples, at_seconds = {}, {}
        for name, value in output_offset.items():
            arr = np.asarray(value, dtype=float)
            if name not in OUTPUT_NAMES or arr.ndim > 1 or not np.all(np.isfinite(arr)):
                raise ValueError(
                    f"output_offset: {name!r}: {value!r} must be a finite offset (a number, or "
                    f"one per remaining second) of one of {OUTPUT_NAMES}"
                )
            if arr.ndim == 0:
                at_samples[name], at_seconds[name] = float(arr), float(arr)
                continue
            if arr.size < remaining:
                raise ValueError(
                    f"output_offset[{name!r}] needs an offset for each of the {remaining} "
                    f"remaining seconds, got {arr.size}"
                )
            at_samples[name], at_seconds[name] = arr[second], arr[:remaining]
        return at_samples, at_seconds

    def _predict(self, x0, k, currents):
        """The surrogate's exact 1-s prediction of the remaining intervals."""
        return self.surrogate.simulate(np.repeat(currents[k:], self.steps[k:]), x0=x0)

    def _violations(self, traj) -> dict:
        bounds, off = self.bounds, self._offset_1s
        series = {name: getattr(traj, name)[1:] + off.get(name, 0.0) for name in bounds}
        out = bound_violations(series, bounds)
        out["soc_final"] = max(0.0, self.problem.soc_final - float(traj.soc[-1]))
        return out
