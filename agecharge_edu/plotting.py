"""All of the package's plotting (the only module that imports matplotlib).

Every function takes ``ax=None`` (or ``axes=None``) and returns what it drew on;
times are shown in minutes and currents in A, at this edge only.
"""

from __future__ import annotations

import io
import textwrap

import numpy as np

__all__ = [
    "plot_bode",
    "plot_charges",
    "plot_comparison",
    "plot_current_profiles",
    "plot_estimates",
    "plot_excitation",
    "explorer_figure",
    "plot_explorer",
    "plot_lifetime",
    "plot_mesh_study",
    "plot_monte_carlo",
    "plot_nyquist_impedance",
    "plot_pareto",
    "plot_static_map",
    "plot_step",
    "plot_study",
    "plot_tradeoff",
    "plot_trajectory",
    "plot_validation",
    "png_bytes",
    "pyplot",
    "save",
]


def pyplot():
    """``matplotlib.pyplot``, with a non-interactive backend where a Qt one would need a
    display (the CLI, the tests and ``reproduce`` draw without one)."""
    import matplotlib

    if matplotlib.get_backend().lower().startswith("qt"):  # pragma: no cover
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path, dpi: int = 120) -> str:
    """Write a figure as PNG, atomically (:func:`agecharge_edu.storage.atomic_write`),
    creating its folder, and close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : str or os.PathLike
        The file to write.
    dpi : int

    Returns
    -------
    str
        The path written.
    """
    import os

    from .storage import atomic_write

    path = os.fspath(path)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format="png"))
    pyplot().close(fig)
    return path


def explorer_figure():
    """(fig, axes): :func:`plot_explorer`'s six panels on a bare ``Figure`` (no pyplot, no
    backend, nothing to close), which draws the same in a notebook, Voila or a test."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(13, 6.5), layout="constrained")
    return fig, fig.subplots(2, 3).ravel()


def png_bytes(fig, dpi: int = 90) -> bytes:
    """The figure as PNG bytes (for an ipywidgets ``Image`` or a page); ``dpi`` in 20-600."""
    if not (isinstance(dpi, int) and 20 <= dpi <= 600):
        raise ValueError(f"dpi must be an integer in [20, 600], got {dpi!r}")
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    return buffer.getvalue()


_PANELS = (
    ("current", "current [A]", 1.0),
    ("voltage", "voltage [V]", 1.0),
    ("soc", "SOC [-]", 1.0),
    ("eta2", r"$\bar\eta_2$ [mV]", 1e3),
    ("sn_surf", r"$\bar s_n$ [-]", 1.0),
    ("sp_surf", r"$\bar s_p$ [-]", 1.0),
    ("ce0", r"$\bar c_{e,0}$, $\bar c_{e,L}$ [-]", 1.0),
    ("q_loss", r"$Q_l$ [mAh]", 1e3),
)


def plot_trajectory(trajectory, axes=None, label=None, **style):
    """Current, voltage, SOC and the virtual outputs of a trajectory, vs minutes.

    Parameters
    ----------
    trajectory : PlantTrajectory
    axes : array of 8 matplotlib Axes, optional
        Created (a 4 x 2 figure) when omitted; pass the result back in to overlay.
    label : str, optional
    **style
        Passed to ``Axes.plot``.

    Returns
    -------
    ndarray of Axes
    """
    plt = pyplot()
    if axes is None:
        _, axes = plt.subplots(4, 2, figsize=(10, 9), sharex=True, constrained_layout=True)
    axes = np.asarray(axes).ravel()
    t = trajectory.time / 60.0
    for ax, (name, ylabel, scale) in zip(axes, _PANELS, strict=True):
        ax.plot(t, getattr(trajectory, name) * scale, label=label, **style)
        if name == "ce0":
            ax.plot(
                t, trajectory.ceL * scale, ls="--", **{k: v for k, v in style.items() if k != "ls"}
            )
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    for ax in axes[-2:]:
        ax.set_xlabel("time [min]")
    if label is not None:
        axes[0].legend()
    return axes


def plot_comparison(ours, reference, labels=("agecharge-edu", "PyBaMM"), axes=None):
    """Overlay two trajectories (e.g. the plant against PyBaMM's DFN)."""
    axes = plot_trajectory(
        reference, axes=axes, label=labels[1], color="tab:red", lw=2.5, alpha=0.6
    )
    return plot_trajectory(ours, axes=axes, label=labels[0], color="tab:blue", lw=1.2)


def plot_tradeoff(charge_time_s, q_loss_Ah, capacity_Ah, ax=None, label=None, **style):
    """Capacity loss (% of capacity) against charge time (min)."""
    plt = pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 3.5), constrained_layout=True)
    ax.plot(
        np.asarray(charge_time_s) / 60.0,
        100.0 * np.asarray(q_loss_Ah) / capacity_Ah,
        marker="o",
        label=label,
        **style,
    )
    ax.set_xlabel("charge time [min]")
    ax.set_ylabel(r"$Q_l$ [% of capacity]")
    ax.grid(True, alpha=0.3)
    if label is not None:
        ax.legend()
    return ax


