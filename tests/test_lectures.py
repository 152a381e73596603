"""Every lecture executes, in quick mode, and is committed without outputs."""

import json
import os
import pathlib
import time

import nbformat
import pytest
from nbclient import NotebookClient

LECTURES = sorted((pathlib.Path(__file__).parents[1] / "lectures").glob("[0-9][0-9]-*.ipynb"))


def test_there_are_lectures():
    assert LECTURES, "no lectures found"


@pytest.mark.parametrize("path", LECTURES, ids=[p.stem for p in LECTURES])
def test_lecture_is_committed_without_outputs(path):
    nb = json.loads(path.read_text())
    for cell in nb["cells"]:
        if cell["cell_type"] == "code":
            assert cell.get("outputs", []) == [], f"{path.name} has outputs"
            assert cell.get("execution_count") is None


@pytest.mark.parametrize("path", LECTURES, ids=[p.stem for p in LECTURES])
def test_lecture_executes_in_quick_mode(path, monkeypatch, tmp_path):
    monkeypatch.setenv("AGECHARGE_QUICK", "1")
    # lecture 06 reads the committed full sweep (cached results are allowed there)
    monkeypatch.setenv("AGECHARGE_FIGURES", str(path.parents[1] / "figures"))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(
        nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    )
    start = time.perf_counter()
    client.execute()
    elapsed = time.perf_counter() - start
    print(f"{path.name}: {elapsed:.1f} s")
    assert elapsed < 120, f"{path.name} took {elapsed:.0f} s in quick mode"
    assert os.environ["AGECHARGE_QUICK"] == "1"
