"""What every lecture prints, for comparing two checkouts (a change that keeps every number).

Runs each lecture of ``REPO`` top to bottom in quick mode (``AGECHARGE_QUICK=1``) with
that checkout first on the path, and writes its text outputs to ``OUT/<lecture>.txt``;
``diff`` two such folders (wall times aside, everything should agree).

    python benchmarks/lecture_outputs.py REPO OUT [NN ...]
"""

import os
import pathlib
import sys
import time

import nbformat
from nbclient import NotebookClient


def outputs(nb) -> str:
    """The text a notebook's code cells printed or returned, each line tagged by its cell."""
    lines = []
    for i, cell in enumerate(nb.cells):
        for out in cell.get("outputs", []) if cell.cell_type == "code" else []:
            if out.get("output_type") == "stream" and out.get("name") == "stdout":
                lines.append(f"[{i}] {out['text']}")
            elif "text/plain" in out.get("data", {}):
                lines.append(f"[{i}] {out['data']['text/plain']}\n")
    return "".join(lines)


def main(repo: pathlib.Path, out: pathlib.Path, only) -> None:
    out.mkdir(parents=True, exist_ok=True)
    os.environ.update(
        AGECHARGE_QUICK="1",
        MPLBACKEND="Agg",
        PYTHONPATH=str(repo),
        AGECHARGE_FIGURES=str(repo / "figures"),
    )
    for path in sorted((repo / "lectures").glob("[0-9][0-9]-*.ipynb")):
        if only and path.stem[:2] not in only:
            continue
        nb = nbformat.read(path, as_version=4)
        start = time.perf_counter()
        resources = {"metadata": {"path": str(repo / "lectures")}}
        NotebookClient(nb, timeout=600, kernel_name="python3", resources=resources).execute()
        (out / f"{path.stem}.txt").write_text(outputs(nb))
        print(f"{path.stem}: {time.perf_counter() - start:.0f} s", flush=True)


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    main(pathlib.Path(sys.argv[1]).resolve(), pathlib.Path(sys.argv[2]), set(sys.argv[3:]))
