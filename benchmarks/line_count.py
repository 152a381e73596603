"""The package's size: all lines, docstring lines and the rest, per layer.

python benchmarks/line_count.py [PACKAGE_DIR]
"""

import ast
import pathlib
import sys


def count(path: pathlib.Path) -> tuple:
    """``(lines, docstring lines)`` of one module."""
    source = path.read_text()
    docs = 0
    for node in ast.walk(ast.parse(source)):
        kinds = (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)
        if isinstance(node, kinds) and node.body:
            first = node.body[0]
            value = getattr(first, "value", None)
            if isinstance(value, ast.Constant) and isinstance(value.value, str):
                docs += first.end_lineno - first.lineno + 1
    return source.count("\n"), docs


def main(root: pathlib.Path) -> None:
    layers = {}
    for path in sorted(root.rglob("*.py")):
        layer = path.relative_to(root).parts[0] if len(path.relative_to(root).parts) > 1 else "."
        lines, docs = count(path)
        total = layers.setdefault(layer, [0, 0])
        total[0] += lines
        total[1] += docs
    print(f"{'layer':12s} {'lines':>7s} {'docstrings':>10s} {'code':>7s}")
    for layer, (lines, docs) in sorted(layers.items()):
        print(f"{layer:12s} {lines:7d} {docs:10d} {lines - docs:7d}")
    lines, docs = (sum(v[i] for v in layers.values()) for i in (0, 1))
    print(f"{'total':12s} {lines:7d} {docs:10d} {lines - docs:7d}")


if __name__ == "__main__":
    here = pathlib.Path(__file__).parents[1] / "agecharge_edu"
    main(pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else here)
