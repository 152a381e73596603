"""The surrogate over the OCP's intervals: the planner's prediction and its linearisation.

Over interval ``i`` (``L`` steps at current ``I_i``), with the blend of the local models
frozen at the mid-SOC ``s^m_i = s_i + (L / 2) kappa I_i``, ``kappa = dt / (3600 C_b)``::

    x_{i+1} = A^L x_i + S_L B(s^m_i) phi(I_i),          S_L = sum_{l < L} A^l
    s_{i+1} = s_i + L kappa I_i                                                (eq. 9)
    y(j)    = h(s_j) + C(s_j) (A^j x_i + S_j B(s^m_i) phi(I_i)) + D(s_j) phi(I_i)

at the sample ``j`` steps in, ``s_j = s_i + j kappa I_i``: eq. (12) lifted exactly for
the paper's LTI surrogate. :meth:`IntervalModel.linearise` gives the affine model
``x_{i+1} = A^L x_i + b_i I_i + g_i s_i + c_i``, ``y(j) = a_j . [s_i; x_i] + q_j I_i + c_j``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agecharge_edu.charging.problem import ChargingProblem, quadrature
from agecharge_edu.plant.trajectory import OUTPUT_NAMES
from agecharge_edu.surrogate.model import Surrogate

__all__ = ["IntervalModel", "Linearisation", "Prediction"]


@dataclass(frozen=True, eq=False)
class Prediction:
    """The interval model's prediction of a current profile.

    Attributes
    ----------
    states : ndarray, (nr, n + 1)
        The (relevant) state at every interval start, the SOC in row 0.
    soc : ndarray, (ns,)
        The SOC at every sample.
    outputs : dict
        ``{name: (ns,)}`` the sampled outputs.
    """

    states: np.ndarray
    soc: np.ndarray
    outputs: dict


@dataclass(frozen=True, eq=False)
class Linearisation:
    """The interval model linearised around an iterate (the SCP subproblem's data).

    Attributes
    ----------
    prediction : Prediction
        The iterate's own prediction.
    b, g, c : ndarray, (nr, n)
        ``x_{i+1} = A^L x_i + b_i I_i + g_i s_i + c_i`` for the relevant states.
    a : dict
        ``{name: (nr, ns)}``: the sample output's gradient in ``[s_i; x_i]``.
    q, const : dict
        ``{name: (ns,)}``: its slope in ``I_i`` and the constant.
    """

    prediction: Prediction
    b: np.ndarray
    g: np.ndarray
    c: np.ndarray
    a: dict
    q: dict
    const: dict


class IntervalModel:
    """The surrogate lifted to the problem's intervals.

    Parameters
    ----------
    surrogate : Surrogate
    problem : ChargingProblem
        Its intervals and quadrature samples.
    outputs : sequence of str
    live_only : bool
        Compute the samples of the intervals from ``k`` only, the elapsed ones' entries
        zero (what the condensed subproblem reads); else every sample, the elapsed ones
        masked by the subproblem (what the cvxpy subproblem's parameters hold).

    Attributes
    ----------
    states : ndarray of int
        Indices of the carried states in the surrogate's ``[s; x_bar]``.
    lifted : dict
        ``{L: A^L}`` over the carried states (SOC first), for each interval length.
    steps : ndarray of int
        Steps per interval.
    sample_interval, sample_offset : ndarray of int
        Each sample's interval and its steps from the interval's start.
    """

    def __init__(self, surrogate: Surrogate, problem: ChargingProblem, outputs, live_only=False):
        outputs = tuple(outputs)
        for name in outputs:
            if name not in OUTPUT_NAMES:
                raise ValueError(f"outputs: {name!r} is not one of {OUTPUT_NAMES}")
        self.problem, self.outputs = problem, outputs
        self.live_only = bool(live_only)
        self._per_interval = problem.samples_per_interval
        self.states = surrogate.relevant_states(outputs)
        dyn = self.states[1:] - 1  # the carried dynamic states
        A = surrogate.A[np.ix_(dyn, dyn)]
        self._rows = [OUTPUT_NAMES.index(o) for o in outputs]
        self._take(surrogate)
        nd = dyn.size
        self.steps = problem.interval_steps()
        self.sample_interval, self.sample_offset, self.sample_weight_s = quadrature(problem)
        longest = int(self.steps.max())
        powers = np.empty((longest + 1, nd, nd))  # A^j
        sums = np.empty((longest + 1, nd, nd))  # S_j = sum_{l < j} A^l
        ramps = np.empty((longest + 1, nd, nd))  # T_j = sum_{l < j} l A^(j-1-l)
        powers[0], sums[0], ramps[0] = np.eye(nd), np.zeros((nd, nd)), np.zeros((nd, nd))
        for j in range(longest):
            powers[j + 1] = A @ powers[j]
            sums[j + 1] = sums[j] + powers[j]
            ramps[j + 1] = A @ ramps[j] + j * np.eye(nd)
        half = 0.5 * self.steps  # the blend's expansion point, in steps from the start
        self._AL = powers[self.steps]  # (n, nd, nd)
        self._SL = sums[self.steps]
        self._RL = ramps[self.steps] - half[:, None, None] * self._SL
        self._Aj = powers[self.sample_offset]  # (ns, nd, nd)
        self._Sj = sums[self.sample_offset]
        self._Rj = ramps[self.sample_offset] - half[self.sample_interval][:, None, None] * self._Sj
        # a diagonal A (the scheduled surrogate's poles) makes the interval maps diagonal
        eye = np.eye(nd, dtype=bool)
        diagonal = all(np.all(M[:, ~eye] == 0.0) for M in (self._AL, self._SL, self._RL))
        self._diagonals = None
        if diagonal:
            self._diagonals = tuple(
                np.diagonal(M, axis1=1, axis2=2) for M in (self._AL, self._SL, self._RL)
            )
        self.lifted = {}
        for L in np.unique(self.steps):
            full = np.zeros((nd + 1, nd + 1))
            full[0, 0] = 1.0
            full[1:, 1:] = powers[L]
            self.lifted[int(L)] = full

    def _take(self, surrogate: Surrogate) -> None:
        """The surrogate's input and output arrays over the carried states, its capacity."""
        dyn, rows = self.states[1:] - 1, self._rows
        self.surrogate = surrogate
        self._B = surrogate.B[:, dyn, :]  # (G, nd, m)
        self._C = surrogate.C[:, rows][:, :, dyn]  # (G, no, nd)
        self._D = surrogate.D[:, rows, :]  # (G, no, m)
        self._kappa = self.problem.dt / (3600.0 * surrogate.capacity_Ah)
        self._last = None  # the last forward pass: (key, result)
        self._last_lin = None  # the last linearisation: (key, Linearisation)

    def retarget(self, surrogate: Surrogate) -> None:
        """Lift ``surrogate`` instead: the same cell's model at another temperature.

        It must share this one's state basis (``A``, the prescribed poles), its SOC
        schedule and its input scales, as the blends of a
        :class:`~agecharge_edu.surrogate.thermal.ThermalSurrogate` do: the lifted powers
        of ``A`` stay, the input and output arrays and the capacity are ``surrogate``'s.

        Parameters
        ----------
        surrogate : Surrogate
        """
        old = self.surrogate
        if not isinstance(surrogate, Surrogate):
            raise ValueError(f"surrogate must be a Surrogate, got {type(surrogate).__name__}")
        same = (
            surrogate.nstates == old.nstates
            and np.array_equal(surrogate.A, old.A)
            and np.array_equal(surrogate.schedule, old.schedule)
            and tuple(surrogate.input_scales_A) == tuple(old.input_scales_A)
            and surrogate.dt == old.dt
            and np.array_equal(surrogate.relevant_states(self.outputs), self.states)
        )
        if not same:
            raise ValueError(
                "surrogate: a retarget needs the same state basis (A), SOC schedule, input "
                "scales and dt as the surrogate it replaces (a ThermalSurrogate's blends share them)"
            )
        self._take(surrogate)

    def output_states(self, name: str) -> np.ndarray:
        """Positions (in the carried states) of the states that move output ``name``."""
        if name not in self.outputs:
            raise ValueError(f"{name!r} is not one of this model's outputs {self.outputs}")
        own = self.surrogate.relevant_states((name,))
        return np.flatnonzero(np.isin(self.states, own))

    @property
    def kappa(self) -> float:
        """SOC per ampere-step, ``dt / (3600 C_b)`` (eq. 9)."""
        return self._kappa

    @property
    def n_states(self) -> int:
        """Carried states, the SOC included."""
        return self.states.size

    def _inputs(self, s_mid, currents):
        """The interval's drive ``B(s^m_i) phi(I_i)``, the blend's ramp, and their derivatives."""
        sur = self.surrogate
        G, nd, m = self._B.shape
        W, dW, d2W = sur.weights(s_mid), sur.weight_slopes(s_mid), sur.weight_curvatures(s_mid)
        flat = self._B.reshape(G, nd * m)
        B, dB, d2B = ((M @ flat).reshape(-1, nd, m) for M in (W, dW, d2W))
        phi, dphi = sur.inputs(currents), sur.input_slopes(currents)
        half = (0.5 * self.steps * self._kappa)[:, None]
        kI = (self._kappa * currents)[:, None]
        Bphi, dBphi = np.einsum("inm,im->in", B, phi), np.einsum("inm,im->in", dB, phi)
        d2Bphi = np.einsum("inm,im->in", d2B, phi)
        u, du_ds = Bphi, dBphi
        du_dI = np.einsum("inm,im->in", B, dphi) + dBphi * half
        v = dBphi * kI
        dv_ds = d2Bphi * kI
        dv_dI = self._kappa * dBphi + kI * np.einsum("inm,im->in", dB, dphi) + dv_ds * half
        return u, du_dI, du_ds, v, dv_dI, dv_ds, phi, dphi

    def _forward(self, x0, k, currents):
        """Interval-start states and the drive, from interval ``k`` (the last one remembered).

        An SCP iteration evaluates its iterate and then linearises around it: the second
        call finds the first's result (the same arrays, not recomputed).
        """
        x0 = np.asarray(x0, dtype=float)
        key = self._key(x0, k, currents)
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        out = self._rolled(x0, k, currents)
        self._last = (key, out)
        return out

    def _rolled(self, x0, k, currents):
        n = self.steps.size
        x = np.asarray(x0, dtype=float)[self.states]
        soc_start = (
            x[0] + np.concatenate([[0.0], np.cumsum(currents[k:] * self.steps[k:])]) * self._kappa
        )
        soc = np.zeros(n + 1)
        soc[k:] = soc_start
        s_mid = soc[:n] + 0.5 * self.steps * self._kappa * currents
        drive = self._inputs(s_mid, currents)
        u, v = drive[0], drive[3]
        X = np.zeros((self.n_states, n + 1))
        X[:, k] = x
        X[0, k + 1 :] = soc[k + 1 :]
        if self._diagonals is not None:  # the same products and sums, one state at a time
            a, s_u, r_v = self._diagonals
            s_u, r_v = s_u * u, r_v * v
            Xt = X[1:].T  # (n + 1, nd), a view
            for i in range(k, n):
                Xt[i + 1] = a[i] * Xt[i] + s_u[i] + r_v[i]
            return X, drive
        for i in range(k, n):
            X[1:, i + 1] = self._AL[i] @ X[1:, i] + self._SL[i] @ u[i] + self._RL[i] @ v[i]
        return X, drive

    def predict(self, x0, k: int, currents) -> Prediction:
        """The sampled outputs of ``currents`` from ``x0`` at interval ``k`` (mask elapsed ones).

        The last linearisation's own prediction when it was of the same currents (the
        same numbers: both come from one computation).
        """
        currents = np.asarray(currents, dtype=float)
        last = self._last_lin
        if last is not None and last[0] == self._key(x0, k, currents):
            return last[1].prediction
        return self._samples(x0, k, currents, derivatives=False)[0]

    def linearise(self, x0, k: int, currents) -> Linearisation:
        """The prediction of ``currents`` and its affine model (the last one remembered).

        Returns
        -------
        Linearisation
        """
        currents = np.asarray(currents, dtype=float)
        key = self._key(x0, k, currents)
        if self._last_lin is not None and self._last_lin[0] == key:
            return self._last_lin[1]
        lin = self._samples(x0, k, currents, derivatives=True)[1]
        self._last_lin = (key, lin)
        return lin

    @staticmethod
    def _key(x0, k, currents):
        return int(k), np.asarray(x0, dtype=float).tobytes(), currents.tobytes()

    def _samples(self, x0, k, currents, derivatives):
        """The prediction (and linearisation) at every sample, or from interval ``k``'s."""
        if not self.live_only or k == 0:
            return self._sampled(x0, k, currents, derivatives, 0)
        j0 = k * self._per_interval  # the first live sample (samples are in interval order)
        prediction, lin = self._sampled(x0, k, currents, derivatives, j0)
        ns = self.sample_interval.size

        def full(a):  # the elapsed samples' entries zero, along the last axis
            out = np.zeros(a.shape[:-1] + (ns,))
            out[..., j0:] = a
            return out

        prediction = Prediction(
            prediction.states,
            full(prediction.soc),
            {name: full(y) for name, y in prediction.outputs.items()},
        )
        if lin is None:
            return prediction, None
        a, q, const = ({n: full(d[n]) for n in d} for d in (lin.a, lin.q, lin.const))
        return prediction, Linearisation(prediction, lin.b, lin.g, lin.c, a, q, const)

    def _sampled(self, x0, k, currents, derivatives, j0):
        """:meth:`_samples` over the samples from ``j0``."""
        sur = self.surrogate
        X, (u, du_dI, du_ds, v, dv_dI, dv_ds, phi, dphi) = self._forward(x0, k, currents)
        si, off = self.sample_interval[j0:], self.sample_offset[j0:]
        Aj, Sj, Rj = self._Aj[j0:], self._Sj[j0:], self._Rj[j0:]
        Ii = currents[si]
        s = X[0, si] + off * self._kappa * Ii  # SOC at each sample
        xj = (
            np.einsum("jab,jb->ja", Aj, X[1:, si].T)
            + np.einsum("jab,jb->ja", Sj, u[si])
            + np.einsum("jab,jb->ja", Rj, v[si])
        )  # (ns, nd)
        G, no, nd = self._C.shape
        m = self._D.shape[2]
        W = sur.weights(s)
        Cs = (W @ self._C.reshape(G, no * nd)).reshape(-1, no, nd)
        Ds = (W @ self._D.reshape(G, no * m)).reshape(-1, no, m)
        h = sur.h(s)[:, self._rows]
        y = h + np.einsum("jon,jn->jo", Cs, xj) + np.einsum("jom,jm->jo", Ds, phi[si])
        prediction = Prediction(X, s, {name: y[:, r] for r, name in enumerate(self.outputs)})
        if not derivatives:
            return prediction, None
        n = self.steps.size
        live = (np.arange(n) >= k).astype(float)
        # the interval map: x_{i+1} = A^L x_i + S_L u_i + R_L v_i, linearised in (I_i, s_i)
        b = (np.einsum("iab,ib->ia", self._SL, du_dI) + np.einsum("iab,ib->ia", self._RL, dv_dI)).T
        g = (np.einsum("iab,ib->ia", self._SL, du_ds) + np.einsum("iab,ib->ia", self._RL, dv_ds)).T
        drive = np.einsum("iab,ib->ia", self._SL, u) + np.einsum("iab,ib->ia", self._RL, v)
        c = drive.T - b * currents - g * X[0, :n]
        b_full = np.vstack([self.steps * self._kappa, b]) * live
        g_full = np.vstack([np.zeros(n), g]) * live
        c_full = np.vstack([np.zeros(n), c]) * live
        # sample outputs: y = h(s) + C(s) x(j) + D(s) phi, s = s_i + j kappa I
        dW = sur.weight_slopes(s)
        dCs = (dW @ self._C.reshape(G, no * nd)).reshape(-1, no, nd)
        dDs = (dW @ self._D.reshape(G, no * m)).reshape(-1, no, m)
        dy_ds = (
            sur.dh(s)[:, self._rows]
            + np.einsum("jon,jn->jo", dCs, xj)
            + np.einsum("jom,jm->jo", dDs, phi[si])
        )  # at fixed x(j) and phi
        CS = np.einsum("jon,jnb->job", Cs, Sj)  # C(s_j) S_j
        CR = np.einsum("jon,jnb->job", Cs, Rj)  # C(s_j) R_j
        dy_dx = np.einsum("jon,jnb->job", Cs, Aj)  # (ns, no, nd)
        dy_dsi = (
            dy_ds + np.einsum("job,jb->jo", CS, du_ds[si]) + np.einsum("job,jb->jo", CR, dv_ds[si])
        )
        dy_dI = (
            dy_ds * (off * self._kappa)[:, None]
            + np.einsum("job,jb->jo", CS, du_dI[si])
            + np.einsum("job,jb->jo", CR, dv_dI[si])
            + np.einsum("jom,jm->jo", Ds, dphi[si])
        )
        a, q, const = {}, {}, {}
        xbar = X[:, si]  # (nr, ns)
        for r, name in enumerate(self.outputs):
            grad = np.vstack([dy_dsi[:, r], dy_dx[:, r, :].T])  # (nr, ns)
            a[name] = grad
            q[name] = dy_dI[:, r]
            const[name] = y[:, r] - np.sum(grad * xbar, axis=0) - q[name] * Ii
        return prediction, Linearisation(prediction, b_full, g_full, c_full, a, q, const)
