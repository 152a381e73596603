"""Lecture 08's dashboard, headless: its controls run Explorer.update, its status says
what is happening, a bad setting is shown and not raised, and its display carries a
static copy of its state for pages without a kernel."""

import base64
from dataclasses import fields

import pytest

from agecharge_edu.course.dashboard import CONTROL_NAMES, RENDERERS, Dashboard
from agecharge_edu.course.explorer import Explorer, Setting

WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"


@pytest.fixture()
def dashboard(plant, surrogate, tmp_path):
    explorer = Explorer(plant, sweep_cache=str(tmp_path / "sweep"))
    return Dashboard(explorer, strategy="offline-surrogate", t_final_min=90.0, n_intervals=10)


def test_the_controls_are_the_settings_fields_with_their_initial_values(dashboard):
    assert tuple(dashboard.controls) == CONTROL_NAMES
    assert set(CONTROL_NAMES) == set(Setting.__dataclass_fields__)
    settings = dashboard.settings()
    assert settings["strategy"] == "offline-surrogate" and settings["t_final_min"] == 90.0
    assert settings["n_intervals"] == 10
    assert settings["i_max_c"] is None  # "no cap", shown as a selected choice
    assert dashboard.controls["i_max_c"].label == "no cap"
    for name, control in dashboard.controls.items():
        assert f"agecharge-control-{name}" in control._dom_classes


def test_each_control_is_built_from_its_fields_declared_range(dashboard):
    """The dashboard declares no range of its own: captions, choices, bounds, steps and
    presets are the metadata of Setting's fields."""
    for spec in fields(Setting):
        meta, control = spec.metadata, dashboard.controls[spec.name]
        assert control.description == meta["label"]
        if "choices" in meta:
            assert tuple(control.options) == meta["choices"]
            continue
        lo, hi = meta["range"]
        if "none" in meta:  # presets, and 0.0 for None
            assert control.options[0] == (meta["none"], 0.0)
            assert [v for _, v in control.options[1:]] == list(meta["presets"])
        elif "presets" in meta:
            assert tuple(control.options) == meta["presets"]
        elif meta.get("typed"):  # unbounded: the explorer's message names the range
            assert not hasattr(control, "min") and control.step == meta["step"]
        else:
            assert (control.min, control.max, control.step) == (lo, hi, meta["step"])
            assert control.readout_format == meta.get("format", control.readout_format)
    slider = dashboard.controls["v_max_V"]
    assert (slider.min, slider.max) == (4.0, 4.3)
    assert dashboard.controls["n_intervals"].max == 100


def test_a_value_off_the_presets_is_offered_beside_them(plant):
    pytest.importorskip("ipywidgets")  # the lectures and course extras
    dashboard = Dashboard(Explorer(plant), gamma=0.997, i_max_c=1.5)
    assert 0.997 in dashboard.controls["gamma"].options
    assert ("1.5C", 1.5) in dashboard.controls["i_max_c"].options
    assert dashboard.settings()["i_max_c"] == 1.5 and dashboard.settings()["gamma"] == 0.997


def test_a_control_change_redraws_the_figure_and_the_summary(dashboard):
    first = dashboard.redraw()
    assert first is not None and first.delivered and dashboard.error is None
    assert 'data-state="ready"' in dashboard.status.value
    image, summary = dashboard.image.value, dashboard.summary.value
    assert image[:8] == b"\x89PNG\r\n\x1a\n" and "offline-surrogate at 90 min" in summary
    states = []
    dashboard.status.observe(lambda change: states.append(change["new"]), "value")
    dashboard.controls["t_final_min"].value = 120.0  # observed: redraws by itself
    assert any('data-state="computing"' in s for s in states)  # shown while it ran
    assert dashboard.snapshot.setting.t_final_min == 120.0
    assert dashboard.summary.value != summary and "120 min" in dashboard.summary.value
    assert dashboard.image.value != image
    assert dashboard.bar.value == 1.0
    # the loss on the figure's summary line is the explorer's own
    assert f"{1e3 * dashboard.snapshot.q_loss_Ah:.4f} mAh" in dashboard.summary.value


def test_a_bad_setting_is_shown_not_raised_and_the_dashboard_keeps_working(dashboard):
    good = dashboard.redraw()
    image = dashboard.image.value
    dashboard.controls["t_final_min"].value = 10.0
    assert dashboard.error.startswith("ValueError: t_final_min must be a number in [30.0, 240.0]")
    assert 'data-state="error"' in dashboard.status.value
    assert "t_final_min must be a number" in dashboard.status.value
    assert dashboard.snapshot is good and dashboard.image.value == image  # the last figure stays
    dashboard.controls["t_final_min"].value = 100.0  # and the next good setting is drawn
    assert dashboard.error is None and dashboard.snapshot.setting.t_final_min == 100.0


def test_an_infeasible_request_is_flagged_in_the_status(dashboard):
    dashboard.controls["i_max_c"].value = 1.0  # 1C cannot charge 0.2 -> 0.9 in 30 min
    dashboard.controls["t_final_min"].value = 30.0
    snap = dashboard.snapshot
    assert snap.status.startswith("infeasible") and not snap.charged
    assert (
        'data-state="missed"' in dashboard.status.value and "infeasible" in dashboard.status.value
    )
    assert "infeasible" in Dashboard.describe(snap)


