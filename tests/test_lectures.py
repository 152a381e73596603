"""Every lecture executes, in quick mode, and is committed without outputs."""

import json
import pathlib
import re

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


def _cells(path):
    return json.loads(path.read_text())["cells"]


def _markdown(path):
    return ["".join(c["source"]) for c in _cells(path) if c["cell_type"] == "markdown"]


@pytest.mark.parametrize("path", LECTURES, ids=[p.stem for p in LECTURES])
def test_every_lecture_states_its_objectives_and_prerequisites_and_ends_with_a_summary(path):
    """The scaffolding of a lecture: what a student will be able to do, what it builds on
    (an earlier lecture, or "none" for the first), how long it takes, and what it
    taught."""
    text = _markdown(path)
    opening = "\n".join(text[:2])  # the title cell, or the cell right after it
    assert re.search(r"\*\*Objectives\.?\*\*", opening), f"{path.name}: no objectives"
    prerequisites = re.search(r"\*\*Prerequisites\.?\*\*(.*)", opening, re.S)
    assert prerequisites, f"{path.name}: no prerequisites"
    if path.name[:2] != "01":
        assert re.search(r"[Ll]ectures? 0\d", prerequisites.group(1)), path.name
    time = re.search(r"\*\*Time\.\*\* about (\d+) minutes \(quick mode: about (\d+) s\)", opening)
    assert time, (
        f"{path.name}: no expected time (**Time.** about N minutes (quick mode: about M s))"
    )
    assert 20 <= int(time.group(1)) <= 120, f"{path.name}: a lecture is a session of 20-120 minutes"
    closing = "\n".join(text[-6:])  # the summary comes before the exercises
    assert re.search(r"(\*\*Summary\.?\*\*|^#+ Summary)", closing, re.M), f"{path.name}: no summary"


@pytest.mark.parametrize("path", LECTURES, ids=[p.stem for p in LECTURES])
def test_no_prose_sends_the_student_to_the_test_suite(path):
    """A lecture proves its claims with its own cells: its prose does not point at the
    tests."""
    for text in _markdown(path):
        for phrase in ("test suite", "tests/", "a test asserts", "a test checks", "a test pins"):
            assert phrase not in text.lower(), f"{path.name}: {phrase!r} in {text[:80]!r}"


def test_lecture_01_shows_the_course_notation():
    code = "\n".join("".join(c["source"]) for c in _cells(LECTURES[0]) if c["cell_type"] == "code")
    assert "notation_markdown" in code
