"""`agecharge-edu lectures --html`: the course as static pages (on tiny lectures; the
real ones are executed by test_lectures). The API reference beside them is built here
from a tiny Sphinx source (the package's own is built by test_reference and, in the
course site, checked by test_browser)."""

import json
import re
import sys
from html.parser import HTMLParser

import pytest

from agecharge_edu.cli import main
from agecharge_edu.course import reference as api
from agecharge_edu.course.site import LectureError, _paper_sections, build_course, find_lectures

TINY_REFERENCE = "Tiny reference\n==============\n\n`The course <../index.html>`_.\n"

#: Every test here builds a (tiny) course site: the fast tier leaves them out.
pytestmark = pytest.mark.lectures


@pytest.fixture(autouse=True)
def tiny_reference(tmp_path_factory, monkeypatch):
    """The reference's sources: a page and a conf.py, a second of Sphinx."""
    pytest.importorskip("sphinx", reason="the course build needs the course extra (Sphinx)")
    folder = tmp_path_factory.mktemp("api-sources")
    (folder / "conf.py").write_text("html_theme = 'basic'\n")
    (folder / "index.rst").write_text(TINY_REFERENCE)
    monkeypatch.setattr(api, "find_sources", lambda source=None, lectures=None: folder)
    return folder


def lecture(folder, name, title, code):
    nbformat = pytest.importorskip("nbformat")  # the course extra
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
    assert ">second</a>" in index  # the title without its "Lecture NN —"
    assert "class='course-notation'" in index and "positive when charging" in index
    meta = json.loads((out / "course.json").read_text())
    assert [m["page"] for m in meta] == ["01-first.html", "02-second.html"]
    assert not list(out.glob("*.tmp"))
    # the reference beside it, linked both ways
    assert "<a href='api/index.html'>API reference</a>" in index
    assert 'href="../index.html"' in (out / "api" / "index.html").read_text()
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(".")) == []


def test_without_the_reference_the_index_does_not_link_it(lectures, tmp_path):
    out = tmp_path / "site"
    build_course(out, source=lectures, log=lambda *_: None, reference=False)
    assert "API reference" not in (out / "index.html").read_text()
    assert not (out / "api").exists()


def test_the_command_leaves_the_reference_out_when_asked(lectures, tmp_path, capsys):
    out = tmp_path / "site"
    assert main(["lectures", "--html", str(out), "--source", str(lectures), "--no-reference"]) == 0
    assert "wrote 2 lectures" in capsys.readouterr().out
    assert not (out / "api").exists()


def test_a_failing_reference_build_writes_no_page(lectures, tmp_path, tiny_reference):
    (tiny_reference / "conf.py").write_text("raise RuntimeError('broken conf')\n")
    out = tmp_path / "site"
    with pytest.raises(api.ReferenceBuildError, match="broken conf"):
        build_course(out, source=lectures, log=lambda *_: None)
    assert list(out.iterdir()) == []  # no page, no MathJax, no staging folder


def test_a_rebuild_replaces_the_reference_whole(lectures, tmp_path, tiny_reference):
    out = tmp_path / "site"
    build_course(out, source=lectures, log=lambda *_: None)
    (out / "api" / "stale.html").write_text("from an older build")
    (tiny_reference / "index.rst").write_text(TINY_REFERENCE.replace("Tiny", "Second"))
    build_course(out, source=lectures, log=lambda *_: None)
    assert not (out / "api" / "stale.html").exists()
    assert "Second reference" in (out / "api" / "index.html").read_text()


def test_a_failing_lecture_names_itself_and_its_cell(lectures, tmp_path):
    lecture(lectures, "03-broken.ipynb", "Lecture 03", ["x = 1", "raise ValueError('bad input')"])
    out = tmp_path / "site"
    with pytest.raises(LectureError, match=r"03-broken.ipynb, cell 2: .*bad input") as info:
        build_course(out, source=lectures, log=lambda *_: None)
    assert info.value.lecture == "03-broken.ipynb" and info.value.cell == 2
    assert not (out / "03-broken.html").exists() and not (out / "index.html").exists()


def test_the_command_reports_a_missing_folder(tmp_path, capsys):
    pytest.importorskip("nbconvert")  # without the course extra, that is the error
    code = main(["lectures", "--html", str(tmp_path / "o"), "--source", str(tmp_path / "none")])
    assert code == 2
    assert "lectures folder" in capsys.readouterr().err
    with pytest.raises(FileNotFoundError, match="no lecture"):
        find_lectures(tmp_path)


def test_the_repository_lectures_are_found_from_any_working_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # not the clone: the lectures beside the package are found
    names = [p.name for p in find_lectures()]
    assert names == sorted(names) and names[0].startswith("01-")


class _Nav(HTMLParser):
    def __init__(self):
        super().__init__()
        self.depth, self.links = 0, []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "nav" and "course-nav" in attrs.get("class", ""):
            self.depth += 1
        elif tag == "a" and self.depth:
            self.links.append((attrs.get("rel"), attrs.get("href")))

    def handle_endtag(self, tag):
        if tag == "nav" and self.depth:
            self.depth -= 1


def nav_links(page: str) -> dict:
    """The course-nav links of a page, rel -> href; the top and bottom bars must agree."""
    parser = _Nav()
    parser.feed(page)
    half = len(parser.links) // 2
    assert parser.links[:half] == parser.links[half:], "top and bottom navigation differ"
    return dict(parser.links[:half])


