"""Identifying the surrogates on the DFN: the static map, the dynamics, the loss models (§2.2).

Two phases (Khalik et al. 2021): ``h(s)``, the six outputs at rest over the SOC as a
cubic spline; then the dynamics, fitted to ``y - h(s)`` on a seeded excitation (the ARX
of eqs. 10-11 and 24 for ``kind="paper"``, :mod:`agecharge_edu.surrogate.scheduled` for
``"scheduled"``); then the loss models' constants. :func:`identify` caches the result on
disk (a damaged file is set aside and identified again).
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass, replace

import numpy as np
from scipy.interpolate import CubicSpline

from agecharge_edu._version import __version__
from agecharge_edu.config import deterministic
from agecharge_edu.constants import F, R
from agecharge_edu.plant.ageing import function_name
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.trajectory import OUTPUT_NAMES
from agecharge_edu.storage import atomic_write, cache_dir, load_npz, read_cached, record_version
from agecharge_edu.surrogate.arx import ARXModel, fit_arx
from agecharge_edu.surrogate.model import PAPER_ORDERS, SURROGATE_KINDS, ARXOrders, Surrogate
from agecharge_edu.surrogate.scheduled import (
    ScheduledDesign,
    collect,
    fit,
    run_experiments,
    staircase,
)

__all__ = [
    "IdentificationData",
    "collect_data",
    "cell_functions",
    "coulomb",
    "equilibrium_map",
    "excitation",
    "identify",
]

_CACHE_FORMAT = 2


def excitation(plant: DFN, seed: int = 0, dt: float = 1.0, n_experiments: int = 4):
    """The paper surrogate's identification input: seeded random charging staircases.

    From rest at a random SOC in [0.1, 0.3] to 0.95, levels held 20-240 s, one in six a
    rest (:func:`~agecharge_edu.surrogate.scheduled.staircase`).

    Returns
    -------
    soc0, currents : list
        Each experiment's initial SOC and currents [A].
    """

    def hold(rng):  # 20-240 s, counted in seconds
        seconds = int(rng.integers(20, 241))
        return max(1, int(round(seconds / dt))), seconds, 1.0

    rng = np.random.default_rng(seed)
    socs, currents = [], []
    for _ in range(n_experiments):
        s0 = float(rng.uniform(0.1, 0.3))
        socs.append(s0)
        currents.append(staircase(rng, s0, plant, hold, 1 / 6))
    return socs, currents


def coulomb(soc0, current, dt, capacity_Ah) -> np.ndarray:
    """SOC at the start of each sample, eq. (9)."""
    return soc0 + np.concatenate([[0.0], np.cumsum(current)[:-1]]) * dt / (capacity_Ah * 3600.0)


def equilibrium_map(plant: DFN, n: int = 201):
    """Phase 1 of the identification: the six outputs at rest over SOC 0..1.

    Parameters
    ----------
    plant : DFN
    n : int
        SOC points, evenly from 0 to 1.

    Returns
    -------
    soc : ndarray, (n,)
    rows : ndarray, (n, 6)
        ``plant.rest_outputs`` at each SOC (the surrogate's ``h_grid``).
    """
    soc = np.linspace(0.0, 1.0, n)
    rows = [plant.rest_outputs(plant.initial_state(float(s))).vector for s in soc]
    return soc, np.array(rows)


@dataclass(frozen=True, eq=False)
class IdentificationData:
    """Plant data for identification: phase 1's equilibrium map, phase 2's runs.

    Attributes
    ----------
    soc_grid, h_grid : ndarray
        The equilibrium map.
    soc0, currents : list
        Each experiment's initial SOC and ``I_k`` [A].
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


def _data_from_runs(plant, soc_grid, h_grid, socs, currents, trajectories, dt):
    spline = CubicSpline(soc_grid, h_grid, axis=0)
    ys, eta, rate = [], [], []
    for s0, cur, traj in zip(socs, currents, trajectories, strict=True):
        ys.append(traj.outputs[1:] - spline(coulomb(s0, cur, dt, plant.capacity_Ah)))
        eta.append(traj.eta2[1:])
        rate.append(np.diff(traj.q_loss) * 3600.0)
    return IdentificationData(soc_grid, h_grid, list(socs), list(currents), ys, eta, rate)


@deterministic
def collect_data(
    plant: DFN, seed: int = 0, dt: float = 1.0, kind: str = "paper", design=None, jobs: int = 1
) -> IdentificationData:
    """Run the two identification phases' experiments on ``plant``.

    Parameters
    ----------
    plant : DFN
    seed, dt : int, float
        Seed of the excitation; sampling time [s].
    kind : {"paper", "scheduled"}
        Whose excitation.
    design : ScheduledDesign, optional
        The scheduled excitation's design.
    jobs : int
        Worker processes for the experiments
        (:func:`~agecharge_edu.surrogate.scheduled.run_experiments`); the data are the
        same bit for bit whatever ``jobs``.

    Returns
    -------
    IdentificationData
    """
    soc_grid, h_grid = equilibrium_map(plant)
    if kind == "scheduled":
        runs = collect(plant, design or ScheduledDesign(), seed, dt, jobs)
    elif kind == "paper":
        runs = run_experiments(plant, *excitation(plant, seed, dt), dt, jobs)
    else:
        raise ValueError(f"kind must be one of {SURROGATE_KINDS}, got {kind!r}")
    return _data_from_runs(plant, soc_grid, h_grid, *runs, dt)


def _fit_loss_correction(surrogate: Surrogate, data: IdentificationData) -> tuple:
    """The ``"corrected"`` loss's ``(c_0, c_I [1/A], c_s)``: on charging steps,
    ``log(loss_DFN) - log(alpha1) - alpha2 eta2_sur = c_0 + c_I I + c_s s``."""
    rows, target = [], []
    for s0, cur, rate in zip(data.soc0, data.currents, data.loss_C, strict=True):
        pred = surrogate.simulate(cur, soc0=s0)
        soc = pred.soc[:-1]
        keep = (cur > 0) & (rate > 0)
        log_paper = np.log(surrogate.alpha1) + surrogate.alpha2 * pred.eta2[1:]
        rows.append(np.column_stack([np.ones(keep.sum()), cur[keep], soc[keep]]))
        target.append(np.log(rate[keep]) - log_paper[keep])
    coef = np.linalg.lstsq(np.vstack(rows), np.concatenate(target), rcond=None)[0]
    return tuple(float(c) for c in coef)


def _cache_key(plant: DFN, kind: str, structure, dt: float, seed: int) -> str:
    cell, fns = plant.cell, cell_functions(plant.cell)
    text = repr(
        (kind, cell, fns, plant.mesh, structure, float(dt), int(seed), _CACHE_FORMAT, __version__)
    )
    if getattr(plant, "kernel", "numba") != "numba":  # the kernels agree to rounding only
        text += plant.kernel
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def cell_functions(cell) -> list:
    """Stable names of a cell's property functions, for cache keys (a cell's repr leaves
    them out).

    Parameters
    ----------
    cell : Cell

    Returns
    -------
    list of str
        The open-circuit potentials', the electrolyte diffusivity's and conductivity's.
    """
    return [
        function_name(f)
        for f in (
            cell.negative.ocp,
            cell.positive.ocp,
            cell.electrolyte.diffusivity,
            cell.electrolyte.conductivity,
        )
    ]


@deterministic
def identify(
    plant: DFN | None = None,
    orders: ARXOrders | None = None,
    dt: float = 1.0,
    seed: int = 0,
    cache: bool = True,
    data: IdentificationData | None = None,
    *,
    kind: str = "scheduled",
    design: ScheduledDesign | None = None,
    jobs: int = 1,
) -> Surrogate:
    """Identify a surrogate of ``plant`` in two phases (``h(s)``, then the dynamics).

    Parameters
    ----------
    plant : DFN, optional
        Default: ``DFN()`` (Chen2020 on the reduced default mesh).
    orders : ARXOrders, optional
        The ARX orders of ``kind="paper"``; default the paper's eq. (24).
    dt, seed : float, int
        Sampling time [s]; seed of the excitation.
    cache : bool
        Reuse (or store) the result in :func:`agecharge_edu.storage.cache_dir`.
    data : IdentificationData, optional
        Plant data from :func:`collect_data` of the same kind; never cached.
    kind : {"scheduled", "paper"}
    design : ScheduledDesign, optional
        The scheduled surrogate's structure; default ``ScheduledDesign()``.
    jobs : int
        Worker processes for the plant's experiments (:func:`collect_data`); the
        surrogate is the same bit for bit whatever ``jobs``, and so is its cache entry.

    Returns
    -------
    Surrogate
    """
    plant = plant if plant is not None else DFN()
    if kind not in SURROGATE_KINDS:
        raise ValueError(f"kind must be one of {SURROGATE_KINDS}, got {kind!r}")
    if kind == "scheduled" and orders is not None:
        raise ValueError("orders are the paper's ARX orders: they apply to kind='paper' only")
    if kind == "paper" and design is not None:
        raise ValueError("design is the scheduled surrogate's: it applies to kind='scheduled'")
    orders = PAPER_ORDERS if kind == "paper" and orders is None else orders
    design = ScheduledDesign() if kind == "scheduled" and design is None else design
    if orders is not None and not isinstance(orders, ARXOrders):
        raise ValueError(f"orders must be an ARXOrders, got {type(orders).__name__}")
    if design is not None and not isinstance(design, ScheduledDesign):
        raise ValueError(f"design must be a ScheduledDesign, got {type(design).__name__}")
    if not (isinstance(jobs, (int, np.integer)) and not isinstance(jobs, bool) and jobs >= 1):
        raise ValueError(f"jobs must be a positive integer, got {jobs!r}")
    structure = orders if kind == "paper" else design
    key = _cache_key(plant, kind, structure, dt, seed)
    path = os.path.join(cache_dir(), f"surrogate-{kind}-{key}.npz")
    cache = cache and data is None  # data from elsewhere is not what the key describes
    if cache:  # a damaged file is set aside (read_cached), identified again, overwritten
        stored = read_cached(path, load_npz, lambda a: _stored_problem(a, kind, orders, design))
        if stored is not None:
            return _build(plant, kind, orders, design, dt, seed, stored)
    data = data if data is not None else collect_data(plant, seed, dt, kind, design, jobs)
    eta, rate = np.concatenate(data.eta2), np.concatenate(data.loss_C)
    keep = np.concatenate(data.currents) > 0
    # log(loss per step) = log(alpha1_fit) + alpha2_fit * eta2(delta_n): linear least squares
    slope, intercept = np.polyfit(eta[keep], np.log(rate[keep]), 1)
    arrays = dict(
        soc_grid=data.soc_grid, h_grid=data.h_grid, fit=np.array([np.exp(intercept), slope])
    )
    if kind == "paper":
        arx = fit_arx(
            data.currents,
            data.residual_outputs,
            np.array(orders.na),
            np.array(orders.nb),
            0,
            output_names=OUTPUT_NAMES,
            input_names=("current",),
        )
        names = ("a", "b", "na", "nb", "nk", "residual_std", "residuals", "n_samples")
        arrays.update({k: getattr(arx, k) for k in names}, residuals=np.array(arx.residuals))
    else:
        socs = [
            coulomb(s0, c, dt, plant.capacity_Ah)
            for s0, c in zip(data.soc0, data.currents, strict=True)
        ]
        res = fit(
            data.currents, socs, data.residual_outputs, design, plant.cell.nominal_capacity_Ah, dt
        )
        arrays.update(
            A=np.diag(res.A),
            B=res.B,
            C=res.C,
            D=res.D,
            scales=np.array(res.scales_A),
            residual_std=res.residual_std,
        )
    surrogate = _build(plant, kind, orders, design, dt, seed, arrays)
    arrays["correction"] = np.array(_fit_loss_correction(surrogate, data))
    surrogate = replace(surrogate, loss_correction=tuple(float(c) for c in arrays["correction"]))
    if cache:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        atomic_write(path, lambda tmp: np.savez(tmp, **arrays), suffix=".tmp.npz")
        record_version(path)
    return surrogate


def _stored_problem(arrays: dict, kind: str, orders=None, design=None):
    """What is wrong with a surrogate's stored arrays (missing, misshapen, not finite,
    other orders or design), or None (the cache's check)."""
    ny = len(OUTPUT_NAMES)
    if kind == "paper":
        names = ("a", "b", "na", "nb", "nk", "residual_std", "residuals", "n_samples")
    else:
        names = ("A", "B", "C", "D", "scales", "residual_std")
    missing = [n for n in ("soc_grid", "h_grid", "fit", *names) if n not in arrays]
    if missing:
        return f"it lacks the arrays {missing}"
    n = np.shape(arrays["soc_grid"])
    shapes = {"soc_grid": n, "h_grid": (*n, ny), "fit": (2,), "residual_std": (ny,)}
    if "correction" in arrays:
        shapes["correction"] = (3,)
    if kind == "paper":
        orders = orders if orders is not None else PAPER_ORDERS
        if not np.array_equal(arrays["na"], np.asarray(orders.na)) or not np.array_equal(
            np.ravel(arrays["nb"]), np.asarray(orders.nb)
        ):
            return "its ARX orders are not the ones asked for"
        shapes.update(nk=(ny, 1), n_samples=())
        shapes.update(a=(ny, ny, np.shape(arrays["a"])[-1]), b=(ny, 1, np.shape(arrays["b"])[-1]))
        shapes.update(residuals=(ny, np.shape(arrays["residuals"])[-1]))
    else:
        design = design if design is not None else ScheduledDesign()
        grid, m = len(design.soc_grid), 1 + len(design.asinh_scales_c)
        nx = np.shape(arrays["A"])[0] if np.ndim(arrays["A"]) else 0
        shapes.update(A=(nx, nx), B=(grid, nx, m), C=(grid, ny, nx), D=(grid, ny, m))
        shapes.update(scales=(m - 1,))
    wrong = sorted(k for k, shape in shapes.items() if np.shape(arrays[k]) != shape)
    if len(n) != 1 or n[0] < 2 or wrong:
        return f"the arrays {wrong or ['soc_grid']} are not of the shapes {kind!r} needs"
    bad = sorted(
        k
        for k in shapes
        if np.asarray(arrays[k]).dtype.kind not in "fiu" or not np.all(np.isfinite(arrays[k]))
    )
    if bad:
        return f"the arrays {bad} are not all finite numbers"
    return None


def _build(plant, kind, orders, design, dt, seed, arrays):
    """The Surrogate from its arrays (freshly fitted or read from the cache)."""
    cell = plant.cell
    side, neg = cell.side_reaction, cell.negative
    alpha1 = side.i02_A_m2 * neg.surface_area_m2_m3 * cell.electrode_area_m2 * dt * neg.thickness_m
    alpha2 = -2.0 * side.alpha_c2 * F / (R * cell.temperature_K)
    a1_fit, a2_fit = (float(v) for v in arrays["fit"])
    correction = tuple(float(c) for c in arrays.get("correction", (0.0, 0.0, 0.0)))
    arx = None
    if kind == "paper":
        arx = ARXModel(
            *(arrays[k] for k in ("na", "nb", "nk", "a", "b", "residual_std")),
            int(arrays["n_samples"]),
            OUTPUT_NAMES,
            ("current",),
            list(arrays["residuals"]),
        )
        lti = arx.to_statespace(dt)
        A, B, C, D = (np.asarray(M, dtype=float) for M in (lti.A, lti.B, lti.C, lti.D))
        B, C, D, schedule, scales = B[None], C[None], D[None], np.array([0.5]), ()
        residual_std = arx.residual_std
    else:
        A, B, C, D = arrays["A"], arrays["B"], arrays["C"], arrays["D"]
        schedule, scales = np.asarray(design.soc_grid), tuple(float(a) for a in arrays["scales"])
        residual_std = arrays["residual_std"]
    return Surrogate(
        kind=kind,
        soc_grid=np.asarray(arrays["soc_grid"]),
        h_grid=np.asarray(arrays["h_grid"]),
        A=np.asarray(A, dtype=float),
        schedule=schedule,
        B=np.asarray(B, dtype=float),
        C=np.asarray(C, dtype=float),
        D=np.asarray(D, dtype=float),
        input_scales_A=scales,
        capacity_Ah=plant.capacity_Ah,
        dt=float(dt),
        alpha1=float(alpha1),
        alpha2=float(alpha2),
        alpha1_fit=a1_fit,
        alpha2_fit=a2_fit,
        loss_correction=correction,
        j2_scale=side.i02_A_m2 / F,
        residual_std=np.asarray(residual_std, dtype=float),
        arx=arx,
        orders=orders,
        design=design,
        description=f"{cell.name}, mesh {plant.mesh.negative}/{plant.mesh.separator}/"
        f"{plant.mesh.positive} r {plant.mesh.particle_negative}, seed {seed}",
        temperature_K=float(cell.temperature_K),
    )