def test_the_display_carries_the_widget_and_a_static_copy_with_the_figure(dashboard):
    dashboard.redraw()
    bundle = dashboard._repr_mimebundle_()
    assert bundle[WIDGET_VIEW]["model_id"] == dashboard.widget.model_id
    page = bundle["text/html"]
    png = base64.b64encode(dashboard.image.value).decode()
    assert f"data:image/png;base64,{png}" in page  # the figure as it is now
    assert "offline-surrogate at 90 min" in page and "t_f [min]" in page


def test_bad_arguments_name_themselves(plant, surrogate):
    with pytest.raises(
        ValueError, match="explorer must be an agecharge_edu.course.explorer.Explorer"
    ):
        Dashboard(plant)
    explorer = Explorer(plant)
    with pytest.raises(ValueError, match=r"unknown setting\(s\) \['t_final'\]"):
        Dashboard(explorer, t_final=90.0)
    with pytest.raises(ValueError, match=r"t_final_min must be a number in \[30.0, 240.0\]"):
        Dashboard(explorer, t_final_min=5.0)
    with pytest.raises(ValueError, match=r"dpi must be an integer in \[20, 600\]"):
        Dashboard(explorer, dpi=0)


def test_both_renderers_draw_the_charge_and_say_how_long_it_took(plant, surrogate, tmp_path):
    """The in-place figure (default) and the reference's redraw show the same charge; the
    status line carries the update's and the rendering's wall times."""
    explorer = Explorer(plant, sweep_cache=str(tmp_path / "sweep"))
    settings = dict(strategy="offline-surrogate", t_final_min=90.0, n_intervals=10)
    live, reference = (Dashboard(explorer, renderer=r, **settings) for r in RENDERERS)
    assert live.renderer == "in-place" and live.figure is not None and reference.figure is None
    shown = [d.redraw() for d in (live, reference)]
    assert shown[1].source == "memory" and shown[1].charge is shown[0].charge  # one charge
    for dashboard in (live, reference):
        assert dashboard.image.value[:8] == b"\x89PNG\r\n\x1a\n"
        assert set(dashboard.timings) == {"update_s", "render_s"}
        assert all(t >= 0.0 for t in dashboard.timings.values())
        status = dashboard.status.value
        assert 'data-state="ready"' in status and 'data-render-s="' in status
        assert f'data-update-s="{dashboard.timings["update_s"]:.4f}"' in status
    assert live.axes[3].lines[0].get_ydata().tolist() == (1e3 * shown[0].eta2_V).tolist()
    with pytest.raises(ValueError, match=r"renderer must be one of \('in-place', 'reference'\)"):
        Dashboard(explorer, renderer="svg")
    with pytest.raises(ValueError, match=r"dpi must be an integer in \[20, 600\]"):
        Dashboard(explorer, dpi=0, renderer="reference")


def test_the_summary_compares_at_the_target_and_says_a_short_charge_missed_it(dashboard):
    """The loss at the target SOC first, the minutes a short charge was run on past t_f
    beside it, the loss as made after, and "missed its target" where it did."""
    from dataclasses import replace

    from agecharge_edu.charging.result import LossAtTarget

    good = dashboard.redraw()
    line = Dashboard.describe(good)
    assert good.delivered and "missed" not in line
    extension = good.at_target.extension_s / 60.0  # a few seconds at most, within the tolerance
    assert (f"extended {extension:.2f} min past t_f" in line) == (extension > 0)
    assert f"Q_l = {1e3 * good.q_loss_at_target_Ah:.4f} mAh at the target SOC" in line
    assert f"as made {1e3 * good.q_loss_Ah:.4f} mAh" in line
    extended = LossAtTarget(6e-4, 2e-3, "extended", "extended ... by 130 s", 130.0)
    short = replace(good, status="short: final SOC 0.8855 < target 0.9", at_target=extended)
    line = Dashboard.describe(short)
    assert "0.6000 mAh at the target SOC, extended 2.17 min past t_f" in line
    assert "missed its target [short: final SOC 0.8855" in line
    unreached = LossAtTarget(None, None, "unreached", "unreached: stopped at SOC 0.85")
    line = Dashboard.describe(replace(short, at_target=unreached))
    assert "as made (at the target SOC: unreached: stopped at SOC 0.85)" in line
    assert "missed its target" in line and "past t_f" not in line


def test_the_observer_control_refuses_a_design_the_surrogate_cannot_carry(plant, surrogate):
    """The observer is a control; a paper-tuned design on the SOC-scheduled surrogate is
    refused at construction, and from the controls shown in the status line."""
    explorer = Explorer(plant)
    assert "observer" in CONTROL_NAMES
    with pytest.raises(ValueError, match="surrogate must be one of"):
        Dashboard(explorer, strategy="closed-loop", observer="paper")
    board = Dashboard(explorer, strategy="offline-surrogate", t_final_min=90.0, n_intervals=10)
    board.controls["strategy"].value = "closed-loop"
    board.controls["observer"].value = "paper"  # on the SOC-scheduled surrogate
    assert board.error.startswith("ValueError: observer 'paper' is tuned by the paper ARX")
    assert 'data-state="error"' in board.status.value
