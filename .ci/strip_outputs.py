"""Strip outputs and execution counts from notebooks (the pre-commit hook).

Lectures are committed without outputs: ``python .ci/strip_outputs.py FILE...`` clears
every code cell's outputs and execution count in place, keeps everything else as
written (nbformat's layout: one-space indent, UTF-8), and exits 1 when it changed a
file, so that pre-commit shows what it fixed.
"""

import json
import pathlib
import sys


def strip(path: pathlib.Path) -> bool:
    """Clear ``path``'s outputs in place; return whether anything changed."""
    text = path.read_text(encoding="utf-8")
    nb = json.loads(text)
    for cell in nb.get("cells", []):
        if cell.get("cell_type") == "code":
            cell["outputs"] = []
            cell["execution_count"] = None
    new = json.dumps(nb, indent=1, ensure_ascii=False) + "\n"
    if new != text:
        path.write_text(new, encoding="utf-8")
        return True
    return False


if __name__ == "__main__":
    changed = [name for name in sys.argv[1:] if strip(pathlib.Path(name))]
    for name in changed:
        print(f"stripped outputs: {name}")
    sys.exit(1 if changed else 0)
