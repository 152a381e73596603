"""The course as a static website that works offline: ``agecharge-edu lectures --html DIR``.

:func:`build_course` executes every lecture (``NN-title.ipynb``) in a fresh kernel, then
writes one page per lecture (nbconvert's ``lab`` template without its CDN scripts), an
``index.html``, a stylesheet, a local MathJax 2.7 (from ``jupyter-server-mathjax``) and the
API reference (:mod:`agecharge_edu.course.reference`). A widget shows the HTML or PNG its
display carries. A failing lecture or reference stops the build before any page is
written; files are written to temporary names and renamed.
"""

from __future__ import annotations

import html
import json
import pathlib
import re
import shutil
import time
from dataclasses import asdict, dataclass

from agecharge_edu.config import kernel_environment
from agecharge_edu.course import reference as api
from agecharge_edu.course.notation import notation_html
from agecharge_edu.lazy import require
from agecharge_edu.storage import copy_tree, replace_tree, write_text

__all__ = ["LectureError", "build_course", "find_lectures"]

_LECTURE = re.compile(r"^\d\d-[\w-]+\.ipynb$")
#: A title's closing words on the paper: "(paper §2.2)", "(beyond the paper)", ": beyond the paper".
_SECTIONS = re.compile(
    r"\s*(?:\(paper (?P<paper>[^)]*)\)|\(beyond the paper\)|:\s*beyond the paper)\s*$",
    re.IGNORECASE,
)
#: MathJax's entry point in ``DIR``, relative to a page.
MATHJAX_ENTRY = "mathjax/MathJax.js?config=TeX-AMS-MML_HTMLorMML-full,Safe"


class LectureError(RuntimeError):
    """A lecture failed to execute: ``lecture`` and ``cell`` say where."""

    def __init__(self, lecture: str, cell: int, message: str):
        super().__init__(f"{lecture}, cell {cell}: {message}")
        self.lecture = lecture
        self.cell = cell


@dataclass(frozen=True)
class _Lecture:
    """One executed lecture: its page's file name, title, paper sections and run time [s]."""

    page: str
    title: str
    sections: str
    seconds: float


def find_lectures(source=None) -> list:
    """The lectures ``NN-title.ipynb`` of a folder, in order.

    Parameters
    ----------
    source : str or path-like, optional
        The folder (default: the clone's ``lectures/``, else ``./lectures``).

    Returns
    -------
    list of pathlib.Path

    Raises
    ------
    FileNotFoundError
        If the folder is missing or holds no lecture.
    """
    if source is None:
        beside = pathlib.Path(__file__).resolve().parents[2] / "lectures"  # the clone's
        source = beside if beside.is_dir() else pathlib.Path("lectures")
    folder = pathlib.Path(source)
    if not folder.is_dir():
        raise FileNotFoundError(
            f"lectures folder {str(folder)!r} not found: run from a clone of the repository "
            "or pass --source DIR"
        )
    found = sorted(p for p in folder.iterdir() if _LECTURE.match(p.name))
    if not found:
        raise FileNotFoundError(f"no lecture (NN-title.ipynb) in {str(folder)!r}")
    return found


def _title(nb, fallback: str) -> str:
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            for line in cell.source.splitlines():
                if line.startswith("# "):
                    return line[2:].strip()
    return fallback


def _paper_sections(title: str) -> str:
    """``"... (paper §2.2, Fig. 3)"`` -> ``"§2.2, Fig. 3"``; ``"beyond the paper"`` or ``""``."""
    found = _SECTIONS.search(title)
    if found and found.group("paper"):
        return found.group("paper").strip()
    return "beyond the paper" if found else ""


def _short(title: str) -> str:
    """``"Lecture 01 — The DFN plant ... (paper §2.1)"`` -> ``"The DFN plant ..."``."""
    return _SECTIONS.sub("", title).split(" — ", 1)[-1].strip()


