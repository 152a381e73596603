"""The SOC-scheduled surrogate's identification: local models on an SOC grid (beyond the paper).

The model, per output ``o`` (``OUTPUT_NAMES``) and prescribed pole ``p = exp(-dt / tau)``::

    z^a_{k+1} = p z^a_k + (1 - p) beta^a(s_k) I_k         (SOC-scheduled input gains)
    z^b_{k+1} = p z^b_k + (1 - p) beta^b(s_k) I_k
    y_o,k = h_o(s_k) + sum_tau [(1 - s_k) z^a_k + s_k z^b_k] + D_o(s_k) phi(I_k)

with the Hammerstein input ``phi(I) = [I, asinh(I / a_1), ...]`` and ``beta``, ``D``
blended between their values at ``soc_grid`` (:func:`blend_weights`). With the poles
fixed it is linear in its parameters and its one-step prediction is its simulation, so
least squares (:func:`fit`) minimises the output error: the orthonormal-basis-function
form (Heuberger, Van den Hof & Wahlberg 2005; LPV: Toth, Heuberger & Van den Hof 2009).
In state-space form ``A`` is constant and diagonal and ``B(s)``, ``C(s)``, ``D(s)``
blend the local models (Torchio et al. 2017; Plett and Trimboli). :func:`excitation` is
its identification input. Nothing here imports the surrogate.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.signal import lfilter

from agecharge_edu.config import deterministic
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.trajectory import OUTPUT_NAMES, PlantError

__all__ = [
    "ScheduledDesign",
    "collect",
    "excitation",
    "fit",
    "run_experiments",
    "staircase",
    "blend_curvatures",
    "blend_slopes",
    "blend_weights",
    "input_features",
    "input_slopes",
    "segment_polynomials",
]


@dataclass(frozen=True)
class ScheduledDesign:
    """The structure of the SOC-scheduled surrogate and of its identification.

    Parameters
    ----------
    time_constants_s : tuple of float
        The prescribed poles' time constants [s], ``p = exp(-dt / tau)``.
    soc_grid : tuple of float
        SOC points of the local models, increasing, spanning [0, 1].
    asinh_scales_c : tuple of float
        Scales ``a_m`` of ``asinh(I / a_m)``, as C-rates.
    n_experiments : int
        Identification experiments (:func:`excitation`).
    ridge : float
        Ridge weight, relative to the scaled columns' mean square.
    affine_output : bool
        The output map ``(1 - s) z^a + s z^b``, or ``z``.
    """

    time_constants_s: tuple = (5.0, 60.0, 1000.0)
    soc_grid: tuple = tuple(round(0.1 * k, 10) for k in range(11))
    asinh_scales_c: tuple = (0.1, 0.4, 1.6)
    n_experiments: int = 32
    ridge: float = 1e-7
    affine_output: bool = True

    def __post_init__(self):
        taus = tuple(float(t) for t in self.time_constants_s)
        if not taus or any(not (np.isfinite(t) and t > 0) for t in taus):
            raise ValueError(
                f"time_constants_s must be positive seconds, got {self.time_constants_s!r}"
            )
        grid = tuple(float(s) for s in self.soc_grid)
        if len(grid) < 2 or np.any(np.diff(grid) <= 0) or grid[0] != 0.0 or grid[-1] != 1.0:
            raise ValueError(
                f"soc_grid must increase from 0 to 1 with at least 2 points, got {self.soc_grid!r}"
            )
        scales = tuple(float(a) for a in self.asinh_scales_c)
        if any(not (np.isfinite(a) and a > 0) for a in scales):
            raise ValueError(
                f"asinh_scales_c must be positive C-rates, got {self.asinh_scales_c!r}"
            )
        if not (isinstance(self.n_experiments, int) and self.n_experiments >= 2):
            raise ValueError(f"n_experiments must be an integer >= 2, got {self.n_experiments!r}")
        if not (isinstance(self.ridge, (int, float)) and 0.0 <= self.ridge < 1.0):
            raise ValueError(f"ridge must lie in [0, 1), got {self.ridge!r}")
        object.__setattr__(self, "time_constants_s", taus)
        object.__setattr__(self, "soc_grid", grid)
        object.__setattr__(self, "asinh_scales_c", scales)
        object.__setattr__(self, "ridge", float(self.ridge))


def blend_weights(soc, grid) -> np.ndarray:
    """The local models' blending weights at ``soc`` on ``grid`` (N, G).

    The cubic Hermite interpolant of the local models with finite-difference
    (Catmull-Rom) slopes ``m_j = (P_{j+1} - P_{j-1}) / (s_{j+1} - s_{j-1})`` (one-sided
    at the ends), continuously differentiable in the SOC; clamped outside the grid.

    Parameters
    ----------
    soc : float or array_like, (N,)
    grid : array_like, (G,)
        Increasing grid points.

    Returns
    -------
    ndarray, (N, G)
    """
    return _hermite(soc, grid, 0)


def blend_slopes(soc, grid) -> np.ndarray:
    """The derivative of :func:`blend_weights` with respect to the SOC (N, G)."""
    return _hermite(soc, grid, 1)


def blend_curvatures(soc, grid) -> np.ndarray:
    """The second derivative of :func:`blend_weights` with respect to the SOC (N, G)."""
    return _hermite(soc, grid, 2)


def segment_polynomials(grid) -> np.ndarray:
    """The blend weights on each grid segment as cubics: ``W(t) = sum_k P[j, k] t^k``.

    Parameters
    ----------
    grid : array_like, (G,)
        Increasing grid points.

    Returns
    -------
    ndarray, (G - 1, 4, G)
        ``P[j]``: on segment ``j``, ``t = (s - grid[j]) / (grid[j+1] - grid[j])``, the
        weights :func:`blend_weights` gives are ``[1, t, t^2, t^3] @ P[j]`` (read-only).
    """
    return _segment_polynomials(tuple(float(v) for v in np.asarray(grid).ravel()))


@lru_cache(maxsize=16)
def _segment_polynomials(grid: tuple) -> np.ndarray:
    """:func:`segment_polynomials` of a tuple of floats (cached)."""
    g = np.asarray(grid, dtype=float)
    G = g.size
    T = np.zeros((G, G))  # slopes m = T P of grid values P
    T[0, :2] = np.array([-1.0, 1.0]) / (g[1] - g[0])
    T[-1, -2:] = np.array([-1.0, 1.0]) / (g[-1] - g[-2])
    for j in range(1, G - 1):
        T[j, j - 1], T[j, j + 1] = -1.0, 1.0
        T[j] /= g[j + 1] - g[j - 1]
    # h00 = 1 - 3t^2 + 2t^3, h01 = 3t^2 - 2t^3, h10 = t - 2t^2 + t^3, h11 = -t^2 + t^3
    h00, h01 = np.array([1.0, 0.0, -3.0, 2.0]), np.array([0.0, 0.0, 3.0, -2.0])
    h10, h11 = np.array([0.0, 1.0, -2.0, 1.0]), np.array([0.0, 0.0, -1.0, 1.0])
    P = np.zeros((G - 1, 4, G))
    for j in range(G - 1):
        width = g[j + 1] - g[j]
        P[j] = width * (np.outer(h10, T[j]) + np.outer(h11, T[j + 1]))
        P[j, :, j] += h00
        P[j, :, j + 1] += h01
    P.flags.writeable = False  # cached: shared by every caller
    return P


#: The last scalar evaluation per order: ``{order: ((soc, grid), weights)}`` (read-only).
_LAST_SCALAR: dict = {}


def _hermite(soc, grid, order):
    key = grid if isinstance(grid, tuple) else tuple(float(v) for v in np.asarray(grid).ravel())
    if np.ndim(soc) == 0:  # one SOC (the EKF, every step; often the same SOC twice)
        last = _LAST_SCALAR.get(order)
        if last is not None and last[0] == (float(soc), key):
            return last[1]
        weights = _hermite_scalar(float(soc), key, order)
        weights.flags.writeable = False
        _LAST_SCALAR[order] = ((float(soc), key), weights)
        return weights
    return _hermite_array(soc, key, order)


def _hermite_scalar(raw, key, order):
    P = _segment_polynomials(key)
    lo, hi = key[0], key[-1]
    s = min(max(raw, lo), hi)
    j = min(max(bisect_right(key, s) - 1, 0), len(key) - 2)
    width = key[j + 1] - key[j]
    t = (s - key[j]) / width
    if order and not lo <= raw <= hi:
        return np.zeros((1, len(key)))
    if order == 0:
        powers = np.array([1.0, t, t * t, t * t * t])
    elif order == 1:
        powers = np.array([0.0, 1.0, 2.0 * t, 3.0 * t * t]) / width
    else:
        powers = np.array([0.0, 0.0, 2.0, 6.0 * t]) / (width * width)
    return (powers @ P[j])[None, :]


def _hermite_array(soc, key, order):
    P = _segment_polynomials(key)
    lo, hi = key[0], key[-1]
    g = np.asarray(key)
    raw = np.atleast_1d(np.asarray(soc, dtype=float))
    s = np.clip(raw, lo, hi)
    j = np.clip(np.searchsorted(g, s, side="right") - 1, 0, g.size - 2)
    width = g[j + 1] - g[j]
    t = (s - g[j]) / width
    one, zero = np.ones_like(t), np.zeros_like(t)
    if order == 0:
        powers = np.column_stack([one, t, t * t, t**3])
    elif order == 1:
        powers = np.column_stack([zero, one, 2.0 * t, 3.0 * t * t]) / width[:, None]
    else:
        powers = np.column_stack([zero, zero, 2.0 * one, 6.0 * t]) / (width * width)[:, None]
    W = np.einsum("nk,nkg->ng", powers, P[j])
    if order:
        W[(raw < lo) | (raw > hi)] = 0.0  # clamped: flat outside
    return W


def input_features(current, scales_A) -> np.ndarray:
    """The Hammerstein inputs ``phi(I) = [I, asinh(I / a_1), ...]`` (N, 1 + len(scales_A))."""
    if np.size(current) == 1:  # one current (the EKF, every step): plain floats
        value = float(np.asarray(current).ravel()[0])
        return np.array([[value] + [math.asinh(value / a) for a in scales_A]])
    current = np.atleast_1d(np.asarray(current, dtype=float))
    cols = [current] + [np.arcsinh(current / a) for a in scales_A]
    return np.column_stack(cols)


def input_slopes(current, scales_A) -> np.ndarray:
    """``d phi / dI`` at ``current`` (N, 1 + len(scales_A))."""
    current = np.atleast_1d(np.asarray(current, dtype=float))
    cols = [np.ones_like(current)] + [1.0 / np.sqrt(a * a + current * current) for a in scales_A]
    return np.column_stack(cols)


def current_ceiling_c(soc: float) -> float:
    """Every excitation's largest current at ``soc`` [C]: 2C up to 0.6, 0.3C at 0.95."""
    return 2.0 - 1.7 * min(1.0, max(0.0, (soc - 0.6) / 0.35))


