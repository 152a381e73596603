"""The SCP subproblem of :mod:`agecharge_edu.charging.mpc`, condensed and solved by SQP.

The same convex subproblem as the cvxpy reference (eqs. 13-16 linearised around an
iterate, with the trust region and the exact l1 penalty of the soft bounds), solved
without a modelling layer:

1. **Condensing.** The linearised interval map ``X_{i+1} = M_i X_i + b_i I_i + c_i``
   (``M_i = A^L + g_i e_0^T``) is rolled out from ``X_k = x_0``, so every state, sampled
   output and loss exponent is affine in the live currents ``u = I[k:]``:
   ``z = z_0 + G_z u``. The states are eliminated and the problem is dense in ``u``.
2. **Newton-SQP.** The exact loss ``sum_j exp(z_j + log w_j)`` is minimised by Newton
   steps: each is the QP with the loss's exact gradient ``G_z^T e`` and Hessian
   ``G_z^T diag(e) G_z`` under the linear rows, solved by DAQP (Arnström, Bemporad &
   Axehill 2022, a dual active-set solver) and accepted by an Armijo search on the
   subproblem's own objective ``f(u) + sum_j w_j max(0, r_j(u))``. The QP keeps the soft
   rows as hard ones; its multipliers ``lambda_j <= w_j`` (the penalty weights) prove the
   exact-penalty optimum has no slack. Where they do not (or the rows cannot all be
   kept), the QP is solved in elastic form, each soft row with its own slack at cost
   ``w_j``.
3. **A working set.** Each QP sees only the rows the iterate breaks and those an earlier
   QP of the subproblem found broken; a row the step breaks joins and the QP is solved
   again, so the set is a speed-up, not an approximation.
4. **Stop** when the model's predicted decrease is below ``tol`` of the objective, or the
   Newton step below ``step_tol``.

The quadratic loss model (``loss_model="quadratic"``) is a QP: one Newton step solves it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_solve

__all__ = ["CondensedSubproblem", "SubproblemData"]

_INF = 1e30  # DAQP's infinity

#: DAQP's exit flags that mean a solution (1 optimal, 2 soft optimal).
_SOLVED = (1, 2)


@dataclass(frozen=True, eq=False)
class SubproblemData:
    """One SCP subproblem, as :class:`~agecharge_edu.charging.mpc.ShrinkingHorizonMPC` poses it.

    Attributes
    ----------
    lin : agecharge_edu.charging.prediction.Linearisation
        The interval model linearised around the iterate.
    x0 : ndarray, (nr,)
        The carried states at the start of interval ``k``, the SOC first.
    k : int
        First live interval.
    bounds : dict
        ``{name: (lower or None, upper or None)}``: the output bounds of eq. (15).
    offset : dict
        ``{name: float or (ns,)}``: offsets added to the sampled outputs.
    currents : ndarray, (n,)
        The iterate's currents [A] (inside the box).
    sbar : ndarray, (n,)
        The iterate's SOC at interval starts (the trust region's centre; 0 before ``k``).
    trust : float
        The trust radius on the SOC.
    box : tuple of ndarray, (n,)
        ``(lo, hi)``: the current box of eq. (14) intersected with the trust region [A].
    zbar : ndarray, (ns,), optional
        The iterate's loss exponents (the quadratic model's expansion point).
    temperature : TemperatureLinearisation, optional
        The iterate's sampled temperature and its slope in the live currents, for a
        bound on ``temperature_K`` (:mod:`agecharge_edu.charging.heat_bound`).
    """

    lin: object
    x0: np.ndarray
    k: int
    bounds: dict
    offset: dict
    currents: np.ndarray
    sbar: np.ndarray
    trust: float
    box: tuple
    zbar: np.ndarray | None = None
    temperature: object = None


class CondensedSubproblem:
    """The SCP subproblem in the live currents only, solved by Newton-SQP with DAQP.

    Parameters
    ----------
    mpc : ShrinkingHorizonMPC
        The planner whose subproblem this solves (its model, loss, samples and penalty).
    tol : float
        Relative decrease below which the Newton iterations stop.
    step_tol : float
        Newton step [A] below which they stop.
    max_newton : int
        Newton steps per subproblem.

    Attributes
    ----------
    last : dict
        What the last solve did: Newton steps, QPs, elastic QPs, rows kept.
    """

    def __init__(self, mpc, tol: float = 1e-14, step_tol: float = 1e-7, max_newton: int = 40):
        import daqp  # a compiled extension: imported with the fast backend only

        self._daqp = daqp
        model = mpc.model
        self.tol, self.step_tol, self.max_newton = tol, step_tol, max_newton
        self._steps = model.steps
        self._kappa = model.kappa
        self._s_int, self._s_off = model.sample_interval, model.sample_offset
        self._lifted = np.stack([model.lifted[int(L)] for L in self._steps])  # (n, nr, nr)
        self._rows = {name: model.output_states(name) for name in model.outputs}
        self._log_w = mpc._log_w
        self._loss = mpc._loss
        self._penalty = mpc.settings.penalty
        self._quadratic = mpc.settings.loss_model == "quadratic"
        self._soc_final = mpc.problem.soc_final
        self._primal_tol = 1e-9
        self.last = {}

    def retarget(self, mpc) -> None:
        """Take ``mpc``'s loss model, log weights and capacity after its ``retarget``.

        Parameters
        ----------
        mpc : ShrinkingHorizonMPC
        """
        self._kappa = mpc.model.kappa
        self._log_w = mpc._log_w
        self._loss = mpc._loss

    # -- condensing ---------------------------------------------------------------------

    def _roll_out(self, data):
        """States at interval starts as ``X0 + S u``: ``X0`` (n+1-k, nr), ``S`` (n+1-k, nr, nl)."""
        lin, k = data.lin, data.k
        n, nr = self._steps.size, self._lifted.shape[1]
        nl = n - k
        X0 = np.empty((nl + 1, nr))
        S = np.zeros((nl + 1, nr, nl))
        X0[0] = data.x0
        for i in range(k, n):
            r = i - k
            M = self._lifted[i].copy()
            M[:, 0] += lin.g[:, i]
            X0[r + 1] = M @ X0[r] + lin.c[:, i]
            S[r + 1, :, :r] = M @ S[r, :, :r]
            S[r + 1, :, r] = lin.b[:, i]
        return X0, S

    def _outputs(self, data, X0, S):
        """Each live sample's outputs ``y0 + G u``, its SOC, and its interval in ``u``."""
        lin, k = data.lin, data.k
        live = np.flatnonzero(self._s_int >= k)
        rel = self._s_int[live] - k  # each live sample's interval, counted from k
        out = {}
        for name, rows in self._rows.items():
            a = lin.a[name][rows][:, live]  # (rows, nsl)
            y0 = np.einsum("rj,jr->j", a, X0[rel][:, rows]) + lin.const[name][live]
            G = np.einsum("rj,jrl->jl", a, S[rel][:, rows, :])
            G[np.arange(live.size), rel] += lin.q[name][live]
            off = data.offset.get(name, 0.0)
            y0 = y0 + (off[live] if np.ndim(off) else off)
            out[name] = (y0, G)
        if data.temperature is not None:  # T_bar + J (u - u_bar), at the live samples
            t = data.temperature
            out["temperature_K"] = (t.temperature - t.jacobian @ data.currents[k:], t.jacobian)
        soc0 = X0[rel, 0]
        Gs = S[rel, 0, :].copy()
        Gs[np.arange(live.size), rel] += self._s_off[live] * self._kappa
        return out, live, rel, soc0, Gs

    def _exponent(self, data, out, live, rel, soc0, Gs):
        """The loss exponents ``z0 + Gz u`` (with ``log w``) at the live samples (eq. 13)."""
        lm = self._loss
        y0, G = out["eta2"]
        z0, Gz = lm.alpha2 * y0, lm.alpha2 * G
        if lm.c_current or lm.c_soc:
            Gz = Gz.copy()
            Gz[np.arange(live.size), rel] += lm.c_current
            z0 = z0 + lm.c_soc * soc0
            Gz = Gz + lm.c_soc * Gs
        return z0 + self._log_w[live], Gz

    def _rows_of(self, data, out, X0, S):
        """The linear rows ``bl <= A u <= bu`` and each soft row's penalty weight (0: hard)."""
        k, n = data.k, self._steps.size
        A, bl, bu, w = [], [], [], []
        # the trust region on the SOC at the starts of intervals k+1..n-1 (hard)
        if n - k > 1:
            A.append(S[1 : n - k, 0, :])
            centre = data.sbar[k + 1 : n] - X0[1 : n - k, 0]
            bl.append(centre - data.trust)
            bu.append(centre + data.trust)
            w.append(np.zeros(n - k - 1))
        cap = self._penalty / 0.01  # eq. (15) softened: 0.01 of output per unit of slack
        for name, (lo, hi) in data.bounds.items():
            y0, G = out[name]
            if hi is not None:
                A.append(G)
                bl.append(np.full(y0.size, -_INF))
                bu.append(hi - y0)
                w.append(np.full(y0.size, cap))
            if lo is not None:
                A.append(G)
                bl.append(lo - y0)
                bu.append(np.full(y0.size, _INF))
                w.append(np.full(y0.size, cap))
        A.append(S[-1:, 0, :])  # eq. (16) softened: 0.001 of SOC per unit of slack
        bl.append(np.array([self._soc_final - X0[-1, 0]]))
        bu.append(np.array([_INF]))
        w.append(np.array([self._penalty / 0.001]))
        return np.vstack(A), np.concatenate(bl), np.concatenate(bu), np.concatenate(w)

    # -- the objective ------------------------------------------------------------------

    def _loss_value(self, u, z0, Gz):
        """The subproblem's loss, its gradient and Hessian in ``u``."""
        z = z0 + Gz @ u
        if self._quadratic:
            E = np.exp(self._zbar_w)
            value = E @ (z - self._lw) + 0.5 * np.sum(E * (z - self._zbar_w) ** 2)
            grad = Gz.T @ (E + E * (z - self._zbar_w))
        else:
            E = np.exp(z)
            value, grad = float(np.sum(E)), Gz.T @ E
        return value, grad, (Gz.T * E) @ Gz

    @staticmethod
    def _violation(Au, bl, bu, w):
        return float(w @ (np.maximum(Au - bu, 0.0) + np.maximum(bl - Au, 0.0)))

    def _qp(self, H, g, A, bl, bu, lo, hi, work):
        """The Newton QP in the step ``d`` on the working set ``work``, grown until no row is broken.

        Only the rows in ``work`` go to DAQP; a row outside it that the step breaks joins it
        and the QP is solved again. The optimum of a relaxation that keeps every dropped row
        is the optimum of the whole QP, so the working set is a speed-up, not an approximation.
        """
        while True:
            rows = np.flatnonzero(work)
            d, flag = self._qp_on(H, g, A[rows], bl[rows], bu[rows], lo, hi, rows)
            if flag not in _SOLVED:
                return d, flag, work
            Ad = A @ d
            broken = ((Ad > bu + self._primal_tol) | (Ad < bl - self._primal_tol)) & ~work
            if not np.any(broken):
                return d, flag, work
            work = work | broken
            self.last["rounds"] += 1

    def _qp_on(self, H, g, A, bl, bu, lo, hi, rows):
        """DAQP on the rows ``rows``: hard first; elastic where the soft rows cannot be kept."""
        daqp, nl = self._daqp, g.size
        soft = self._w[rows] > 0
        d, _, flag, info = daqp.solve(
            H, g, A, np.concatenate([hi, bu]), np.concatenate([lo, bl]), None,
            primal_tol=self._primal_tol,
        )  # fmt: skip
        self.last["qps"] += 1
        if flag in _SOLVED:
            lam = np.asarray(info["lam"])[nl:]
            if np.all(np.abs(lam[soft]) <= self._w[rows][soft] * (1 + 1e-9)):
                return np.asarray(d), flag
        # elastic: each soft row may break at its penalty weight (Newton's l1 QP)
        d, converged = elastic_qp(H, g, (A, bl, bu, self._w[rows]), (lo, hi))
        self.last["elastic"] += 1
        return d, (1 if converged else -99)

    # -- the solve ------------------------------------------------------------------------

    def _pose(self, data):
        """The condensed subproblem: loss exponents ``z0 + Gz u`` and rows ``bl <= A u <= bu``."""
        X0, S = self._roll_out(data)
        out, live, rel, soc0, Gs = self._outputs(data, X0, S)
        z0, Gz = self._exponent(data, out, live, rel, soc0, Gs)
        if self._quadratic:
            self._lw = self._log_w[live]
            self._zbar_w = data.zbar[live] + self._lw
        A, bl, bu, w = self._rows_of(data, out, X0, S)
        self._w = w
        return z0, Gz, A, bl, bu, w

    def hard_violation(self, data: SubproblemData, currents) -> float:
        """How far ``currents`` break the subproblem's hard rows: the box and the trust region.

        Parameters
        ----------
        data : SubproblemData
        currents : array_like, (n,)

        Returns
        -------
        float
            The largest violation [A for the box, SOC for the trust region]; 0 if none.
        """
        _, _, A, bl, bu, w = self._pose(data)
        u = np.asarray(currents, dtype=float)[data.k :]
        lo, hi = data.box[0][data.k :], data.box[1][data.k :]
        Au = (A @ u)[w == 0]
        rows = np.maximum(Au - bu[w == 0], 0.0) + np.maximum(bl[w == 0] - Au, 0.0)
        box = np.maximum(u - hi, 0.0) + np.maximum(lo - u, 0.0)
        return float(max(np.max(rows, initial=0.0), np.max(box, initial=0.0)))

    def objective(self, data: SubproblemData, currents) -> float:
        """The subproblem's objective at ``currents`` (its loss model and l1 penalties).

        Parameters
        ----------
        data : SubproblemData
        currents : array_like, (n,)

        Returns
        -------
        float
            In the planner's scaled units, as the cvxpy subproblem's objective.
        """
        z0, Gz, A, bl, bu, w = self._pose(data)
        u = np.asarray(currents, dtype=float)[data.k :]
        return self._loss_value(u, z0, Gz)[0] + self._violation(A @ u, bl, bu, w)

    def solve(self, data: SubproblemData) -> tuple:
        """The subproblem's currents (zero before ``k``) and a cvxpy-style status.

        Parameters
        ----------
        data : SubproblemData

        Returns
        -------
        currents : ndarray, (n,) or None
        status : str
            ``"optimal"``, ``"optimal_inaccurate"`` (Newton's step limit) or
            ``"solver_error"``.
        """
        k, n = data.k, self._steps.size
        z0, Gz, A, bl, bu, w = self._pose(data)
        lo, hi = data.box[0][k:], data.box[1][k:]
        self.last = dict(newton=0, qps=0, elastic=0, rounds=0, rows=w.size)
        u = np.clip(data.currents[k:], lo, hi)
        value, grad, hess = self._loss_value(u, z0, Gz)
        Au = A @ u
        phi = value + self._violation(Au, bl, bu, w)
        scale = max(float(np.sum(np.exp(z0 + Gz @ u))), abs(phi), 1e-300)
        work = (Au > bu) | (Au < bl)  # the working set starts with the rows u breaks
        status = "optimal_inaccurate"
        for _ in range(self.max_newton):
            self.last["newton"] += 1
            d, flag, work = self._qp(hess, grad, A, bl - Au, bu - Au, lo - u, hi - u, work)
            if flag not in _SOLVED:
                return None, "solver_error"
            Ad = A @ d
            predicted = (
                grad @ d + 0.5 * d @ hess @ d + self._violation(Au + Ad, bl, bu, w)
            ) - self._violation(Au, bl, bu, w)
            if -predicted <= self.tol * scale or np.max(np.abs(d), initial=0.0) <= self.step_tol:
                status = "optimal"
                break
            alpha = 1.0
            while True:
                trial = np.clip(u + alpha * d, lo, hi)
                t_value, t_grad, t_hess = self._loss_value(trial, z0, Gz)
                t_Au = A @ trial
                t_phi = t_value + self._violation(t_Au, bl, bu, w)
                if t_phi <= phi + 1e-4 * alpha * predicted or alpha < 1e-8:
                    break
                alpha *= 0.5
            u, value, grad, hess, Au, phi = trial, t_value, t_grad, t_hess, t_Au, t_phi
        currents = np.zeros(n)
        currents[k:] = u
        return currents, status