# The page template: nbconvert's lab template without its CDN scripts, with the local
# MathJax, the course's stylesheet and navigation.
_TEMPLATE = r"""{%- extends 'index.html.j2' -%}
{%- block html_head_js -%}{%- endblock html_head_js -%}
{%- block jupyter_widgets -%}{%- endblock jupyter_widgets -%}
{%- block html_head_js_mermaidjs -%}{%- endblock html_head_js_mermaidjs -%}
{%- block html_head_js_mathjax -%}
<script type="text/x-mathjax-config">
MathJax.Hub.Config({
  TeX: {equationNumbers: {autoNumber: "AMS", useLabelIds: true}},
  tex2jax: {inlineMath: [["$", "$"], ["\\(", "\\)"]],
            displayMath: [["$$", "$$"], ["\\[", "\\]"]],
            processEscapes: true, processEnvironments: true},
  "HTML-CSS": {availableFonts: [], preferredFont: null, webFont: "STIX-Web",
               imageFont: null, linebreaks: {automatic: true}},
  displayAlign: "center",
  messageStyle: "none",
  menuSettings: {zoom: "None"}
});
MathJax.Hub.Queue(function () { document.body.setAttribute("data-math", "typeset"); });
</script>
<script src="{{ resources.course.mathjax }}"></script>
{%- endblock html_head_js_mathjax -%}
{%- block html_head_css -%}
<link rel="stylesheet" href="course.css">
{%- endblock html_head_css -%}
{%- block body_header -%}
{{ super() }}
{{ resources.course.nav }}
{%- endblock body_header -%}
{% block body_footer %}
{{ resources.course.nav }}
{{ super() }}
{% endblock body_footer %}
"""

_CSS = """\
nav.course-nav {
  display: flex; gap: 1.5em; align-items: baseline; flex-wrap: wrap;
  max-width: 1200px; margin: 0.8em auto; padding: 0.6em 1em;
  font: 15px/1.4 system-ui, sans-serif; background: #f3f5f8; border-radius: 6px;
}
nav.course-nav .course-position { color: #555; margin-left: auto; }
nav.course-nav a { color: #1a5fb4; text-decoration: none; }
nav.course-nav a:hover { text-decoration: underline; }
body.course-index {
  max-width: 900px; margin: 2em auto; padding: 0 1em;
  font: 16px/1.5 system-ui, sans-serif; color: #222;
}
body.course-index h1 { margin-bottom: 0.2em; }
body.course-index .subtitle { color: #555; margin-top: 0; }
table.course-lectures, table.course-notation { border-collapse: collapse; width: 100%; margin: 1.5em 0; }
table.course-lectures th, table.course-lectures td,
table.course-notation th, table.course-notation td {
  text-align: left; padding: 0.5em 0.7em; border-bottom: 1px solid #ddd; vertical-align: top;
}
table.course-lectures th, table.course-notation th { background: #f3f5f8; }
table.course-lectures td.time { text-align: right; white-space: nowrap; color: #555; }
.agecharge-dashboard table.agecharge-settings { border-collapse: collapse; margin: 0.5em 0; }
.agecharge-dashboard table.agecharge-settings th,
.agecharge-dashboard table.agecharge-settings td { padding: 0.1em 0.8em; text-align: left; }
.agecharge-dashboard img { max-width: 100%; }
"""


_WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"


def _static_widgets(nb) -> None:
    """In place: a widget output keeps the HTML or PNG beside it, or is removed."""
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        kept = []
        for output in cell.get("outputs", []):
            data = output.get("data", {})
            if _WIDGET_VIEW in data:
                if not ({"text/html", "image/png"} & set(data)):
                    continue
                del data[_WIDGET_VIEW]
            kept.append(output)
        cell.outputs = kept


def _nav(lectures, index: int) -> str:
    """Previous / contents / next links for lecture ``index`` of ``lectures``."""

    def link(rel, target, label):
        return (
            f'<a rel="{rel}" href="{html.escape(target.page)}" '
            f'title="{html.escape(target.title)}">{label}</a>'
        )

    parts = []
    if index > 0:
        parts.append(link("prev", lectures[index - 1], f"&larr; {lectures[index - 1].page[:2]}"))
    parts.append('<a rel="contents" href="index.html">Contents</a>')
    if index + 1 < len(lectures):
        parts.append(link("next", lectures[index + 1], f"{lectures[index + 1].page[:2]} &rarr;"))
    position = (
        f"lecture {index + 1} of {len(lectures)}: {html.escape(_short(lectures[index].title))}"
    )
    return (
        f'<nav class="course-nav">{" ".join(parts)}'
        f'<span class="course-position">{position}</span></nav>'
    )