def staircase(rng, s0: float, plant: DFN, hold, rest_share: float) -> np.ndarray:
    """A charging staircase from rest at ``s0`` to SOC 0.95 (both surrogates' excitation).

    Each level is a rest with probability ``rest_share``, else uniform from 0.05C up to
    ``current_ceiling_c``.

    Parameters
    ----------
    rng : numpy.random.Generator
    s0 : float
        The starting SOC.
    plant : DFN
    hold : callable
        ``hold(rng) -> (steps, count, unit_s)``: the level's steps and its duration
        (``count * unit_s`` seconds).
    rest_share : float
        The share of levels that are rests.

    Returns
    -------
    ndarray
        One current per step [A].
    """
    c_nom = plant.cell.nominal_capacity_Ah
    cap_As = plant.capacity_Ah * 3600.0
    s, segs = s0, []
    while s < 0.95:
        steps, count, unit_s = hold(rng)
        level = 0.0 if rng.random() < rest_share else float(rng.uniform(0.05, current_ceiling_c(s)))
        segs.append(np.full(steps, level * c_nom))
        s += level * c_nom * count * unit_s / cap_As
    return np.concatenate(segs)


def _smooth_charge(rng, s0, plant, dt):
    """A smooth charge with ripples from ``s0`` to SOC 0.95 (:func:`excitation`)."""
    c_nom = plant.cell.nominal_capacity_Ah
    cap_As = plant.capacity_Ah * 3600.0
    i0, floor = rng.uniform(0.4, 2.0), rng.uniform(0.1, 0.5)
    tau = rng.uniform(600.0, 4000.0)
    freq, phase = rng.uniform(1 / 600, 1 / 20, 4), rng.uniform(0, 2 * np.pi, 4)
    amp = rng.uniform(0.0, 0.25)
    hold = max(1, int(round(5.0 / dt)))  # held 5 s
    s, out, k = s0, [], 0
    while s < 0.95:
        t = k * dt
        base = floor + (i0 - floor) * np.exp(-t / tau)
        ripple = 1.0 + 2.0 * amp * float(np.mean(np.sin(2 * np.pi * freq * t + phase)))
        level = max(0.0, min(base * ripple, current_ceiling_c(s))) * c_nom
        out += [level] * hold
        s += level * hold * dt / cap_As
        k += hold
    return np.array(out)


