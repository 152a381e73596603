"""Plots of charges and their comparisons: Figs. 5-8, Fig. 4, the explorer, the lifetime."""

from __future__ import annotations

import textwrap

import numpy as np

from agecharge_edu.charging.result import Status, loss_to_compare
from agecharge_edu.charging.strategies import STRATEGIES, reference_strategy
from agecharge_edu.plotting.base import pyplot
from agecharge_edu.plotting.models import PANELS, plot_trajectory

__all__ = [
    "plot_charges",
    "plot_current_profiles",
    "plot_estimates",
    "plot_explorer",
    "plot_lifetime",
    "plot_pareto",
]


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
                axes[panel].axhline(value * PANELS[panel][2], color="k", ls=":", lw=1.0)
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


#: Legend text of the hollow markers: charges that missed their target SOC.
_MISSED_NOTE = "hollow: target SOC missed"


def _missed(rows) -> np.ndarray:
    """Which rows missed their target SOC."""
    return np.array([Status.parse(s).missed for s in rows["status"]], dtype=bool)


def _delivered(rows) -> np.ndarray:
    """Which rows delivered their target SOC."""
    return np.array([Status.parse(s).ok for s in rows["status"]], dtype=bool)


def _front_rows(table):
    """The rows a Pareto front draws: ``"ok"`` and those that missed the target SOC."""
    return table[_delivered(table) | _missed(table)]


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


def _curves(part):
    """The curves of one scenario: ``(rows, label, style)`` per strategy, gamma and observer."""
    observer = part["observer"] if "observer" in part else part["strategy"].map(lambda _: "")
    for (strategy, gamma, obs), grp in part.groupby(
        ["strategy", part["gamma"].fillna(-1.0), observer.fillna("")], sort=False
    ):
        gamma = None if gamma == -1.0 else gamma
        entry = STRATEGIES.get(strategy)
        if entry is None:  # a table of a strategy no longer registered
            style, label = {}, strategy
        else:
            style, label = entry.curve_style(gamma, obs), entry.legend(gamma, obs)
        yield grp.sort_values("t_final_min"), label, style


def plot_pareto(table, axes=None, unit="mAh", relative=False):
    """Fig. 4: the DFN's capacity loss against the charge time, per strategy and scenario.

    The loss is :func:`agecharge_edu.charging.result.loss_to_compare`'s (at the target SOC
    where the table has it); charges that missed their target SOC are hollow.

    Parameters
    ----------
    table : pandas.DataFrame
        The sweep's rows (:func:`agecharge_edu.studies.sweep.pareto`).
    axes : sequence of Axes, optional
        One per scenario (two per scenario with ``relative``).
    unit : {"mAh", "%"}
    relative : bool
        Add a row: each loss relative to the reference strategy's at the same time [%].

    Returns
    -------
    ndarray of Axes
    """
    plt = pyplot()
    if unit not in ("mAh", "%"):
        raise ValueError(f"unit must be 'mAh' or '%', got {unit!r}")
    drawn = _front_rows(table)
    scenarios = list(dict.fromkeys(table["scenario"]))
    rows = 2 if relative else 1
    if axes is None:
        _, axes = plt.subplots(
            rows,
            len(scenarios),
            figsize=(6 * len(scenarios), 4.5 * rows),
            sharex=True,
            sharey="row",
            constrained_layout=True,
            squeeze=False,
        )
    axes = np.asarray(axes).reshape(rows, len(scenarios))
    any_missed = False
    for col, scenario in enumerate(scenarios):
        part = drawn[drawn["scenario"] == scenario]
        bench = part[part["strategy"] == reference_strategy()]
        reference = loss_to_compare(bench).set_axis(bench["t_final_min"])
        for grp, label, style in _curves(part):
            miss = _missed(grp)
            loss = loss_to_compare(grp).to_numpy()
            per_ah = grp["q_loss_pct"].astype(float).to_numpy() / grp["q_loss_Ah"].to_numpy()
            ys = [1e3 * loss if unit == "mAh" else loss * per_ah]
            if relative:
                ref = reference.reindex(grp["t_final_min"]).to_numpy()
                ys.append(100.0 * (loss / ref - 1.0))
            for ax, y in zip(axes[:, col], ys, strict=False):
                (line,) = ax.plot(
                    grp["t_final_min"], y, label=label, lw=1.3, ms=4, markevery=list(~miss), **style
                )
                marker = style.get("marker", "o")
                any_missed |= _hollow(ax, grp["t_final_min"], y, miss, line.get_color(), marker, 4)
        axes[0, col].set_title(scenario, fontsize=10)
        axes[-1, col].set_xlabel("charge time t_f [min]")
        for ax in axes[:, col]:
            ax.grid(True, alpha=0.3)
    axes[0, 0].set_ylabel("DFN capacity loss " + ("[mAh]" if unit == "mAh" else "[% of capacity]"))
    if relative:
        axes[1, 0].set_ylabel("above the offline DFN's loss [%]")
    if any_missed:
        _note_missed(axes[0, 0])
    axes[0, 0].legend(fontsize=8)
    return axes.ravel()