def plot_mesh_study(n_points, errors, ax=None, labels=None):
    """Error of each quantity against the number of unknowns, log-log."""
    plt = pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 3.5), constrained_layout=True)
    errors = np.atleast_2d(np.asarray(errors, dtype=float))
    for k, row in enumerate(errors):
        ax.loglog(n_points, row, marker="o", label=None if labels is None else labels[k])
    ax.set_xlabel("unknowns per time step")
    ax.set_ylabel("error against the finest mesh")
    ax.grid(True, which="both", alpha=0.3)
    if labels is not None:
        ax.legend()
    return ax


_LABELS = {
    "voltage": ("voltage [V]", 1.0),
    "eta2": (r"$\bar\eta_2$ [mV]", 1e3),
    "sn_surf": (r"$\bar s_n$ [-]", 1.0),
    "sp_surf": (r"$\bar s_p$ [-]", 1.0),
    "ce0": (r"$\bar c_{e,0}$ [-]", 1.0),
    "ceL": (r"$\bar c_{e,L}$ [-]", 1.0),
    "j2": (r"$j_2(\delta_n)$ [nmol m$^{-2}$ s$^{-1}$]", 1e9),
}


def plot_validation(validation, axes=None):
    """Fig. 3: the surrogate (blue) against the DFN (red), six outputs and ``j2``.

    The dotted grey line is ``h(s)`` alone, the static map without dynamics.
    """
    plt = pyplot()
    if axes is None:
        _, axes = plt.subplots(4, 2, figsize=(10, 9), sharex=True, constrained_layout=True)
    axes = np.asarray(axes).ravel()
    dfn, sur = validation.dfn, validation.surrogate
    t = dfn.time / 60.0
    for k, (ax, name) in enumerate(zip(axes, _LABELS, strict=False)):
        ylabel, scale = _LABELS[name]
        ax.plot(t, getattr(dfn, name) * scale, color="tab:red", lw=2.2, alpha=0.7, label="DFN")
        ax.plot(t, getattr(sur, name) * scale, color="tab:blue", lw=1.2, label="surrogate")
        if name != "j2":
            ax.plot(t, validation.h_only[:, k] * scale, color="grey", ls=":", label="h(s) only")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    ax = axes[7]
    ax.plot(t, dfn.q_loss * 1e3, color="tab:red", lw=2.2, alpha=0.7, label="DFN")
    ax.plot(t, sur.q_loss * 1e3, color="tab:blue", lw=1.2, label="surrogate, eq. (13)")
    ax.set_ylabel(r"$Q_l$ [mAh]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    axes[0].legend(fontsize=8)
    for ax in axes[-2:]:
        ax.set_xlabel("time [min]")
    return axes


def plot_bode(systems, labels, output, omega=None, axes=None, styles=None):
    """Bode magnitude and phase of one output channel for several systems.

    Parameters
    ----------
    systems : sequence of control.StateSpace
        Discrete systems with a ``"current"`` input and named outputs.
    labels : sequence of str
    output : str
        Output name, e.g. ``"voltage"``.
    omega : ndarray, optional
        Frequencies [rad/s]; default 1e-4 up to the Nyquist frequency.
    """
    import control

    plt = pyplot()
    if axes is None:
        _, axes = plt.subplots(2, 1, figsize=(5, 4.5), sharex=True, constrained_layout=True)
    dt = systems[0].dt
    omega = np.logspace(-4, np.log10(np.pi / dt) - 1e-3, 300) if omega is None else omega
    styles = styles or [{} for _ in systems]
    for sys, label, style in zip(systems, labels, styles, strict=True):
        k = list(sys.output_labels).index(output)
        resp = control.frequency_response(sys[k, 0], omega)
        axes[0].loglog(omega, np.abs(resp.complex).ravel(), label=label, **style)
        axes[1].semilogx(omega, np.degrees(np.unwrap(np.angle(resp.complex.ravel()))), **style)
    axes[0].set_ylabel(f"|{output} / current|")
    axes[1].set_ylabel("phase [deg]")
    axes[1].set_xlabel(r"$\omega$ [rad/s]")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=8)
    return axes


