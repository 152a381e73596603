"""The explorer's figure for a live front end: six panels drawn once, updated in place.

:func:`~agecharge_edu.plotting.results.plot_explorer` is the reference: it clears its
axes and draws a snapshot from scratch, with a constrained layout. An
:class:`ExplorerFigure` shows the same data, the same labels and the same axis limits,
but keeps its artists and changes only their data, on a fixed layout, and encodes the
Agg canvas itself: what a dashboard redraws after every change.
"""

from __future__ import annotations

import io

import numpy as np

from agecharge_edu.plotting.results import (
    _EXPLORER_TITLES,
    _explorer_estimate,
    _explorer_front,
    _explorer_front_frame,
    _explorer_scenario,
    _explorer_star,
    _explorer_summary,
)

__all__ = ["ExplorerFigure"]

#: The fixed layout: each panel's ``[left, bottom, width, height]`` in figure fractions,
#: about where a constrained layout puts them, with room on the left for six-character
#: tick labels (a constant current) and on the right for the summary's lines.
LAYOUT = tuple(
    (left, bottom, 0.255, 0.3876) for bottom in (0.5744, 0.0752) for left in (0.052, 0.369, 0.658)
)

#: The PNG's zlib level: 1 encodes several times faster than 6 for a few percent more bytes.
PNG_LEVEL = 1


def _check_dpi(dpi):
    if not (isinstance(dpi, int) and not isinstance(dpi, bool) and 20 <= dpi <= 600):
        raise ValueError(f"dpi must be an integer in [20, 600], got {dpi!r}")


class ExplorerFigure:
    """Lecture 07's six panels on one figure whose artists are updated in place.

    Shows an explorer :class:`~agecharge_edu.course.explorer.Snapshot` as
    :func:`~agecharge_edu.plotting.results.plot_explorer` does (the same series, labels,
    legends, summary and axis limits), on a fixed layout. The sweep's front is drawn
    once per scenario and hidden while another is shown; a legend is rebuilt only when
    its entries change.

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
    """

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
        self.axes = axes = np.array([self.fig.add_axes(rect) for rect in LAYOUT])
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
        Image.fromarray(rgba[..., :3]).save(buffer, format="png", compress_level=PNG_LEVEL)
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
