"""The README's quick start is what CI runs, and the numbers it and ``docs/results.md``
quote are the committed figures'."""

import pathlib
import re

ROOT = pathlib.Path(__file__).parents[1]


def test_quick_start_has_two_commands_and_ci_runs_the_second():
    readme = (ROOT / "README.md").read_text()
    section = readme.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    commands = re.findall(r"```bash\n(.*?)\n```", section, flags=re.S)
    assert len(commands) == 2
    assert all("\n" not in c for c in commands)
    assert "agecharge-edu reproduce --quick" in commands[0]
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert commands[1] in ci


def test_the_readme_is_a_front_door_of_at_most_about_200_lines():
    assert len((ROOT / "README.md").read_text().splitlines()) <= 200


#: The rows of the 67-min table in ``docs/results.md`` and the rows of ``figures/charges-67min.csv``
#: they quote: (strategy, scenario, gamma, surrogate kind).
ROWS_67 = {
    "CC-CV": ("cccv", "i_min=0", None, None),
    "MSCC": ("mscc", "i_min=0", None, None),
    "offline surrogate": ("offline-surrogate", "i_min=0", None, "scheduled"),
    "closed loop, gamma = 1": ("closed-loop", "i_min=0", 1.0, "scheduled"),
    "closed loop, gamma = 0.999": ("closed-loop", "i_min=0", 0.999, "scheduled"),
    "closed loop, gamma = 0.995": ("closed-loop", "i_min=0", 0.995, "scheduled"),
    "paper's filter, gamma = 1": ("closed-loop", "i_min=0", 1.0, "paper"),
    "paper's filter, gamma = 0.999": ("closed-loop", "i_min=0", 0.999, "paper"),
    "paper's filter, gamma = 0.995": ("closed-loop", "i_min=0", 0.995, "paper"),
    "offline surrogate, paper's ARX": ("offline-surrogate", "i_min=0", None, "paper"),
    "offline surrogate, 1C cap": ("offline-surrogate", "i_min=0, i_max=1C", None, "scheduled"),
    "closed loop, gamma = 0.999, 1C cap": ("closed-loop", "i_min=0, i_max=1C", 0.999, "scheduled"),
}


def _charges_67(strategy, scenario="i_min=0", gamma=None, surrogate=None) -> dict:
    import csv

    with open(ROOT / "figures" / "charges-67min.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    (row,) = [
        r
        for r in rows
        if r["strategy"] == strategy
        and r["scenario"] == scenario
        and (gamma is None or float(r["gamma"]) == gamma)
        and (surrogate is None or r["surrogate"] == surrogate)
    ]
    return row


def test_the_results_page_quotes_the_committed_67_min_charges():
    readme = (ROOT / "docs" / "results.md").read_text()
    table = readme.split("| strategy | DFN Q_l [mAh] | final SOC |", 1)[1].split("\n\n", 1)[0]
    quoted = {}
    for line in table.splitlines()[2:]:
        cells = [c.strip() for c in line.strip("|").split("|")]
        quoted[cells[0]] = (float(cells[1]), float(cells[2].split()[0]), "short" in cells[2])
    assert set(quoted) == set(ROWS_67)
    for label, (strategy, scenario, gamma, surrogate) in ROWS_67.items():
        row = _charges_67(strategy, scenario, gamma, surrogate)
        q_loss_mAh, final_soc, short = quoted[label]
        assert abs(1e3 * float(row["q_loss_Ah"]) - q_loss_mAh) <= 5e-4, label
        assert abs(float(row["final_soc"]) - final_soc) <= 5e-4, label
        assert short == row["status"].startswith("short"), label


def test_the_readme_quotes_the_committed_67_min_charges():
    readme = " ".join((ROOT / "README.md").read_text().split())
    closed, _, mscc, cccv = map(
        float,
        re.search(
            r"At 67 min \(Figs. 7-8\) the closed loop loses (\d\.\d+) mAh, the offline DFN "
            r"(\d\.\d+), MSCC (\d\.\d+) and CC-CV (\d\.\d+)",
            readme,
        ).groups(),
    )
    for quoted, row in (
        (closed, _charges_67("closed-loop", gamma=0.999, surrogate="scheduled")),
        (mscc, _charges_67("mscc")),
        (cccv, _charges_67("cccv")),
    ):
        assert abs(1e3 * float(row["q_loss_Ah"]) - quoted) <= 5e-4, row["strategy"]


def test_the_readme_quotes_the_committed_sweep():
    import pandas as pd

    readme = " ".join((ROOT / "README.md").read_text().split())
    low, high = map(
        float,
        re.search(
            r"At exactly SOC 0\.9 the surrogate strategies end (\d\.\d+)-(\d\.\d+) % above the "
            r"offline DFN",
            readme,
        ).groups(),
    )
    table = pd.read_csv(ROOT / "figures" / "pareto.csv")
    at_target = table.set_index(["strategy", "scenario", "t_final_min"]).q_loss_at_target_Ah
    dfn = at_target.loc["offline-dfn"]
    fair = table[(table.surrogate == "scheduled") & table.status.eq("ok")]
    excess = 100 * (
        fair.q_loss_at_target_Ah.to_numpy()
        / dfn.loc[list(zip(fair.scenario, fair.t_final_min, strict=True))].to_numpy()
        - 1
    )
    assert len(fair) == 18 * 4  # the offline plan and three closed loops, every point delivered
    assert round(excess.min(), 2) == low and round(excess.max(), 2) == high


def test_the_usual_files_are_there_and_agree_with_the_package():
    import tomllib

    import yaml

    from agecharge_edu import __version__

    citation = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert citation["cff-version"] == "1.2.0"
    assert citation["version"] == citation["preferred-citation"]["version"] == __version__
    titles = [ref["title"] for ref in citation["references"]]
    assert any("Surrogate Model" in t for t in titles)  # the paper it reproduces
    assert citation["license"] == "BSD-3-Clause"
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["license"] == "BSD-3-Clause" and project["license-files"] == ["LICENSE"]
    assert (ROOT / "LICENSE").read_text().startswith("BSD 3-Clause License")
    changelog = (ROOT / "CHANGELOG.md").read_text()
    assert f"## [{__version__}] - " in changelog
    contributing = (ROOT / "CONTRIBUTING.md").read_text()
    for topic in ('pytest -m "not slow"', "ruff format", "DFNEquations.residual", "FusedResidual"):
        assert topic in contributing, topic
