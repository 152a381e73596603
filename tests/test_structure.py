"""The repository's structure: one home per concept, no private names across modules,
modules and classes of readable size, one atomic writer, self-contained docs."""

import ast
import json
import pathlib
import re
import shutil
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).parents[1]
PACKAGE = sorted((ROOT / "agecharge_edu").rglob("*.py"))
BENCHMARKS = sorted((ROOT / "benchmarks").glob("*.py"))
LECTURES = sorted((ROOT / "lectures").glob("[0-9][0-9]-*.ipynb"))

#: Private-looking names that are public API of the standard library or NumPy.
_ALLOWED = {"_asdict", "_replace", "_fields", "_make", "_field_defaults"}


def _defined_privates(tree) -> set:
    """Private names a module defines: functions, classes, assignments, attributes of
    ``self``/``cls`` and dataclass fields."""
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.add(node.id)
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
            names.add(node.attr)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", None) == "__setattr__":
            if len(node.args) >= 2 and isinstance(node.args[1], ast.Constant):
                names.add(node.args[1].value)
    return {n for n in names if isinstance(n, str) and n.startswith("_")}


def _foreign_privates(source: str, filename: str) -> list:
    """Uses of a private name (``_x``, not a dunder) that this code does not define:
    ``from m import _x``, and ``obj._x`` for any ``obj`` but ``self`` and ``cls``."""
    tree = ast.parse(source, filename)
    own = _defined_privates(tree)
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            for alias in node.names:
                if alias.name.startswith("_") and not alias.name.startswith("__"):
                    found.append(
                        f"{filename}:{node.lineno}: from {node.module} import {alias.name}"
                    )
        elif isinstance(node, ast.Attribute):
            name = node.attr
            if not name.startswith("_") or name.startswith("__") or name in _ALLOWED:
                continue
            if isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"):
                continue
            if name not in own:
                found.append(f"{filename}:{node.lineno}: .{name}")
    return found