def plot_explorer(snapshot, nominal_capacity_Ah, pareto=None, axes=None):
    """Lecture 07's dashboard: one explorer :class:`~agecharge_edu.course.explorer.Snapshot`.

    Panels: current, SOC, voltage, ``eta2`` against its plating bound, the charge on
    the Pareto front (``pareto`` drawn faintly) and a summary.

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
    est = _explorer_estimate(s)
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
    for ax, title in zip(axes[:4], _EXPLORER_TITLES, strict=True):
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("time [min]")
        ax.grid(True, alpha=0.3)
    ax = axes[4]
    if pareto is not None:
        _explorer_front(ax, pareto, _explorer_scenario(s))
    if charged:
        x, y, style = _explorer_star(snapshot)
        ax.plot(x, y, "*", **style)
    _explorer_front_frame(ax)
    if ax.get_legend_handles_labels()[0]:  # nothing to label: no sweep and no charge
        ax.legend(fontsize=6, ncol=2)
    ax = axes[5]
    ax.axis("off")
    ax.text(0.02, 0.95, _explorer_summary(snapshot), va="top", family="monospace", fontsize=10)
    return axes


#: The titles of the explorer's four time panels.
_EXPLORER_TITLES = ("current [C-rate]", "SOC [-]", "voltage [V]", r"$\bar\eta_2$ (plating) [mV]")


def _explorer_estimate(setting) -> str:
    """The legend label of the strategy's estimate: the EKF's, or the surrogate's prediction."""
    return "EKF" if "observer" in STRATEGIES[setting.strategy].options else "surrogate prediction"


def _explorer_scenario(setting) -> str:
    """The sweep scenario whose front the explorer's Pareto panel shows for ``setting``."""
    return "i_min=0" if setting.i_max_c is None else "i_min=0, i_max=1C"


def _explorer_front(ax, pareto, scenario) -> list:
    """The sweep's front of ``scenario`` drawn faintly on ``ax``: the artists drawn."""
    lines, collections = len(ax.lines), len(ax.collections)
    drawn = _front_rows(pareto)
    part = drawn[drawn["scenario"] == scenario]
    any_missed = False
    for grp, label, _ in _curves(part):
        x, y = grp["t_final_min"], 1e3 * loss_to_compare(grp)
        (line,) = ax.plot(x, y, lw=0.9, alpha=0.45, label=label)
        any_missed |= _hollow(ax, x, y, _missed(grp), line.get_color(), "o", 3)
    if any_missed:
        _note_missed(ax, 3)
    return [*ax.lines[lines:], *ax.collections[collections:]]


def _explorer_star(snapshot):
    """``(x, y, style)`` of the charge's star on the Pareto panel (hollow if it missed)."""
    missed = not snapshot.status.ok  # hollow, like the sweep's charges that missed
    at = getattr(snapshot, "at_target", None)
    shown = snapshot.q_loss_Ah if at is None or at.q_loss_Ah is None else at.q_loss_Ah
    style = dict(
        color="k",
        mfc="none" if missed else "k",
        ms=14,
        label="this charge" + (" (target SOC missed)" if missed else ""),
    )
    return snapshot.setting.t_final_min, 1e3 * shown, style


def _explorer_front_frame(ax):
    """The Pareto panel's title, labels and grid."""
    ax.set_title("on the Pareto front (DFN)", fontsize=10)
    ax.set_xlabel("charge time t_f [min]")
    ax.set_ylabel("capacity loss [mAh]")
    ax.grid(True, alpha=0.3)


def _explorer_summary(snapshot) -> str:
    """The text of the explorer's summary panel: why it missed, the losses, the source."""
    lines = []
    if not snapshot.status.ok:  # infeasible, or a charge that missed its target SOC: why
        lines = textwrap.wrap(snapshot.status, 60)[:3]
    if snapshot.time_s.size > 0:
        at = getattr(snapshot, "at_target", None)
        lines += [
            f"Q_l = {1e3 * snapshot.q_loss_Ah:.4f} mAh",
            *_at_target_lines(at),
            f"final SOC = {snapshot.final_soc:.3f}",
            *(f"max {k} violation = {1e3 * v:.3g} mV" for k, v in snapshot.max_violation.items()),
        ]
    lines += ["", f"{snapshot.source}, {snapshot.compute_s:.1f} s"]
    return "\n".join(lines)


def _at_target_lines(at):
    """The summary's line for the loss at the target SOC (none if not computed)."""
    if at is None:
        return []
    if at.q_loss_Ah is None:
        return textwrap.wrap(f"Q_l at the target SOC: {at.reason}", 60)[:2]
    return [f"Q_l at the target SOC = {1e3 * at.q_loss_Ah:.4f} mAh ({at.how})"]


#: The colours of the lifetime curves, by strategy.
_STYLE_BAR = {
    "closed-loop": dict(color="tab:blue"),
    "offline-surrogate": dict(color="tab:orange"),
    "cccv": dict(color="0.3"),
}


def plot_lifetime(results, ax=None):
    """Capacity retention against cycle, one curve per ``LifetimeResult``, with the end-of-life line."""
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