#: The reference's index in ``DIR``, relative to the course's index.
API_INDEX = "api/index.html"


def _index_html(lectures, quick: bool, reference: bool = False) -> str:
    from agecharge_edu._version import __version__

    rows = "\n".join(
        f'<tr><td>{lec.page[:2]}</td><td><a href="{html.escape(lec.page)}">'
        f"{html.escape(_short(lec.title))}</a></td>"
        f"<td>{html.escape(lec.sections)}</td>"
        f'<td class="time">{lec.seconds:.0f} s</td></tr>'
        for lec in lectures
    )
    mode = "quick mode (AGECHARGE_QUICK=1)" if quick else "full mode"
    total = sum(lec.seconds for lec in lectures)
    return (
        "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>\n"
        "<meta name='viewport' content='width=device-width, initial-scale=1.0'>\n"
        "<title>Ageing-aware fast charging of Li-ion batteries: the course</title>\n"
        "<link rel='stylesheet' href='course.css'></head>\n"
        "<body class='course-index'>\n"
        "<h1>Ageing-aware fast charging of Li-ion batteries</h1>\n"
        "<p class='subtitle'>A course that reproduces, section by section, <em>Closed-loop "
        "Optimal Ageing-Aware Charging of Li-ion Batteries Using a Surrogate Model</em>: a "
        "DFN plant with a capacity-loss side reaction, an ARX surrogate, a Kalman filter "
        "with forgetting factor and a shrinking-horizon MPC, then goes beyond it.</p>\n"
        "<table class='course-lectures'>\n"
        "<tr><th>#</th><th>lecture</th><th>paper</th><th>executed in</th></tr>\n"
        f"{rows}\n</table>\n"
        "<h2>Notation</h2>\n<p>Positive current charges the cell; SI units inside the code, "
        "minutes and C-rates only in text and plots.</p>\n"
        f"{notation_html()}"
        f"<p>Every lecture was executed top to bottom in a fresh kernel, in {mode}, "
        f"in {total:.0f} s in all, by <code>agecharge-edu lectures --html</code> "
        f"(agecharge-edu {__version__}). Open a notebook in Jupyter to run it yourself, "
        "and <code>agecharge-edu explore</code> for lecture 08's explorer.</p>\n"
        + (
            f"<p class='course-api'><a href='{API_INDEX}'>API reference</a>: every module "
            "of the package, generated from its docstrings.</p>\n"
            if reference
            else ""
        )
        + "</body></html>\n"
    )


def _copy_mathjax(out: pathlib.Path) -> None:
    """Copy MathJax from ``jupyter-server-mathjax`` into ``out/mathjax``."""
    from importlib.metadata import version

    import jupyter_server_mathjax

    source = pathlib.Path(jupyter_server_mathjax.__file__).parent / "static"
    if not (source / "MathJax.js").is_file():
        raise FileNotFoundError(f"MathJax.js not found in {str(source)!r}")
    copy_tree(
        source, out / "mathjax", f"jupyter-server-mathjax {version('jupyter-server-mathjax')}"
    )


def _execute(path, timeout, kernel_name, quick):
    """Execute one lecture in a fresh kernel in its folder; returns (notebook, seconds)."""
    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError, CellTimeoutError, DeadKernelError

    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(
        nb,
        timeout=timeout,
        kernel_name=kernel_name,
        store_widget_state=False,  # pages show the widgets' fallbacks
        resources={"metadata": {"path": str(path.parent)}},
    )
    start = time.perf_counter()
    try:
        client.execute(env=kernel_environment(quick))
    except CellExecutionError as exc:
        failing = next(
            (
                i
                for i, c in enumerate(nb.cells)
                if c.cell_type == "code"
                and any(o.get("output_type") == "error" for o in c.get("outputs", []))
            ),
            -1,
        )
        reason = str(exc).strip().splitlines()[-1] if str(exc).strip() else repr(exc)
        raise LectureError(path.name, failing, reason) from exc
    except (CellTimeoutError, DeadKernelError) as exc:
        started = [i for i, c in enumerate(nb.cells) if c.cell_type == "code" and c.execution_count]
        reason = (
            f"no answer within the timeout of {timeout:g} s (--timeout)"
            if isinstance(exc, CellTimeoutError)
            else "the kernel died"
        )
        raise LectureError(path.name, started[-1] if started else -1, reason) from exc
    return nb, time.perf_counter() - start


