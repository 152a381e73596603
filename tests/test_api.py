"""The package's front: the top-level names a newcomer needs, imported lazily, and
``__all__`` lists that hold only what something outside its module uses.

Run as a script, ``python tests/test_api.py`` prints every ``__all__`` name that
nothing outside its module uses (or only the tests), module by module.
"""

import ast
import functools
import importlib
import json
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).parents[1]

#: What a first session types: ``from agecharge_edu import ...``.
FRONT = {
    "charge",
    "ChargingProblem",
    "ChargeResult",
    "STRATEGIES",
    "DFN",
    "Cell",
    "chen2020",
    "identify",
    "Surrogate",
    "validate",
    "estimate",
}


def test_the_front_holds_what_a_newcomer_needs():
    import agecharge_edu

    assert FRONT <= set(agecharge_edu.__all__)
    assert set(agecharge_edu.__all__) <= set(dir(agecharge_edu))


def test_importing_the_front_loads_no_solver_until_a_name_is_used():
    code = (
        "import sys\n"
        "from agecharge_edu import DFN, ChargingProblem, charge, chen2020\n"
        "assert not {'cvxpy', 'control', 'pandas'} & set(sys.modules), sorted(sys.modules)\n"
        "from agecharge_edu import identify, Surrogate\n"
        "assert 'control' in sys.modules\n"
    )
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-3000:]


def test_a_front_name_is_the_public_object_of_its_home():
    import agecharge_edu

    for name, module in agecharge_edu._EXPORTS.items():
        home = importlib.import_module(module)
        assert name in home.__all__, (name, module)
        assert getattr(agecharge_edu, name) is getattr(home, name), (name, module)
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        agecharge_edu.nothing  # noqa: B018


def test_the_subpackages_still_import_by_name():
    from agecharge_edu import plotting, storage

    assert plotting.__name__ == "agecharge_edu.plotting" and storage.atomic_write


# ---------------------------------------------------------------------------------------
# Who uses each name of an __all__


@functools.cache
def _tree(path: pathlib.Path) -> ast.Module:
    """A package file's syntax tree, parsed once (read, never changed)."""
    return ast.parse(path.read_text())


def _module_name(path: pathlib.Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _static_all(tree) -> list | None:
    """The names of a module's ``__all__`` (a list literal, or ``sorted(_EXPORTS)``)."""
    values = {}
    for node in tree.body:
        if isinstance(node, ast.Assign) and len(node.targets) == 1:
            target = node.targets[0]
            if isinstance(target, ast.Name):
                values[target.id] = node.value
    found = values.get("__all__")
    if found is None:
        return None
    if isinstance(found, ast.Call):  # sorted(_EXPORTS)
        found = values[found.args[0].id]
        return [k.value for k in found.keys]
    return [e.value for e in found.elts if isinstance(e, ast.Constant)]


def _re_exports(tree) -> set:
    """The names a package ``__init__`` re-exports (its ``_EXPORTS`` keys)."""
    for node in tree.body:
        if (
            isinstance(node, ast.Assign)
            and getattr(node.targets[0], "id", None) == "_EXPORTS"
            and isinstance(node.value, ast.Dict)
        ):
            return {k.value for k in node.value.keys}
    return set()


def _code_cells(path: pathlib.Path) -> str:
    cells = json.loads(path.read_text())["cells"]
    lines = [
        line
        for cell in cells
        if cell["cell_type"] == "code"
        for line in "".join(cell["source"]).splitlines()
        if not line.lstrip().startswith(("%", "!"))
    ]
    return "\n".join(lines)


def _markdown_code(path: pathlib.Path) -> str:
    """The code a reader of a Markdown file copies: its fenced Python blocks and its
    inline calls and imports (`` `teacher_notes()` ``)."""
    blocks, inside, keep = [], False, False
    for line in path.read_text().splitlines():
        if line.lstrip().startswith("```"):
            keep = not inside and line.strip().removeprefix("```") in ("python", "py", "")
            inside = not inside
            continue
        if inside and keep:
            blocks.append(line)
        elif not inside:
            blocks += [c for c in re.findall(r"`([^`]+)`", line) if "(" in c or "import " in c]
    return "\n".join(b for b in blocks if _parses(b) or inside)


def _parses(code: str) -> bool:
    try:
        ast.parse(code)
    except SyntaxError:
        return False
    return True


def _identifiers(source) -> set:
    """Every name the code (a string, or its parsed tree) reads: names, attributes and
    imported names (the package's own ``_EXPORTS`` entries are definitions, not uses)."""
    try:
        tree = ast.parse(source) if isinstance(source, str) else source
    except SyntaxError:
        return set()
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            found.add(node.id)
        elif isinstance(node, ast.Attribute):
            found.add(node.attr)
        elif isinstance(node, ast.ImportFrom):
            found.update(a.name for a in node.names)
    return found


def _sources():
    """``(kind, name, identifiers)`` of every file whose code may use the package."""
    for path in sorted((ROOT / "agecharge_edu").rglob("*.py")):
        body = _tree(path).body
        if path.name == "__init__.py":  # a re-export is not a use
            body = [
                n
                for n in body
                if not (isinstance(n, ast.Assign) and getattr(n.targets[0], "id", "") == "_EXPORTS")
            ]
        yield "package", _module_name(path), _identifiers(ast.Module(body, type_ignores=[]))
    for path in sorted((ROOT / "benchmarks").glob("*.py")):
        yield "benchmarks", path.name, _identifiers(path.read_text())
    for path in sorted((ROOT / "lectures").glob("*.ipynb")):
        yield "lectures", path.name, _identifiers(_code_cells(path))
    # docs/package.md is the module table: it names every module's names, uses none
    for path in [
        ROOT / "README.md",
        ROOT / "CONTRIBUTING.md",
        ROOT / "docs" / "methods.md",
        ROOT / "docs" / "results.md",
    ]:
        yield "docs", path.name, _identifiers(_markdown_code(path))
    for path in sorted((ROOT / "tests").rglob("*.py")):
        if path.name != pathlib.Path(__file__).name:
            yield "tests", path.name, _identifiers(path.read_text())


def exported_names() -> dict:
    """``{module: [names]}``: each module's ``__all__`` but the names a package
    ``__init__`` re-exports from its modules (they are counted where defined)."""
    found = {}
    for path in sorted((ROOT / "agecharge_edu").rglob("*.py")):
        tree = _tree(path)
        names = _static_all(tree)
        if names is None:
            continue
        own = [n for n in names if not n.startswith("__")]
        if path.name == "__init__.py":
            own = [n for n in own if n not in _re_exports(tree)]
            own = [n for n in own if _defined_in(tree, n)]
        if own:
            found[_module_name(path)] = own
    return found


def _defined_in(tree, name: str) -> bool:
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and node.name == name:
            return True
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == name for t in node.targets):
            return True
    return False


