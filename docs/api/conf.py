"""Sphinx configuration of the API reference (``docs/api``).

Built by :func:`agecharge_edu.course.reference.stage_reference`, which
``agecharge-edu lectures --html DIR`` calls to write the reference into ``DIR/api``,
beside the course; ``sphinx-build docs/api OUT`` builds it alone (then MathJax and the
link to the course work once ``OUT`` sits at ``DIR/api``). No page loads anything from
the network: the theme (furo) ships its assets, MathJax 2.7 is the course's own copy in
``DIR/mathjax`` and no extension fetches an inventory.

Every module of the package gets a page, written at build time into ``generated/``
(:func:`write_stubs`): the package is walked with :mod:`pkgutil`, so a new module
gets its page without a list to edit. A module's page documents what its ``__all__``
names (or, without one, its public functions, classes and documented data) and
defines there; a package's page has its docstring, a table of the names it
re-exports (linked to where they are defined) and its modules.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import pathlib
import pkgutil
import re
import sys

import agecharge_edu
from agecharge_edu._version import __version__
from agecharge_edu.course.site import MATHJAX_ENTRY

project = "agecharge-edu"
author = "agecharge-edu contributors"
copyright = "agecharge-edu contributors, BSD-3-Clause"
release = version = __version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
]

templates_path = ["_templates"]
exclude_patterns = ["_build"]
root_doc = "index"
nitpicky = True  # a reference to a name of the package that does not resolve warns

autosummary_generate = False  # the pages are written by write_stubs
autodoc_default_options = {"member-order": "bysource"}
autodoc_typehints = "none"  # the numpydoc sections give the types
numpydoc_show_class_members = False  # autodoc documents the members themselves
numpydoc_class_members_toctree = False

# MathJax 2.7, the course's local copy in DIR/mathjax (the reference is DIR/api); a
# relative mathjax_path is taken relative to DIR/api/_static
mathjax_path = f"../../{MATHJAX_ENTRY}"
mathjax_config_path = "_static/mathjax-config.js"

html_theme = "furo"
html_title = f"agecharge-edu {release}: API reference"
html_static_path = ["_static"]
html_copy_source = False
html_show_sourcelink = False
html_sidebars = {
    "**": [
        "sidebar/brand.html",
        "sidebar/course.html",
        "sidebar/search.html",
        "sidebar/scroll-start.html",
        "sidebar/navigation.html",
        "sidebar/scroll-end.html",
    ]
}

STUBS = "generated"
#: id(object) -> the full name it is documented under, and "__modules__" -> the modules
#: (filled by write_stubs; not in the environment, which is pickled).
_DOCUMENTED: dict = {}
#: A data value whose repr is longer is documented without it.
SHORT_REPR = 80


def public_modules() -> list:
    """Every public module of the package, the package first (no name part starting
    with ``_``)."""
    names = ["agecharge_edu"] + [
        info.name
        for info in pkgutil.walk_packages(agecharge_edu.__path__, "agecharge_edu.")
        if not any(part.startswith("_") for part in info.name.split("."))
    ]
    return [importlib.import_module(name) for name in names]


def _assigned(module) -> set:
    """The names a module assigns at its top level."""
    try:
        tree = ast.parse(inspect.getsource(module))
    except (OSError, TypeError):
        return set()
    names = set()
    for node in tree.body:
        targets = node.targets if isinstance(node, ast.Assign) else [getattr(node, "target", None)]
        names.update(t.id for t in targets if isinstance(t, ast.Name))
    return names


def _documented_data(module) -> set:
    """The top-level names of ``module`` with a ``#:`` comment or a docstring."""
    from sphinx.pycode import ModuleAnalyzer

    try:
        docs = ModuleAnalyzer.for_module(module.__name__).find_attr_docs()
    except Exception:  # no source
        return set()
    return {name for scope, name in docs if not scope}


