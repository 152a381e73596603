"""The command line: the README's main job, in small."""

import csv

import pytest

from agecharge_edu.cli import main


def test_simulate_writes_figure_and_csv(tmp_path, capsys):
    png, out = tmp_path / "charge.png", tmp_path / "charge.csv"
    code = main(
        [
            "simulate",
            "--protocol",
            "cccv",
            "--c-rate",
            "2",
            "--soc-target",
            "0.4",
            "--plot",
            str(png),
            "--csv",
            str(out),
        ]
    )
    assert code == 0
    text = capsys.readouterr().out
    assert "capacity loss" in text and "charge time" in text
    assert png.stat().st_size > 10_000
    rows = list(csv.DictReader(out.open()))
    assert float(rows[0]["soc"]) == pytest.approx(0.2)
    assert float(rows[-1]["soc"]) == pytest.approx(0.4, abs=1e-6)
    assert max(float(r["voltage_V"]) for r in rows) <= 4.2 + 1e-9


def test_simulate_for_time(capsys):
    assert main(["simulate", "--protocol", "mscc", "--t-final", "40", "--soc-target", "0.5"]) == 0
    assert "charge time     40.0" in capsys.readouterr().out


def test_simulate_on_the_thermal_plant_prints_and_writes_its_temperature(tmp_path, capsys):
    """--ambient makes the plant thermal: the CSV's temperature starts at the ambient and
    rises; an ambient outside the property range is refused in the CLI's units."""
    out = tmp_path / "warm.csv"
    args = ["simulate", "--c-rate", "1.5", "--soc-target", "0.5", "--ambient", "10"]
    assert main([*args, "--csv", str(out)]) == 0
    assert "temperature     10.0 -> peak" in capsys.readouterr().out
    rows = list(csv.DictReader(out.open()))
    temperature = [float(r["temperature_K"]) for r in rows]
    assert temperature[0] == pytest.approx(283.15)
    assert max(temperature) > 283.15 + 5.0
    assert main(["simulate", "--c-rate", "1", "--ambient", "75"]) == 2
    assert "--ambient must lie in [-10, 60] °C" in capsys.readouterr().err
    assert main(["simulate", "--c-rate", "1", "--ambient", "20", "--h", "-1"]) == 2


def test_infeasible_time_is_a_clear_error(capsys):
    assert main(["simulate", "--t-final", "10"]) == 2
    assert "minimum is" in capsys.readouterr().err


def test_bad_arguments_exit_with_usage(capsys):
    with pytest.raises(SystemExit) as info:
        main(["simulate", "--t-final", "-3"])
    assert info.value.code == 2
    assert "must be > 0" in capsys.readouterr().err


def test_charge_offline_surrogate_writes_json_and_figure(tmp_path, capsys, surrogate):
    import json

    png, out = tmp_path / "plan.png", tmp_path / "plan.json"
    code = main(
        [
            "charge",
            "--strategy",
            "offline-surrogate",
            "--t-final",
            "67",
            "--plot",
            str(png),
            "--json",
            str(out),
        ]
    )
    assert code == 0
    text = capsys.readouterr().out
    assert "offline-surrogate" in text and "capacity loss" in text
    data = json.loads(out.read_text())
    assert data["summary"]["t_final_min"] == pytest.approx(67.0)
    assert data["summary"]["final_soc"] == pytest.approx(0.9, abs=0.005)
    assert png.stat().st_size > 10_000


def test_charge_closed_loop_short_with_cap(capsys, surrogate):
    code = main(
        [
            "charge",
            "--t-final",
            "12",
            "--soc0",
            "0.3",
            "--soc-target",
            "0.45",
            "--intervals",
            "6",
            "--gamma",
            "0.995",
            "--i-max",
            "1.5C",
            "--no-progress",
        ]
    )
    assert code == 0
    text = capsys.readouterr().out
    assert "closed loop, gamma = 0.995" in text and "plans           6" in text


@pytest.mark.parametrize(
    "argv, message",
    [
        (["charge", "--strategy", "cccv", "--i-max", "0.5C"], "minimum time is 86.6 min"),
        (["charge", "--gamma", "1.5"], "--gamma"),
    ],
)
def test_charge_reports_bad_requests(argv, message, capsys):
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_charge_rejects_a_current_without_unit(capsys):
    with pytest.raises(SystemExit):
        main(["charge", "--i-max", "5"])
    assert "'1C'" in capsys.readouterr().err


def test_charge_that_misses_its_target_exits_3_and_says_why(tmp_path, capsys, surrogate):
    import json

    png, out = tmp_path / "short.png", tmp_path / "short.json"
    argv = ["charge", "--strategy", "offline-surrogate", "--t-final", "10"]
    code = main([*argv, "--plot", str(png), "--json", str(out)])
    assert code == 3
    captured = capsys.readouterr()
    summary = json.loads(out.read_text())["summary"]  # still written
    assert png.stat().st_size > 10_000
    final = summary["final_soc"]
    assert final < 0.7
    assert summary["shortfall"] == pytest.approx(0.9 - final)
    assert summary["status"].startswith(f"short: final SOC {final:.4f} < target 0.9 (")
    assert f"status          {summary['status']}" in captured.out
    err = captured.err.strip().splitlines()[-1]
    assert err.startswith(f"agecharge-edu: target SOC 0.9 not reached: {final:.4f} (")
    assert "eta2 bound -0.4 V reached" in err  # the plan rides the plating bound
    assert err.endswith(")") and summary["status"].endswith(err.partition(" (")[2])


def test_charge_that_delivers_exits_0_with_status_ok(capsys):
    code = main(["charge", "--strategy", "cccv", "--t-final", "10", "--soc-target", "0.25"])
    captured = capsys.readouterr()
    assert code == 0
    assert "status          ok" in captured.out
    assert "not reached" not in captured.err


def test_charge_help_documents_the_exit_codes(capsys):
    from agecharge_edu.charging.result import SOC_TOLERANCE

    with pytest.raises(SystemExit) as info:
        main(["charge", "--help"])
    assert info.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "exit codes: 0 the target SOC was delivered" in text
    assert f"SOC_TOLERANCE = {SOC_TOLERANCE:g}" in text
    assert "2 bad input" in text and "3 the charge ran but missed the target SOC" in text


def test_the_choices_and_ranges_are_the_packages_own(capsys):
    """The CLI lists no strategy, protocol or range of its own: each is read from where
    it is declared (the strategies' registry, the explorer's Setting)."""
    from dataclasses import fields

    from agecharge_edu.charging.strategies import interactive_strategies, strategies_of
    from agecharge_edu.cli import build_parser
    from agecharge_edu.course.explorer import Setting

    for protocol in strategies_of("protocol"):
        assert build_parser().parse_args(["simulate", "--protocol", protocol]).protocol == protocol
    for name in interactive_strategies():
        assert build_parser().parse_args(["charge", "--strategy", name]).strategy == name
    for name in (*strategies_of("surrogate", "dfn"), "pulse"):
        with pytest.raises(SystemExit):
            build_parser().parse_args(["simulate", "--protocol", name])
    for name in strategies_of("dfn"):  # minutes, not seconds
        with pytest.raises(SystemExit):
            build_parser().parse_args(["charge", "--strategy", name])
    capsys.readouterr()
    with pytest.raises(SystemExit):
        main(["explore", "--help"])
    lo, hi = next(f for f in fields(Setting) if f.name == "n_intervals").metadata["range"]
    assert f"intervals, {lo}-{hi}" in " ".join(capsys.readouterr().out.split())
