"""The environment that made a result: package versions, Python, platform and BLAS.

``agecharge-edu reproduce`` writes ``environment.json`` (every distribution's version,
Python, the platform, the BLAS libraries and threads) and ``constraints.txt`` (for
``pip install -c figures/constraints.txt .``) beside ``pareto.csv``. Neither holds a
time stamp, a host name or a path: one environment writes the same bytes.
"""

from __future__ import annotations

import json
import os
import platform
import re
import sys

__all__ = ["write_provenance"]

#: The distribution these files describe the environment of (not in the constraints).
PROJECT = "agecharge-edu"


def _canonical(name: str) -> str:
    """A distribution's name normalised as pip compares them (PEP 503)."""
    return re.sub(r"[-_.]+", "-", name).lower()


def _distributions() -> dict:
    """``{canonical name: version}`` of every installed distribution but this package
    (the first on ``sys.path`` where one is installed twice), sorted by name."""
    from importlib.metadata import distributions

    found = {}
    for dist in distributions():
        name = dist.metadata["Name"]
        if name and _canonical(name) != PROJECT:
            found.setdefault(_canonical(name), dist.version)
    return dict(sorted(found.items()))


def _blas() -> list:
    """The BLAS libraries NumPy, SciPy and cvxpy load, with the threads they run on now
    (all three imported first, so the record does not depend on what was loaded)."""
    import cvxpy  # noqa: F401  (their BLAS libraries are loaded on import)
    import numpy  # noqa: F401
    import scipy.linalg  # noqa: F401
    from threadpoolctl import threadpool_info

    keep = ("user_api", "internal_api", "version", "threading_layer", "architecture")
    found = [
        {
            "library": os.path.basename(info.get("filepath", "")),
            **{k: info.get(k) for k in keep},
            "num_threads": info.get("num_threads"),
        }
        for info in threadpool_info()
    ]
    return sorted(found, key=lambda info: info["library"])


def _environment_record() -> dict:
    """What made a result: every distribution's version, Python, the platform, the BLAS.

    Returns
    -------
    dict
        ``package``, ``python``, ``platform``, ``blas``, ``blas_threads`` and
        ``distributions`` (``{name: version}``).
    """
    from agecharge_edu._version import __version__
    from agecharge_edu.config import blas_threads

    libc, libc_version = platform.libc_ver()
    return {
        "package": {"name": PROJECT, "version": __version__},
        "python": {
            "version": platform.python_version(),
            "implementation": platform.python_implementation(),
        },
        "platform": {
            "system": platform.system(),
            "machine": platform.machine(),
            "libc": f"{libc} {libc_version}".strip(),
            "byteorder": sys.byteorder,
        },
        "blas": _blas(),
        "blas_threads": blas_threads(),
        "distributions": _distributions(),
    }


def _constraints_text(record: dict | None = None) -> str:
    """A pip constraints file pinning every distribution of ``record`` (default this
    environment's ``_environment_record``) but this package."""
    record = _environment_record() if record is None else record
    python = record["python"]["version"]
    lines = [
        f"# The environment that made these results (Python {python}); recreate it with",
        "#     pip install -c constraints.txt .",
    ]
    lines += [f"{name}=={version}" for name, version in record["distributions"].items()]
    return "\n".join(lines) + "\n"


def write_provenance(folder) -> tuple:
    """Write ``environment.json`` and ``constraints.txt`` into ``folder`` (atomically).

    Parameters
    ----------
    folder : str or os.PathLike
        An existing folder (``reproduce``'s output, beside ``pareto.csv``).

    Returns
    -------
    tuple of str
        The two paths written.
    """
    from agecharge_edu.storage import write_text

    record = _environment_record()
    paths = (os.path.join(folder, "environment.json"), os.path.join(folder, "constraints.txt"))
    write_text(paths[0], json.dumps(record, indent=1) + "\n")
    write_text(paths[1], _constraints_text(record))
    return paths
