"""Shared fixtures, and the rule that makes the fast tier (``pytest -m "not slow"``).

A test is ``slow`` when it is marked so, when it is marked ``lectures``, ``browser`` or
``pybamm`` (each of those takes seconds to minutes), or when it uses a session fixture
that identifies a surrogate or builds the course (:data:`SLOW_FIXTURES`): the first
test to ask for one pays for it, and which test is first depends on the selection.

The whole session runs on the package's one BLAS thread (``session_blas_threads``). It
caches its surrogates in a temporary folder (``surrogate_cache``), but numba's compiled
code in the user's own cache folder (``NUMBA_CACHE_DIR``, set below before anything
imports numba): the first session on an empty cache compiles it once, the later ones,
and every process a test starts, load it.
"""

import os

import pytest

from agecharge_edu.config import cache_root
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.mesh import PYBAMM_MESH

#: numba's cache: where the package itself would put it (``$AGECHARGE_CACHE/numba``, read
#: before ``surrogate_cache`` points ``AGECHARGE_CACHE`` at the session's folder), unless
#: the user names one. tests/test_plant_kernel.py checks the package's own choice of
#: folder in a process without this variable.
os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(cache_root(), "numba"))

#: ``pytester`` runs pytest in this process on a folder of its own (tests/test_tiers.py).
pytest_plugins = ["pytester"]

#: Markers that imply ``slow``.
SLOW_MARKERS = ("lectures", "browser", "pybamm")

#: Fixtures whose set-up takes seconds or more: an identification of a surrogate, the
#: course site's build (every lecture executed; it also marks its users ``lectures``),
#: and the API reference's build (``api_reference``, read by ``tests/test_reference.py``
#: and copied into the course site).
SLOW_FIXTURES = frozenset(
    {"surrogate", "scheduled", "scheduled_10c", "course_site", "reference", "api_reference"}
)

#: Worker processes of the session's identifications: the surrogates are the serial
#: run's bit for bit (``tests/test_scheduled.py``), so their cache entries are too.
JOBS = os.cpu_count() or 1


def pytest_collection_modifyitems(config, items):
    for item in items:
        if "course_site" in item.fixturenames:
            item.add_marker(pytest.mark.lectures)
        if SLOW_FIXTURES & set(item.fixturenames) or any(
            item.get_closest_marker(name) for name in SLOW_MARKERS
        ):
            item.add_marker(pytest.mark.slow)


@pytest.fixture(scope="session", autouse=True)
def session_blas_threads():
    """The whole session on the BLAS threads the package's own runs take
    (:func:`~agecharge_edu.config.blas_threads`: one, unless ``AGECHARGE_BLAS_THREADS``
    says otherwise; 0 leaves BLAS as it is), not only inside its ``deterministic``
    functions: a test's own linear algebra (a reference solution, a dense Jacobian at
    PyBaMM's mesh) then gives the same numbers on any machine, and two BLAS threads
    fighting other processes for two cores cannot make a small factorisation take
    seconds. A test that needs more threads sets them itself (test_reproducibility.py)."""
    from agecharge_edu.config import _one_blas_thread  # deterministic's own

    with _one_blas_thread():
        yield


@pytest.fixture(scope="session", autouse=True)
def surrogate_cache(tmp_path_factory):
    """Identified surrogates are cached in a temporary folder, never in ~/.cache."""
    folder = tmp_path_factory.mktemp("surrogate-cache")
    mp = pytest.MonkeyPatch()
    mp.setenv("AGECHARGE_CACHE", str(folder))  # lecture kernels inherit it
    yield folder
    mp.undo()


@pytest.fixture(scope="session")
def plant():
    """The plant at its reduced default mesh (Chen2020 cell)."""
    return DFN()


@pytest.fixture(scope="session")
def surrogate(plant, surrogate_cache):
    """The paper's surrogate (the ARX of eq. 24) of the default plant (identified once per
    session)."""
    from agecharge_edu.surrogate.identification import identify

    return identify(plant, kind="paper", jobs=JOBS)


