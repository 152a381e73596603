"""The SCP subproblem of :mod:`agecharge_edu.charging.mpc` as a cvxpy problem: the reference.

:class:`CvxpySubproblem` is a base of
:class:`~agecharge_edu.charging.mpc.ShrinkingHorizonMPC` (``backend="cvxpy"``): the convex
subproblem of one SCP iteration (eqs. 12-16 linearised around the iterate, the loss of
eq. 13 exact in exponential cones or as its quadratic model, the soft bounds with their
exact l1 penalty, the trust region on the SOC), built once as a DPP problem whose
parameters each iteration sets, and solved by Clarabel. The condensed Newton-SQP of
:mod:`agecharge_edu.charging.condensed` solves the same subproblem faster.
"""

from __future__ import annotations

import warnings

import cvxpy as cp
import numpy as np

from agecharge_edu.charging.condensed import SubproblemData

__all__ = ["CvxpySubproblem"]


def _quadratic_loss(z, ns: int) -> dict:
    """The second-order model of eq. (13) in the loss exponents ``z``, and its parameters.

    Around ``zbar``, with ``E = exp(zbar + log w)``: ``grad z + (root z - shift)^2`` per
    sample, ``grad = E``, ``root = sqrt(E / 2)``, ``shift = root zbar`` (DPP).
    """
    grad = cp.Parameter(ns, name="loss_grad")
    root = cp.Parameter(ns, nonneg=True, name="loss_sqrt_curvature")
    shift = cp.Parameter(ns, name="loss_shift")
    loss = grad @ z + cp.sum_squares(cp.multiply(root, z) - shift)
    return dict(loss=loss, grad=grad, root=root, shift=shift)


