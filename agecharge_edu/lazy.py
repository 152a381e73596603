"""What is imported when: lazy re-exports and optional packages.

A subpackage re-exports its first names without importing their modules until a name
is used (:func:`exports`, PEP 562), so a lower layer never loads a higher one's
dependencies; :func:`require` names every missing package of an extra at once.
"""

from __future__ import annotations

import importlib
import sys

__all__ = ["exports", "require"]


def exports(package: str, names: dict):
    """``__getattr__`` and ``__dir__`` for a package that re-exports ``names`` lazily.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    names : dict
        ``{name: module}``: each re-exported name and the module (absolute) that
        defines it.

    Returns
    -------
    tuple of callable
        ``(__getattr__, __dir__)``, to assign at the package's top level.

    Examples
    --------
    >>> getattr_, dir_ = exports("pkg", {"sqrt": "math"})
    >>> getattr_("sqrt")(4.0)
    2.0
    >>> "sqrt" in dir_()
    True
    """
    module_ = sys.modules.get(package)  # the package being initialised
    namespace = None if module_ is None else module_.__dict__

    def __getattr__(name: str):
        try:
            module = names[name]
        except KeyError:
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        value = getattr(importlib.import_module(module), name)
        if namespace is not None:
            namespace[name] = value
        return value

    def __dir__():
        return sorted(set(names) | set(namespace or ()))

    return __getattr__, __dir__


def require(modules, needed_by: str, extra: str = "course") -> None:
    """Fail with one message naming every module of ``modules`` that cannot be imported.

    Parameters
    ----------
    modules : iterable of str
        Importable names (``"voila.app"`` is reported as ``voila``).
    needed_by : str
        What needs them, the start of the message (e.g. ``"the course build"``).
    extra : str
        The optional-dependency group that installs them.

    Raises
    ------
    ImportError
        ``"<needed_by> needs a, b: pip install 'agecharge-edu[<extra>]' ..."``.

    Examples
    --------
    >>> require(["math"], "this example")
    >>> require(["math", "no_such_module"], "this example")
    Traceback (most recent call last):
    ...
    ImportError: this example needs no_such_module: pip install 'agecharge-edu[course]' (or ".[course]" in a clone)
    """
    missing = []
    for module in modules:
        try:
            importlib.import_module(module)
        except ImportError:
            missing.append(module.split(".")[0])
    if missing:
        raise ImportError(
            f"{needed_by} needs {', '.join(missing)}: "
            f"pip install 'agecharge-edu[{extra}]' (or \".[{extra}]\" in a clone)"
        )