def test_pages_have_their_figures_local_math_and_navigation_under_mplbackend_agg(
    tmp_path, monkeypatch
):
    """The failure modes of a static site: MPLBACKEND=Agg inherited by the kernels (no
    figures), MathJax and scripts from a CDN, pages without links between them."""
    src = tmp_path / "lectures"
    src.mkdir()
    lecture(
        src,
        "01-plot.ipynb",
        "Lecture 01 — A plot (paper §2.1, Fig. 3)",
        ["import matplotlib.pyplot as plt\nplt.plot([0, 1], [1, 0]);"],
    )
    lecture(src, "02-more.ipynb", "Lecture 02 — More: beyond the paper", ["print(1)"])
    lecture(src, "03-last.ipynb", "Lecture 03 — Last (beyond the paper)", ["print(2)"])
    monkeypatch.setenv("MPLBACKEND", "Agg")
    out = tmp_path / "site"
    pages = build_course(out, source=src, quick=True, log=lambda *_: None)
    first, middle, last = (p.read_text() for p in pages)
    assert len(re.findall(r'<img [^>]*src="data:image/png;base64,', first)) == 1  # inline anyway
    assert (out / "mathjax" / "MathJax.js").is_file()
    assert (out / "mathjax" / "jax" / "output" / "HTML-CSS" / "fonts" / "STIX-Web").is_dir()
    for page in (first, middle, last):
        assert '<script src="mathjax/MathJax.js?config=' in page
        assert '<script src="http' not in page and "cdn." not in page.split("</style>")[-1]
        assert 'href="course.css"' in page
    assert nav_links(first) == {"contents": "index.html", "next": "02-more.html"}
    assert nav_links(middle) == {
        "prev": "01-plot.html",
        "contents": "index.html",
        "next": "03-last.html",
    }
    assert nav_links(last) == {"prev": "02-more.html", "contents": "index.html"}
    meta = json.loads((out / "course.json").read_text())
    assert [m["sections"] for m in meta] == ["§2.1, Fig. 3", "beyond the paper", "beyond the paper"]
    index = (out / "index.html").read_text()
    assert "<td>§2.1, Fig. 3</td>" in index and "A plot</a>" in index
    assert not list(out.glob("*.tmp")) and not [
        p for p in out.iterdir() if p.name.startswith(".mathjax")
    ]


def test_a_widget_shows_its_static_copy_or_nothing(tmp_path):
    src = tmp_path / "lectures"
    src.mkdir()
    lecture(
        src,
        "01-widgets.ipynb",
        "Lecture 01 — Widgets",
        [
            "import ipywidgets as W\nW.IntSlider(value=3)",  # no static copy: left out
            "class Board:\n"
            "    def __init__(self):\n"
            "        self.w = W.Button()\n"
            "    def _repr_mimebundle_(self, **kw):\n"
            "        b = self.w._repr_mimebundle_(**kw)\n"
            "        b['text/html'] = '<p class=\"copy\">STATIC %d</p>' % self.n\n"
            "        return b\n"
            "board = Board(); board.n = 1\n"
            "handle = display(board, display_id=True)",
            "board.n = 2\nhandle.update(board)",  # the page shows the last update
        ],
    )
    (page,) = build_course(tmp_path / "site", source=src, log=lambda *_: None)
    text = page.read_text()
    assert "IntSlider(value=3)" not in text  # its text/plain repr is not shown either
    assert '<p class="copy">STATIC 2</p>' in text and "STATIC 1" not in text
    assert "application/vnd.jupyter.widget-view+json" not in text


def test_paper_sections_are_read_from_the_title():
    assert _paper_sections("Lecture 02 — X (paper §2.2, §4.1, Fig. 3)") == "§2.2, §4.1, Fig. 3"
    assert _paper_sections("Lecture 07 — Explore (beyond the paper)") == "beyond the paper"
    assert _paper_sections("Lecture 08 — Robustness: beyond the paper") == "beyond the paper"
    assert _paper_sections("Lecture 09 — Notes") == ""


def test_a_reference_flag_that_is_not_a_bool_is_refused(tmp_path, lectures):
    with pytest.raises(ValueError, match="reference must be True or False, got 'yes'"):
        build_course(tmp_path / "o", source=lectures, reference="yes")


def test_a_bad_timeout_is_refused(tmp_path, lectures):
    with pytest.raises(ValueError, match="timeout must be a number of seconds > 0"):
        build_course(tmp_path / "o", source=lectures, timeout=0)


def test_a_missing_package_says_which_and_how_to_install_it(lectures, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "jupyter_server_mathjax", None)  # import fails
    with pytest.raises(ImportError, match=r"needs jupyter_server_mathjax: pip install "):
        build_course(tmp_path / "o", source=lectures, log=lambda *_: None)
    assert not (tmp_path / "o").exists()  # refused before anything ran or was written
    monkeypatch.delitem(sys.modules, "jupyter_server_mathjax")
    monkeypatch.setitem(sys.modules, "sphinx", None)  # the reference's
    with pytest.raises(ImportError, match=r"needs sphinx: pip install 'agecharge-edu\[course\]'"):
        build_course(tmp_path / "o", source=lectures, log=lambda *_: None)
    assert not (tmp_path / "o").exists()


def test_a_cell_that_runs_out_of_time_names_its_lecture_and_cell(lectures, tmp_path):
    lecture(lectures, "03-slow.ipynb", "Lecture 03", ["x = 1", "import time\ntime.sleep(30)"])
    with pytest.raises(LectureError, match=r"03-slow.ipynb, cell 2: no answer within the timeout"):
        build_course(tmp_path / "o", source=lectures, timeout=2, log=lambda *_: None)
    assert not (tmp_path / "o").exists()
    with pytest.raises(ValueError, match="kernel_name must be a kernel's name"):
        build_course(tmp_path / "o", source=lectures, kernel_name="")
    with pytest.raises(ValueError, match="timeout must be a number of seconds > 0, got True"):
        build_course(tmp_path / "o", source=lectures, timeout=True)
