"""Every lecture executes, in quick mode, and is committed without outputs."""

import json
import pathlib

import pytest

from tests.conftest import QUICK_MARKER

LECTURES = sorted((pathlib.Path(__file__).parents[1] / "lectures").glob("[0-9][0-9]-*.ipynb"))


def test_the_lectures_are_numbered_titled_and_cite_their_section():
    """One lecture per paper section (§2-§4), then exploration and robustness: numbered
    01, 02, ... without gaps, each titled "Lecture NN" and naming its section or saying
    that it goes beyond the paper."""
    numbers = [int(p.name[:2]) for p in LECTURES]
    assert numbers == list(range(1, len(LECTURES) + 1)) and len(LECTURES) >= 8
    for number, path in zip(numbers, LECTURES, strict=True):
        nb = json.loads(path.read_text())
        title = "".join(nb["cells"][0]["source"]).splitlines()[0]
        assert title.startswith(f"# Lecture {number:02d}"), f"{path.name}: {title!r}"
        intro = "".join(nb["cells"][0]["source"])
        assert "§" in intro or "beyond the paper" in intro.lower(), path.name


@pytest.mark.parametrize("path", LECTURES, ids=[p.stem for p in LECTURES])
def test_lecture_is_committed_without_outputs(path):
    nb = json.loads(path.read_text())
    for cell in nb["cells"]:
        if cell["cell_type"] == "code":
            assert cell.get("outputs", []) == [], f"{path.name} has outputs"
            assert cell.get("execution_count") is None


@pytest.mark.parametrize("path", LECTURES, ids=[p.stem for p in LECTURES])
def test_lecture_executes_in_quick_mode(path, course_site):
    """Every lecture runs top to bottom in a fresh kernel, in quick mode, in under two
    minutes: the course site's build (tests/conftest.py) executes them."""
    record = {x["page"]: x for x in json.loads((course_site / "course.json").read_text())}
    lecture = record[path.stem + ".html"]
    print(f"{path.name}: {lecture['seconds']:.1f} s")
    assert lecture["seconds"] < 120, f"{path.name} took {lecture['seconds']:.0f} s in quick mode"
    page = (course_site / lecture["page"]).read_text()
    assert f"{QUICK_MARKER} True True" in page, "the kernel was not in quick mode"
