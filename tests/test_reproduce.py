"""`agecharge-edu reproduce`: the plumbing from the sweep to Figs. 3-8 and the CSV.

The charges themselves are tested in test_sweep / test_experiments / test_offline_dfn;
here the runner is replaced by synthetic results so that the test is fast.
"""

import os

import numpy as np
import pandas as pd

from agecharge_edu.cli import main
from agecharge_edu.studies import reproduce as rp
from agecharge_edu.studies.sweep.runner import cache_dir_of, row_labels


def fake_run_cases(case_list, jobs=None, scheduler=None, cache_dir=None, progress=True):
    folder = cache_dir_of(cache_dir)
    rows = []
    for case in case_list:
        t = np.arange(0.0, 60.0 * case.t_final_min + 1.0)
        soc = np.linspace(0.2, 0.9, t.size)
        np.savez(
            os.path.join(folder, case.key() + ".npz"),
            time=t,
            current=np.full(t.size, 4.0),
            voltage=3.6 + 0.5 * soc,
            soc=soc,
            soc_est=soc + 0.01,
            voltage_est=3.6 + 0.5 * soc,
            **{k: np.zeros(t.size) for k in ("eta2", "sn_surf", "sp_surf", "ce0", "ceL", "j2")},
            q_loss=np.linspace(0.0, 1e-3, t.size),
        )
        rows.append(
            {  # the runner's labels (sweep.runner.row_labels), with synthetic results
                **row_labels(case),
                "status": "ok",
                "q_loss_Ah": 1e-3 * 60.0 / case.t_final_min,
                "q_loss_pct": 0.01,
                "final_soc": 0.9,
                "wall_time_s": 1.0,
            }
        )
    return rows


def test_reproduce_quick_writes_every_figure_and_the_csv(tmp_path, monkeypatch, capsys, surrogate):
    monkeypatch.setattr(rp, "run_cases", fake_run_cases)
    out = tmp_path / "figs"
    code = main(
        ["reproduce", "--quick", "--out", str(out), "--cache", str(tmp_path / "c"), "--no-progress"]
    )
    assert code == 0
    for n in range(3, 8):
        pngs = list(out.glob(f"fig{n}-*.png"))
        assert pngs and all(p.stat().st_size > 10_000 for p in pngs), pngs
    # Figs. 4-6 also with the paper's own filter, beside the fair ones
    assert {p.name for p in out.glob("*-paper-filter.png")} == {
        "fig4-paper-filter.png",
        "fig5-closed-loop-soc-paper-filter.png",
        "fig6-closed-loop-voltage-paper-filter.png",
    }
    assert not list(out.glob("fig8-*.png"))  # the capped scenario is the full run's
    table = pd.read_csv(out / "pareto.csv")
    # three charge times, i_min = 0 only: five strategies, three closed loops, the
    # three closed loops with the paper's filter and DFN* started from its gamma = 0.995
    assert len(table) == 3 * (5 + 3 + 3 + 1)
    assert (table["observer"] == "paper").sum() == 12
    star = table[table["strategy"].eq("offline-dfn-star") & table["observer"].eq("paper")]
    assert len(star) == 3
    assert set(table["t_final_min"]) == set(rp.QUICK_T_FINALS_MIN)
    # the wall times, the one number two runs differ in, are beside the tables, not in them
    assert "wall_time_s" not in table and "wall_time_s" not in pd.read_csv(
        out / "charges-67min.csv"
    )
    timings = pd.read_csv(out / "timings.csv")
    assert len(timings) == len(table) + 1 and "wall_time_s" in timings  # + one figure case
    assert {"environment.json", "constraints.txt"} <= {p.name for p in out.iterdir()}
    assert not list(out.glob("*.tmp"))
    assert "capacity loss [mAh]" in capsys.readouterr().out