def own_members(module) -> list:
    """``(kind, name)`` of what ``module`` documents: the names of its ``__all__`` that it
    defines (without ``__all__``: its public functions and classes and its documented
    data), in that order; kind is ``"data"``, ``"class"`` or ``"function"``."""
    assigned = _assigned(module)
    if hasattr(module, "__all__"):
        names = [n for n in module.__all__ if not n.startswith("__")]
    else:
        documented = _documented_data(module)
        names = [
            n
            for n, obj in vars(module).items()
            if not n.startswith("_")
            and (
                (inspect.isclass(obj) or inspect.isfunction(obj))
                or (n in documented and not inspect.ismodule(obj))
            )
        ]
    found = []
    for name in names:
        obj = getattr(module, name)
        if inspect.isclass(obj) or inspect.isfunction(obj):
            if obj.__module__ == module.__name__:
                found.append(("class" if inspect.isclass(obj) else "function", name))
        elif not inspect.ismodule(obj) and name in assigned:
            found.append(("data", name))
    return found


def _ours(cls) -> bool:
    return (cls.__module__ or "").split(".")[0] == "agecharge_edu"


def skip_member(app, what, name, obj, skip, options):
    """Leave out a named tuple's field accessors ("Alias for field number 0"): the
    class's Attributes section describes its fields (``autodoc-skip-member``)."""
    if what == "class" and (getattr(obj, "__doc__", None) or "").startswith("Alias for field"):
        return True
    return None


def _one_line(text: str) -> str:
    return " ".join(text.split())


_ROLE = re.compile(
    r":(?P<role>mod|class|func|data|attr|meth|exc|obj):`(?P<tilde>~?)(?P<target>[\w.]+)`"
)


def _summary(module) -> str:
    """The first paragraph of ``module``'s docstring, on one line, its references made
    absolute (it is shown on the package's page, outside the module)."""
    doc = inspect.getdoc(module) or ""

    def absolute(found):
        target = found["target"]
        if target.startswith("agecharge_edu"):
            return found[0]
        title = target.rsplit(".", 1)[-1] if found["tilde"] else target
        return f":{found['role']}:`{title} <{module.__name__}.{target}>`"

    return _ROLE.sub(absolute, _one_line(doc.split("\n\n")[0]))


def _page(module, documented: dict) -> str:
    """The reST of ``module``'s page."""
    name = module.__name__
    lines = [name.replace("_", r"\_"), "=" * (len(name) + name.count("_")), ""]
    lines += [f".. automodule:: {name}", "   :no-members:", ""]
    own = own_members(module)
    # data without a ``#:`` comment would show its type's docstring: its value only
    bare = {n for k, n in own if k == "data"} - _documented_data(module)
    exported = [
        documented[id(getattr(module, n))]
        for n in getattr(module, "__all__", [])
        if not n.startswith("__")
        and id(getattr(module, n)) in documented
        and documented[id(getattr(module, n))] != f"{name}.{n}"
    ]
    if own or exported:
        lines += [".. rubric:: Contents", "", ".. autosummary::", "   :nosignatures:", ""]
        lines += [f"   ~{n}" for _, n in own if n not in bare]
        lines += [f"   ~{home.removeprefix(name + '.')}" for home in exported]
        lines.append("")
    if exported:
        lines += [
            f"The names after the first {len(own)} are defined and documented in its modules."
            if own
            else "It re-exports these names; each is documented where it is defined.",
            "",
        ]
    for kind, n in own:
        obj = getattr(module, n)
        if kind == "data" and n in bare:
            lines.append(f".. py:data:: {name}.{n}")
            if len(repr(obj)) <= SHORT_REPR:
                lines.append(f"   :value: {obj!r}")
        elif kind == "data":
            lines.append(f".. autodata:: {name}.{n}")
            if len(repr(obj)) > SHORT_REPR:
                lines.append("   :no-value:")
        elif kind == "class":
            lines += [f".. autoclass:: {name}.{n}", "   :members:", "   :show-inheritance:"]
            outside = [c.__name__ for c in obj.__mro__[1:] if not _ours(c)]
            if len(outside) < len(obj.__mro__) - 1:  # a base of the package: its members too
                lines.append(f"   :inherited-members: {', '.join(outside)}")
        else:
            lines.append(f".. autofunction:: {name}.{n}")
        lines.append("")
    subs = [
        m
        for m in documented["__modules__"]
        if m.__name__.rpartition(".")[0] == name and m.__name__ != name
    ]
    if subs:
        lines += [".. rubric:: Modules", ""]
        lines += [f"* :mod:`{m.__name__}`: {_summary(m)}" for m in subs]
        lines += ["", ".. toctree::", "   :hidden:", ""]
        lines += [f"   {m.__name__}" for m in subs]
        lines.append("")
    return "\n".join(lines)


