"""Open-loop optimal charging on the DFN itself: the paper's benchmark (§4.2, Fig. 4).

The MPC's OCP, eqs. (13)-(16), posed on the DFN with its own loss ``Q_l`` (eq. 7). Exact
gradients come from forward sensitivities through the implicit stepper (:func:`sensitivities`,
``dz = -J^-1 (R_x dx + R_I dI)``); a sequential convex program (cvxpy + Clarabel) searches
on ``substeps`` steps per interval, and the optimum is judged on the 1-s DFN.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.result import ChargeResult
from agecharge_edu.config import deterministic
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.sensitivity import output_names, state_size, step_tangent
from agecharge_edu.plant.trajectory import OUTPUT_NAMES, PlantError

__all__ = [
    "ConvexSubproblem",
    "SCPSettings",
    "Sensitivities",
    "offline_dfn",
    "offline_dfn_star",
    "priced",
    "sensitivities",
]


@dataclass(frozen=True, eq=False)
class Sensitivities:
    """A DFN run of a piecewise-constant profile and its exact derivatives.

    Attributes
    ----------
    time : ndarray, (N + 1,)
        Time [s] at the end of each step (0 first).
    outputs : ndarray, (N, 6) or (N, 7)
        The six outputs (``OUTPUT_NAMES``) at the end of each step; on a thermal plant
        the temperature [K] after it as a seventh
        (:func:`~agecharge_edu.plant.sensitivity.output_names`).
    q_loss_Ah : float
    final_soc : float
    d_outputs : ndarray, (N, 6, n) or (N, 7, n)
        Derivatives of the outputs with respect to the ``n`` interval currents [1/A].
    d_q_loss : ndarray, (n,)
        Gradient of ``q_loss_Ah`` [A h / A].
    d_final_soc : ndarray, (n,)
    q_steps : ndarray, (N,)
        The loss increment of each step [A h].
    d_q_steps : ndarray, (N, n)
        Their gradients.
    """

    time: np.ndarray
    outputs: np.ndarray
    q_loss_Ah: float
    final_soc: float
    d_outputs: np.ndarray
    d_q_loss: np.ndarray
    d_final_soc: np.ndarray
    q_steps: np.ndarray
    d_q_steps: np.ndarray


def _step_lengths(durations_s, substeps: int):
    return [np.full(substeps, d / substeps) for d in durations_s]


def sensitivities(plant: DFN, currents, durations_s, soc0: float = 0.2, substeps: int = 1):
    """Simulate ``currents`` held for ``durations_s`` each, with forward sensitivities.

    On a thermal plant (``DFN(thermal=...)``) the temperature is a state of the
    tangent and the seventh output.

    Parameters
    ----------
    plant : DFN
    currents : array_like, (n,)
        Current of each interval [A], positive = charging.
    durations_s : array_like, (n,)
        Length of each interval [s].
    soc0 : float
        Initial SOC (rest).
    substeps : int
        Implicit-Euler steps per interval.

    Returns
    -------
    Sensitivities

    Raises
    ------
    PlantError
        If a step needs the plant's sub-stepping fallback: use more ``substeps``.
    """
    currents = np.asarray(currents, dtype=float)
    durations = np.asarray(durations_s, dtype=float)
    if currents.ndim != 1 or currents.shape != durations.shape:
        raise ValueError("currents and durations_s must be 1-D arrays of the same length")
    if not (np.all(np.isfinite(currents)) and np.all(durations > 0)):
        raise ValueError("currents must be finite and durations_s > 0")
    if not (isinstance(substeps, int) and substeps >= 1):
        raise ValueError(f"substeps must be a positive integer, got {substeps!r}")
    n = currents.size
    state = plant.initial_state(soc0)
    nn, rn = plant.mesh.negative, plant.mesh.particle_negative
    thermal = plant.thermal is not None
    S = np.zeros((state_size(plant), n))  # dx_k / dI (the temperature last, if thermal)
    unit = np.eye(n)  # d I_i / d I
    dq = np.zeros(n)
    times, outs, douts, qs, dqs = [0.0], [], [], [], []
    for i, (current, steps) in enumerate(
        zip(currents, _step_lengths(durations, substeps), strict=True)
    ):
        for dt in steps:
            _hold(plant, state)
            ctx = plant.step_context(state, float(dt))
            new, out = plant.step(state, float(current), float(dt))
            _hold(plant, state)
            if abs(new.time_s - state.time_s - dt) > 1e-9 or not _single_step(
                plant, new, ctx, current
            ):
                raise PlantError(
                    f"the step of {dt:.3g} s at {current:+.4g} A needed sub-steps; "
                    "sensitivities need more substeps",
                    state.time_s,
                    "Newton iteration",
                )
            live = slice(0, i + 1)  # only intervals up to i have influenced the state
            S[:, live], dy, dqk = step_tangent(plant, new.z, ctx, S[:, live], unit[i, live], state)
            full = np.zeros((dy.shape[0], n))
            full[:, live] = dy
            douts.append(full)
            row = np.zeros(n)
            row[live] = dqk
            dq += row
            dqs.append(row)
            qs.append(new.q_loss_Ah - state.q_loss_Ah)
            outs.append(np.append(out.vector, out.temperature_K) if thermal else out.vector)
            times.append(new.time_s)
            state = new
    return Sensitivities(
        time=np.array(times),
        outputs=np.array(outs),
        q_loss_Ah=float(state.q_loss_Ah),
        final_soc=float(state.soc),
        d_outputs=np.array(douts),
        d_q_loss=dq,
        d_final_soc=plant.soc_gradient() @ S[: nn * rn],  # SOC is linear in the shells
        q_steps=np.array(qs),
        d_q_steps=np.array(dqs),
    )


def priced(r: Sensitivities, loss, currents, durations_s, substeps, soc0, capacity_Ah):
    """``r`` with its loss replaced by a :class:`~agecharge_edu.surrogate.model.LossModel`'s.

    Returns
    -------
    Sensitivities
    """
    from dataclasses import replace

    lengths = np.concatenate(_step_lengths(np.asarray(durations_s, float), substeps))
    n, N = len(currents), lengths.size
    owner = np.repeat(np.arange(n), substeps)  # each step's interval
    step_current = np.asarray(currents, float)[owner]
    charge = np.concatenate([[0.0], np.cumsum(step_current * lengths)])[:-1]
    soc = soc0 + charge / (3600.0 * capacity_Ah)
    d_soc = np.zeros((N, n))  # d s_k / d I_j: the seconds of interval j before step k
    for k in range(1, N):
        d_soc[k] = d_soc[k - 1]
        d_soc[k, owner[k - 1]] += lengths[k - 1] / (3600.0 * capacity_Ah)
    eta2 = r.outputs[:, OUTPUT_NAMES.index("eta2")]
    q = loss.per_step_C(eta2, step_current, soc) * lengths / loss.dt / 3600.0  # [A h]
    d_exp = loss.alpha2 * r.d_outputs[:, OUTPUT_NAMES.index("eta2"), :] + loss.c_soc * d_soc
    d_exp[np.arange(N), owner] += loss.c_current
    dq = q[:, None] * d_exp
    return replace(r, q_steps=q, d_q_steps=dq, q_loss_Ah=float(q.sum()), d_q_loss=dq.sum(axis=0))


def _hold(plant, state):
    """On a thermal plant, hold the parameters at ``state``'s temperature (its step's)."""
    if plant.thermal is not None:
        plant.set_temperature(state.temperature_K)


def _single_step(plant, new, ctx, current):
    """The converged unknowns solve the full step's residual (no sub-stepping)."""
    r = plant.residual(new.z, ctx, -current / plant.cell.electrode_area_m2)
    return bool(np.max(np.abs(r) / plant.newton_scale) < 1e-5)


