"""`agecharge-edu lectures --html`: the course as static pages (on tiny lectures; the
real ones are executed by test_lectures)."""

import json

import nbformat
import pytest

from agecharge_edu.cli import main
from agecharge_edu.course import LectureError, build_course, find_lectures


def lecture(folder, name, title, code):
    nb = nbformat.v4.new_notebook()
    nb.cells = [
        nbformat.v4.new_markdown_cell(f"# {title}\n\nSome text."),
        *(nbformat.v4.new_code_cell(c) for c in code),
    ]
    nbformat.write(nb, folder / name)


@pytest.fixture()
def lectures(tmp_path):
    src = tmp_path / "lectures"
    src.mkdir()
    lecture(src, "02-second.ipynb", "Lecture 02 — second", ["print(6 * 7)"])
    lecture(
        src,
        "01-first.ipynb",
        "Lecture 01 — first",
        [
            "import os, pathlib",
            "print('quick', os.environ['AGECHARGE_QUICK'], pathlib.Path.cwd().name)",
        ],
    )
    (src / "notes.ipynb").write_text("not a lecture")  # ignored: not NN-title
    return src


def test_the_course_has_every_lecture_executed_and_an_index(lectures, tmp_path):
    out = tmp_path / "site"
    pages = build_course(out, source=lectures, quick=True, log=lambda *_: None)
    assert [p.name for p in pages] == ["01-first.html", "02-second.html"]
    first = pages[0].read_text()
    assert "quick 1 lectures" in first  # quick mode, run from the lectures' folder
    assert "42" in pages[1].read_text()  # outputs are on the page
    index = (out / "index.html").read_text()
    assert index.index("01-first.html") < index.index("02-second.html")
    assert "Lecture 02 — second" in index
    meta = json.loads((out / "course.json").read_text())
    assert [m["page"] for m in meta] == ["01-first.html", "02-second.html"]
    assert not list(out.glob("*.tmp"))


def test_a_failing_lecture_names_itself_and_its_cell(lectures, tmp_path):
    lecture(lectures, "03-broken.ipynb", "Lecture 03", ["x = 1", "raise ValueError('bad input')"])
    out = tmp_path / "site"
    with pytest.raises(LectureError, match=r"03-broken.ipynb, cell 2: .*bad input") as info:
        build_course(out, source=lectures, log=lambda *_: None)
    assert info.value.lecture == "03-broken.ipynb" and info.value.cell == 2
    assert not (out / "03-broken.html").exists() and not (out / "index.html").exists()


def test_the_command_reports_a_missing_folder(tmp_path, capsys):
    code = main(["lectures", "--html", str(tmp_path / "o"), "--source", str(tmp_path / "none")])
    assert code == 2
    assert "lectures folder" in capsys.readouterr().err
    with pytest.raises(FileNotFoundError, match="no lecture"):
        find_lectures(tmp_path)


def test_the_repository_lectures_are_found():
    names = [p.name for p in find_lectures()]
    assert names == sorted(names) and names[0].startswith("01-")