def build_course(
    out_dir,
    source=None,
    quick: bool = False,
    timeout: float = 900.0,
    kernel_name: str = "python3",
    log=print,
    reference: bool = True,
) -> list:
    """Execute every lecture and write the course as a static site that works offline.

    Parameters
    ----------
    out_dir : path
        Folder for the pages, ``index.html``, ``course.css``, ``course.json``,
        ``mathjax/`` and ``api/``.
    source : path, optional
        The lectures' folder (default: the clone's); their working directory.
    quick : bool
        Run in quick mode (``AGECHARGE_QUICK=1``).
    timeout : float
        Seconds allowed per cell, > 0.
    kernel_name : str
    log : callable
    reference : bool
        Also build the API reference into ``out_dir/api`` and link the index to it.

    Returns
    -------
    list of pathlib.Path
        The lecture pages, in order.

    Raises
    ------
    LectureError
        A lecture's cell raised; no page is written.
    agecharge_edu.course.reference.ReferenceBuildError
        Sphinx failed on the reference; no page is written.
    ImportError
        A package of the ``course`` extra is not installed.
    """
    if not (isinstance(timeout, (int, float)) and not isinstance(timeout, bool) and timeout > 0):
        raise ValueError(f"timeout must be a number of seconds > 0, got {timeout!r}")
    if not (isinstance(kernel_name, str) and kernel_name):
        raise ValueError(
            f"kernel_name must be a kernel's name, e.g. 'python3', got {kernel_name!r}"
        )
    if not isinstance(reference, bool):
        raise ValueError(f"reference must be True or False, got {reference!r}")
    packages = ("nbclient", "nbconvert", "nbformat", "ipykernel", "ipywidgets")
    reference_packages = api.REFERENCE_PACKAGES if reference else ()
    require((*packages, "jupyter_server_mathjax", *reference_packages), "the course build")
    import nbformat

    paths = find_lectures(source)
    api_source = api.find_sources(lectures=paths[0].parent) if reference else None
    titles = [_title(nbformat.read(p, as_version=4), p.stem) for p in paths]
    executed, lectures = [], []
    for path, title in zip(paths, titles, strict=True):
        nb, seconds = _execute(path, timeout, kernel_name, quick)
        executed.append(nb)
        lectures.append(_Lecture(path.stem + ".html", title, _paper_sections(title), seconds))
        log(f"{path.name}: executed in {seconds:.0f} s")
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    staged = None
    if reference:  # staged beside out/api, put in place once the pages are written
        staged, _ = api.stage_reference(out / "api", source=api_source, log=log)
    try:
        pages = _write_site(out, executed, lectures, quick, reference, log)
        if staged is not None:
            replace_tree(staged, out / "api")
            log(f"-> {out / API_INDEX}")
    finally:
        if staged is not None and staged.exists():  # the pages failed: not put in place
            shutil.rmtree(staged, ignore_errors=True)
    return pages


def _write_site(out, executed, lectures, quick, reference, log) -> list:
    """Write the pages of the executed lectures, the index and the assets into ``out``."""
    from jinja2 import DictLoader
    from nbconvert import HTMLExporter

    _copy_mathjax(out)
    write_text(out / "course.css", _CSS)
    exporter = HTMLExporter(
        template_name="lab",
        extra_loaders=[DictLoader({"agecharge-course.html.j2": _TEMPLATE})],
        template_file="agecharge-course.html.j2",
    )
    pages = []
    for i, (nb, lecture) in enumerate(zip(executed, lectures, strict=True)):
        _static_widgets(nb)
        resources = {
            "metadata": {"name": lecture.title},
            "course": {"nav": _nav(lectures, i), "mathjax": MATHJAX_ENTRY},
        }
        body, _ = exporter.from_notebook_node(nb, resources=resources)
        page = out / lecture.page
        write_text(page, body)
        pages.append(page)
        log(f"-> {page}")
    write_text(out / "index.html", _index_html(lectures, quick, reference))
    write_text(out / "course.json", json.dumps([asdict(x) for x in lectures], indent=1))
    return pages
