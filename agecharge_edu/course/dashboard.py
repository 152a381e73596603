"""Lecture 08's dashboard: :meth:`Explorer.update` behind ipywidgets controls.

One :class:`Dashboard` serves the notebook (``.show()``), the web app
(:mod:`agecharge_edu.course.webapp`) and the static course page, for which its display
also carries an HTML rendering of its state. A control change redraws; a refused setting
or a failed charge shows its message in the status line and raises nothing.
"""

from __future__ import annotations

import base64
import html
import time
from dataclasses import fields

from agecharge_edu.course.explorer import Explorer, Setting, Snapshot

__all__ = ["CONTROL_NAMES", "Dashboard"]

#: The controls: one per field of :class:`agecharge_edu.course.explorer.Setting`, in order.
CONTROL_NAMES = tuple(spec.name for spec in fields(Setting))

#: The ways a :class:`Dashboard` redraws its figure (its ``renderer``).
RENDERERS = ("in-place", "reference")

_STYLES = {
    "ready": "color: #26a269",
    "computing": "color: #c64600; font-weight: bold",
    "missed": "color: #c64600",
    "error": "color: #c01c28; font-weight: bold",
}


def _with(options, value):
    """``options`` with ``value`` added (sorted) if it is not among them."""
    return options if value in options else tuple(sorted((*options, value)))


def _control(W, spec, value):
    """The control of one :class:`Setting` field, built from its metadata."""
    meta = spec.metadata
    common = {"description": meta["label"], "style": {"description_width": "initial"}}
    slider = {"continuous_update": False, **common}
    if "choices" in meta:
        return W.Dropdown(options=meta["choices"], value=value, **common)
    if "none" in meta:  # presets and None, which 0.0 stands for (a Dropdown reads a value
        # of None as "nothing selected")
        unit = meta.get("unit", "")
        shown = meta["presets"] if value in (None, *meta["presets"]) else (*meta["presets"], value)
        options = ((meta["none"], 0.0), *((f"{p:g}{unit}", p) for p in shown))
        return W.Dropdown(options=options, value=value or 0.0, **common)
    if "presets" in meta:
        return W.SelectionSlider(options=_with(meta["presets"], value), value=value, **slider)
    if meta.get("typed"):  # not bounded: a value out of range reaches the explorer's message
        return W.FloatText(value=value, step=meta["step"], **common)
    lo, hi = meta["range"]
    if meta.get("integer"):
        return W.IntSlider(value=value, min=lo, max=hi, step=meta["step"], **slider)
    readout = {"readout_format": meta["format"]} if "format" in meta else {}
    return W.FloatSlider(value=value, min=lo, max=hi, step=meta["step"], **readout, **slider)


def _observes(setting) -> bool:
    """Whether the setting's strategy runs an observer (the closed loop)."""
    from agecharge_edu.charging.strategies import STRATEGIES

    return "observer" in STRATEGIES[setting.strategy].options


