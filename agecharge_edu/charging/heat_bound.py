"""The planner's temperature: the surrogate's heat model at the plan's samples, and its bound.

A plan with a temperature bound (``problem.output_bounds["temperature_K"]``) predicts the
cell's temperature from a :class:`~agecharge_edu.surrogate.heat_model.HeatModel` driven by
the planner's own prediction of the current, the voltage and the SOC. Over the
quadrature's spans (sample ``j`` stands for ``w_j`` seconds of its interval's current),
the heat model's implicit-Euler balance integrates exactly for a heat held over a span::

    T_j = r^{w_j} T_{j-1} + (1 - r^{w_j}) T_amb + S_j Q_j,        r = C / (C + G dt)
    E_j = a^{w_j} E_{j-1} + (1 - a^{w_j}) kappa I_j^2,            a = exp(-dt / tau_E)
    Q_j = I_j (V_j - U(s_j)) - (E_j - E_{j-1}) / w_j

with ``S_j = (1 - r^{w_j}) / G`` (``w_j / C`` adiabatic): ``T = T_free + H Q`` with a
constant lower-triangular ``H``. The SCP linearises ``Q`` around its iterate through the
interval model's linearised voltage (condensed in the live currents ``u``):
``T(u) = T_bar + J (u - u_bar)``, a row block of the subproblem in either backend.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["TemperatureRows", "TemperatureLinearisation"]


@dataclass(frozen=True, eq=False)
class TemperatureLinearisation:
    """The sampled temperature of an iterate and its slope in the live currents.

    Attributes
    ----------
    live : ndarray of int
        The live samples' indices.
    temperature : ndarray, (nsl,)
        ``T_bar`` at the live samples [K].
    jacobian : ndarray, (nsl, n - k)
        ``dT / du`` [K/A].
    """

    live: np.ndarray
    temperature: np.ndarray
    jacobian: np.ndarray


class TemperatureRows:
    """The heat model over a problem's quadrature spans (module docstring).

    Parameters
    ----------
    heat_model : HeatModel
        Its ``heat_capacity_J_K``, ``conductance_W_K``, ``storage_J_A2``,
        ``storage_time_s``, ``ocv`` and ``ambient_K``.
    model : IntervalModel
        The planner's interval model (its samples and voltage output).
    """

    def __init__(self, heat_model, model):
        if "voltage" not in model.outputs:
            raise ValueError("model: the temperature needs the interval model's voltage output")
        self.heat = heat_model
        self.model = model
        w = np.asarray(model.sample_weight_s, dtype=float)
        dt = model.problem.dt
        c, g = heat_model.heat_capacity_J_K / dt, heat_model.conductance_W_K
        steps = w / dt
        self._decay = (c / (c + g)) ** steps  # r^{w_j}
        self._gain = steps / c if g == 0 else (1.0 - self._decay) / g  # S_j [K/W]
        self._store = math.exp(-dt / heat_model.storage_time_s) ** steps  # a^{w_j}
        self._w = w

    def _chain(self, j0, decay):
        """``P[s, j] = prod_{j < l <= s} decay_l`` for live samples ``j0 <= j <= s``."""
        logs = np.cumsum(np.log(decay[j0:]))
        P = np.exp(logs[:, None] - logs[None, :])
        return np.tril(P)

    def predict(self, prediction, currents, k: int, start: tuple):
        """The temperature [K] and the stored energy [J] at the live samples.

        Parameters
        ----------
        prediction : Prediction
            The interval model's prediction of ``currents`` from interval ``k``.
        currents : ndarray, (n,)
        k : int
        start : tuple
            ``(T, E)`` now: the measured temperature [K] and the heat model's store [J].

        Returns
        -------
        tuple
            ``(live, T, E, Q)``: the live samples, and at them the temperature, the
            store and the heat.
        """
        m = self.model
        live = np.flatnonzero(m.sample_interval >= k)
        j0 = live[0]
        cur = currents[m.sample_interval[live]]
        V = prediction.outputs["voltage"][live]
        s = prediction.soc[live]
        T0, E0 = start
        Pe = self._chain(j0, self._store)
        drive = (1.0 - self._store[live]) * self.heat.storage_J_A2 * cur**2
        E = Pe @ drive + np.cumprod(self._store[live]) * E0
        dE = np.diff(np.r_[E0, E]) / self._w[live]
        Q = cur * (V - self.heat.ocv(s)) - dE
        Pt = self._chain(j0, self._decay)
        free = np.cumprod(self._decay[live])
        amb = self.heat.ambient_K
        T = free * T0 + (1.0 - free) * amb + Pt @ (self._gain[live] * Q)
        return live, T, E, Q

    def linearise(self, lin, x0, k: int, currents, start: tuple) -> TemperatureLinearisation:
        """:meth:`predict`'s temperature and its Jacobian in the live currents.

        Parameters
        ----------
        lin : Linearisation
            The interval model linearised around ``currents`` (its prediction too).
        x0 : ndarray
            The carried states at the start of interval ``k``.
        k : int
        currents : ndarray, (n,)
        start : tuple
            ``(T, E)`` now.

        Returns
        -------
        TemperatureLinearisation
        """
        m = self.model
        live, T, E, Q = self.predict(lin.prediction, currents, k, start)
        si = m.sample_interval[live] - k  # each live sample's interval in u
        n_live = m.steps.size - k
        dV, ds = _condensed_voltage(lin, x0, k, m)  # (nsl, n_live) each
        cur = currents[m.sample_interval[live]]
        s = lin.prediction.soc[live]
        V = lin.prediction.outputs["voltage"][live]
        onehot = np.zeros((live.size, n_live))
        onehot[np.arange(live.size), si] = 1.0
        # the store: E = Pe drive(I^2), dE/du = Pe diag((1 - a^w) kappa 2 I) onehot
        Pe = self._chain(live[0], self._store)
        dE = Pe @ (
            ((1.0 - self._store[live]) * self.heat.storage_J_A2 * 2.0 * cur)[:, None] * onehot
        )
        d_dE = np.diff(np.vstack([np.zeros(n_live), dE]), axis=0) / self._w[live][:, None]
        dQ = (
            (V - self.heat.ocv(s))[:, None] * onehot
            + cur[:, None] * (dV - self.heat.ocv(s, 1)[:, None] * ds)
            - d_dE
        )
        Pt = self._chain(live[0], self._decay)
        J = Pt @ (self._gain[live][:, None] * dQ)
        return TemperatureLinearisation(live, T, J)

    def violation(self, prediction, currents, k: int, start: tuple, upper: float) -> float:
        """The merit's sum of ``max(T - upper, 0)`` over the live samples [K]."""
        T = self.predict(prediction, currents, k, start)[1]
        return float(np.sum(np.maximum(T - upper, 0.0)))

    def parameters(self, t: TemperatureLinearisation, k: int, currents) -> tuple:
        """``(jacobian (ns, n), constant (ns,))``: ``T = J I + c`` over every sample, the
        elapsed ones zero (the cvxpy subproblem's parameters)."""
        ns, n = self.model.sample_interval.size, self.model.steps.size
        jac, const = np.zeros((ns, n)), np.zeros(ns)
        jac[t.live, k:] = t.jacobian
        const[t.live] = t.temperature - t.jacobian @ currents[k:]
        return jac, const

    def along(self, profile, voltage, soc0: float, start: tuple) -> np.ndarray:
        """The heat model's 1-s temperature along ``profile`` at ``voltage`` (N+1,) [K]."""
        return self.heat.predict(start[0], profile, voltage, soc0, storage0=start[1])


def _condensed_voltage(lin, x0, k, model):
    """The live samples' voltage and SOC, affine in the live currents: their slopes."""
    n = model.steps.size
    rows = model.output_states("voltage")
    nr, nl = model.n_states, n - k
    S = np.zeros((nl + 1, nr, nl))  # d X_{k+r} / du
    for i in range(k, n):
        r = i - k
        M = model.lifted[int(model.steps[i])].copy()
        M[:, 0] += lin.g[:, i]
        S[r + 1, :, :r] = M @ S[r, :, :r]
        S[r + 1, :, r] = lin.b[:, i]
    live = np.flatnonzero(model.sample_interval >= k)
    rel = model.sample_interval[live] - k
    a = lin.a["voltage"][rows][:, live]
    dV = np.einsum("rj,jrl->jl", a, S[rel][:, rows, :])
    dV[np.arange(live.size), rel] += lin.q["voltage"][live]
    ds = S[rel, 0, :].copy()
    ds[np.arange(live.size), rel] += model.sample_offset[live] * model.kappa
    return dV, ds