@pytest.fixture(scope="session")
def scheduled(plant, surrogate_cache):
    """The SOC-scheduled surrogate of the default plant, the fair strategies' (identified
    once per session)."""
    from agecharge_edu.surrogate.identification import identify

    return identify(plant, kind="scheduled", jobs=JOBS)


@pytest.fixture(scope="session")
def scheduled_10c(surrogate_cache):
    """The SOC-scheduled surrogate of the cell at 10 °C (the thermal family's grid point
    below 25 °C), identified once per session into the session's cache, where
    :class:`~agecharge_edu.surrogate.thermal.ThermalSurrogate` and the closed loop find
    it."""
    from agecharge_edu.plant.ageing import cell_at_temperature
    from agecharge_edu.surrogate.identification import identify

    return identify(DFN(cell_at_temperature(283.15)), kind="scheduled", jobs=JOBS)


@pytest.fixture(scope="session")
def plant_pybamm_mesh():
    return DFN(mesh=PYBAMM_MESH)


#: What the cell the course fixture appends to every lecture prints (the mode the kernel
#: itself ran in, not this process's variable).
QUICK_MARKER = "kernel quick mode:"


@pytest.fixture(scope="session")
def api_reference(tmp_path_factory):
    """The package's API reference, built once per session by Sphinx, strictly (any
    warning fails it): ``(folder, warnings, log lines)``. ``tests/test_reference.py``
    checks it; the course site's build takes a copy of it instead of building it again
    (the course build's own Sphinx run is tested on a tiny source in test_course.py)."""
    from agecharge_edu.course.reference import _build_reference

    out = tmp_path_factory.mktemp("reference") / "api"
    lines = []
    warnings = _build_reference(out, strict=True, log=lines.append)
    return out, warnings, lines


def _copied_reference(built):
    """A stand-in for :func:`agecharge_edu.course.reference.stage_reference` that stages a
    copy of the session's strict build (the same sources, so the same pages)."""
    import pathlib
    import shutil

    from agecharge_edu.storage import stage_dir

    folder, warnings, lines = built

    def stage(target, source=None, strict=False, log=print):
        staging = pathlib.Path(stage_dir(target))
        shutil.copytree(folder, staging, dirs_exist_ok=True)  # stage_dir made it, empty
        for line in lines:
            log(line)
        return staging, list(warnings)

    return stage


@pytest.fixture(scope="session")
def course_site(tmp_path_factory, surrogate_cache, surrogate, scheduled, api_reference):
    """The course site of the repository's lectures, built once per session as CI builds
    it: quick mode, with ``MPLBACKEND=Agg`` in the environment. Every lecture gets one
    more cell that prints the kernel's own quick mode (:data:`QUICK_MARKER`).

    Returns the site's folder; ``course.json`` beside the pages holds each lecture's
    execution time. Both surrogates are identified (into the session's cache) before the
    kernels start, so that no lecture's time includes an identification. The API
    reference in ``api/`` is the session's strict build (``api_reference``), staged and
    put in place by the course build as its own would be.
    """
    import pathlib

    import nbformat

    from agecharge_edu.course import reference
    from agecharge_edu.course.site import build_course, find_lectures

    repo = pathlib.Path(__file__).parents[1]
    source = tmp_path_factory.mktemp("lectures")
    for path in find_lectures(repo / "lectures"):
        nb = nbformat.read(path, as_version=4)
        nb.cells.append(
            nbformat.v4.new_code_cell(
                f"from agecharge_edu import config\nprint({QUICK_MARKER!r}, config.QUICK, "
                "config._is_quick())"
            )
        )
        nbformat.write(nb, source / path.name)
    site = tmp_path_factory.mktemp("site")
    mp = pytest.MonkeyPatch()
    mp.setenv("MPLBACKEND", "Agg")  # as .ci/run sets it: the pages must have figures anyway
    # lecture 06 reads the committed full sweep (cached results are allowed there)
    mp.setenv("AGECHARGE_FIGURES", str(repo / "figures"))
    mp.setattr(reference, "stage_reference", _copied_reference(api_reference))
    try:
        build_course(site, source=source, quick=True, timeout=300, log=print)
    finally:
        mp.undo()
    return site