class CvxpySubproblem:
    """The cvxpy reference subproblem of the planner (a base of ``ShrinkingHorizonMPC``).

    Uses the planner's problem, interval model, samples, bounds and loss model.

    Attributes
    ----------
    subproblem : cvxpy.Problem
        Built once (DPP) by :meth:`_build_cvxpy`; a plan sets its parameters.
    """

    def _build_cvxpy(self):
        """The subproblem as a DPP cvxpy problem, built once (the reference backend)."""
        n, nr, ns = self.problem.n_intervals, self.model.n_states, self._s_int.size
        used = self._used

        Icur = cp.Variable(n, name="current")
        X = cp.Variable((nr, n + 1), name="state")  # the carried states, the SOC in row 0
        # x0 placed in the column of interval k (zeros elsewhere): X[:, k] = x0
        self.x0_at = cp.Parameter((nr, n + 1), name="x0_at_k")
        self.live_x = cp.Parameter((nr, n), nonneg=True, name="live_states")
        self.live_s = cp.Parameter(ns, nonneg=True, name="live_samples")
        # masks the loss of elapsed samples inside the exponent: 0 live, -200 elapsed
        self.log_live_s = cp.Parameter(ns, name="log_live_samples")
        self.i_lo = cp.Parameter(n, name="i_lo")
        self.i_hi = cp.Parameter(n, name="i_hi")
        self.sbar = cp.Parameter(n, name="soc_ref")
        self.trust = cp.Parameter(nonneg=True, name="trust")
        # the interval map linearised along the iterate: X_{i+1} = A^L X_i + b I + g s + c
        self.b = cp.Parameter((nr, n), name="b_current")
        self.g = cp.Parameter((nr, n), name="g_soc")
        self.c = cp.Parameter((nr, n), name="c_const")
        # each sample output: a . X_i + q I_i + c0, over the states that move the output
        self.a = {k: cp.Parameter((self._rows[k].size, ns), name=f"a_{k}") for k in used}
        self.q = {k: cp.Parameter(ns, name=f"q_{k}") for k in used}
        self.c0 = {k: cp.Parameter(ns, name=f"c0_{k}") for k in used}
        I_s = Icur[self._s_int]  # each sample's interval
        self._I_var = Icur

        def output(name):
            X_s = X[self._rows[name]][:, self._s_int]
            return (
                cp.sum(cp.multiply(self.a[name], X_s), axis=0)
                + cp.multiply(self.q[name], I_s)
                + self.c0[name]
            )

        cons = self._dynamics(X, Icur)
        loss = self._objective(output, X, I_s, cons)
        penalty = self._soft_bounds(output, X, cons)
        self.subproblem = cp.Problem(cp.Minimize(loss + penalty), cons)
        if not self.subproblem.is_dpp():  # pragma: no cover - a programming error
            raise RuntimeError("the MPC subproblem is not DPP")
        self._I, self._X = Icur, X

    def _dynamics(self, X, Icur) -> list:
        """Eqs. (12) lifted and (14), and the SOC's trust region: the constraint list."""
        n, nr = self.problem.n_intervals, X.shape[0]
        # Eq. (12) lifted: X[:, i+1] = live_i A^L X[:, i] + b_i I_i + g_i s_i + c_i + x0 [i+1 = k]
        cons = [X[:, 0] == self.x0_at[:, 0], Icur >= self.i_lo, Icur <= self.i_hi]  # eq. (14)
        ones = np.ones((nr, 1))
        for L, AL in self.model.lifted.items():
            idx = np.flatnonzero(self.steps == L)
            step = cp.multiply(self.live_x[:, idx], AL @ X[:, idx])
            step += cp.multiply(
                self.b[:, idx], ones @ cp.reshape(Icur[idx], (1, idx.size), order="F")
            )
            step += cp.multiply(self.g[:, idx], ones @ X[0:1, idx])
            cons.append(X[:, idx + 1] == step + self.c[:, idx] + self.x0_at[:, idx + 1])
        cons.append(cp.abs(X[0, :n] - self.sbar) <= self.trust)  # trust region on the SOC
        return cons

    def _objective(self, output, X, I_s, cons):
        """The scaled loss of eq. (13) at the samples (its quadratic model adds to ``cons``).

        The loss model's constants are parameters (:meth:`_set_parameters`), so that a
        :meth:`retarget` keeps the problem: the exponent ``alpha2 eta2 + c_I I + c_s s``
        as ``alpha2`` times ``eta2``'s own parameters, plus ``c_I`` and ``c_s`` terms.
        """
        ns, rows = self._s_int.size, self._rows["eta2"]
        self.z_a = cp.Parameter((rows.size, ns), name="exponent_a")  # alpha2 a_eta2
        self.z_q = cp.Parameter(ns, name="exponent_q")  # alpha2 q_eta2 + c_I + c_s kappa j
        self.z_c = cp.Parameter(ns, name="exponent_c")  # alpha2 c0_eta2
        self.z_s = cp.Parameter(name="exponent_soc")  # c_s
        self.log_w = cp.Parameter(ns, name="log_weights")
        X_s = X[rows][:, self._s_int]
        exponent = (  # eq. (13) (corrected: + c_I I + c_s s)
            cp.sum(cp.multiply(self.z_a, X_s), axis=0)
            + cp.multiply(self.z_q, I_s)
            + self.z_c
            + self.z_s * X[0, self._s_int]
        )
        if self.settings.loss_model == "exp":  # exact: one exponential cone per sample
            return cp.sum(cp.exp(exponent + self.log_w + self.log_live_s))
        z = cp.Variable(ns, name="loss_exponent")  # its second-order model around the iterate
        cons.append(z == exponent)
        self._quad = _quadratic_loss(z, ns)
        return self._quad["loss"]

    def _soft_bounds(self, output, X, cons):
        """Eqs. (15)-(16), softened by slacks with an exact penalty: the penalty term."""
        ns, slack_terms = self._s_int.size, []
        bound = self._bound_par = {}
        if self._temp is not None:  # T_bar + J (I - I_bar) at the samples (heat_bound)
            n = self.problem.n_intervals
            self.t_jac = cp.Parameter((ns, n), name="temperature_jacobian")
            self.t_const = cp.Parameter(ns, name="temperature_const")
        for name, (lo, hi) in self._bounds.items():
            if name == "temperature_K":
                y = self.t_jac @ self._I_var + self.t_const
            else:
                y = output(name)
            # slacks in units of 0.01 of the output (10 mV, 1 % of a stoichiometry)
            if hi is not None:
                sl = cp.Variable(ns, nonneg=True, name=f"slack_{name}_hi")
                bound[name, 1] = cp.Parameter(name=f"upper_{name}", value=hi)
                cons.append(y <= bound[name, 1] + 0.01 * sl)  # eq. (15), softened
                slack_terms.append(cp.sum(cp.multiply(self.live_s, sl)))
            if lo is not None:
                sl = cp.Variable(ns, nonneg=True, name=f"slack_{name}_lo")
                bound[name, 0] = cp.Parameter(name=f"lower_{name}", value=lo)
                cons.append(y >= bound[name, 0] - 0.01 * sl)
                slack_terms.append(cp.sum(cp.multiply(self.live_s, sl)))
        soc_slack = cp.Variable(nonneg=True, name="slack_soc_final")
        cons.append(
            X[0, self.problem.n_intervals] >= self.problem.soc_final - 0.001 * soc_slack
        )  # eq. (16), softened
        return self.settings.penalty * (sum(slack_terms) + soc_slack)

    def _set_parameters(self, data: SubproblemData):
        """The cvxpy subproblem's parameters from ``data``."""
        n, nr, k, lin = self.problem.n_intervals, self._X.shape[0], data.k, data.lin
        live = (np.arange(n) >= k).astype(float)
        x0_at = np.zeros((nr, n + 1))
        x0_at[:, k] = data.x0
        self.x0_at.value = x0_at
        self.live_x.value = np.tile(live, (nr, 1))
        self.live_s.value = live[self._s_int]
        self.log_live_s.value = np.where(live[self._s_int] > 0, 0.0, -200.0)
        self.i_lo.value, self.i_hi.value = data.box
        self.b.value, self.g.value, self.c.value = lin.b, lin.g, lin.c
        for name in self._used:
            self.a[name].value = lin.a[name][self._rows[name]]
            self.q[name].value = lin.q[name]
            self.c0[name].value = lin.const[name] + data.offset.get(name, 0.0)
        lm = self._loss  # the exponent of eq. (13): alpha2 eta2 + c_I I + c_s s
        self.z_a.value = lm.alpha2 * self.a["eta2"].value
        self.z_q.value = (
            lm.alpha2 * self.q["eta2"].value
            + lm.c_current
            + lm.c_soc * self._s_off * self.model.kappa
        )
        self.z_c.value = lm.alpha2 * self.c0["eta2"].value
        self.z_s.value = lm.c_soc
        self.log_w.value = self._log_w
        if self._temp is not None:
            jac_const = self._temp.parameters(data.temperature, k, data.currents)
            self.t_jac.value, self.t_const.value = jac_const
        for (name, side), par in self._bound_par.items():
            par.value = data.bounds[name][side]
        if self.settings.loss_model == "quadratic":
            self._set_quadratic(data.zbar, live[self._s_int])
        self.sbar.value = data.sbar
        self.trust.value = data.trust

    def _set_quadratic(self, zbar, live_s):
        """The quadratic model's parameters around the iterate's loss exponents ``zbar``."""
        E = live_s * np.exp(zbar + self._log_w)  # elapsed samples: weight 0
        root = np.sqrt(0.5 * E)
        self._quad["grad"].value = E
        self._quad["root"].value = root
        self._quad["shift"].value = root * zbar

    def _solve(self) -> tuple:
        """Solve the subproblem as its parameters stand: cvxpy's status and compile time."""
        try:
            with warnings.catch_warnings():  # an inaccurate solve shows in `status`
                warnings.simplefilter("ignore", UserWarning)
                self.subproblem.solve(
                    solver=self.settings.solver, warm_start=True, **self.solver_options
                )
            status = self.subproblem.status
        except cp.SolverError:
            status = "solver_error"
        compile_s = self.subproblem.compilation_time
        return status, float("nan") if compile_s is None else float(compile_s)
