"""The API reference (``docs/api``, built by Sphinx beside the course): a page per public
module, the functions and classes with their parameters, offline, and written whole or
not at all. The reference is built once per session (``api_reference`` in conftest.py),
strictly (any Sphinx warning fails: a broken reference or a bad role in a docstring); the
browser checks are in test_browser.py, on the course site's copy of that build."""

import importlib
import inspect
import pkgutil
import re
import sys

import pytest

import agecharge_edu
from agecharge_edu.charging.strategies import charge
from agecharge_edu.course import reference as api
from agecharge_edu.course.reference import ReferenceBuildError, _build_reference
from agecharge_edu.plant.dfn import DFN

pytest.importorskip("sphinx", reason="the reference needs the course extra (Sphinx)")

#: Every public module of the package (no name part with a leading underscore).
PUBLIC = ["agecharge_edu"] + [
    info.name
    for info in pkgutil.walk_packages(agecharge_edu.__path__, "agecharge_edu.")
    if not any(part.startswith("_") for part in info.name.split("."))
]


@pytest.fixture(scope="module")
def reference(api_reference):
    """The session's strict build of the package's reference (``conftest.api_reference``,
    also the course site's)."""
    out, warnings, lines = api_reference
    assert warnings == []
    assert re.fullmatch(r"api/: \d+ pages of the API reference in \d+ s, 0 warnings", lines[0])
    return out


def entry(page: str, anchor: str) -> str:
    """The HTML of the description whose ``<dt>`` has ``id=anchor``, up to the next
    description of the same level or the end of its ``<dl>``."""
    start = page.index(f'id="{anchor}"')
    rest = page[start:]
    ends = [m.start() for m in re.finditer(r'<dt class="sig sig-object py" id="', rest)][1:]
    # the next entry that is not one of this object's members
    for end in ends:
        following = rest[end:].split('id="', 1)[1].split('"', 1)[0]
        if not following.startswith(anchor + "."):
            return rest[:end]
    return rest


def documented_parameters(html: str) -> set:
    """The names in an entry's Parameters field list (numpydoc's ``<dt>`` of each)."""
    params = html.split("Parameters", 1)[1].split("</dd>\n</dl>", 1)[0]
    names = re.findall(r"<dt><strong>([^<]+)</strong>", params)
    return {n.strip() for group in names for n in group.split(",")}


def test_every_public_module_has_a_page(reference):
    assert len(PUBLIC) > 40  # the walk found the subpackages' modules
    pages = {p.stem for p in (reference / "generated").glob("*.html")}
    assert sorted(set(PUBLIC) - pages) == []
    assert "agecharge_edu._version" not in pages  # private modules have none
    index = (reference / "index.html").read_text()
    assert 'href="generated/agecharge_edu.html"' in index
    for name in ("agecharge_edu.studies.sweep.cases", "agecharge_edu.charging.strategies"):
        page = (reference / "generated" / f"{name}.html").read_text()
        assert f'id="module-{name}"' in page  # the module's page, not a namesake's


def test_a_function_is_documented_with_its_parameters(reference):
    page = (reference / "generated" / "agecharge_edu.charging.strategies.html").read_text()
    html = entry(page, "agecharge_edu.charging.strategies.charge")
    expected = {p for p in inspect.signature(charge).parameters if p != "options"}
    assert expected <= documented_parameters(html)
    assert "Returns" in html and "ChargeResult" in html
    # its cross-references resolve to the pages where the names are defined
    assert (
        'href="agecharge_edu.charging.problem.html#agecharge_edu.charging.problem.ChargingProblem"'
        in html
    )


def test_a_class_is_documented_with_its_parameters_and_methods(reference):
    page = (reference / "generated" / "agecharge_edu.plant.dfn.html").read_text()
    html = entry(page, "agecharge_edu.plant.dfn.DFN")
    assert set(inspect.signature(DFN).parameters) <= documented_parameters(html)
    for method in ("simulate", "step", "linearize", "initial_state"):  # step: inherited
        assert f'id="agecharge_edu.plant.dfn.DFN.{method}"' in html, method
    step = entry(page, "agecharge_edu.plant.dfn.DFN.step")
    assert {"state", "current"} <= documented_parameters(step)
    assert "Alias for field number" not in page  # a named tuple's fields are described once