# The final SOC is the charge's purpose: when the output bounds cannot all be met (the
# DFN's plating bound at short charge times), the l1 penalty trades them, not the SOC.
_SOC_WEIGHT = 100.0


class ConvexSubproblem:
    """The convex model of the DFN OCP around a profile, built once (DPP).

    Step ``k``'s loss is ``q_k exp(g_k . d / q_k)`` (the DFN's value and gradient at the
    iterate); outputs and the final SOC are linearised, the bounds soft, ``|d| <= trust``.

    Parameters
    ----------
    n : int
        Decision variables (intervals).
    n_steps : int
        DFN steps of a run.
    rows : list of tuple
        One ``(output index, sign, offset)`` per bound: ``sign * y + offset >= 0``.
    penalty : float
        Weight of the bounds' slacks (the final SOC's weighs 100 times more).
    causal : bool, optional
        Declare the Jacobians' causal (block lower triangular) sparsity.

    Attributes
    ----------
    d : cvxpy.Variable
        The step, the solution after :meth:`solve`.
    i_bar, lo, hi, log_q, G, trust, y, J, s_gap, g_s : cvxpy.Parameter
        The model's parameters (set ``G`` and ``J`` with :meth:`set_causal`).
    prob : cvxpy.Problem
    """

    def __init__(self, n, n_steps, rows, penalty, causal=True):
        import cvxpy as cp

        self._causal = None
        pattern = {}
        if causal:
            k, j = np.tril_indices(n_steps, 0, n)
            keep = j <= k // (n_steps // n)
            self._causal = (k[keep], j[keep])
            pattern = {"sparsity": self._causal}

        self.d = cp.Variable(n, name="step")
        self.i_bar = cp.Parameter(n, name="current")
        self.lo = cp.Parameter(n, name="i_lo")
        self.hi = cp.Parameter(n, name="i_hi")
        self.log_q = cp.Parameter(n_steps, name="log_q")
        self.G = cp.Parameter((n_steps, n), name="dlogq", **pattern)
        self.trust = cp.Parameter(nonneg=True, name="trust")
        self.y = [cp.Parameter(n_steps, name=f"y{j}") for j in range(len(rows))]
        self.J = [cp.Parameter((n_steps, n), name=f"J{j}", **pattern) for j in range(len(rows))]
        self.s_gap = cp.Parameter(name="soc_gap")
        self.g_s = cp.Parameter(n, name="dsoc")
        cons = [
            self.i_bar + self.d >= self.lo,
            self.i_bar + self.d <= self.hi,
            cp.abs(self.d) <= self.trust,
        ]
        slack_sum = 0
        for j in range(len(rows)):
            sl = cp.Variable(n_steps, nonneg=True)
            cons.append(self.y[j] + self.J[j] @ self.d + sl >= 0)  # margin >= 0, softened
            slack_sum = slack_sum + cp.sum(sl)
        s_sl = cp.Variable(nonneg=True)
        cons.append(self.s_gap + self.g_s @ self.d + s_sl >= 0)
        loss = cp.sum(cp.exp(self.G @ self.d + self.log_q))
        self.prob = cp.Problem(cp.Minimize(loss + penalty * (slack_sum + _SOC_WEIGHT * s_sl)), cons)
        if not self.prob.is_dpp():  # pragma: no cover - a programming error
            raise RuntimeError("the offline DFN subproblem is not DPP")

    def solve(self, **options):
        """Solve with Clarabel (cvxpy itself reads the sparse parameters densely)."""
        import warnings

        import cvxpy as cp

        with warnings.catch_warnings():
            warnings.filterwarnings(
                "ignore", "Reading from a sparse CVXPY expression", RuntimeWarning
            )
            self.prob.solve(solver=cp.CLARABEL, **options)

    def set_causal(self, param, dense):
        """Set a causal (block lower triangular) Jacobian parameter from its dense form."""
        from scipy.sparse import coo_array

        if self._causal is None:
            param.value = dense
            return
        param.value_sparse = coo_array((dense[self._causal], self._causal), shape=dense.shape)


