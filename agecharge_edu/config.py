"""Every setting the environment can change, with its default, in one place.

============================  ==============================================
``AGECHARGE_QUICK=1``         quick mode: shorter sweeps, coarser studies
``AGECHARGE_CACHE``           cache folder (default ``~/.cache/agecharge-edu``)
``AGECHARGE_FIGURES``         committed figures and ``pareto.csv`` (default
                              the repository's ``figures/``)
``AGECHARGE_BLAS_THREADS``    BLAS threads of the computations (default ``1``;
                              ``0`` leaves BLAS as it is)
============================  ==============================================

The functions read the environment when called.
"""

from __future__ import annotations

import contextlib
import functools
import os
import pathlib

__all__ = [
    "QUICK",
    "blas_threads",
    "cache_root",
    "compiled_module",
    "deterministic",
    "figures_dir",
    "kernel_environment",
    "numba_cache",
]

QUICK_VARIABLE = "AGECHARGE_QUICK"
CACHE_VARIABLE = "AGECHARGE_CACHE"
FIGURES_VARIABLE = "AGECHARGE_FIGURES"
BLAS_THREADS_VARIABLE = "AGECHARGE_BLAS_THREADS"

#: matplotlib's backend for notebook kernels that draw into their outputs.
_INLINE_BACKEND = "module://matplotlib_inline.backend_inline"


def _is_quick() -> bool:
    """True when ``AGECHARGE_QUICK`` is ``1`` in the environment now."""
    return os.environ.get(QUICK_VARIABLE, "0") == "1"


#: Quick mode as it was when the package was imported (what a lecture's kernel sees).
QUICK = _is_quick()


def cache_root() -> str:
    """The cache folder: ``$AGECHARGE_CACHE``, else ``~/.cache/agecharge-edu``."""
    return os.environ.get(
        CACHE_VARIABLE, os.path.join(os.path.expanduser("~"), ".cache", "agecharge-edu")
    )


def compiled_module(name: str):
    """The numba-compiled module ``name``, numba imported (and its cache folder set) first.

    numba's cache is ``numba`` in the cache folder (:func:`cache_root`), unless
    ``NUMBA_CACHE_DIR`` (numba's own setting) names another: the first call of a fresh
    cache compiles, later ones load the compiled code.

    Parameters
    ----------
    name : str
        The module's import name, e.g. ``"agecharge_edu.estimation.compiled_loops"``.

    Returns
    -------
    module
    """
    import importlib

    numba_cache()
    return importlib.import_module(name)


def numba_cache() -> str:
    """Point numba's cache at ``numba`` in the cache folder (unless ``NUMBA_CACHE_DIR`` is set).

    The compiled modules call it before their decorators, which read it: however they
    are imported, their compiled code is cached there, not beside the package.

    Returns
    -------
    str
        numba's cache folder.
    """
    import numba

    if not numba.config.CACHE_DIR:
        numba.config.CACHE_DIR = os.path.join(cache_root(), "numba")
    return numba.config.CACHE_DIR


def figures_dir() -> pathlib.Path:
    """The committed figures: ``$AGECHARGE_FIGURES``, else the repository's ``figures/``.

    Looked for beside the package folder, then as ``./figures`` or ``../figures``.
    """
    folder = os.environ.get(FIGURES_VARIABLE)
    if folder:
        return pathlib.Path(folder)
    beside = pathlib.Path(__file__).resolve().parents[1] / "figures"
    for candidate in (
        beside,
        pathlib.Path.cwd() / "figures",
        pathlib.Path.cwd().parent / "figures",
    ):
        if candidate.is_dir():
            return candidate
    return beside


@contextlib.contextmanager
def _quick_mode(on: bool = True):
    """Set ``AGECHARGE_QUICK`` for the duration of a ``with`` block, then restore it."""
    previous = os.environ.get(QUICK_VARIABLE)
    os.environ[QUICK_VARIABLE] = "1" if on else "0"
    try:
        yield
    finally:
        if previous is None:
            os.environ.pop(QUICK_VARIABLE, None)
        else:
            os.environ[QUICK_VARIABLE] = previous


def kernel_environment(quick: bool) -> dict:
    """The environment for a notebook kernel that builds a page: this process's, with
    ``AGECHARGE_QUICK`` set by ``quick``, ``MPLBACKEND`` the inline backend and BLAS on
    one thread (unless set already)."""
    env = dict(os.environ)
    env[QUICK_VARIABLE] = "1" if quick else "0"
    env["MPLBACKEND"] = _INLINE_BACKEND
    for threads in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        env.setdefault(threads, "1")
    return env


def blas_threads() -> int:
    """The BLAS threads of the package's computations: ``$AGECHARGE_BLAS_THREADS``, else 1.

    ``0`` means leave the BLAS libraries as they are.

    Returns
    -------
    int

    Raises
    ------
    ValueError
        If the variable is not a whole number >= 0.
    """
    text = os.environ.get(BLAS_THREADS_VARIABLE, "1").strip()
    try:
        threads = int(text)
    except ValueError:
        threads = -1
    if threads < 0:
        raise ValueError(
            f"{BLAS_THREADS_VARIABLE} must be a whole number >= 0 (0: leave BLAS as it is), "
            f"got {text!r}"
        )
    return threads


@contextlib.contextmanager
def _one_blas_thread():
    """Run a block with the BLAS libraries on :func:`blas_threads` threads, then restore them.

    One thread gives the same numbers to the last bit whatever the core count or load;
    ``AGECHARGE_BLAS_THREADS=0`` leaves BLAS as it is. :func:`deterministic` runs a
    function inside it; the test session runs inside it whole (``tests/conftest.py``).

    Yields
    ------
    None
    """
    threads = blas_threads()
    if threads == 0:
        yield
        return
    import numpy  # noqa: F401  (loads NumPy's BLAS)
    import scipy.linalg  # noqa: F401  (loads SciPy's)
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=threads):
        yield


def deterministic(func):
    """Decorate ``func`` to run inside ``_one_blas_thread`` (its calls nest)."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with _one_blas_thread():
            return func(*args, **kwargs)

    return wrapper