def test_a_package_page_links_the_names_it_re_exports_to_their_homes(reference):
    page = (reference / "generated" / "agecharge_edu.charging.html").read_text()
    assert (
        'href="agecharge_edu.charging.strategies.html#agecharge_edu.charging.strategies.charge"'
        in page
    )
    assert 'href="agecharge_edu.charging.mpc.html"' in page  # and its modules


def test_the_pages_load_nothing_from_the_network_and_math_from_the_course(reference):
    pages = sorted(reference.rglob("*.html"))
    assert len(pages) == len(PUBLIC) + 4  # index, genindex, py-modindex, search
    for path in pages:
        text = path.read_text()
        assert not re.search(r'<(script|link|img)[^>]+(src|href)="(https?:)?//', text), path
        (src,) = re.findall(r'<script[^>]* src="([^"]*MathJax.js)\?config=[^"]*"', text)
        assert (path.parent / src).resolve() == reference.parent / "mathjax" / "MathJax.js"
    index = (reference / "index.html").read_text()
    assert 'href="../index.html"' in index  # back to the course
    problem = (reference / "generated" / "agecharge_edu.charging.problem.html").read_text()
    assert r'<div class="math notranslate nohighlight">' in problem and r"\sum_k" in problem
    assert not (reference / "_sources").exists() or not list((reference / "_sources").iterdir())


def test_the_repository_holds_no_generated_page():
    sources = api.find_sources()
    assert sources.name == "api" and (sources / "index.rst").is_file()
    assert not (sources / "generated").exists() or not list((sources / "generated").iterdir())


# ----------------------------------------------------------------------------
# on a tiny source of its own (a second of Sphinx, not the package's reference)


def tiny_source(folder, index="Tiny\n====\n\nText.\n", conf=""):
    folder.mkdir(parents=True)
    (folder / "conf.py").write_text(f"html_theme = 'basic'\nnitpicky = True\n{conf}")
    (folder / "index.rst").write_text(index)
    return folder


def test_a_failed_build_leaves_the_previous_reference_and_no_staging(tmp_path):
    out = tmp_path / "site" / "api"
    out.parent.mkdir()
    _build_reference(out, source=tiny_source(tmp_path / "good"), log=lambda *_: None)
    before = (out / "index.html").read_text()
    broken = tiny_source(tmp_path / "bad", index="Bad\n===\n\nSee :func:`nowhere`.\n")
    with pytest.raises(ReferenceBuildError, match="1 warnings") as info:
        _build_reference(out, source=broken, strict=True, log=lambda *_: None)
    assert "nowhere" in info.value.warnings[0]
    assert (out / "index.html").read_text() == before
    assert sorted(p.name for p in out.parent.iterdir()) == ["api"]  # no staging folder left
    # not strict: the warning is reported and the reference written
    lines = []
    warnings = _build_reference(out, source=broken, log=lines.append)
    assert len(warnings) == 1 and lines[0].endswith("1 warnings") and "nowhere" in lines[1]
    assert "Bad" in (out / "index.html").read_text()
    failing = tiny_source(tmp_path / "raises", conf="raise RuntimeError('bad conf')\n")
    with pytest.raises(ReferenceBuildError, match="bad conf"):
        _build_reference(out, source=failing, log=lambda *_: None)
    assert "Bad" in (out / "index.html").read_text()
    assert sorted(p.name for p in out.parent.iterdir()) == ["api"]


def test_missing_sources_or_packages_are_named(tmp_path, monkeypatch):
    with pytest.raises(FileNotFoundError, match="API reference's sources"):
        _build_reference(tmp_path / "api", source=tmp_path / "none")
    monkeypatch.setitem(sys.modules, "numpydoc", None)  # import fails
    with pytest.raises(ImportError, match=r"needs numpydoc: pip install 'agecharge-edu\[course\]'"):
        _build_reference(tmp_path / "api", source=tiny_source(tmp_path / "src"))
    assert not (tmp_path / "api").exists()


def test_the_extras_that_build_the_site_include_the_reference_packages():
    import tomllib

    from tests.test_structure import ROOT

    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"
    ]
    for extra in ("course", "test"):
        names = {re.split(r"[<>=\[ ]", r)[0].lower() for r in extras[extra]}
        assert {"sphinx", "numpydoc", "furo"} <= names, extra
    for module in api.REFERENCE_PACKAGES:
        importlib.import_module(module)