@dataclass(frozen=True)
class SCPSettings:
    """The settings of :func:`offline_dfn`'s sequential convex program.

    Parameters
    ----------
    substeps : int
        DFN steps per interval during the optimisation.
    max_iterations : int
        SCP iterations at most.
    tol : float
        Stop when an accepted step lowers the merit by less than this, relative.
    penalty : float
        Weight of violations per 0.01 and step (the final SOC's: 100 times, per 0.001).
    """

    substeps: int = 2
    max_iterations: int = 25
    tol: float = 1e-3
    penalty: float = 100.0

    def __post_init__(self):
        if not (isinstance(self.max_iterations, int) and self.max_iterations >= 1):
            raise ValueError(
                f"max_iterations must be a positive integer, got {self.max_iterations!r}"
            )
        if not (self.tol > 0 and self.penalty > 0):
            raise ValueError(
                f"tol and penalty must be > 0, got tol={self.tol!r}, penalty={self.penalty!r}"
            )


#: Clarabel's options for the subproblem.
_SOLVER_OPTIONS = {"static_regularization_constant": 1e-7, "tol_gap_rel": 1e-6, "tol_feas": 1e-7}
#: The first trust radius [C] and the radius below which the search stops.
_TRUST_START, _TRUST_MIN = 0.5, 1e-4


def _bound_rows(problem: ChargingProblem, names=OUTPUT_NAMES) -> list:
    """``(output index, sign, offset)`` per output bound: margin ``sign * y + offset >= 0``.

    ``names``: the sensitivities' outputs (``plant.sensitivity.output_names``: on a
    thermal plant ``temperature_K`` too, so that its bound is one of the rows).
    """
    rows = []
    for name, (lo, hi_b) in problem.output_bounds.items():
        if name not in names:
            raise ValueError(
                f"problem: the offline DFN cannot bound {name!r} on this plant (its outputs "
                f"are {names}; a bound on temperature_K needs a thermal plant)"
            )
        o = names.index(name)
        if hi_b is not None:
            rows.append((o, -1.0, hi_b))
        if lo is not None:
            rows.append((o, 1.0, -lo))
    return rows