def excitation(plant: DFN, design: ScheduledDesign, seed: int = 0, dt: float = 1.0):
    """The scheduled surrogate's identification input: staircases and smooth charges.

    From rest at stratified SOCs in [0.05, 0.35] to 0.95. Even experiments are
    staircases (levels of 10 s to 10 min, log-uniform, one in eight a rest); odd ones
    decay from 0.4-2C to 0.1-0.5C (time constant 10-67 min) with ripples of up to 25 %,
    held 5 s at a time.

    Returns
    -------
    soc0, currents : list
        Each experiment's initial SOC and currents [A].
    """

    def hold(rng):  # log-uniform in [10 s, 10 min]
        steps = max(1, int(np.exp(rng.uniform(np.log(10.0), np.log(600.0))) / dt))
        return steps, steps, dt

    rng = np.random.default_rng(seed)
    socs, currents = [], []
    for e in range(design.n_experiments):
        # start SOCs stratified over [0.05, 0.35] (staircases and smooth runs each)
        s0 = float(0.05 + 0.3 * ((e // 2) + rng.uniform()) / ((design.n_experiments + 1) // 2))
        if e % 2 == 0:
            cur = staircase(rng, s0, plant, hold, 1 / 8)
        else:
            cur = _smooth_charge(rng, s0, plant, dt)
        socs.append(s0)
        currents.append(cur)
    return socs, currents


@dataclass(frozen=True, eq=False)
class ScheduledFit:
    """The fitted local models and the data they came from.

    Attributes
    ----------
    A : ndarray, (n,)
        The diagonal of the constant state matrix (the prescribed poles, one per state).
    B, C, D : ndarray
        Local models on the SOC grid: ``B`` (G, n, m), ``C`` (G, 6, n), ``D`` (G, 6, m).
    scales_A : tuple of float
        The asinh scales [A].
    state_outputs : ndarray of int, (n,)
        The output each state belongs to.
    residual_std : ndarray, (6,)
        Standard deviation of the simulation error on the identification data.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    scales_A: tuple
    state_outputs: np.ndarray
    residual_std: np.ndarray


def _design_matrix(current, soc, poles, grid, scales_A, affine=True):
    """Regressors of one experiment: ``(1 - s) x_gp``, ``s x_gp`` (or ``x_gp``) and
    ``w_g(s) phi(I)``, with ``x_gp`` pole ``p`` driven by ``w_g(s) I`` from rest."""
    W = blend_weights(soc, grid)
    states = []
    for g in range(grid.size):
        u = W[:, g] * current
        for p in poles:
            states.append(lfilter([0.0, 1.0 - p], [1.0, -p], u))  # x_{k+1} = p x_k + (1-p) u_k
    X = np.column_stack(states)  # (N, G * P)
    static = (W[:, :, None] * input_features(current, scales_A)[:, None, :]).reshape(len(soc), -1)
    if not affine:
        return np.hstack([X, static])
    return np.hstack([(1.0 - soc)[:, None] * X, soc[:, None] * X, static])


def fit(
    currents, socs, residual_outputs, design: ScheduledDesign, nominal_capacity_Ah: float, dt=1.0
):
    """Least-squares fit of the scheduled model on ``y - h(s)`` (all outputs at once).

    Parameters
    ----------
    currents, socs : list of ndarray
        ``I_k`` [A] and ``s_k`` (eq. 9) of each experiment.
    residual_outputs : list of ndarray
        ``y_k - h(s_k)``, (N, 6) per experiment.
    design : ScheduledDesign
    nominal_capacity_Ah : float
        Sets the asinh scales in amperes.
    dt : float

    Returns
    -------
    ScheduledFit
    """
    grid = np.asarray(design.soc_grid)
    poles = np.exp(-dt / np.asarray(design.time_constants_s))
    scales = tuple(a * nominal_capacity_Ah for a in design.asinh_scales_c)
    G, P, m, ny = grid.size, poles.size, 1 + len(scales), len(OUTPUT_NAMES)
    parts = 2 if design.affine_output else 1
    n_cols = parts * G * P + G * m
    flags = (design.affine_output,)
    gram, rhs, sq, count = np.zeros((n_cols, n_cols)), np.zeros((n_cols, ny)), np.zeros(n_cols), 0
    for cur, s, y in zip(currents, socs, residual_outputs, strict=True):
        Phi = _design_matrix(
            np.asarray(cur, float), np.asarray(s, float), poles, grid, scales, *flags
        )
        gram += Phi.T @ Phi
        rhs += Phi.T @ np.asarray(y, float)
        sq += np.sum(Phi * Phi, axis=0)
        count += Phi.shape[0]
    # column scaling, so that one ridge fits all columns
    scale = np.where(sq > 0, np.sqrt(sq / count), 1.0)
    scaled = gram / np.outer(scale, scale) + design.ridge * count * np.eye(n_cols)
    theta = np.linalg.solve(scaled, rhs / scale[:, None]) / scale[:, None]  # (n_cols, 6)
    # realisation, block diagonal by output: states (o, part a/b, pole)
    n = ny * parts * P
    A = np.tile(poles, parts * ny)
    state_outputs = np.repeat(np.arange(ny), parts * P)
    B = np.zeros((G, n, m))
    C = np.zeros((G, ny, n))
    D = np.transpose(theta[parts * G * P :].reshape(G, m, ny), (0, 2, 1)).copy()  # (G, 6, m)
    gains = theta[: parts * G * P].reshape(parts, G, P, ny)  # beta at the grid points
    for o in range(ny):
        for part in range(parts):
            idx = (o * parts + part) * P + np.arange(P)
            B[:, idx, 0] = (1.0 - poles) * gains[part, :, :, o]
            if parts == 1:
                C[:, o, idx] = 1.0
            else:  # the output map is affine in s: (1 - s) z^a + s z^b
                C[:, o, idx] = ((1.0 - grid) if part == 0 else grid)[:, None]
    res = [
        np.asarray(y, float)
        - _design_matrix(np.asarray(c, float), np.asarray(s, float), poles, grid, scales, *flags)
        @ theta
        for c, s, y in zip(currents, socs, residual_outputs, strict=True)
    ]
    return ScheduledFit(A, B, C, D, scales, state_outputs, np.std(np.vstack(res), axis=0))


def run_experiments(plant: DFN, socs, currents, dt: float = 1.0, jobs: int = 1):
    """Run identification experiments on ``plant``, each from rest at its SOC.

    An experiment that drives the plant to a physical limit is cut a minute before it.

    Parameters
    ----------
    plant : DFN
    socs, currents : list
        Each experiment's initial SOC and currents [A].
    dt : float
        Sampling time [s].
    jobs : int
        Worker processes; 1 runs the experiments here, one after another. The
        experiments are independent and each runs with one BLAS thread, so the result
        is the same bit for bit whatever ``jobs``.

    Returns
    -------
    soc0, currents, trajectories : list
        The currents as run (cut where the plant stopped) and their trajectories.
    """
    if not (isinstance(jobs, (int, np.integer)) and not isinstance(jobs, bool) and jobs >= 1):
        raise ValueError(f"jobs must be a positive integer, got {jobs!r}")
    socs, currents = list(socs), list(currents)
    if len(socs) != len(currents):
        raise ValueError(
            f"socs and currents must have one entry per experiment, got {len(socs)} "
            f"and {len(currents)}"
        )
    jobs = min(int(jobs), len(socs))
    if jobs <= 1:
        runs = [_run_experiment(plant, s0, cur, dt) for s0, cur in zip(socs, currents, strict=True)]
    else:
        from concurrent.futures import ProcessPoolExecutor

        longest_first = sorted(range(len(socs)), key=lambda i: -np.size(currents[i]))
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = {
                i: pool.submit(_run_experiment, plant, socs[i], currents[i], dt)
                for i in longest_first
            }
            runs = [futures[i].result() for i in range(len(socs))]
    return socs, [cur for cur, _ in runs], [traj for _, traj in runs]


@deterministic
def _run_experiment(plant: DFN, s0: float, cur, dt: float):
    """One experiment of :func:`run_experiments`: ``(currents as run, trajectory)``."""
    try:
        return cur, plant.simulate(cur, dt=dt, soc0=s0)
    except PlantError as err:
        cur = cur[: max(60, int(err.time_s / dt) - 60)]
        return cur, plant.simulate(cur, dt=dt, soc0=s0)


def collect(plant: DFN, design: ScheduledDesign, seed: int = 0, dt: float = 1.0, jobs: int = 1):
    """Run :func:`excitation` on ``plant``.

    Parameters
    ----------
    plant : DFN
    design : ScheduledDesign
    seed, dt : int, float
        Seed of the excitation; sampling time [s].
    jobs : int
        Worker processes (:func:`run_experiments`).

    Returns
    -------
    soc0, currents, trajectories : list
        As :func:`run_experiments`.
    """
    return run_experiments(plant, *excitation(plant, design, seed, dt), dt, jobs)