def elastic_qp(H, g, rows, box, tol: float = 1e-8, max_iterations: int = 60):
    """The l1-elastic QP by a dense primal-dual interior-point method (Mehrotra).

    Minimises ``0.5 d'Hd + g'd + sum_j w_j dist(A_j d, [bl_j, bu_j])`` subject to
    ``lo <= d <= hi`` and, for the rows with ``w_j = 0``, ``bl_j <= A_j d <= bu_j``. Each
    row's elastic slack and the box are eliminated, so every Newton step solves one
    ``(H + G' Theta^-1 G)`` system in ``d`` alone (Nocedal & Wright 2006, §16.6).

    Parameters
    ----------
    H : ndarray, (nl, nl)
        Positive semi-definite Hessian.
    g : ndarray, (nl,)
    rows : tuple of ndarray
        ``(A, bl, bu, w)``: the rows ``A`` (m, nl), their bounds ``bl, bu`` (m,; beyond
        ``+-1e29``: none) and each one's penalty weight ``w`` (m,; 0 makes it hard).
    box : tuple of ndarray
        ``(lo, hi)`` with ``lo <= 0 <= hi``.
    tol : float
        The residuals, relative to the data, at which it stops (the complementarity gap:
        ``0.1 tol``).
    max_iterations : int

    Returns
    -------
    d : ndarray, (nl,)
    converged : bool
    """
    A, bl, bu, w = rows
    # each row scaled to unit weight (soft) or unit norm (hard): multipliers of one size
    norms = np.maximum(np.max(np.abs(A), axis=1, initial=0.0), 1e-300)
    r = np.where(w > 0, w, 1.0 / norms)
    fin_l, fin_u = bl > -0.5 * _INF, bu < 0.5 * _INF
    bl_s = np.where(fin_l, bl * r, -_INF)
    bu_s = np.where(fin_u, bu * r, _INF)
    ipm = _InteriorPoint(H, g, A * r[:, None], bl_s, bu_s, np.where(w > 0, 1.0, 0.0), box)
    best, best_err = ipm.d, np.inf
    for _ in range(max_iterations):
        if ipm.converged(tol):
            return ipm.d, True
        if ipm.error < best_err:
            best, best_err = ipm.d, ipm.error
        try:
            ipm.iterate()
        except np.linalg.LinAlgError:  # the normal matrix lost definiteness: stalled
            break
    return best, best_err <= 100.0 * tol  # stalled near the optimum: its best iterate


