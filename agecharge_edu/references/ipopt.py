"""An independent solution of the sampled OCP, eqs. (13)-(16), with CasADi and IPOPT.

The yardstick for :class:`agecharge_edu.charging.mpc.ShrinkingHorizonMPC`: the same
problem (:func:`agecharge_edu.charging.problem.quadrature`), built independently of the
MPC's lifting, linearisation and slacks, on the 1-s surrogate itself (``h(s)`` as an exact
CasADi B-spline) with hard bounds. :func:`evaluate` measures any current profile on it
with numpy. CasADi (a test extra) is imported on first use.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from agecharge_edu.charging.problem import ChargingProblem, quadrature
from agecharge_edu.metrics import bound_violations
from agecharge_edu.plant.trajectory import OUTPUT_NAMES
from agecharge_edu.surrogate.model import Surrogate

__all__ = [
    "IpoptOCP",
    "ReferenceSolution",
    "evaluate",
]


def _casadi():
    try:
        import casadi
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("the IPOPT reference needs CasADi: pip install casadi") from exc
    return casadi


def _casadi_h(surrogate: Surrogate):
    """``h(s)`` of ``surrogate`` as a CasADi B-spline ``s -> (6,)``, exactly."""
    from scipy.interpolate import BSpline, CubicSpline

    ca = _casadi()
    columns = [
        BSpline.from_power_basis(CubicSpline(surrogate.soc_grid, surrogate.h_grid[:, j]))
        for j in range(surrogate.h_grid.shape[1])
    ]
    knots = columns[0].t
    coeffs = np.stack([b.c for b in columns], axis=1)  # (n_coeffs, n_outputs)
    s = ca.MX.sym("s")
    m = coeffs.shape[1]
    return ca.Function(
        "h", [s], [ca.bspline(s, ca.DM(coeffs.reshape(-1)), [list(knots)], [3], m, {})]
    )


def _casadi_blend(surrogate: Surrogate, s, kind):
    """:func:`agecharge_edu.surrogate.scheduled.blend_weights` at the symbolic SOC ``s``
    (CasADi type ``kind``, SX or MX), exactly."""
    from agecharge_edu.surrogate.scheduled import blend_weights

    ca = _casadi()
    grid = np.asarray(surrogate.schedule, dtype=float)
    G = grid.size
    # the cubic of each segment, recovered from the weights at four points of it
    t = np.array([0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0])
    vander = np.vander(t, 4, increasing=True)
    s_c = ca.fmin(ca.fmax(s, grid[0]), grid[-1])
    weights = kind.zeros(G)
    for j in range(G - 1):
        width = grid[j + 1] - grid[j]
        inside = grid[j] + t * width
        inside[-1] = np.nextafter(grid[j + 1], grid[j])  # the segment's own end
        coef = np.linalg.solve(vander, blend_weights(inside, grid))  # (4, G)
        tau = (s_c - grid[j]) / width
        poly = ca.mtimes(ca.DM(coef.T), ca.vertcat(1, tau, tau**2, tau**3))  # (G, 1)
        last = j == G - 2
        on = ca.logic_and(s_c >= grid[j], s_c <= grid[j + 1] if last else s_c < grid[j + 1])
        weights += ca.if_else(on, 1.0, 0.0) * poly
    return weights


def _casadi_samples(surrogate: Surrogate, problem: ChargingProblem, x0, k: int, currents, names):
    """The sampled outputs of the 1-s surrogate as CasADi expressions of the currents.

    Step by step from ``x0`` at the start of interval ``k``, only the states that move ``names``.

    Parameters
    ----------
    currents : casadi.MX, (n - k,)
        The decision variables: the currents of intervals ``k..n-1``.
    names : sequence of str
        The outputs wanted.

    Returns
    -------
    dict
        ``{name: MX (ns_live,)}``, ``"soc"``, ``"current"`` (at each live sample), ``"soc_final"``.
    """
    ca = _casadi()
    steps = problem.interval_steps()
    interval, offset, _ = quadrature(problem)
    starts = np.concatenate([[0], np.cumsum(steps)])
    states = surrogate.relevant_states(names)
    dyn = states[1:] - 1
    x = np.asarray(x0, dtype=float)
    rows = [OUTPUT_NAMES.index(o) for o in names]
    A = ca.DM(surrogate.A[np.ix_(dyn, dyn)])
    Bg = [ca.DM(surrogate.B[g][dyn]) for g in range(surrogate.schedule.size)]
    Cg = [ca.DM(surrogate.C[g][np.ix_(rows, dyn)]) for g in range(surrogate.schedule.size)]
    Dg = [ca.DM(surrogate.D[g][rows]) for g in range(surrogate.schedule.size)]
    h = _casadi_h(surrogate)

    def blended(kind, mats):
        xs, cur, soc = kind.sym("x", dyn.size), kind.sym("I"), kind.sym("s")
        phi = ca.vertcat(cur, *[ca.asinh(cur / a) for a in surrogate.input_scales_A])
        w = _casadi_blend(surrogate, soc, kind)
        return xs, cur, soc, phi, [sum(w[g] * M[g] for g in range(len(M))) for M in mats]

    # one step as a small SX function, folded over the charge; the outputs (MX: h is a
    # B-spline node) only at the samples
    xs, cur, soc, phi, (B,) = blended(ca.SX, (Bg,))
    step = ca.Function("step", [xs, cur, soc], [ca.mtimes(A, xs) + ca.mtimes(B, phi)])
    xs, cur, soc, phi, (C, D) = blended(ca.MX, (Cg, Dg))
    out = ca.Function("out", [xs, cur, soc], [h(soc)[rows] + ca.mtimes(C, xs) + ca.mtimes(D, phi)])
    N = int(starts[-1] - starts[k])
    owner = np.repeat(np.arange(steps.size - k), steps[k:])  # each step's live interval
    repeat = np.zeros((N, steps.size - k))
    repeat[np.arange(N), owner] = 1.0
    kappa = problem.dt / (3600.0 * surrogate.capacity_Ah)
    before = np.vstack([np.zeros(steps.size - k), np.cumsum(repeat, axis=0)[:-1]])
    I_t = ca.mtimes(ca.DM(repeat), currents)  # (N,)
    s_t = x[0] + ca.mtimes(ca.DM(kappa * before), currents)  # eq. (9), at each step start
    traj = step.mapaccum(N)(ca.DM(x[1:][dyn]), I_t.T, s_t.T)  # states after each step
    X = ca.horzcat(ca.DM(x[1:][dyn]), traj[:, :-1])  # states at each step start
    live = interval >= k
    t_live = (starts[interval[live]] + offset[live] - starts[k]).tolist()
    Y = out.map(len(t_live))(X[:, t_live], I_t[t_live].T, s_t[t_live].T)  # (len(rows), ns)
    result = {name: Y[r, :].T for r, name in enumerate(names)}
    result["soc"] = s_t[t_live]
    result["current"] = I_t[t_live]
    result["soc_final"] = x[0] + kappa * ca.sum1(I_t)
    return result


def _sample_maps(surrogate: Surrogate, problem: ChargingProblem, x0, k: int = 0):
    """Affine maps from the currents to the outputs at the sample points (eq. 12, from ``x0``).

    Returns
    -------
    dict
        ``lin`` (ns, 6, n) and ``off`` (ns, 6): ``y - h(s)`` at sample ``j`` is
        ``lin[j] @ I + off[j]``; ``soc_lin`` (ns, n), ``soc_off`` (ns,): the SOC
        at the sample; ``final_lin`` (n,), ``final_off``: the final SOC; ``live``
        (ns,) marks samples in intervals ``>= k``.
    """
    m = surrogate.model
    A, B, C, D = (np.asarray(M, dtype=float) for M in (m.A, m.B, m.C, m.D))
    steps = problem.interval_steps()
    n, nx = steps.size, A.shape[0]
    interval, offset, _ = quadrature(problem)
    starts = np.concatenate([[0], np.cumsum(steps)])
    sample_step = starts[interval] + offset  # the global step of each sample
    ns = sample_step.size
    lin, off = np.zeros((ns, C.shape[0], n)), np.zeros((ns, C.shape[0]))
    soc_lin, soc_off = np.zeros((ns, n)), np.zeros(ns)
    X = np.zeros((nx, n))  # state response to a unit current in each interval
    x = np.asarray(x0, dtype=float).copy()  # free response
    order = np.argsort(sample_step, kind="stable")
    pos = int(np.searchsorted(sample_step[order], starts[k]))  # skip elapsed samples
    for t in range(starts[k], starts[-1]):
        i = np.searchsorted(starts, t, side="right") - 1  # interval of step t
        while pos < ns and sample_step[order[pos]] == t:
            j = order[pos]
            lin[j] = C @ X
            lin[j, :, i] += D[:, 0]
            off[j] = C @ x
            soc_lin[j], soc_off[j] = X[0], x[0]
            pos += 1
        X = A @ X
        X[:, i] += B[:, 0]
        x = A @ x
    live = interval >= k
    return dict(
        lin=lin,
        off=off,
        soc_lin=soc_lin,
        soc_off=soc_off,
        final_lin=X[0].copy(),
        final_off=float(x[0]),
        live=live,
    )


def evaluate(
    surrogate: Surrogate, problem: ChargingProblem, currents, x0=None, k: int = 0, loss="paper"
) -> dict:
    """Cost and constraint values of ``currents`` on the sampled OCP (numpy only).

    Parameters
    ----------
    currents : array_like, (n,)
        Current per interval [A]; entries before ``k`` are ignored.
    x0 : array_like, optional
        Surrogate state at the start of interval ``k`` (default: rest at ``soc0``).
    loss : str
        The loss model priced (:data:`agecharge_edu.surrogate.model.LOSSES`).

    Returns
    -------
    dict
        ``cost_Ah``, ``outputs`` ``{name: (ns_live,)}``, ``final_soc``, and ``violation``:
        the largest violation of each bound (0 when met).
    """
    currents = np.asarray(currents, dtype=float)
    steps = problem.interval_steps()
    if currents.shape != steps.shape:
        raise ValueError(
            f"currents must have one entry per interval ({steps.size}), got {currents.shape}"
        )
    if x0 is None:
        x0 = surrogate.rest_state(problem.soc0)
    interval, offset, weight = quadrature(problem)
    starts = np.concatenate([[0], np.cumsum(steps)])
    traj = surrogate.simulate(np.repeat(currents[k:], steps[k:]), x0=x0)
    live = interval >= k
    rows = starts[interval[live]] - starts[k] + offset[live] + 1
    eta2 = traj.eta2[rows]
    current = np.repeat(currents, steps)[starts[interval[live]] + offset[live]]
    soc = traj.soc[rows - 1]  # at the sample step's start
    per_step = surrogate.loss_per_step_C(eta2, loss, current, soc)
    cost = float(np.sum(weight[live] / problem.dt * per_step)) / 3600.0
    outputs = {name: getattr(traj, name)[rows] for name in OUTPUT_NAMES}
    violation = bound_violations(outputs, problem.output_bounds)
    hi = np.inf if problem.i_max_A is None else problem.i_max_A
    violation["current"] = max(
        0.0, float(np.max(problem.i_min_A - currents[k:])), float(np.max(currents[k:] - hi))
    )
    violation["soc_final"] = max(0.0, problem.soc_final - float(traj.soc[-1]))
    return dict(cost_Ah=cost, outputs=outputs, final_soc=float(traj.soc[-1]), violation=violation)


@dataclass(frozen=True, eq=False)
class ReferenceSolution:
    """IPOPT's solution of the sampled OCP.

    Attributes
    ----------
    currents : ndarray, (n,)
        Current per interval [A] (zero before ``k``).
    cost_Ah : float
        The sampled loss of eq. (13) at the solution [A h].
    status : str
        IPOPT's return status.
    iterations, solve_time_s : int, float
        IPOPT's iterations and the wall time of ``nlpsol`` [s].
    """

    currents: np.ndarray
    cost_Ah: float
    status: str
    iterations: int
    solve_time_s: float

    @property
    def ok(self) -> bool:
        """True when IPOPT reports success."""
        return self.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")


class IpoptOCP:
    """The sampled OCP from interval ``k`` and state ``x0``, built once for IPOPT.

    Parameters
    ----------
    surrogate, problem
        As for the MPC.
    x0 : array_like, optional
        State at the start of interval ``k`` (default rest at ``problem.soc0``).
    k : int
        First interval to decide.
    tol : float
        IPOPT's ``tol`` and ``constr_viol_tol``.
    loss : str
        The loss model minimised (:data:`agecharge_edu.surrogate.model.LOSSES`).
    """

    def __init__(
        self,
        surrogate: Surrogate,
        problem: ChargingProblem,
        x0=None,
        k: int = 0,
        tol: float = 1e-10,
        loss: str = "paper",
    ):
        ca = _casadi()
        if x0 is None:
            x0 = surrogate.rest_state(problem.soc0)
        if not (isinstance(k, (int, np.integer)) and 0 <= k < problem.n_intervals):
            raise ValueError(
                f"k must be an interval index in [0, {problem.n_intervals - 1}], got {k!r}"
            )
        self.problem, self.k, self._cap = problem, int(k), surrogate.capacity_Ah
        nl = problem.n_intervals - self.k
        cur = ca.MX.sym("I", nl)
        interval, _, weight = quadrature(problem)
        live = interval >= self.k
        names = ["eta2"] + [name for name in problem.output_bounds if name != "eta2"]
        nonlinear = bool(surrogate.scheduled or surrogate.input_scales_A)
        if nonlinear:  # the scheduled surrogate: nonlinear in the currents
            y = _casadi_samples(surrogate, problem, x0, self.k, cur, names)
            soc, current, final = y["soc"], y["current"], y["soc_final"]
        else:  # the LTI paper surrogate: affine maps from a unit pulse per interval
            maps = _sample_maps(surrogate, problem, x0, k)
            lin = maps["lin"][live][:, :, self.k :]
            off = maps["off"][live]
            soc = ca.mtimes(ca.DM(maps["soc_lin"][live][:, self.k :]), cur) + ca.DM(
                maps["soc_off"][live]
            )
            h = _casadi_h(surrogate).map(int(live.sum()))(soc.T).T  # (ns_live, 6)
            y = {}
            for name in names:
                o = OUTPUT_NAMES.index(name)
                y[name] = ca.mtimes(ca.DM(lin[:, o, :]), cur) + ca.DM(off[:, o]) + h[:, o]
            current = ca.vertcat(*[cur[i - self.k] for i in interval[live]])
            final = ca.dot(ca.DM(maps["final_lin"][self.k :]), cur) + maps["final_off"]
        lm = surrogate.loss_model(loss)
        w = weight[live] / problem.dt * lm.alpha1 / 3600.0  # A h per unit exp
        self._scale = float(np.sum(w) * np.exp(surrogate.alpha2 * -0.35))
        exponent = lm.alpha2 * y["eta2"] + lm.c0 + lm.c_current * current + lm.c_soc * soc
        cost = ca.dot(ca.DM(w / self._scale), ca.exp(exponent))
        g, lbg, ubg = [], [], []
        for name, (lo, hi) in problem.output_bounds.items():
            g.append(y[name])
            size = y[name].shape[0]
            lbg.append(np.full(size, -np.inf if lo is None else lo))
            ubg.append(np.full(size, np.inf if hi is None else hi))
        g.append(final)
        lbg.append([problem.soc_final])
        ubg.append([np.inf])
        opts = {
            "ipopt.tol": tol,
            "ipopt.constr_viol_tol": tol,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "print_time": False,
            "ipopt.max_iter": 500,
        }
        if nonlinear:  # second derivatives through 4,000 steps cost more than they save
            opts["ipopt.hessian_approximation"] = "limited-memory"
        self._solver = ca.nlpsol("ocp", "ipopt", {"x": cur, "f": cost, "g": ca.vertcat(*g)}, opts)
        self._lbg, self._ubg = np.concatenate(lbg), np.concatenate(ubg)
        hi = np.inf if problem.i_max_A is None else problem.i_max_A
        self._lbx, self._ubx = np.full(nl, problem.i_min_A), np.full(nl, hi)
        self._lam_g = None

    def solve(self, warm=None, warm_duals: bool = False) -> ReferenceSolution:
        """Solve from ``warm`` currents (n,), default a constant current (``warm_duals``: and
        the previous multipliers).

        Returns
        -------
        ReferenceSolution
        """
        pb, k = self.problem, self.k
        if warm is None:
            guess = np.full(
                pb.n_intervals - k, (pb.soc_final - pb.soc0) * self._cap * 3600.0 / pb.t_final_s
            )
        else:
            guess = np.asarray(warm, dtype=float)[k:]
        args = dict(x0=guess, lbx=self._lbx, ubx=self._ubx, lbg=self._lbg, ubg=self._ubg)
        if warm_duals and self._lam_g is not None:
            args.update(lam_g0=self._lam_g, lam_x0=self._lam_x)
        start = time.perf_counter()
        sol = self._solver(**args)
        elapsed = time.perf_counter() - start
        stats = self._solver.stats()
        self._lam_g, self._lam_x = np.array(sol["lam_g"]).ravel(), np.array(sol["lam_x"]).ravel()
        currents = np.zeros(pb.n_intervals)
        currents[k:] = np.array(sol["x"]).ravel()
        return ReferenceSolution(
            currents=currents,
            cost_Ah=float(sol["f"]) * self._scale,
            status=str(stats["return_status"]),
            iterations=int(stats["iter_count"]),
            solve_time_s=elapsed,
        )