@dataclass(frozen=True, eq=False)
class _Point:
    """One DFN run of the SCP: currents [C], sensitivities, scaled margins and violation."""

    x: np.ndarray
    r: Sensitivities
    margins: list
    soc_gap: float
    viol: float


class _DFNProgram:
    """The DFN OCP in the SCP's variables: currents in C-rates, margins scaled."""

    def __init__(self, plant, problem, settings, loss):
        self.plant, self.problem, self.settings, self.loss = plant, problem, settings, loss
        self.durations = problem.interval_steps() * problem.dt
        self.one_c = plant.cell.nominal_capacity_Ah  # decision variables in C-rates
        self.rows = _bound_rows(problem, output_names(plant))
        hi = 4.0 * self.one_c if problem.i_max_A is None else problem.i_max_A
        self.lo_c, self.hi_c = problem.i_min_A / self.one_c, hi / self.one_c  # [C]

    def start(self, initial) -> np.ndarray:
        """The first currents [C]: ``initial`` [A] (default constant) clipped to the bounds."""
        problem, plant, n = self.problem, self.plant, self.problem.n_intervals
        if initial is None:
            c = (problem.soc_final - problem.soc0) * plant.capacity_Ah * 3600.0 / problem.t_final_s
            initial = np.full(n, c)
        initial = np.asarray(initial, dtype=float)
        if initial.shape != (n,) or not np.all(np.isfinite(initial)):
            raise ValueError(f"initial must hold {n} finite currents, got shape {initial.shape}")
        return np.clip(initial / self.one_c, self.lo_c, self.hi_c)

    def evaluate(self, xc) -> _Point:
        """Run the DFN with sensitivities at ``xc`` [C]."""
        problem, substeps, one_c = self.problem, self.settings.substeps, self.one_c
        r = sensitivities(self.plant, xc * one_c, self.durations, problem.soc0, substeps)
        if self.loss is not None:
            capacity = self.plant.capacity_Ah
            r = priced(r, self.loss, xc * one_c, self.durations, substeps, problem.soc0, capacity)
        margins = [(sign * r.outputs[:, o] + off) / 0.01 for o, sign, off in self.rows]
        soc_gap = (r.final_soc - problem.soc_final) / 0.001
        viol = sum(float(np.sum(np.maximum(-m, 0.0))) for m in margins)
        viol += _SOC_WEIGHT * max(-soc_gap, 0.0)
        return _Point(xc, r, margins, soc_gap, viol)

    def merit(self, point: _Point, q_ref: float) -> float:
        """The loss scaled by ``q_ref`` plus the penalised violations."""
        return point.r.q_loss_Ah / q_ref + self.settings.penalty * point.viol

    def linearise(self, sub: ConvexSubproblem, point: _Point, q_ref: float) -> None:
        """Set ``sub``'s parameters to the convex model around ``point``."""
        r, one_c = point.r, self.one_c
        q = np.maximum(r.q_steps, 1e-300)
        sub.i_bar.value = point.x
        sub.log_q.value = np.log(q / q_ref)
        sub.set_causal(sub.G, r.d_q_steps * one_c / q[:, None])
        for j, (o, sign, _) in enumerate(self.rows):
            sub.y[j].value = point.margins[j]
            sub.set_causal(sub.J[j], sign * r.d_outputs[:, o, :] * one_c / 0.01)
        sub.s_gap.value = point.soc_gap
        sub.g_s.value = r.d_final_soc * one_c / 0.001


def _trust_step(program, sub, point, merit, q_ref, trust):
    """Solve ``sub``, shrinking the trust radius until a step lowers the DFN's merit.

    Returns the accepted point and merit (None, None if none) and the next radius.
    """
    import cvxpy as cp

    while trust >= _TRUST_MIN:
        sub.trust.value = trust
        try:
            sub.solve(**_SOLVER_OPTIONS)
        except cp.SolverError:
            trust *= 0.5
            continue
        if sub.d.value is None:
            trust *= 0.5
            continue
        x_new = np.clip(point.x + sub.d.value, program.lo_c, program.hi_c)
        try:
            new = program.evaluate(x_new)
        except PlantError:
            trust *= 0.5
            continue
        merit_new = program.merit(new, q_ref)
        if merit_new < merit:
            step = float(np.max(np.abs(x_new - point.x)))
            trust = min(2.0 * trust, 1.0) if step > 0.9 * trust else trust
            return new, merit_new, trust
        trust *= 0.5
    return None, None, trust


