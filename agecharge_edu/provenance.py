"""The environment that made a result: package versions, Python, platform and BLAS.

``agecharge-edu reproduce`` writes two files beside ``pareto.csv``:

* ``environment.json`` (``_environment_record``): the exact version of every
  installed distribution, Python, the platform, the BLAS libraries as
  ``threadpoolctl`` sees them (library, version, CPU kernel) and the BLAS threads
  the computations ran on (:func:`agecharge_edu.config.blas_threads`);
* ``constraints.txt`` (``_constraints_text``): one ``name==version`` line per
  distribution, so that ``pip install -c figures/constraints.txt .`` installs the
  package with exactly those versions.

Neither holds a time stamp, a host name or a user's path: two runs in one environment
write the same bytes.
"""

from __future__ import annotations

import json
import os
import platform
import re
import sys

__all__ = ["write_provenance"]

#: The distribution these files describe the environment of (left out of the constraints:
#: it is what ``pip install -c constraints.txt .`` installs).
PROJECT = "agecharge-edu"


def _canonical(name: str) -> str:
    """A distribution's name normalised as pip compares them (PEP 503)."""
    return re.sub(r"[-_.]+", "-", name).lower()


def _distributions() -> dict:
    """``{canonical name: version}`` of every installed distribution but this package
    (whose version ``_environment_record`` gives from the source), sorted by name
    (the first found on ``sys.path`` where one is installed twice, as Python imports it)."""
    from importlib.metadata import distributions

    found = {}
    for dist in distributions():
        name = dist.metadata["Name"]
        if name and _canonical(name) != PROJECT:
            found.setdefault(_canonical(name), dist.version)
    return dict(sorted(found.items()))


def _blas() -> list:
    """The BLAS libraries NumPy, SciPy and cvxpy load (SCS's, which cvxpy imports, though
    the charges' Clarabel solves do not call it), with the threads they run on now.

    All three are imported first, so that the record does not depend on what the
    process happened to have loaded (a sweep's main process or its workers).
    """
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
        ``package`` (this package's version), ``python`` (version and implementation),
        ``platform`` (system, machine, libc), ``blas`` (one entry per library, under the
        thread limit in force where it is called), ``blas_threads`` (the package's
        setting) and ``distributions`` (``{name: version}``).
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
    """A pip constraints file pinning every distribution of ``record`` but this package.

    Parameters
    ----------
    record : dict, optional
        An ``_environment_record``; default this environment's.

    Returns
    -------
    str
    """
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
