"""The explorer's live figure (plotting.ExplorerFigure) against its reference
(plotting.plot_explorer): the same series, labels, legends, summary and axis limits for
every kind of charge, one figure reused like a fresh one to the pixel, and a fixed
layout whose panels do not overlap."""

import io

import matplotlib
import numpy as np
import pandas as pd
import pytest

matplotlib.use("Agg")

from agecharge_edu import plotting  # noqa: E402
from agecharge_edu.charging.problem import ChargingProblem  # noqa: E402
from agecharge_edu.charging.result import ChargeResult, LossAtTarget  # noqa: E402
from agecharge_edu.course.explorer import Explorer, Setting, Snapshot  # noqa: E402
from agecharge_edu.plotting import ExplorerFigure  # noqa: E402

ONE_C = 5.0


def _table():
    """A small sweep table: both scenarios, a row that missed its target, an infeasible one."""
    rows = []
    for scenario, scale in (("i_min=0", 1.0), ("i_min=0, i_max=1C", 1.2)):
        for strategy, points in (
            ("cccv", ((60.0, 6e-4, "ok"), (100.0, 4e-4, "ok"), (140.0, 3.6e-4, "ok"))),
            ("offline-dfn", ((60.0, 5e-4, "ok"), (100.0, 3e-4, "ok"), (140.0, 2.9e-4, "ok"))),
            (
                "offline-surrogate",
                ((60.0, 5.5e-4, "ok"), (100.0, 3.2e-4, "short: final SOC 0.88 < 0.9")),
            ),
            ("mscc", ((60.0, None, "infeasible: too slow"), (100.0, 3.5e-4, "ok"))),
        ):
            for t, q, status in points:
                rows.append(
                    dict(
                        strategy=strategy,
                        scenario=scenario,
                        gamma=None,
                        status=status,
                        t_final_min=t,
                        q_loss_Ah=None if q is None else q * scale,
                        q_loss_pct=None if q is None else q * scale * 20.0,
                    )
                )
    return pd.DataFrame(rows)


@pytest.fixture(scope="module")
def protocol_snapshots(plant, tmp_path_factory):
    """Charges without a surrogate: delivered, capped (the other front), infeasible, and
    two short ones made by hand (10 min at 1 A), with and without a loss at the target."""
    explorer = Explorer(plant, sweep_cache=str(tmp_path_factory.mktemp("sweep")))
    traj = plant.simulate(np.full(600, 1.0), soc0=0.2)
    result = ChargeResult(
        "cccv", None, ChargingProblem(t_final_s=600.0), traj, None, None, 600.0, 0.0
    )
    setting, short = Setting(strategy="cccv", t_final_min=60.0), "short: final SOC 0.23 < 0.9"
    unreached = LossAtTarget(None, None, "unreached", "unreached: the extension stopped")
    snaps = [
        explorer.update(strategy="cccv", t_final_min=100.5),
        Snapshot(setting, short, result, source="memory", at_target=unreached),  # hollow star
        explorer.update(strategy="mscc", t_final_min=120.5, i_max_c=1.0),  # the other front
        explorer.update(strategy="mscc", t_final_min=30.0, i_max_c=1.0),  # infeasible
        Snapshot(Setting(), short, result, source="memory"),  # no loss at the target
    ]
    assert [s.status.kind for s in snaps] == ["ok", "short", "ok", "infeasible", "short"]
    return snaps


@pytest.fixture(scope="module")
def estimated_snapshots(plant, surrogate, tmp_path_factory):
    """Charges with an estimate: the surrogate's prediction and the closed loop's EKF."""
    explorer = Explorer(plant, sweep_cache=str(tmp_path_factory.mktemp("sweep")))
    common = dict(surrogate="paper (eq. 24)", n_intervals=10)
    return [
        explorer.update(strategy="offline-surrogate", t_final_min=90.5, **common),
        explorer.update(strategy="closed-loop", t_final_min=80.5, **common),
    ]


def _drawn(axes, fig):
    """What each panel shows, after drawing: its visible lines (data, label, style), its
    markers, legend, titles, limits and texts."""
    fig.canvas.draw()
    panels = []
    for ax in axes:
        lines = [
            (
                np.asarray(line.get_xdata(), float).tolist(),
                np.asarray(line.get_ydata(), float).tolist(),
                line.get_label() if not line.get_label().startswith("_") else "",
                matplotlib.colors.to_rgba(line.get_color()),
                line.get_linestyle(),
                line.get_linewidth(),
                line.get_alpha(),
                line.get_marker(),
                str(line.get_markerfacecolor()),
                line.get_drawstyle(),
            )
            for line in ax.lines
            if line.get_visible() and len(line.get_xdata())
        ]
        markers = [
            (c.get_offsets().tolist(), c.get_edgecolors().tolist())
            for c in ax.collections
            if c.get_visible()
        ]
        legend = ax.get_legend()
        panels.append(
            dict(
                lines=sorted(lines, key=repr),
                markers=sorted(markers, key=repr),
                legend=None if legend is None else [t.get_text() for t in legend.get_texts()],
                title=ax.get_title(),
                labels=(ax.get_xlabel(), ax.get_ylabel()),
                limits=(ax.get_xlim(), ax.get_ylim()),
                texts=[t.get_text() for t in ax.texts if t.get_visible()],
                axis=ax.axison,
            )
        )
    return panels