def _received() -> set:
    """The names the public docstrings give as a type: of a parameter, an attribute,
    a returned value, a raised exception or a warning (a user receives these), and the
    bases of the public classes (their pages show them)."""
    import warnings

    from numpydoc.docscrape import NumpyDocString

    found = set()
    for path in sorted((ROOT / "agecharge_edu").rglob("*.py")):
        for node in ast.walk(_tree(path)):
            if not isinstance(node, (ast.FunctionDef, ast.ClassDef)):
                continue
            if node.name.startswith("_") and node.name != "__init__":
                continue
            if isinstance(node, ast.ClassDef):  # a public class's bases are documented with it
                found.update(b.id for b in node.bases if isinstance(b, ast.Name))
            doc = ast.get_docstring(node)
            if not doc:
                continue
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                parsed = NumpyDocString(doc)
            for section in ("Parameters", "Attributes", "Returns", "Yields", "Raises", "Warns"):
                for entry in parsed[section]:
                    found.update(re.findall(r"\w+", f"{entry.name} {entry.type}"))
    return found


def usage() -> dict:
    """``{module: {name: kinds}}``: for each ``__all__`` name, the kinds of file
    (``package``, ``benchmarks``, ``lectures``, ``docs``, ``tests``) outside its module
    whose code reads it, and ``docstring`` if a public docstring gives it as a type."""
    sources = list(_sources())
    received = _received()
    table = {}
    for module, names in exported_names().items():
        table[module] = {
            name: {
                kind
                for kind, where, used in sources
                if name in used and not (kind == "package" and where == module)
            }
            | ({"docstring"} if name in received else set())
            for name in names
        }
    return table


def unused(table: dict | None = None) -> dict:
    """``{module: [names]}`` that nothing but the tests (or nothing at all) uses, read
    off ``table`` (default: :func:`usage`)."""
    return {
        module: sorted(n for n, kinds in names.items() if not kinds - {"tests"})
        for module, names in (usage() if table is None else table).items()
        if any(not kinds - {"tests"} for kinds in names.values())
    }


#: Modules whose ``__all__`` may name what nothing outside them uses: none.
KNOWN: dict = {}


@pytest.fixture(scope="module")
def usage_table():
    """:func:`usage`, computed once for the tests that read it."""
    return usage()


def test_every_name_of_an_all_is_used_outside_its_module(usage_table):
    """Nothing but ``KNOWN`` (which shrinks to empty as its modules are pruned): a name
    pruned from a known module must leave ``KNOWN`` too."""
    assert unused(usage_table) == KNOWN


def test_the_usage_check_sees_a_lecture_and_ignores_a_definition(usage_table):
    table = usage_table
    assert "lectures" in table["agecharge_edu.charging.offline_dfn"]["sensitivities"]
    assert "package" in table["agecharge_edu.plant.dfn"]["DFN"]


if __name__ == "__main__":
    table = usage()
    total = sum(len(n) for n in table.values())
    tests_only = {m: [n for n, k in d.items() if k == {"tests"}] for m, d in table.items()}
    nothing = {m: [n for n, k in d.items() if not k] for m, d in table.items()}
    print(f"{total} names in __all__ lists")
    print(f"used only by tests: {sum(map(len, tests_only.values()))}")
    for module, names in tests_only.items():
        if names:
            print(f"  {module}: {', '.join(names)}")
    print(f"used by nothing: {sum(map(len, nothing.values()))}")
    for module, names in nothing.items():
        if names:
            print(f"  {module}: {', '.join(names)}")
