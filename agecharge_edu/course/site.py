"""The course as a static website that works offline: ``agecharge-edu lectures --html DIR``.

:func:`build_course` executes every lecture (``NN-title.ipynb``) top to bottom in a
fresh kernel, then writes one page per lecture with its outputs (nbconvert's ``lab``
template, extended here), an ``index.html``, a stylesheet and a local copy of MathJax:

* **figures**: the kernels draw with the inline backend whatever ``MPLBACKEND`` the
  calling process has (:func:`agecharge_edu.config.kernel_environment`);
* **math**: typeset in the browser by MathJax 2.7 (HTML-CSS output with the STIX web
  fonts), copied into
  ``DIR/mathjax`` from the ``jupyter-server-mathjax`` package (the Jupyter project's
  offline MathJax, the version nbconvert's templates are written for); no page loads
  anything from the network (nbconvert's CDN scripts, require.js, mermaid and the
  widget manager, are left out);
* **navigation**: previous, next and contents links at the top and the bottom of
  every page;
* **an index**: the course's title, each lecture with the paper sections it covers
  and the time it took to execute;
* **the API reference**: built with Sphinx into ``DIR/api``
  (:mod:`agecharge_edu.course.reference`), on the same local MathJax; the index links
  to it and it links back;
* **widgets**: a static page has no kernel, so a widget's output shows the HTML or
  PNG that its display carries beside the widget (lecture 07's dashboard carries its
  state and figure at the end of the build, :mod:`agecharge_edu.course.dashboard`); a
  widget without one (a progress bar) is left out.

Nbconvert's templates were chosen over Jupyter Book: the lectures are already
executed here (in order, with one error naming the failing lecture and cell, and
their times for the index), a course of eight pages needs a template, not a site
generator, and Jupyter Book 2 is a Node.js program while Jupyter Book 1's widget
and math support load from a CDN.

A lecture that fails stops the build with an error naming the lecture and the failing
cell before any page is written, and so does a failed build of the reference (it is
built, into a staging folder, once every lecture has run); every file is written to a
temporary file and renamed, and the reference's folder is renamed into place whole, so
a failed build leaves no half-written page.
"""

from __future__ import annotations

import html
import json
import pathlib
import re
import shutil
import time
from dataclasses import dataclass

from agecharge_edu.config import kernel_environment
from agecharge_edu.course import reference as api
from agecharge_edu.course.notation import notation_html
from agecharge_edu.lazy import require
from agecharge_edu.storage import copy_tree, replace_tree, write_text

__all__ = [
    "LectureError",
    "build_course",
]

_LECTURE = re.compile(r"^\d\d-[\w-]+\.ipynb$")
#: A title's closing words on the paper: "(paper §2.2, Fig. 3)", "(beyond the paper)"
#: or ": beyond the paper".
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
    """One executed lecture of the course.

    Attributes
    ----------
    page : str
        Its page's file name (``NN-title.html``).
    title : str
        The first level-1 heading of the notebook.
    sections : str
        The paper sections it covers (``_paper_sections``).
    seconds : float
        Wall time its execution took.
    """

    page: str
    title: str
    sections: str
    seconds: float


def _find_lectures(source=None) -> list:
    """The lectures ``NN-title.ipynb`` of ``source``, in order.

    Parameters
    ----------
    source : path, optional
        Default: ``lectures/`` next to the package (a clone of the repository), else
        ``./lectures``.

    Raises
    ------
    FileNotFoundError
        If the folder does not exist or holds no lecture.
    """
    if source is None:
        beside = (
            pathlib.Path(__file__).resolve().parents[2] / "lectures"
        )  # the clone: agecharge_edu/course/ -> root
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
    """The paper sections a lecture's title names.

    Parameters
    ----------
    title : str
        A lecture's title, e.g. ``"Lecture 02 — The surrogate (paper §2.2, §4.1, Fig. 3)"``.

    Returns
    -------
    str
        ``"§2.2, §4.1, Fig. 3"`` for that title; ``"beyond the paper"`` for a title that
        says so; ``""`` for any other.
    """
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
    """Replace each widget output of an executed notebook by what a page without a
    kernel can show.

    Parameters
    ----------
    nb : nbformat.NotebookNode
        Changed in place: a widget's output keeps the HTML or PNG its display carries
        beside the widget (:class:`agecharge_edu.course.dashboard.Dashboard` carries its state
        and figure); a widget with neither (a progress bar, a bare slider) is removed.
    """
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
        "and <code>agecharge-edu explore</code> for lecture 07's explorer.</p>\n"
        + (
            f"<p class='course-api'><a href='{API_INDEX}'>API reference</a>: every module "
            "of the package, generated from its docstrings.</p>\n"
            if reference
            else ""
        )
        + "</body></html>\n"
    )


