"""The API reference, built with Sphinx beside the course: ``DIR/api`` of
``agecharge-edu lectures --html DIR``.

:func:`stage_reference` runs Sphinx (autodoc, autosummary, numpydoc, furo) on
``docs/api`` of a clone, into a staging folder that replaces the target only once the
build has finished. The pages load nothing from the network: MathJax is the course's own
copy in ``DIR/mathjax``.
"""

from __future__ import annotations

import io
import pathlib
import shutil
import tempfile
import time

from agecharge_edu.lazy import require
from agecharge_edu.storage import replace_tree, stage_dir

__all__ = ["REFERENCE_PACKAGES", "ReferenceBuildError", "find_sources", "stage_reference"]

#: The packages (import names) the reference's build needs: the ``course`` extra's.
REFERENCE_PACKAGES = ("sphinx", "numpydoc", "furo")


class ReferenceBuildError(RuntimeError):
    """Sphinx failed, or warned in a strict build: ``warnings`` lists what it said."""

    def __init__(self, message: str, warnings: list):
        super().__init__(message)
        self.warnings = warnings


def find_sources(source=None, lectures=None) -> pathlib.Path:
    """The folder of the reference's Sphinx sources (``conf.py``, ``index.rst``).

    Parameters
    ----------
    source : path, optional
        The folder itself. Default: ``docs/api`` of the package's clone, else
        ``lectures/../docs/api``, else ``./docs/api``.
    lectures : path, optional
        The lectures' folder.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    FileNotFoundError
        If the folder has no ``conf.py``.
    """
    if source is None:
        candidates = [pathlib.Path(__file__).resolve().parents[2] / "docs" / "api"]
        if lectures is not None:
            candidates.append(pathlib.Path(lectures).resolve().parent / "docs" / "api")
        candidates.append(pathlib.Path("docs") / "api")
        source = next((c for c in candidates if (c / "conf.py").is_file()), candidates[-1])
    folder = pathlib.Path(source)
    if not (folder / "conf.py").is_file():
        raise FileNotFoundError(
            f"the API reference's sources ({str(folder / 'conf.py')!r}) were not found: "
            "run from a clone of the repository"
        )
    return folder


def stage_reference(target, source=None, strict: bool = False, log=print):
    """Build the reference into a staging folder beside ``target``; the caller puts it in
    place (:func:`agecharge_edu.storage.replace_tree`) or removes it.

    Parameters
    ----------
    target : path
        The folder the reference is meant for (``DIR/api``); its parent must exist.
    source : path, optional
        Its Sphinx sources (:func:`find_sources`).
    strict : bool
        Fail on any warning (after reporting them all).
    log : callable

    Returns
    -------
    (pathlib.Path, list of str)
        The staging folder and Sphinx's warnings.

    Raises
    ------
    ReferenceBuildError
        Sphinx failed, or warned with ``strict``; nothing is left behind.
    ImportError
        Sphinx, numpydoc or furo is missing (the ``course`` extra).
    """
    require(REFERENCE_PACKAGES, "the API reference")
    from sphinx.application import Sphinx
    from sphinx.util.docutils import docutils_namespace, patch_docutils

    source = find_sources(source)
    staging = pathlib.Path(stage_dir(target))
    status, warning = io.StringIO(), io.StringIO()
    start = time.perf_counter()
    try:
        with tempfile.TemporaryDirectory(prefix="agecharge-api-") as work:
            src = pathlib.Path(work) / "src"
            shutil.copytree(source, src, ignore=shutil.ignore_patterns("generated", "_build"))
            with patch_docutils(src), docutils_namespace():
                app = Sphinx(
                    src,
                    src,
                    staging,
                    pathlib.Path(work) / "doctrees",
                    "html",
                    status=status,
                    warning=warning,
                    freshenv=True,
                    warningiserror=strict,  # and keeps going: every warning is reported
                )
                app.build()
        warnings = [w for w in warning.getvalue().splitlines() if "WARNING" in w or "ERROR" in w]
        if app.statuscode:
            raise ReferenceBuildError(
                f"the API reference's build failed with {len(warnings)} warnings:\n"
                + "\n".join(warnings),
                warnings,
            )
    except BaseException as exc:
        shutil.rmtree(staging, ignore_errors=True)
        if isinstance(exc, Exception) and not isinstance(exc, (ReferenceBuildError, ImportError)):
            raise ReferenceBuildError(
                f"the API reference's build failed: {exc}", warning.getvalue().splitlines()
            ) from exc
        raise
    pages = len(list(staging.rglob("*.html")))
    log(
        f"api/: {pages} pages of the API reference in {time.perf_counter() - start:.0f} s, "
        f"{len(warnings)} warnings"
    )
    for line in warnings:
        log(line)
    return staging, warnings


def _build_reference(out_dir, source=None, strict: bool = False, log=print) -> list:
    """Build the API reference into ``out_dir``, replaced whole; returns Sphinx's warnings
    (:func:`stage_reference`)."""
    staging, warnings = stage_reference(out_dir, source=source, strict=strict, log=log)
    replace_tree(staging, out_dir)
    return warnings