def plot_nyquist_impedance(systems, labels, omega=None, ax=None, styles=None):
    """Impedance-style Nyquist plot of the voltage channel: -Im Z against Re Z.

    ``Z = dV/dI`` with charging current positive, so ``Re Z > 0`` is resistance.
    """
    import control

    plt = pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 4), constrained_layout=True)
    dt = systems[0].dt
    omega = np.logspace(-3.5, np.log10(np.pi / dt) - 1e-3, 400) if omega is None else omega
    styles = styles or [{} for _ in systems]
    for sys, label, style in zip(systems, labels, styles, strict=True):
        k = list(sys.output_labels).index("voltage")
        z = control.frequency_response(sys[k, 0], omega).complex.ravel()
        ax.plot(z.real * 1e3, -z.imag * 1e3, label=label, **style)
    ax.set_xlabel(r"Re $Z$ [m$\Omega$]")
    ax.set_ylabel(r"$-$Im $Z$ [m$\Omega$]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return ax


def plot_step(system, t_final_s=1800.0, axes=None, amplitude=1.0):
    """Response of every output to a current step of ``amplitude`` A."""
    import control

    plt = pyplot()
    n = system.noutputs
    if axes is None:
        _, axes = plt.subplots(
            (n + 1) // 2,
            2,
            figsize=(10, 2.2 * ((n + 1) // 2)),
            sharex=True,
            constrained_layout=True,
        )
    axes = np.asarray(axes).ravel()
    t = np.arange(0.0, t_final_s + system.dt / 2, system.dt)
    resp = control.step_response(system, T=t)
    for k, ax in enumerate(axes[:n]):
        name = system.output_labels[k]
        ylabel, scale = _LABELS.get(name, (name, 1.0))
        ax.plot(t / 60.0, amplitude * resp.outputs[k, 0] * scale)
        ax.set_ylabel(ylabel.replace("[", "per A ["))
        ax.grid(True, alpha=0.3)
    for ax in axes[-2:]:
        ax.set_xlabel("time [min]")
    return axes


def plot_static_map(surrogate, axes=None, soc=None):
    """Phase 1: the equilibrium map ``h(s)`` of the six outputs against SOC."""
    plt = pyplot()
    if axes is None:
        _, axes = plt.subplots(2, 3, figsize=(11, 5), sharex=True, constrained_layout=True)
    axes = np.asarray(axes).ravel()
    soc = np.linspace(0.02, 1.0, 300) if soc is None else soc
    h = surrogate.h(soc)
    for k, (ax, name) in enumerate(zip(axes, list(_LABELS)[:6], strict=True)):
        ylabel, scale = _LABELS[name]
        ax.plot(soc, h[:, k] * scale)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    for ax in axes[-3:]:
        ax.set_xlabel("SOC [-]")
    return axes


def plot_excitation(soc0, currents, capacity_Ah, dt=1.0, axes=None):
    """Phase 2's input: the current of each identification experiment and its SOC."""
    plt = pyplot()
    if axes is None:
        _, axes = plt.subplots(2, 1, figsize=(9, 4.5), sharex=True, constrained_layout=True)
    for k, (s0, cur) in enumerate(zip(soc0, currents, strict=True)):
        t = np.arange(cur.size + 1) * dt / 60.0
        axes[0].step(t[1:], cur, where="pre", lw=0.8, label=f"experiment {k + 1}")
        axes[1].plot(t, s0 + np.r_[0.0, np.cumsum(cur)] * dt / (capacity_Ah * 3600.0), lw=1.0)
    axes[0].set_ylabel("current [A]")
    axes[1].set_ylabel("SOC [-]")
    axes[1].set_xlabel("time [min]")
    axes[0].legend(fontsize=8, ncol=4)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    return axes


def plot_estimates(results, quantity="soc", axes=None):
    """Figs. 5 and 6: the DFN (red) against each estimate (blue), one panel each.

    Parameters
    ----------
    results : sequence of EstimationResult
    quantity : {"soc", "voltage"}
    """
    plt = pyplot()
    if quantity not in ("soc", "voltage"):
        raise ValueError(f"quantity must be 'soc' or 'voltage', got {quantity!r}")
    n = len(results)
    if axes is None:
        _, axes = plt.subplots(
            (n + 1) // 2,
            2,
            figsize=(10, 3.2 * ((n + 1) // 2)),
            sharex=True,
            sharey=True,
            constrained_layout=True,
        )
    axes = np.asarray(axes).ravel()
    for ax, res in zip(axes, results, strict=False):
        t = res.time / 60.0
        truth = res.soc_true if quantity == "soc" else res.voltage_true
        est = res.soc_est if quantity == "soc" else res.voltage_est
        ax.plot(t, truth, color="tab:red", lw=2.2, alpha=0.7, label="DFN")
        ax.plot(t, est, color="tab:blue", lw=1.1, label="estimate")
        err = res.soc_rmse if quantity == "soc" else 1e3 * res.voltage_rmse
        unit = "" if quantity == "soc" else " mV"
        ax.set_title(f"{res.label}: RMSE {err:.3g}{unit}", fontsize=10)
        ax.set_ylabel("SOC [-]" if quantity == "soc" else "voltage [V]")
        ax.grid(True, alpha=0.3)
    for ax in axes[-2:]:
        ax.set_xlabel("time [min]")
    axes[0].legend(fontsize=8)
    return axes


_PANEL_OF = {"voltage": 1, "eta2": 3, "sn_surf": 4, "sp_surf": 5, "ce0": 6, "ceL": 6}


def plot_charges(results, axes=None, bounds=None):
    """Overlay charges (ChargeResult) on the 4 x 2 panels, with the output bounds.

    Parameters
    ----------
    results : sequence of ChargeResult
    axes : array of 8 Axes, optional
    bounds : dict, optional
        ``{output: (lower, upper)}``; default the first result's problem bounds.

    Returns
    -------
    ndarray of Axes
    """
    results = list(results)
    if not results:
        raise ValueError("results must hold at least one ChargeResult")
    for res in results:
        axes = plot_trajectory(res.trajectory, axes=axes, label=res.label, lw=1.3)
    if bounds is None and results[0].problem is not None:
        bounds = results[0].problem.output_bounds
    for name, pair in (bounds or {}).items():
        panel = _PANEL_OF[name]
        for value in pair:
            if value is not None:  # drawn in the panel's units (eta2 in mV)
                axes[panel].axhline(value * _PANELS[panel][2], color="k", ls=":", lw=1.0)
    return axes


def plot_current_profiles(results, nominal_capacity_Ah, ax=None, title=None):
    """Figs. 7 and 8: the applied current of each charge, as a C-rate, vs minutes.

    Parameters
    ----------
    results : sequence of ChargeResult
    nominal_capacity_Ah : float
        Divides the current into a C-rate.
    ax : Axes, optional
    title : str, optional
    """
    plt = pyplot()
    if not nominal_capacity_Ah > 0:
        raise ValueError(f"nominal_capacity_Ah must be > 0, got {nominal_capacity_Ah!r}")
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    for res in results:
        traj = res.trajectory
        ax.step(
            traj.time[1:] / 60.0,
            traj.current[1:] / nominal_capacity_Ah,
            where="pre",
            label=res.label,
            lw=1.4,
        )
    ax.set_xlabel("time [min]")
    ax.set_ylabel("current [C-rate]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title, fontsize=10)
    return ax


_STYLE = {
    "cccv": dict(color="k", ls="--", marker="s"),
    "mscc": dict(color="0.45", ls="--", marker="D"),
    "offline-surrogate": dict(color="tab:orange", marker="^"),
    "offline-dfn": dict(color="tab:purple", marker="v"),
    "offline-dfn-star": dict(color="tab:pink", ls=":", marker="*"),
}
_GAMMA_COLOR = {1.0: "tab:blue", 0.999: "tab:green", 0.995: "tab:red"}
#: Legend text of the hollow markers: charges that missed their target SOC.
_MISSED_NOTE = "hollow: target SOC missed"


def _missed(rows) -> np.ndarray:
    """Which rows missed their target SOC: status ``"short: ..."`` or ``"over: ..."``
    (:attr:`agecharge_edu.charging.ChargeResult.status`)."""
    return rows["status"].astype(str).str.startswith(("short:", "over:")).to_numpy()


def _front_rows(table):
    """The rows a Pareto front draws: ``"ok"`` and those that missed the target SOC
    (drawn hollow); infeasible rows (no charge) are left out."""
    return table[(table["status"] == "ok").to_numpy() | _missed(table)]


def _hollow(ax, x, y, missed, color, marker, size):
    """Hollow markers at the points of ``x, y`` whose ``missed`` is true; True if any."""
    missed = np.asarray(missed, dtype=bool)
    if not missed.any():
        return False
    ax.scatter(
        np.asarray(x)[missed],
        np.asarray(y)[missed],
        marker=marker or "o",
        s=size**2,
        facecolors="none",
        edgecolors=color,
        linewidths=1.0,
        zorder=3,
    )
    return True


def _note_missed(ax, size=4):
    """A legend entry explaining the hollow markers."""
    ax.plot([], [], ls="none", marker="o", ms=size, mfc="none", mec="0.3", label=_MISSED_NOTE)


def plot_pareto(table, axes=None, unit="mAh"):
    """Fig. 4: the DFN's capacity loss against the charge time, per strategy and scenario.

    Parameters
    ----------
    table : pandas.DataFrame
        The sweep's rows (:func:`agecharge_edu.sweep.pareto`). Charges that missed
        their target SOC (status ``"short: ..."`` or ``"over: ..."``) are drawn
        with hollow markers (and a legend note); infeasible rows are left out.
    axes : sequence of Axes, optional
        One per scenario.
    unit : {"mAh", "%"}
    """
    plt = pyplot()
    if unit not in ("mAh", "%"):
        raise ValueError(f"unit must be 'mAh' or '%', got {unit!r}")
    drawn = _front_rows(table)
    scenarios = list(dict.fromkeys(table["scenario"]))
    if axes is None:
        _, axes = plt.subplots(
            1,
            len(scenarios),
            figsize=(6 * len(scenarios), 4.5),
            sharey=True,
            constrained_layout=True,
            squeeze=False,
        )
    axes = np.asarray(axes).ravel()
    any_missed = False
    for ax, scenario in zip(axes, scenarios, strict=False):
        part = drawn[drawn["scenario"] == scenario]
        observer = part["observer"] if "observer" in part else part["strategy"].map(lambda _: "")
        for (strategy, gamma, obs), grp in part.groupby(
            ["strategy", part["gamma"].fillna(-1.0), observer.fillna("")], sort=False
        ):
            grp = grp.sort_values("t_final_min")
            miss = _missed(grp)
            y = 1e3 * grp["q_loss_Ah"] if unit == "mAh" else grp["q_loss_pct"]
            if strategy == "closed-loop":
                style = dict(color=_GAMMA_COLOR.get(gamma, None), marker="o")
                label = f"closed loop, gamma = {gamma:g}"
                if obs == "paper":  # the paper's filter and planner (lecture 06)
                    style.update(ls="--", marker="s")
                    label += ", paper's filter"
            else:
                style, label = _STYLE.get(strategy, {}), strategy
            (line,) = ax.plot(
                grp["t_final_min"], y, label=label, lw=1.3, ms=4, markevery=list(~miss), **style
            )
            marker = style.get("marker", "o")
            any_missed |= _hollow(ax, grp["t_final_min"], y, miss, line.get_color(), marker, 4)
        ax.set_title(scenario, fontsize=10)
        ax.set_xlabel("charge time t_f [min]")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("DFN capacity loss " + ("[mAh]" if unit == "mAh" else "[% of capacity]"))
    if any_missed:
        _note_missed(axes[0])
    axes[0].legend(fontsize=8)
    return axes


def plot_explorer(snapshot, nominal_capacity_Ah, pareto=None, axes=None):
    """Lecture 07's dashboard: one explorer :class:`~agecharge_edu.explore.Snapshot`.

    Panels: the current as a C-rate; SOC and voltage, the DFN's against the
    estimate; the DFN's side-reaction overpotential ``eta2`` [mV] against the
    plating bound ``eta2 >= eta2_min_V`` (:attr:`~agecharge_edu.explore.Setting.eta2_min_V`);
    the charge on the Pareto front (``pareto``, the sweep's table, drawn faintly;
    charges that missed their target SOC as hollow markers, this one too); a
    summary (the status first when it is not ``"ok"``). A charge that missed its
    target SOC is drawn like a delivered one; an infeasible request has no series.

    Parameters
    ----------
    snapshot : Snapshot
    nominal_capacity_Ah : float
        Divides the current into a C-rate.
    pareto : pandas.DataFrame, optional
    axes : array of 6 Axes, optional

    Returns
    -------
    ndarray of Axes
        The six panels.
    """
    plt = pyplot()
    if not nominal_capacity_Ah > 0:
        raise ValueError(f"nominal_capacity_Ah must be > 0, got {nominal_capacity_Ah!r}")
    if axes is None:
        _, axes = plt.subplots(2, 3, figsize=(13, 6.5), constrained_layout=True)
    axes = np.asarray(axes).ravel()
    for ax in axes:
        ax.clear()
    s = snapshot.setting
    t = snapshot.time_s / 60.0
    est = "EKF" if s.strategy == "closed-loop" else "surrogate prediction"
    charged = snapshot.time_s.size > 0  # ok, or a real charge that missed its target
    if charged:
        axes[0].step(t[1:], snapshot.current_A[1:] / nominal_capacity_Ah, where="pre", lw=1.4)
        for ax, truth, guess, bound in (
            (axes[1], snapshot.soc, snapshot.soc_est, None),
            (axes[2], snapshot.voltage_V, snapshot.voltage_est, s.v_max_V),
        ):
            ax.plot(t, truth, color="tab:red", lw=2.0, alpha=0.7, label="DFN")
            if guess is not None:
                ax.plot(t[: len(guess)], guess, color="tab:blue", lw=1.1, label=est)
            if bound is not None:
                ax.axhline(bound, color="k", ls=":", lw=1.0, label="bound")
            ax.legend(fontsize=8)
        axes[3].plot(t, 1e3 * snapshot.eta2_V, color="tab:red", lw=1.6, label="DFN")
        axes[3].axhline(1e3 * s.eta2_min_V, color="k", ls=":", lw=1.0, label="plating bound")
        axes[3].legend(fontsize=8)
    for ax, title in zip(
        axes[:4],
        ("current [C-rate]", "SOC [-]", "voltage [V]", r"$\bar\eta_2$ (plating) [mV]"),
        strict=True,
    ):
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("time [min]")
        ax.grid(True, alpha=0.3)
    ax = axes[4]
    if pareto is not None:
        drawn = _front_rows(pareto)
        scenario = "i_min=0" if s.i_max_c is None else "i_min=0, i_max=1C"
        part = drawn[drawn["scenario"] == scenario]
        any_missed = False
        for (strategy, gamma), grp in part.groupby(
            ["strategy", part["gamma"].fillna(-1.0)], sort=False
        ):
            grp = grp.sort_values("t_final_min")
            label = f"closed loop {gamma:g}" if strategy == "closed-loop" else strategy
            x, y = grp["t_final_min"], 1e3 * grp["q_loss_Ah"]
            (line,) = ax.plot(x, y, lw=0.9, alpha=0.45, label=label)
            any_missed |= _hollow(ax, x, y, _missed(grp), line.get_color(), "o", 3)
        if any_missed:
            _note_missed(ax, 3)
    if charged:
        missed = snapshot.status != "ok"  # hollow, like the sweep's charges that missed
        ax.plot(
            s.t_final_min,
            1e3 * snapshot.q_loss_Ah,
            "*",
            color="k",
            mfc="none" if missed else "k",
            ms=14,
            label="this charge" + (" (target SOC missed)" if missed else ""),
        )
    ax.set_title("on the Pareto front (DFN)", fontsize=10)
    ax.set_xlabel("charge time t_f [min]")
    ax.set_ylabel("capacity loss [mAh]")
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:  # nothing to label: no sweep and no charge
        ax.legend(fontsize=6, ncol=2)
    ax = axes[5]
    ax.axis("off")
    lines = []
    if snapshot.status != "ok":  # infeasible, or a charge that missed its target SOC: why
        lines = textwrap.wrap(snapshot.status, 60)[:3]
    if charged:
        lines += [
            f"Q_l = {1e3 * snapshot.q_loss_Ah:.4f} mAh",
            f"final SOC = {snapshot.final_soc:.3f}",
            *(f"max {k} violation = {1e3 * v:.3g} mV" for k, v in snapshot.max_violation.items()),
        ]
    lines += ["", f"{snapshot.source}, {snapshot.compute_s:.1f} s"]
    ax.text(0.02, 0.95, "\n".join(lines), va="top", family="monospace", fontsize=10)
    return axes


def plot_study(table, group="plant_cell", axes=None, title=None):
    """A robustness study: loss, final SOC and bound excess per group and strategy.

    Parameters
    ----------
    table : pandas.DataFrame
        Rows of :mod:`agecharge_edu.robustness` (``strategy``,
        ``q_loss_mAh``, ``final_soc``, ``max_violation_voltage``,
        ``max_violation_eta2``, ``status``). Charges that missed their target SOC
        are drawn hatched; infeasible ones are left out.
    group : str
        The column on the x axis (``"plant_cell"``, ``"soc0_guess"``, ...).
    axes : array of 3 Axes, optional
    title : str, optional
    """
    plt = pyplot()
    ok = _front_rows(table).copy()
    ok["excess_mV"] = 1e3 * ok[["max_violation_voltage", "max_violation_eta2"]].max(axis=1)
    if axes is None:
        _, axes = plt.subplots(1, 3, figsize=(13, 3.8), constrained_layout=True)
    axes = np.asarray(axes).ravel()
    groups = list(dict.fromkeys(ok[group].map(lambda v: "-" if v is None else v)))
    strategies = list(dict.fromkeys(ok["strategy"]))
    width = 0.8 / max(len(strategies), 1)
    for ax, column, label in zip(
        axes,
        ("q_loss_mAh", "final_soc", "excess_mV"),
        ("DFN capacity loss [mAh]", "final SOC (DFN) [-]", "max excess over 4.2 V / plating [mV]"),
        strict=True,
    ):
        for j, strategy in enumerate(strategies):
            part = ok[ok["strategy"] == strategy]
            keys = part[group].map(lambda v: "-" if v is None else v)
            x = [groups.index(k) + (j - (len(strategies) - 1) / 2) * width for k in keys]
            bars = ax.bar(
                x, part[column], width=width, label=strategy, **_STYLE_BAR.get(strategy, {})
            )
            for bar, missed in zip(bars, _missed(part), strict=True):
                if missed:
                    bar.set_hatch("//")
                    bar.set_edgecolor("k")
        ax.set_xticks(range(len(groups)), [str(g) for g in groups])
        ax.set_xlabel(group)
        ax.set_title(label, fontsize=10)
        ax.grid(True, axis="y", alpha=0.3)
    axes[1].axhline(0.9, color="k", ls=":", lw=1.0)
    if _missed(ok).any():
        axes[0].bar(
            [], [], color="w", edgecolor="k", hatch="//", label="hatched: target SOC missed"
        )
    axes[0].legend(fontsize=8)
    if title:
        axes[0].figure.suptitle(title, fontsize=11)
    return axes


_STYLE_BAR = {
    "closed-loop": dict(color="tab:blue"),
    "offline-surrogate": dict(color="tab:orange"),
    "cccv": dict(color="0.3"),
}


def plot_monte_carlo(table, axes=None):
    """The sensor study: each Monte Carlo closed loop (dots), their mean (bar) and the
    noise-free charges of every strategy (lines), for the loss and the final SOC. Every
    charge that ran is drawn, those that missed their target SOC too (the final-SOC
    panel shows by how much)."""
    plt = pyplot()
    ok = _front_rows(table)
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
    axes = np.asarray(axes).ravel()
    noisy = ok[(ok["strategy"] == "closed-loop") & (ok["voltage_noise_V"] > 0)]
    clean = ok[~ok.index.isin(noisy.index)]
    rng = np.random.default_rng(0)  # jitter of the dots only
    for ax, column, label in zip(
        axes, ("q_loss_mAh", "final_soc"), ("DFN capacity loss [mAh]", "final SOC [-]"), strict=True
    ):
        x = rng.uniform(-0.15, 0.15, len(noisy))
        ax.plot(x, noisy[column], "o", color="tab:blue", alpha=0.6, label="noisy closed loops")
        ax.hlines(noisy[column].mean(), -0.3, 0.3, color="tab:blue", lw=2.5, label="their mean")
        for _, row in clean.iterrows():
            ax.axhline(
                row[column],
                ls="--",
                lw=1.2,
                label=f"{row['strategy']} (no noise)",
                **{k: v for k, v in _STYLE_BAR.get(row["strategy"], {}).items()},
            )
        ax.set_xlim(-1, 1)
        ax.set_xticks([])
        ax.set_title(label, fontsize=10)
        ax.grid(True, axis="y", alpha=0.3)
    axes[0].legend(fontsize=7)
    return axes


def plot_lifetime(results, ax=None):
    """Capacity retention against cycle number, one curve per
    :class:`~agecharge_edu.lifetime.LifetimeResult`, with the end-of-life line."""
    plt = pyplot()
    results = list(results)
    if not results:
        raise ValueError("results must hold at least one LifetimeResult")
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    for res in results:
        ax.plot(
            res.cycles,
            100 * res.retention,
            marker="o",
            ms=3,
            lw=1.4,
            label=f"{res.strategy}: EOL at {res.cycles_to_eol:.0f} cycles"
            + (" (extrapolated)" if res.extrapolated else ""),
            **_STYLE_BAR.get(res.strategy, {}),
        )
    ax.axhline(100 * results[0].eol_retention, color="k", ls=":", lw=1.0)
    ax.set_xlabel("cycle")
    ax.set_ylabel("capacity retention [%]")
    ax.set_title(f"charges of {results[0].t_final_min:g} min, one side reaction", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return ax