def write_stubs(app) -> None:
    """Write a page per public module into ``<source>/generated`` (``builder-inited``)."""
    modules = public_modules()
    documented = {"__modules__": modules}  # id(object) -> its documented full name
    for module in modules:
        for _, n in own_members(module):
            documented.setdefault(id(getattr(module, n)), f"{module.__name__}.{n}")
    _DOCUMENTED.clear()
    _DOCUMENTED.update(documented)
    folder = pathlib.Path(app.srcdir) / STUBS
    folder.mkdir(exist_ok=True)
    wanted = set()
    for module in modules:
        path = folder / f"{module.__name__}.rst"
        text = _page(module, documented)
        wanted.add(path.name)
        if not path.is_file() or path.read_text(encoding="utf-8") != text:
            path.write_text(text, encoding="utf-8")
    for stale in folder.glob("*.rst"):
        if stale.name not in wanted:
            stale.unlink()


def _lookup(name: str):
    """The object a dotted name of the package names (modules imported), or None."""
    module, _, rest = name, "", ""
    while module:
        try:
            obj = importlib.import_module(module)
        except ImportError:
            module, _, head = module.rpartition(".")
            rest = f"{head}.{rest}" if rest else head
            continue
        for part in rest.split(".") if rest else []:
            if not hasattr(obj, part):
                return None
            obj = getattr(obj, part)
        return obj
    return None


def _attribute_owner(obj, attr: str) -> bool:
    """Whether class ``obj`` has ``attr`` (a field, an attribute or one its docstring's
    Attributes section describes)."""
    if not inspect.isclass(obj):
        return False
    fields = getattr(obj, "__dataclass_fields__", {})
    doc = inspect.getdoc(obj) or ""
    return attr in fields or hasattr(obj, attr) or f"\n{attr} :" in f"\n{doc}"


def resolve(app, env, node, contnode):
    """Resolve a reference that Python's domain did not (``missing-reference``).

    * a name of the package that another module or a package re-exports (the packages'
      docstrings name them so) resolves to where it is documented;
    * an attribute of a class that has no entry of its own (a dataclass field
      described in the class's Attributes section) resolves to its class;
    * a name outside the package (the standard library, NumPy) is left as text: no
      inventory is fetched, the reference is built offline.
    """
    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"].lstrip("~.")
    documented = _DOCUMENTED
    context = [c for c in (node.get("py:class"), None) if c is not None] + [None]
    candidates = []
    for scope in (node.get("py:module"), None):
        for cls in context:
            parts = [p for p in (scope, cls, target) if p]
            candidates.append(".".join(parts))
    domain = env.domains["py"]

    def xref(name, reftype):
        return domain.resolve_xref(env, node["refdoc"], app.builder, reftype, name, node, contnode)

    for name in dict.fromkeys(candidates):
        if not name.startswith("agecharge_edu"):
            continue
        obj = _lookup(name)
        if obj is not None and id(obj) in documented:
            found = xref(documented[id(obj)], "obj")
            if found is not None:
                return found
        owner, _, attr = name.rpartition(".")
        owner_obj = _lookup(owner)
        if owner_obj is not None and _attribute_owner(owner_obj, attr):
            home = documented.get(id(owner_obj))
            found = xref(home, "class") if home else None
            if found is not None:
                return found
    top = target.split(".")[0]
    if top != "agecharge_edu" and top in sys.modules:
        return contnode  # outside the package: no inventory offline, plain text
    return None


def setup(app):
    # MathJax on every page, as on every lecture's: a page is typeset (and marked so,
    # _static/mathjax-config.js) whether or not it has math
    app.set_html_assets_policy("always")
    app.connect("builder-inited", write_stubs)
    app.connect("missing-reference", resolve)
    app.connect("autodoc-skip-member", skip_member)