class _InteriorPoint:
    """The iterate of :func:`elastic_qp`: rows ``G d - s + z = h`` and the box.

    Every row ``j`` has its slack ``z_j >= 0`` and multiplier ``lam_j >= 0``; a soft row
    also an elastic slack ``s_j >= 0`` whose multiplier ``mu_j = w_j - lam_j >= 0``. The
    box ``-d + zl = -lo``, ``d + zh = hi`` has multipliers ``ll``, ``lh``.
    """

    def __init__(self, H, g, A, bl, bu, w, box):
        up, down = bu < 0.5 * _INF, bl > -0.5 * _INF
        self.H, self.g, (self.lo, self.hi) = H, g, box
        self.G = np.vstack([A[up], -A[down]])
        self.h = np.concatenate([bu[up], -bl[down]])
        self.w = np.concatenate([w[up], w[down]])
        soft = self.soft = self.w > 0
        nl = g.size
        self.d = np.zeros(nl)
        self.zl, self.zh = np.maximum(-self.lo, 1.0), np.maximum(self.hi, 1.0)
        self.ll, self.lh = np.ones(nl), np.ones(nl)
        self.s = np.where(soft, np.maximum(-self.h, 0.0) + 1.0, 0.0)
        self.z = np.maximum(self.h + self.s, 1.0)
        self.lam = np.where(soft, np.minimum(1.0, 0.5 * self.w), 1.0)
        self.mu = np.where(soft, self.w - self.lam, 1.0)
        self.scale = 1.0 + max(np.max(np.abs(g)), np.max(np.abs(self.h), initial=0.0))
        self.count = 2 * nl + self.h.size + int(soft.sum())

    def _pairs(self):
        """Every (nonnegative variable, complementary variable) pair."""
        soft = self.soft
        return (
            (self.z, self.lam), (self.zl, self.ll), (self.zh, self.lh),
            (self.s[soft], self.mu[soft]),
        )  # fmt: skip

    def _gap(self, pairs) -> float:
        return sum(float(a @ b) for a, b in pairs) / self.count

    def converged(self, tol: float) -> bool:
        """Compute the residuals; True when they and the gap are below ``tol``."""
        d, soft = self.d, self.soft
        self.r_d = self.H @ d + self.g + self.G.T @ self.lam + self.lh - self.ll
        self.r_p = self.G @ d - self.s + self.z - self.h
        self.r_lo, self.r_hi = -d + self.zl + self.lo, d + self.zh - self.hi
        self.r_w = np.where(soft, self.lam + self.mu - self.w, 0.0)
        self.mu_gap = self._gap(self._pairs())
        dual_scale = self.scale + float(np.max(np.abs(self.G.T @ self.lam), initial=0.0))
        residual = max(
            float(np.max(np.abs(self.r_d))) / dual_scale,
            max(float(np.max(np.abs(r), initial=0.0)) for r in (self.r_p, self.r_lo, self.r_hi))
            / self.scale,
            float(np.max(np.abs(self.r_w), initial=0.0)),
        )
        self.error = max(residual, 10.0 * self.mu_gap / self.scale)
        return self.error <= tol

    def _factor(self):
        mu = np.where(self.soft, self.mu, 1.0)
        self.D = 1.0 / (self.z / self.lam + np.where(self.soft, self.s / mu, 0.0))
        K = self.H + (self.G.T * self.D) @ self.G
        K[np.diag_indices(self.d.size)] += self.ll / self.zl + self.lh / self.zh
        self.L = np.linalg.cholesky(K)

    def _direction(self, target: float, corr) -> tuple:
        """The Newton direction towards complementarity ``target`` (with Mehrotra's ``corr``)."""
        soft, mu = self.soft, np.where(self.soft, self.mu, 1.0)
        c_z, c_s, c_l, c_h = corr
        r_zc = self.z * self.lam - target + c_z
        r_sc = np.where(soft, self.s * self.mu - target + c_s, 0.0)
        r_lc, r_hc = self.zl * self.ll - target + c_l, self.zh * self.lh - target + c_h
        rho = self.r_p + np.where(soft, (r_sc - self.s * self.r_w) / mu, 0.0) - r_zc / self.lam
        rho_l, rho_h = self.r_lo - r_lc / self.ll, self.r_hi - r_hc / self.lh
        dl, dh = self.ll / self.zl, self.lh / self.zh
        rhs = -self.r_d - self.G.T @ (self.D * rho) + dl * rho_l - dh * rho_h
        dd = cho_solve((self.L, True), rhs)  # two triangular solves with the factor
        dlam = self.D * (self.G @ dd + rho)
        dll, dlh = dl * (-dd + rho_l), dh * (dd + rho_h)
        dz = (-r_zc - self.z * dlam) / self.lam
        dzl, dzh = (-r_lc - self.zl * dll) / self.ll, (-r_hc - self.zh * dlh) / self.lh
        dmu = np.where(soft, -self.r_w - dlam, 0.0)
        ds = np.where(soft, (-r_sc - self.s * dmu) / mu, 0.0)
        return dd, dlam, dll, dlh, dz, dzl, dzh, ds, dmu

    def _moves(self, step) -> tuple:
        """The pairs of :meth:`_pairs` with their moves along ``step``."""
        _, dlam, dll, dlh, dz, dzl, dzh, ds, dmu = step
        soft = self.soft
        return (
            (self.z, dz, self.lam, dlam), (self.zl, dzl, self.ll, dll),
            (self.zh, dzh, self.lh, dlh), (self.s[soft], ds[soft], self.mu[soft], dmu[soft]),
        )  # fmt: skip

    def _longest(self, step) -> float:
        alpha = 1.0
        for a, da, b, db in self._moves(step):
            for v, dv in ((a, da), (b, db)):
                neg = dv < 0
                if np.any(neg):
                    alpha = min(alpha, float(np.min(-v[neg] / dv[neg])))
        return alpha

    def iterate(self):
        """One predictor-corrector step (call :meth:`converged` first)."""
        self._factor()
        affine = self._direction(0.0, (0.0, 0.0, 0.0, 0.0))
        a = self._longest(affine)
        moved = [(x + a * dx, y + a * dy) for x, dx, y, dy in self._moves(affine)]
        sigma = (self._gap(moved) / self.mu_gap) ** 3
        _, dlam, dll, dlh, dz, dzl, dzh, ds, dmu = affine
        corr = (dz * dlam, np.where(self.soft, ds * dmu, 0.0), dzl * dll, dzh * dlh)
        step = self._direction(sigma * self.mu_gap, corr)
        alpha = min(1.0, 0.99 * self._longest(step))
        dd, dlam, dll, dlh, dz, dzl, dzh, ds, dmu = step
        self.d = self.d + alpha * dd
        self.lam, self.ll, self.lh = (
            self.lam + alpha * dlam,
            self.ll + alpha * dll,
            self.lh + alpha * dlh,
        )
        self.z, self.zl, self.zh = self.z + alpha * dz, self.zl + alpha * dzl, self.zh + alpha * dzh
        self.s = np.where(self.soft, self.s + alpha * ds, 0.0)
        self.mu = np.where(self.soft, self.mu + alpha * dmu, 1.0)