class Dashboard:
    """The explorer's controls, status, summary and figure as one ipywidget.

    Parameters
    ----------
    explorer : Explorer
    pareto : pandas.DataFrame, optional
        The sweep's table for the Pareto panel (default ``explorer.pareto``).
    dpi : int
        Resolution of the figure, 20-600.
    renderer : {"in-place", "reference"}
        How the figure is redrawn: ``"in-place"`` (default) updates the artists of one
        :class:`agecharge_edu.plotting.results.ExplorerFigure`; ``"reference"`` draws it anew
        with :func:`agecharge_edu.plotting.results.plot_explorer` on a constrained layout. Both
        show the same data, labels and axis limits.
    **settings
        Initial values of the controls (fields of :class:`Setting`).

    Attributes
    ----------
    controls : dict of str to ipywidgets.Widget
        One per name of :data:`CONTROL_NAMES`, CSS class ``agecharge-control-<name>``.
    status, summary : ipywidgets.HTML
        ``computing...``, ``ready`` or the error message; the charge in one line.
    bar : ipywidgets.FloatProgress
    image : ipywidgets.Image
        The six panels as PNG.
    widget : ipywidgets.VBox
        All of the above.
    snapshot : Snapshot or None
        The charge shown (None before the first redraw).
    error : str or None
        The message of the last refused setting or failed charge.
    figure : ExplorerFigure or None
        The figure the ``"in-place"`` renderer updates (None for ``"reference"``).
    timings : dict
        Wall times [s] of the last redraw shown: ``update_s`` (:meth:`Explorer.update`)
        and ``render_s`` (the figure drawn and encoded); the status line carries them as
        ``data-update-s`` and ``data-render-s``.
    """

    def __init__(
        self, explorer: Explorer, pareto=None, dpi: int = 90, renderer="in-place", **settings
    ):
        import ipywidgets as W

        from agecharge_edu import plotting

        if not isinstance(explorer, Explorer):
            raise ValueError(
                f"explorer must be an agecharge_edu.course.explorer.Explorer, got {explorer!r}"
            )
        unknown = set(settings) - set(CONTROL_NAMES)
        if unknown:
            raise ValueError(f"unknown setting(s) {sorted(unknown)}; use {list(CONTROL_NAMES)}")
        if renderer not in RENDERERS:
            raise ValueError(f"renderer must be one of {RENDERERS}, got {renderer!r}")
        initial = Setting(**settings).check_observer()  # validates
        self.explorer = explorer
        self.pareto = explorer.pareto if pareto is None else pareto
        self.nominal_capacity_Ah = explorer.plant.cell.nominal_capacity_Ah
        self.renderer = renderer
        if renderer == "in-place":  # validates dpi
            self.figure = plotting.ExplorerFigure(self.nominal_capacity_Ah, self.pareto, dpi)
            self.fig, self.axes = self.figure.fig, self.figure.axes
        else:
            self.figure = None
            self.fig, self.axes = plotting.explorer_figure()
            plotting.png_bytes(self.fig, dpi)  # validates dpi
        self.dpi = dpi
        self.snapshot: Snapshot | None = None
        self.error: str | None = None
        self.timings: dict = {}
        self._handle = None
        self.controls = {
            spec.name: _control(W, spec, getattr(initial, spec.name)) for spec in fields(Setting)
        }
        for name, control in self.controls.items():
            control.add_class(f"agecharge-control-{name}")
            control.observe(self._changed, "value")
        self.status = W.HTML(value=self._status_html("ready", "ready"))
        self.status.add_class("agecharge-status")
        self.bar = W.FloatProgress(value=0.0, min=0.0, max=1.0, description="charge")
        self.summary = W.HTML(value="")
        self.summary.add_class("agecharge-summary")
        self.image = W.Image(format="png")
        self.image.add_class("agecharge-figure")
        names = list(self.controls.values())
        self.widget = W.VBox(
            [
                W.HBox(names[:4]),
                W.HBox(names[4:]),
                W.HBox([self.status, self.bar]),
                self.summary,
                self.image,
            ]
        )

    @classmethod
    def standalone(cls, figures=None, **settings) -> Dashboard:
        """A dashboard on a fresh :class:`Explorer` of the default DFN: what
        ``agecharge-edu explore`` serves.

        Parameters
        ----------
        figures : path, optional
            The folder of the sweep's ``pareto.csv`` (default
            :func:`agecharge_edu.config.figures_dir`), if it is there.
        **settings
            Initial values of the controls.
        """
        import pathlib

        import pandas as pd

        from agecharge_edu.config import figures_dir
        from agecharge_edu.plant.dfn import DFN

        table = pathlib.Path(figures_dir() if figures is None else figures) / "pareto.csv"
        pareto = pd.read_csv(table) if table.exists() else None
        return cls(Explorer(DFN(), pareto=pareto), **settings)

    # ------------------------------------------------------------------
    def settings(self) -> dict:
        """The controls' values, by :class:`Setting` field (``i_max_c`` None: no cap)."""
        values = {name: control.value for name, control in self.controls.items()}
        for spec in fields(Setting):
            if "none" in spec.metadata:  # 0.0 stands for None
                values[spec.name] = values[spec.name] or None
        return values

    def redraw(self) -> Snapshot | None:
        """Run :meth:`Explorer.update` on the controls' values and show its charge.

        Returns
        -------
        Snapshot or None
            The charge shown, or None if refused or failed (:attr:`error` says why).
        """
        self.status.value = self._status_html("computing", "computing...")
        self.bar.value = 0.0
        start = time.perf_counter()
        try:
            snap = self.explorer.update(progress=self._progress, **self.settings())
            computed = time.perf_counter()
            image = self._render(snap)
        except Exception as exc:  # noqa: BLE001 - a front end shows it, it must not crash
            self.error = f"{type(exc).__name__}: {exc}"
            self.status.value = self._status_html("error", self.error)
            self._refresh_display()
            return None
        self.timings = {"update_s": computed - start, "render_s": time.perf_counter() - computed}
        self.image.value = image
        self.bar.value = 1.0
        self.snapshot, self.error = snap, None
        self.summary.value = html.escape(self.describe(snap))
        if snap.delivered:
            self.status.value = self._status_html("ready", "ready", self.timings)
        else:  # infeasible, or a charge that missed its target SOC: flagged
            text = f"missed its target: {snap.status}" if snap.missed else snap.status
            self.status.value = self._status_html("missed", text, self.timings)
        self._refresh_display()
        return snap

    @staticmethod
    def describe(snap: Snapshot) -> str:
        """One line on a charge: strategy (and observer), charge time, the loss at the
        target SOC with the minutes a short charge was extended past ``t_f``, the loss as
        made, final SOC, ``missed its target`` where it did, and the source."""
        s = snap.setting
        observer = f" ({s.observer} observer)" if _observes(s) else ""
        head = f"{s.strategy}{observer} at {s.t_final_min:g} min"
        if not snap.charged:
            return f"{head}: {snap.status}"
        at, made = snap.q_loss_at_target_Ah, f"{1e3 * snap.q_loss_Ah:.4f} mAh"
        if at is None:
            why = "not computed" if snap.at_target is None else snap.at_target.reason
            loss = f"Q_l = {made} as made (at the target SOC: {why})"
        else:
            extension = snap.extension_min
            extended = f", extended {extension:.2f} min past t_f" if extension else ""
            loss = f"Q_l = {1e3 * at:.4f} mAh at the target SOC{extended} (as made {made})"
        flag = f", missed its target [{snap.status}]" if snap.missed else ""
        return (
            f"{head}: {loss}, final SOC {snap.final_soc:.3f}{flag} "
            f"({snap.source}, {snap.compute_s:.1f} s)"
        )

    def show(self) -> Dashboard:
        """Display the dashboard (drawn first if need be); later redraws update the
        display's static rendering. Returns ``self``."""
        from IPython.display import display

        if self.snapshot is None and self.error is None:
            self.redraw()
        self._handle = display(self, display_id=True)
        return self

    # ------------------------------------------------------------------
    def _render(self, snap) -> bytes:
        """The figure of ``snap`` as PNG bytes, drawn by :attr:`renderer`."""
        from agecharge_edu import plotting

        if self.figure is not None:
            return self.figure.show(snap).png()
        plotting.plot_explorer(snap, self.nominal_capacity_Ah, pareto=self.pareto, axes=self.axes)
        return plotting.png_bytes(self.fig, self.dpi)

    def _changed(self, change):
        self.redraw()

    def _progress(self, fraction):
        self.bar.value = float(fraction)

    @staticmethod
    def _status_html(kind, text, timings=None):
        data = "".join(
            f' data-{name.replace("_", "-")}="{value:.4f}"'
            for name, value in (timings or {}).items()
        )
        return (
            f'<span class="agecharge-{kind}" data-state="{kind}"{data} style="{_STYLES[kind]}">'
            f"{html.escape(text)}</span>"
        )

    def _refresh_display(self):
        if self._handle is not None:
            self._handle.update(self)

    def static_html(self) -> str:
        """The dashboard's settings, status, summary and figure as plain HTML (escaped)."""
        rows = "".join(
            f"<tr><th>{html.escape(control.description)}</th>"
            f"<td>{html.escape(str(getattr(control, 'label', None) or control.value))}</td></tr>"
            for control in self.controls.values()
        )
        figure = ""
        if self.image.value:
            data = base64.b64encode(self.image.value).decode("ascii")
            figure = (
                f'<img class="agecharge-figure" alt="the explorer\'s figure" '
                f'src="data:image/png;base64,{data}">'
            )
        return (
            '<div class="agecharge-dashboard">'
            "<p><em>The explorer as it was at the end of this page's build. Run the notebook "
            "in Jupyter, or <code>agecharge-edu explore</code>, to move the controls.</em></p>"
            f'<table class="agecharge-settings">{rows}</table>'
            f"<p>{self.status.value}</p>"
            f'<p class="agecharge-summary">{self.summary.value}</p>{figure}</div>'
        )

    def _repr_mimebundle_(self, include=None, exclude=None):
        bundle = self.widget._repr_mimebundle_(include=include, exclude=exclude)
        bundle = dict(bundle or {})
        bundle["text/html"] = self.static_html()
        return bundle