def _cells(path):
    nb = json.loads(path.read_text())
    code = ["".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code"]
    # IPython magics and shell escapes are not Python
    lines = [
        ln for cell in code for ln in cell.splitlines() if not ln.lstrip().startswith(("%", "!"))
    ]
    return "\n".join(lines)


@pytest.mark.parametrize("path", PACKAGE + BENCHMARKS, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_module_or_benchmark_uses_another_modules_private_name(path):
    assert _foreign_privates(path.read_text(), path.name) == []


@pytest.mark.parametrize("path", LECTURES, ids=lambda p: p.stem)
def test_no_lecture_uses_a_private_name(path):
    assert _foreign_privates(_cells(path), path.name) == []


def test_the_private_name_check_would_catch_a_crossing():
    code = "from agecharge_edu.studies.sweep import _atomic\nplant._residual(z)\nself._ok = 1\n"
    found = _foreign_privates(code, "x.py")
    assert found == [
        "x.py:1: from agecharge_edu.studies.sweep import _atomic",
        "x.py:2: ._residual",
    ]


def _classes(tree):
    for node in ast.walk(tree):
        if isinstance(node, ast.ClassDef):
            yield node.name, node.end_lineno - node.lineno + 1


@pytest.mark.parametrize("path", PACKAGE, ids=lambda p: str(p.relative_to(ROOT)))
def test_modules_and_classes_are_of_readable_size(path):
    text = path.read_text()
    assert len(text.splitlines()) <= 800, f"{path.name} has {len(text.splitlines())} lines"
    for name, lines in _classes(ast.parse(text)):
        assert lines <= 500, f"{path.name}: class {name} has {lines} lines"


def _modules_containing(*needles) -> list:
    return [
        p.relative_to(ROOT).as_posix()
        for p in PACKAGE
        if any(needle in p.read_text() for needle in needles)
    ]


def test_there_is_one_atomic_writer():
    assert _modules_containing("mkstemp", "os.replace") == ["agecharge_edu/storage.py"]


def test_every_environment_setting_is_read_in_config():
    assert _modules_containing("os.environ", "getenv") == ["agecharge_edu/config.py"]


def test_the_strategy_groups_are_read_off_the_registry():
    """Which strategies are protocols (or interactive) is said once, by each Strategy's
    kind in charging.strategies.STRATEGIES; no module lists them again."""
    assert _modules_containing('("cccv", "mscc")', "('cccv', 'mscc')", "INTERACTIVE =") == []


def test_no_module_states_a_dated_timing():
    """Timings go stale: the package names the benchmark that measures them, and
    benchmarks/README.md keeps the dated figures."""
    dated = re.compile(r"\b20\d\d-[01]\d-[0-3]\d\b|\d-core machine|\bon this machine\b")
    found = [
        f"{p.relative_to(ROOT)}:{number}"
        for p in PACKAGE
        for number, line in enumerate(p.read_text().splitlines(), 1)
        if dated.search(line)
    ]
    assert found == []


def test_no_file_cites_what_the_repository_does_not_have():
    files = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    this = pathlib.Path(__file__).relative_to(ROOT).as_posix()
    bad = []
    for name in files:
        path = ROOT / name
        if name == this or not path.is_file() or path.suffix in (".png", ".npz", ".pdf"):
            continue
        text = path.read_text(errors="ignore")
        if "NOTES" + ".md" in text or "shared" + "/" in text:
            bad.append(name)
    assert bad == []


def _run_time_imports(tree):
    """The ``import`` and ``from ... import`` statements of a module, lazy ones inside
    functions included, those under ``if TYPE_CHECKING:`` (either branch) left out.

    An import is a statement, and no expression holds a statement, so the walk does not
    descend into expressions."""
    todo = [tree]
    while todo:
        node = todo.pop()
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            continue
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
            continue
        todo.extend(n for n in ast.iter_child_nodes(node) if not isinstance(n, ast.expr))


def _import_graph(root: pathlib.Path = ROOT) -> dict:
    """Module -> the package modules it imports at run time (lazy imports inside
    functions included, ``if TYPE_CHECKING:`` blocks left out), read from the package
    under ``root``."""
    names = {}
    for path in sorted((root / "agecharge_edu").rglob("*.py")):
        parts = path.relative_to(root).with_suffix("").parts
        names[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    graph = {}
    for module, path in names.items():
        package = module if path.name == "__init__.py" else module.rpartition(".")[0]
        graph[module] = set()
        for node in _run_time_imports(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                for alias in node.names:  # import agecharge_edu.x.y: x.y and its packages
                    parts = alias.name.split(".")
                    for n in range(2, len(parts) + 1):
                        name = ".".join(parts[:n])
                        if name in names and name != module:
                            graph[module].add(name)
                continue
            base = package.split(".")[: len(package.split(".")) - node.level + 1]
            target = ".".join(base + [node.module or ""]).rstrip(".") if node.level else node.module
            if not node.level and not (target or "").startswith("agecharge_edu"):
                continue
            # ``from package import submodule`` imports the submodule, and the
            # package only for the names that are not submodules
            found = [f"{target}.{a.name}" for a in node.names]
            if not all(name in names for name in found):
                found.append(target)
            for name in found:
                if name in names and name not in (module, "agecharge_edu"):
                    graph[module].add(name)
    return graph


#: The layers, bottom up, in the order of the data flow: a module may import from its
#: own layer and the layers below, never from a layer above. The top-level modules
#: named in the first layer are shared utilities; ``agecharge_edu/__init__.py``
#: re-exports the first names a newcomer needs and belongs to no layer.
LAYERS = (
    (
        "agecharge_edu._version",
        "agecharge_edu.config",
        "agecharge_edu.constants",
        "agecharge_edu.lazy",
        "agecharge_edu.storage",
        "agecharge_edu.cache",
        "agecharge_edu.metrics",
        "agecharge_edu.provenance",
    ),
    ("agecharge_edu.plant",),
    ("agecharge_edu.surrogate",),
    ("agecharge_edu.estimation",),
    ("agecharge_edu.charging",),
    ("agecharge_edu.references",),
    ("agecharge_edu.plotting",),
    ("agecharge_edu.studies",),
    ("agecharge_edu.course",),
    ("agecharge_edu.cli",),
)


def _layer(module: str) -> int:
    for rank, prefixes in enumerate(LAYERS):
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return rank
    raise AssertionError(f"{module} belongs to no layer: add it to LAYERS in {__name__}")


def _upward_imports(graph: dict) -> list:
    """Every ``module -> imported`` edge that runs from a lower layer to a higher one."""
    return [
        f"{module} -> {other}"
        for module in sorted(graph)
        if module != "agecharge_edu"
        for other in sorted(graph[module])
        if _layer(other) > _layer(module)
    ]


@pytest.fixture(scope="module")
def graph():
    """The repository's import graph (:func:`_import_graph`), read once for the tests that
    check it."""
    return _import_graph()


def test_every_import_runs_down_the_layers(graph):
    assert graph["agecharge_edu.studies.robustness"] >= {"agecharge_edu.plant.ageing"}
    assert "agecharge_edu.studies.sweep.cases" in graph["agecharge_edu.studies.sweep.table"]
    assert _upward_imports(graph) == []


def test_the_layer_check_fails_on_a_planted_upward_import(tmp_path):
    shutil.copytree(ROOT / "agecharge_edu", tmp_path / "agecharge_edu")
    stepping = tmp_path / "agecharge_edu" / "plant" / "stepping.py"
    stepping.write_text(
        stepping.read_text() + "\n\ndef _planted():\n"
        "    from agecharge_edu.charging.strategies import charge\n\n    return charge\n"
    )
    assert _upward_imports(_import_graph(tmp_path)) == [
        "agecharge_edu.plant.stepping -> agecharge_edu.charging.strategies"
    ]
    stepping.write_text(stepping.read_text() + "\n\nimport agecharge_edu.studies.gap\n")
    assert "agecharge_edu.plant.stepping -> agecharge_edu.studies.gap" in _upward_imports(
        _import_graph(tmp_path)
    )


def test_the_top_level_holds_few_modules_and_every_module_has_a_layer(graph):
    top = sorted(p.stem for p in (ROOT / "agecharge_edu").glob("*.py") if p.stem != "__init__")
    assert len(top) <= 10, top
    for module in graph:
        if module != "agecharge_edu":
            _layer(module)


def test_no_import_cycle(graph):
    done, path = set(), []

    def visit(module):
        if module in path:
            raise AssertionError("import cycle: " + " -> ".join(path[path.index(module) :]))
        if module in done:
            return
        path.append(module)
        for other in sorted(graph[module]):
            visit(other)
        path.pop()
        done.add(module)

    for module in sorted(graph):
        visit(module)


def test_the_module_table_lists_every_module():
    """``docs/package.md`` names every module of the package (a new one must be added)."""
    table = (ROOT / "docs" / "package.md").read_text()
    missing = [
        module
        for module, path in (
            (".".join(p.relative_to(ROOT).with_suffix("").parts), p) for p in PACKAGE
        )
        if path.name not in ("__init__.py", "_version.py")
        and f"`{module}`" not in table
        and f"`{module.rpartition('.')[0]}`" not in table  # a package described whole
    ]
    assert missing == []


def test_a_package_re_exports_only_its_own_modules_names_lazily():
    """A subpackage's ``_EXPORTS`` (see :mod:`agecharge_edu.lazy`) name modules of that
    package only, so that a re-export cannot run up the layers."""
    import importlib

    for init in sorted((ROOT / "agecharge_edu").glob("*/__init__.py")):
        package = importlib.import_module(f"agecharge_edu.{init.parent.name}")
        for name, module in getattr(package, "_EXPORTS", {}).items():
            assert module.startswith(package.__name__ + "."), (package.__name__, name, module)
            assert getattr(package, name) is getattr(importlib.import_module(module), name)


def test_importing_the_package_or_the_plant_loads_no_solver():
    """``import agecharge_edu`` and the plant load neither cvxpy, python-control nor
    pandas (the charging and surrogate layers load them when they run), and importing
    the strategies loads no solver until a surrogate strategy runs."""
    code = (
        "import sys\n"
        "import agecharge_edu, agecharge_edu.plant.dfn, agecharge_edu.charging\n"
        "assert not {'cvxpy', 'control', 'pandas'} & set(sys.modules), sorted(sys.modules)\n"
        "import agecharge_edu.charging.strategies\n"
        "assert not {'cvxpy', 'control'} & set(sys.modules)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-3000:]