def test_reproduce_full_writes_fig8_and_both_scenarios(tmp_path, monkeypatch, surrogate):
    monkeypatch.setattr(rp, "run_cases", fake_run_cases)
    studied = []
    monkeypatch.setattr(rp, "oracle_study", lambda out_dir, jobs: studied.append(out_dir))
    heated = []
    monkeypatch.setattr(rp, "thermal_files", lambda out_dir, jobs: heated.append(out_dir) or ())
    out = tmp_path / "figs"
    table = rp.reproduce(out, cache_dir=tmp_path / "c", progress=False, log=lambda *_: None)
    assert studied == [out]  # lecture 08's oracle study: the full run's only
    assert heated == [out]  # and lecture 09's thermal study
    (png,) = out.glob("fig8-*.png")
    assert png.stat().st_size > 10_000
    assert set(table["scenario"]) == {"i_min=0", "i_min=0, i_max=1C"}
    # six charges per scenario, and the paper's three closed loops and offline plan (on
    # the paper's surrogate)
    table67 = pd.read_csv(out / "charges-67min.csv")
    assert len(table67) == 12 + 4
    paper_rows = table67[table67["surrogate"] == "paper"]
    assert sorted(paper_rows["strategy"]) == ["closed-loop"] * 3 + ["offline-surrogate"]


def test_a_failed_case_leaves_the_figures_and_ends_the_command_with_4(
    tmp_path, monkeypatch, capsys, surrogate
):
    """A case whose worker died twice (``status="failed: ..."``, no series): the figures
    are written without it, and the command names it and exits 4."""

    def with_a_failure(case_list, **kwargs):
        rows = fake_run_cases(case_list, **kwargs)
        for i, case in enumerate(case_list):
            if case.strategy == "mscc" and case.t_final_min == 67.0:
                os.remove(os.path.join(cache_dir_of(kwargs["cache_dir"]), case.key() + ".npz"))
                rows[i] = {
                    **dict.fromkeys(rows[i]),
                    **row_labels(case),
                    "status": "failed: its worker was killed by SIGKILL (exit code -9), twice",
                }
        return rows

    monkeypatch.setattr(rp, "run_cases", with_a_failure)
    out = tmp_path / "figs"
    code = main(
        ["reproduce", "--quick", "--out", str(out), "--cache", str(tmp_path / "c"), "--no-progress"]
    )
    captured = capsys.readouterr()
    assert code == 4
    assert len(list(out.glob("fig*.png"))) == 8  # Figs. 3-7, three also with the paper's filter
    assert "1 failed; capacity loss" in captured.out
    assert captured.err.strip().splitlines()[-1] == (
        "agecharge-edu: 1 charges failed (their worker died twice; the figures are written "
        "without them; rerun to retry them): mscc at 67 min (i_min=0)"
    )


def test_the_oracle_study_writes_every_case_without_its_timings(tmp_path, monkeypatch):
    from agecharge_edu.studies import robustness

    def study(cases, **kwargs):
        return pd.DataFrame(
            [{"case": k, "who": "oracle", "wall_time_s": 1.0, "q_loss_mAh": 0.5} for k in cases]
        )

    monkeypatch.setattr(robustness, "study", study)
    path = rp.oracle_study(tmp_path, jobs=2)
    rows = pd.read_csv(path)
    assert list(rows["case"]) == [*robustness.ORACLE_CASES, *robustness.TUNING_CASES]
    assert "wall_time_s" not in rows  # two runs differ in nothing else


def test_the_thermal_study_writes_its_table_without_timings_and_its_fronts(tmp_path, monkeypatch):
    from agecharge_edu.studies import thermal

    def study(jobs=None):
        rows = []
        for ambient in (10.0, 25.0, 40.0):
            for t in (60.0, 90.0):
                rows.append(dict(
                    t_final_min=t, ambient_C=ambient, cooling="poor", strategy="cccv",
                    bounded=True, final_soc=0.9, q_loss_Ah=1e-3, q_loss_at_target_Ah=1e-3,
                    over_temperature_K=0.0, over_voltage_mV=0.0, plating_mV=0.0,
                    wall_time_s=1.0,
                ))  # fmt: skip
        return pd.DataFrame(rows)

    monkeypatch.setattr(thermal, "thermal_study", study)
    csv, png = rp.thermal_files(tmp_path, jobs=2)
    rows = pd.read_csv(csv)
    assert len(rows) == 6 and "wall_time_s" not in rows
    assert os.path.getsize(png) > 10_000