def _agree(snapshots, pareto):
    live = ExplorerFigure(ONE_C, pareto=pareto)
    for snap in snapshots:  # one figure for all, as a dashboard keeps it
        live.show(snap).png()
        reference = plotting.plot_explorer(snap, ONE_C, pareto=pareto)
        expected = _drawn(reference, reference[0].figure)
        got = _drawn(live.axes, live.fig)
        for k, (mine, theirs) in enumerate(zip(got, expected, strict=True)):
            where = (snap.setting.strategy, snap.status, k)
            # the limits to rounding (their data limits gathered in another order)
            assert np.allclose(mine.pop("limits"), theirs.pop("limits"), rtol=1e-13, atol=0), where
            assert mine == theirs, where
        matplotlib.pyplot.close(reference[0].figure)


@pytest.mark.parametrize("pareto", [None, "table"], ids=["no sweep", "sweep"])
def test_the_live_figure_shows_what_the_reference_draws(protocol_snapshots, pareto):
    _agree(protocol_snapshots, None if pareto is None else _table())


def test_the_live_figure_shows_the_estimates_as_the_reference_does(estimated_snapshots):
    _agree(estimated_snapshots, _table())
    assert estimated_snapshots[1].soc_est is not None  # the EKF's line was compared


def _pixels(png):
    from PIL import Image

    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    return np.asarray(Image.open(io.BytesIO(png)))


def test_a_reused_figure_draws_each_charge_as_a_fresh_one(protocol_snapshots):
    """The kept artists, the cached Pareto panel and the fixed x labels leave nothing of
    the charge before: every image equals a new figure's, to the pixel."""
    table = _table()
    live = ExplorerFigure(ONE_C, pareto=table)
    order = [0, 1, 2, 0, 3, 4, 1, 1]  # scenario switches, the same limits again, repeats
    for k in order:
        snap = protocol_snapshots[k]
        again = _pixels(live.show(snap).png())
        fresh = _pixels(ExplorerFigure(ONE_C, pareto=table).show(snap).png())
        assert again.shape == (585, 1170, 3)
        assert np.array_equal(again, fresh), k


def test_the_fixed_x_labels_sit_where_the_automatic_placement_puts_them(protocol_snapshots):
    table = _table()
    fixed = ExplorerFigure(ONE_C, pareto=table)
    fixed.show(protocol_snapshots[0]).png()  # places them
    for snap in protocol_snapshots[1:3]:
        free = ExplorerFigure(ONE_C, pareto=table)
        free.show(snap)
        free.fig.canvas.draw()  # placed automatically, nothing fixed yet
        fixed.show(snap).png()
        for mine, auto in zip(fixed.axes[:5], free.axes[:5], strict=True):
            box, placed = (a.xaxis.label.get_window_extent().get_points() for a in (mine, auto))
            assert np.allclose(box, placed, rtol=0, atol=1e-6)  # [pixels]


def test_the_fixed_layout_keeps_the_panels_apart(protocol_snapshots):
    """Tick labels, titles, axis labels and legends of the five plotting panels stay
    inside the figure and off each other, for each kind of charge."""
    live = ExplorerFigure(ONE_C, pareto=_table())
    assert len(ExplorerFigure.LAYOUT) == 6
    for snap in protocol_snapshots:
        live.show(snap).png()
        renderer = live.fig.canvas.get_renderer()
        boxes = [ax.get_tightbbox(renderer) for ax in live.axes[:5]]
        for k, box in enumerate(boxes):
            assert live.fig.bbox.x0 <= box.x0 and box.x1 <= live.fig.bbox.x1, k
            assert live.fig.bbox.y0 <= box.y0 and box.y1 <= live.fig.bbox.y1, k
            for j in range(k):
                assert not box.overlaps(boxes[j]), (snap.setting.strategy, j, k)


def test_bad_arguments_name_themselves():
    with pytest.raises(ValueError, match="nominal_capacity_Ah must be > 0, got 0"):
        ExplorerFigure(0)
    with pytest.raises(ValueError, match=r"dpi must be an integer in \[20, 600\], got 10"):
        ExplorerFigure(ONE_C, dpi=10)
    with pytest.raises(ValueError, match=r"dpi must be an integer in \[20, 600\], got True"):
        ExplorerFigure(ONE_C, dpi=True)
