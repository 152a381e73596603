"""Plots of charges and their comparisons: Figs. 5-8, Fig. 4, the explorer (drawn anew, or
updated in place for a live dashboard), the lifetime."""

from __future__ import annotations

import io
import textwrap

import numpy as np

from agecharge_edu.charging.result import Status, loss_to_compare
from agecharge_edu.charging.strategies import STRATEGIES, reference_strategy
from agecharge_edu.plotting.base import pyplot
from agecharge_edu.plotting.models import PANELS, plot_trajectory

__all__ = [
    "ExplorerFigure",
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


#: Legend text of the crosses: charges that never reached their target SOC.
_UNREACHED_NOTE = "x: target SOC not reached, loss as made"


def _pareto_losses(grp):
    """A curve's losses to draw [A h] and which of them were never at the target SOC.

    At the target SOC where the table has it (:func:`loss_to_compare`); a row whose charge
    never reached it (``q_loss_at_target_Ah`` empty) has only its loss as made, which is
    not the same charge: it is returned apart, to be drawn off the curve.
    """
    import pandas as pd

    loss = loss_to_compare(grp).to_numpy()
    if "q_loss_at_target_Ah" not in grp:  # a table from before the column: as made
        return loss, np.zeros(len(grp), dtype=bool)
    at = pd.to_numeric(grp["q_loss_at_target_Ah"], errors="coerce").to_numpy(dtype=float)
    return loss, ~np.isfinite(at) & np.isfinite(loss)


def plot_pareto(table, axes=None, unit="mAh", relative=False):
    """Fig. 4: the DFN's capacity loss against the charge time, per strategy and scenario.

    Every loss is at exactly the target SOC
    (:func:`agecharge_edu.charging.result.loss_to_compare`; a table without
    ``q_loss_at_target_Ah`` draws losses as made). A charge that missed its target SOC is
    drawn hollow, at its loss once completed to the target; one that never reached it
    has no loss at the target: it is drawn as a cross at its loss as made, off the curve.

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
    any_missed = any_unreached = False
    for col, scenario in enumerate(scenarios):
        part = drawn[drawn["scenario"] == scenario]
        bench = part[part["strategy"] == reference_strategy()]
        reference = loss_to_compare(bench).set_axis(bench["t_final_min"])
        for grp, label, style in _curves(part):
            loss, unreached = _pareto_losses(grp)
            miss = _missed(grp) & ~unreached
            per_ah = grp["q_loss_pct"].astype(float).to_numpy() / grp["q_loss_Ah"].to_numpy()
            ys = [1e3 * loss if unit == "mAh" else loss * per_ah]
            if relative:
                ref = reference.reindex(grp["t_final_min"]).to_numpy()
                ys.append(100.0 * (loss / ref - 1.0))
            for ax, y in zip(axes[:, col], ys, strict=False):
                on_curve = np.where(unreached, np.nan, y)
                (line,) = ax.plot(
                    grp["t_final_min"],
                    on_curve,
                    label=label,
                    lw=1.3,
                    ms=4,
                    markevery=list(~miss & ~unreached),
                    **style,
                )
                marker = style.get("marker", "o")
                any_missed |= _hollow(ax, grp["t_final_min"], y, miss, line.get_color(), marker, 4)
                if unreached.any():
                    x = grp["t_final_min"].to_numpy()[unreached]
                    ax.scatter(x, y[unreached], marker="x", s=25, color=line.get_color(), zorder=3)
                    any_unreached = True
        axes[0, col].set_title(scenario, fontsize=10)
        axes[-1, col].set_xlabel("charge time t_f [min]")
        for ax in axes[:, col]:
            ax.grid(True, alpha=0.3)
    axes[0, 0].set_ylabel("DFN capacity loss " + ("[mAh]" if unit == "mAh" else "[% of capacity]"))
    if relative:
        axes[1, 0].set_ylabel("above the offline DFN's loss [%]")
    if any_missed:
        _note_missed(axes[0, 0])
    if any_unreached:
        axes[0, 0].plot([], [], ls="none", marker="x", ms=5, color="0.3", label=_UNREACHED_NOTE)
    axes[0, 0].legend(fontsize=8)
    return axes.ravel()


def plot_explorer(snapshot, nominal_capacity_Ah, pareto=None, axes=None):
    """Lecture 08's dashboard: one explorer :class:`~agecharge_edu.course.explorer.Snapshot`.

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
        missed = snapshot.time_s.size > 0  # a charge was made
        lines = textwrap.wrap(("missed its target: " if missed else "") + snapshot.status, 60)[:3]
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
    extended = f", +{at.extension_s / 60.0:.2f} min past t_f" if at.extension_s else ""
    return [f"Q_l at the target SOC = {1e3 * at.q_loss_Ah:.4f} mAh ({at.how}{extended})"]


def _check_dpi(dpi):
    """Refuse a ``dpi`` that is not an integer in 20-600."""
    if not (isinstance(dpi, int) and not isinstance(dpi, bool) and 20 <= dpi <= 600):
        raise ValueError(f"dpi must be an integer in [20, 600], got {dpi!r}")


class ExplorerFigure:
    """Lecture 08's six panels on one figure whose artists are updated in place.

    :func:`plot_explorer` is the reference: it clears its axes and draws a snapshot from
    scratch, with a constrained layout. An ``ExplorerFigure`` shows an explorer
    :class:`~agecharge_edu.course.explorer.Snapshot` with the same data, labels,
    legends, summary and axis limits, but keeps its artists and changes only their data,
    on a fixed layout (``LAYOUT``), and encodes the Agg canvas itself: what a
    dashboard redraws after every change. The sweep's front is drawn once per scenario
    and kept off the panel while another is shown; a legend is rebuilt only when its
    entries change.

    Parameters
    ----------
    nominal_capacity_Ah : float
        Divides the current into a C-rate, > 0.
    pareto : pandas.DataFrame, optional
        The sweep's table, drawn faintly on the Pareto panel.
    dpi : int
        Resolution of :meth:`png`, 20-600.

    Attributes
    ----------
    fig : matplotlib.figure.Figure
        On an Agg canvas.
    axes : ndarray of 6 Axes
        The panels, in :func:`~agecharge_edu.plotting.results.plot_explorer`'s order.
    snapshot : Snapshot or None
        The snapshot shown (None before the first :meth:`show`).
    """

    #: Each panel's ``[left, bottom, width, height]`` in figure fractions: about where a
    #: constrained layout puts them, with room on the left for six-character tick labels
    #: (a constant current) and on the right for the summary's lines.
    LAYOUT = tuple(
        (left, bottom, 0.255, 0.3876)
        for bottom in (0.5744, 0.0752)
        for left in (0.052, 0.369, 0.658)
    )

    #: The PNG's zlib level: 1 encodes faster than the default 6, for about the same bytes
    #: on a figure of lines and text.
    PNG_LEVEL = 1

    def __init__(self, nominal_capacity_Ah, pareto=None, dpi: int = 90):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        if not (isinstance(nominal_capacity_Ah, (int, float)) and nominal_capacity_Ah > 0):
            raise ValueError(f"nominal_capacity_Ah must be > 0, got {nominal_capacity_Ah!r}")
        _check_dpi(dpi)
        self.nominal_capacity_Ah = float(nominal_capacity_Ah)
        self.pareto = pareto
        self.fig = Figure(figsize=(13, 6.5), dpi=dpi)
        FigureCanvasAgg(self.fig)
        self.axes = axes = np.array([self.fig.add_axes(rect) for rect in self.LAYOUT])
        for ax, title in zip(axes[:4], _EXPLORER_TITLES, strict=True):
            ax.set_title(title, fontsize=10)
            ax.set_xlabel("time [min]")
            ax.grid(True, alpha=0.3)
        _explorer_front_frame(axes[4])
        axes[5].axis("off")
        for ax in (*axes[:4], axes[5]):  # no y label to place beside the tick labels
            ax.yaxis.set_label_coords(0.0, 0.5)
        (self._current,) = axes[0].plot([], [], drawstyle="steps-pre", lw=1.4)
        self._truth = [
            axes[k].plot([], [], color="tab:red", lw=2.0, alpha=0.7, label="DFN")[0] for k in (1, 2)
        ]
        self._guess = [axes[k].plot([], [], color="tab:blue", lw=1.1)[0] for k in (1, 2)]
        self._v_bound = axes[2].axhline(0.0, color="k", ls=":", lw=1.0, label="bound")
        (self._eta2,) = axes[3].plot([], [], color="tab:red", lw=1.6, label="DFN")
        self._eta2_bound = axes[3].axhline(0.0, color="k", ls=":", lw=1.0, label="plating bound")
        # above the front's curves (zorder 2), below its hollow markers (3), as drawn last
        (self._star,) = axes[4].plot([], [], "*", zorder=2.5)
        self._text = axes[5].text(0.02, 0.95, "", va="top", family="monospace", fontsize=10)
        self._fronts = {}  # scenario -> the artists of its faint front
        self._scenario = None  # the front on the panel
        self._legends = [None] * 5  # per panel: the entries of its legend
        self._front_key = self._front_pixels = None  # the Pareto panel last drawn
        self._placed = False  # the x labels' places fixed
        self.snapshot = None

    # ------------------------------------------------------------------
    def show(self, snapshot) -> ExplorerFigure:
        """Show ``snapshot``: new data in the artists, rescaled panels. Returns ``self``."""
        charged = snapshot.time_s.size > 0  # ok, or a real charge that missed its target
        s = snapshot.setting
        for artist in [self._current, *self._truth, *self._guess, self._eta2]:
            artist.set_visible(charged)
            if not charged:  # hidden data would still steer a legend's "best" place
                artist.set_data([], [])
        for bound in (self._v_bound, self._eta2_bound):
            bound.set_visible(charged)
        if charged:
            t = snapshot.time_s / 60.0
            self._current.set_data(t[1:], snapshot.current_A[1:] / self.nominal_capacity_Ah)
            series = ((snapshot.soc, snapshot.soc_est), (snapshot.voltage_V, snapshot.voltage_est))
            for truth, guess, (true, guessed) in zip(self._truth, self._guess, series, strict=True):
                truth.set_data(t, true)
                guess.set_visible(guessed is not None)
                if guessed is None:
                    guess.set_data([], [])
                else:
                    guess.set_data(t[: len(guessed)], guessed)
                    guess.set_label(_explorer_estimate(s))
            self._v_bound.set_ydata([s.v_max_V, s.v_max_V])
            self._eta2.set_data(t, 1e3 * snapshot.eta2_V)
            self._eta2_bound.set_ydata([1e3 * s.eta2_min_V, 1e3 * s.eta2_min_V])
        self._show_front(snapshot, charged)
        self._text.set_text(_explorer_summary(snapshot))
        bounds = {2: self._v_bound, 3: self._eta2_bound}
        for k, ax in enumerate(self.axes[:5]):
            self._rescale(ax, bounds.get(k))
            self._legend(k, charged or k == 4)
        self.snapshot = snapshot
        return self

    def png(self) -> bytes:
        """The figure as PNG bytes: the Agg canvas drawn and encoded at zlib level ``PNG_LEVEL``.

        The Pareto panel without its star is drawn only when its front, limits or legend
        changed, and otherwise restored from the pixels of that drawing; the star is drawn
        over it.
        """
        from PIL import Image

        canvas = self.fig.canvas
        front = self.axes[4]
        front.set_animated(True)  # left out of the figure's own drawing
        try:
            canvas.draw()
        finally:
            front.set_animated(False)
        renderer = canvas.get_renderer()
        key = (self._scenario, front.get_xlim(), front.get_ylim(), self._legends[4])
        if key != self._front_key:
            shown = self._star.get_visible()
            self._star.set_visible(False)
            front.draw(renderer)
            self._star.set_visible(shown)
            extent = front.get_tightbbox(renderer).padded(2.0)
            self._front_pixels = canvas.copy_from_bbox(extent.intersection(extent, self.fig.bbox))
            self._front_key = key
        else:
            canvas.restore_region(self._front_pixels)
        if not self._placed:  # the x labels stay where the first drawing put them
            self._place_xlabels()
        if self._star.get_visible():
            front.draw_artist(self._star)
        rgba = np.asarray(canvas.buffer_rgba())
        buffer = io.BytesIO()
        Image.fromarray(rgba[..., :3]).save(buffer, format="png", compress_level=self.PNG_LEVEL)
        return buffer.getvalue()

    # ------------------------------------------------------------------
    def _show_front(self, snapshot, charged):
        """The sweep's front of the snapshot's scenario (drawn once, kept) and its star."""
        ax, scenario = self.axes[4], _explorer_scenario(snapshot.setting)
        if self.pareto is not None and scenario != self._scenario:
            for artist in self._fronts.get(self._scenario, ()):
                artist.remove()  # off the panel: no limits, no legend entry, no "best" place
            if scenario in self._fronts:
                for artist in self._fronts[scenario]:
                    ax.add_artist(artist)
            else:
                ax.set_prop_cycle(None)  # the colours a cleared panel gives
                self._fronts[scenario] = _explorer_front(ax, self.pareto, scenario)
            self._scenario = scenario
        self._star.set_visible(charged)
        if charged:
            x, y, style = _explorer_star(snapshot)
            self._star.set_data([x], [y])
            self._star.set(**style)
        else:
            self._star.set_data([], [])

    def _place_xlabels(self):
        """Fix each x label where the automatic placement put it: below tick labels whose
        height does not change, so placing them again at every drawing finds the same."""
        for ax in self.axes[:5]:
            x, y = ax.xaxis.label.get_position()  # x in axes fractions, y in pixels
            ax.xaxis.set_label_coords(x, ax.transAxes.inverted().transform((0.0, y))[1])
        self._placed = True

    @staticmethod
    def _rescale(ax, bound=None):
        """The limits the reference gives a cleared panel ((0, 1) if it shows nothing).

        As there, a ``bound`` line widens the panel only if it lies outside the limits
        of the rest (with their margins).
        """
        shown = bound is not None and bound.get_visible()
        if shown:
            bound.set_visible(False)
        ax.relim(visible_only=True)
        if not np.isfinite(ax.dataLim.get_points()).all():
            ax.set_xlim(0.0, 1.0)
            ax.set_ylim(0.0, 1.0)
            return
        ax.set_autoscale_on(True)
        ax.autoscale_view()
        if shown:
            bound.set_visible(True)
            lo, hi = ax.get_ybound()
            if not lo <= bound.get_ydata()[0] <= hi:
                ax.relim(visible_only=True)
                ax.autoscale_view()

    def _legend(self, k, shown):
        """Panel ``k``'s legend of its visible labelled lines, rebuilt if they changed."""
        ax = self.axes[k]
        handles = [
            a for a in ax.lines if shown and a.get_visible() and not a.get_label().startswith("_")
        ]
        if k == 4:  # the charge's star last, after the front, as drawn last
            handles = [a for a in handles if a is not self._star] + [self._star] * (
                self._star in handles
            )
        entries = tuple((id(a), a.get_label(), str(a.get_markerfacecolor())) for a in handles)
        if entries == self._legends[k]:
            return
        self._legends[k] = entries
        if ax.get_legend() is not None:
            ax.get_legend().remove()
        if handles:
            style = {"fontsize": 6, "ncol": 2} if k == 4 else {"fontsize": 8}
            ax.legend(handles=handles, **style)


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


#: Colours and labels of the thermal study's strategies (``studies.thermal.STRATEGIES``).
_THERMAL_STYLE = {
    "isothermal": ("tab:gray", "closed loop, isothermal plan"),
    "thermal": ("tab:red", "closed loop, following the heat"),
    "offline-dfn": ("k", "offline DFN optimum"),
    "cccv": ("tab:blue", "CC-CV"),
    "mscc": ("tab:green", "MSCC"),
}


def plot_thermal_fronts(table, axes=None, bounded=True):
    """The thermal study's fronts: the thermal DFN's loss at the target SOC against the
    charge time, one panel per ambient, per strategy (poor cooling solid, good dashed).

    A charge that never reached its target is drawn as a cross at its loss as made; one
    that missed it (ended more than 0.002 from SOC 0.9: its loss once completed to the
    target) or broke a bound (a temperature 0.5 K over its bound, or a voltage or
    plating bound by more than 5 mV) is drawn hollow; the curves join the others.

    Parameters
    ----------
    table : pandas.DataFrame
        :func:`agecharge_edu.studies.thermal.thermal_study`'s rows.
    axes : sequence of Axes, optional
        One per ambient.
    bounded : bool
        Draw the rows with the temperature bound (else those without, where run).

    Returns
    -------
    ndarray of Axes
    """
    plt = pyplot()
    part = table[table["bounded"] == bounded]
    if not bounded:  # the strategies that do not read the bound, as they ran
        part = table[
            (table["bounded"] == bounded) | ~table["strategy"].isin(["thermal", "offline-dfn"])
        ]
    ambients = sorted(dict.fromkeys(part["ambient_C"]))
    if axes is None:
        _, axes = plt.subplots(
            1, len(ambients), figsize=(5 * len(ambients), 4.2), constrained_layout=True,
            squeeze=False,
        )  # fmt: skip
    axes = np.asarray(axes).reshape(-1)
    for ax, ambient in zip(axes, ambients, strict=True):
        here = part[part["ambient_C"] == ambient]
        for (strategy, cooling), grp in here.groupby(["strategy", "cooling"], sort=False):
            grp = grp.sort_values("t_final_min")
            colour, label = _THERMAL_STYLE.get(strategy, ("tab:purple", strategy))
            loss = grp["q_loss_at_target_Ah"].astype(float).to_numpy()
            made = grp["q_loss_Ah"].astype(float).to_numpy()
            t = grp["t_final_min"].to_numpy()
            broke = (
                (grp["over_temperature_K"] > 0.5)
                | (grp["over_voltage_mV"] > 5.0)
                | (grp["plating_mV"] > 5.0)
                | ((grp["final_soc"] - 0.9).abs() > 2e-3)
            ).to_numpy()
            style = "-" if cooling == "poor" else "--"
            on_curve = np.where(broke, np.nan, 1e3 * loss)
            ax.plot(t, on_curve, style, color=colour, lw=1.3,
                    label=f"{label} ({cooling} cooling)")  # fmt: skip
            ok = ~np.isnan(loss)
            ax.plot(t[ok & ~broke], 1e3 * loss[ok & ~broke], "o", color=colour, ms=4)
            ax.plot(t[ok & broke], 1e3 * loss[ok & broke], "o", mfc="none", color=colour, ms=6)
            ax.plot(t[~ok], 1e3 * made[~ok], "x", color=colour, ms=7)
        ax.set_title(f"ambient {ambient:g} °C")
        ax.set_xlabel("charge time [min]")
        ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("capacity loss at the target SOC [mAh]")
    axes[-1].legend(fontsize=7, loc="upper right")
    return axes