def _copy_mathjax(out: pathlib.Path) -> None:
    """Copy MathJax from the ``jupyter-server-mathjax`` package into ``out/mathjax``
    (:func:`agecharge_edu.storage.copy_tree`: once per version of the package)."""
    from importlib.metadata import version

    import jupyter_server_mathjax

    source = pathlib.Path(jupyter_server_mathjax.__file__).parent / "static"
    if not (source / "MathJax.js").is_file():
        raise FileNotFoundError(f"MathJax.js not found in {str(source)!r}")
    copy_tree(
        source, out / "mathjax", f"jupyter-server-mathjax {version('jupyter-server-mathjax')}"
    )


def _require_course_packages(reference: bool = False) -> None:
    packages = ("nbclient", "nbconvert", "nbformat", "ipykernel", "ipywidgets")
    reference_packages = api.REFERENCE_PACKAGES if reference else ()
    require((*packages, "jupyter_server_mathjax", *reference_packages), "the course build")


def _execute(path, timeout, kernel_name, quick):
    """Execute one lecture in a fresh kernel (in the lectures' folder, where
    :func:`agecharge_edu.config.figures_dir` finds a clone's ``../figures``); returns
    (notebook, seconds)."""
    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError, CellTimeoutError, DeadKernelError

    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(
        nb,
        timeout=timeout,
        kernel_name=kernel_name,
        store_widget_state=False,  # pages show the widgets' fallbacks (_static_widgets)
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
        Folder for ``index.html``, one ``NN-title.html`` per lecture, ``course.css``,
        ``course.json`` (the lectures' titles, sections and times), ``mathjax/`` and
        ``api/`` (the API reference).
    source : path, optional
        The lectures' folder (``_find_lectures``). Lectures run with it as their
        working directory, so their relative paths (``../figures``) hold.
    quick : bool
        Run in quick mode (``AGECHARGE_QUICK=1``): about a minute per lecture.
    timeout : float
        Seconds allowed per cell, > 0.
    kernel_name : str
    log : callable
    reference : bool
        Build the API reference into ``out_dir/api`` too
        (:func:`agecharge_edu.course.reference.stage_reference`, on ``docs/api`` of the
        clone, or beside ``source``), after the lectures ran and before any page is
        written, and link the index to it.

    Returns
    -------
    list of pathlib.Path
        The lecture pages, in order (``index.html`` is beside them).

    Raises
    ------
    LectureError
        A lecture's cell raised; no page is written.
    agecharge_edu.course.reference.ReferenceBuildError
        Sphinx failed on the reference; no page is written.
    ImportError
        A package the build needs is not installed (the ``course`` extra: Sphinx,
        numpydoc and furo for the reference).
    """
    if not (isinstance(timeout, (int, float)) and not isinstance(timeout, bool) and timeout > 0):
        raise ValueError(f"timeout must be a number of seconds > 0, got {timeout!r}")
    if not (isinstance(kernel_name, str) and kernel_name):
        raise ValueError(
            f"kernel_name must be a kernel's name, e.g. 'python3', got {kernel_name!r}"
        )
    if not isinstance(reference, bool):
        raise ValueError(f"reference must be True or False, got {reference!r}")
    _require_course_packages(reference)
    import nbformat

    paths = _find_lectures(source)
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
    write_text(
        out / "course.json",
        json.dumps(
            [
                {"page": x.page, "title": x.title, "sections": x.sections, "seconds": x.seconds}
                for x in lectures
            ],
            indent=1,
        ),
    )
    return pages