@deterministic
def offline_dfn(
    plant: DFN,
    problem: ChargingProblem,
    initial=None,
    settings: SCPSettings | None = None,
    strategy: str = "offline-dfn",
    loss=None,
) -> ChargeResult:
    """Optimise the ``n`` interval currents on the DFN, open loop (the paper's DFN).

    Each SCP iteration builds a :class:`ConvexSubproblem` from one sensitivity run and
    accepts the step only if the DFN's true merit falls.

    Parameters
    ----------
    plant : DFN
    problem : ChargingProblem
    initial : array_like, optional
        Starting currents per interval [A]; default a constant current to ``soc_final``.
    settings : SCPSettings, optional
    strategy : str
        Name in the result.
    loss : LossModel, optional
        Optimise this loss model on the DFN's own outputs instead of the true loss.

    Returns
    -------
    ChargeResult
        The optimum on the 1-s DFN; ``info``: iterations, merits, ``Q_l`` and currents.
    """
    start = time.perf_counter()
    settings = SCPSettings() if settings is None else settings
    problem.check(plant.capacity_Ah)
    program = _DFNProgram(plant, problem, settings, loss)
    point, iterations, history, converged = _sequential_convex(program, initial)
    currents = point.x * program.one_c
    traj = plant.simulate(
        np.repeat(currents, problem.interval_steps()), dt=problem.dt, soc0=problem.soc0
    )
    return ChargeResult(
        strategy=strategy,
        gamma=None,
        problem=problem,
        trajectory=traj,
        soc_est=None,
        voltage_est=None,
        charge_time_s=float(traj.time[-1]),
        wall_time_s=time.perf_counter() - start,
        info=dict(
            iterations=iterations,
            merit_history=history,
            q_loss_opt_Ah=point.r.q_loss_Ah,
            violation_opt=point.viol * 0.01,
            currents=currents,
            converged=converged,
        ),
    )


def _sequential_convex(program: _DFNProgram, initial):
    """The SCP from ``initial``: last accepted point, iterations, merit history, converged."""
    settings, n = program.settings, program.problem.n_intervals
    point = program.evaluate(program.start(initial))
    q_ref = max(point.r.q_loss_Ah, 1e-12)
    merit = program.merit(point, q_ref)
    sub = ConvexSubproblem(n, point.r.q_steps.size, program.rows, settings.penalty)
    sub.lo.value, sub.hi.value = np.full(n, program.lo_c), np.full(n, program.hi_c)
    trust, history, iterations, accepted = _TRUST_START, [merit], 0, False
    for iterations in range(1, settings.max_iterations + 1):  # noqa: B007 - returned
        program.linearise(sub, point, q_ref)
        new, merit_new, trust = _trust_step(program, sub, point, merit, q_ref, trust)
        accepted = new is not None
        if not accepted:
            break
        gain = merit - merit_new
        point, merit = new, merit_new
        history.append(merit)
        if gain < settings.tol * merit:
            break
    return point, iterations, history, bool(accepted)


def offline_dfn_star(
    plant: DFN, problem: ChargingProblem, initial_currents, **kwargs
) -> ChargeResult:
    """The paper's DFN*: :func:`offline_dfn` started from a closed-loop profile.

    Parameters
    ----------
    plant, problem
        As :func:`offline_dfn`.
    initial_currents : ChargeResult or array_like
        A closed loop of the same problem, or its 1-s current; averaged per interval.
    **kwargs
        Passed to :func:`offline_dfn`.

    Returns
    -------
    ChargeResult
        Strategy ``"offline-dfn-star"``.
    """
    steps = problem.interval_steps()
    if isinstance(initial_currents, ChargeResult):
        applied = initial_currents.trajectory.current[1:]
    else:
        applied = np.asarray(initial_currents, float)
    if applied.shape != (steps.sum(),):
        raise ValueError(
            f"initial_currents must be a charge of the same problem: {steps.sum()} steps, "
            f"got {applied.shape}"
        )
    edges = np.concatenate([[0], np.cumsum(steps)])
    initial = np.array([applied[a:b].mean() for a, b in zip(edges[:-1], edges[1:], strict=True)])
    return offline_dfn(plant, problem, initial=initial, strategy="offline-dfn-star", **kwargs)
