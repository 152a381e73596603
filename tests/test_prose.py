"""The lectures' prose: every claim is backed by an asserting cell beside it, and the
check catches a claim that is not (agecharge_edu.course.prose)."""

import copy
import json
import pathlib

import pytest

from agecharge_edu.course.prose import find_claims, unbacked_claims

LECTURES = sorted((pathlib.Path(__file__).parents[1] / "lectures").glob("[0-9][0-9]-*.ipynb"))


def _md(cell_id, text):
    return {"cell_type": "markdown", "id": cell_id, "metadata": {}, "source": [text]}


def _code(cell_id, text):
    return {
        "cell_type": "code",
        "id": cell_id,
        "metadata": {},
        "source": [text],
        "outputs": [],
        "execution_count": None,
    }


def _write(tmp_path, cells):
    path = tmp_path / "nb.ipynb"
    path.write_text(
        json.dumps({"cells": cells, "metadata": {}, "nbformat": 4, "nbformat_minor": 5})
    )
    return path


@pytest.mark.parametrize("path", LECTURES, ids=[p.stem for p in LECTURES])
def test_every_claim_of_a_lecture_is_backed_by_an_asserting_cell(path):
    unbacked = unbacked_claims(path)
    assert not unbacked, f"{path.name}: " + "; ".join(
        f"[{c.cell}] {c.sentence[:90]!r} ({c.problem})" for c in unbacked
    )


@pytest.mark.parametrize("path", LECTURES, ids=[p.stem for p in LECTURES])
def test_a_planted_unsupported_sentence_fails_the_check(path, tmp_path):
    """Into each lecture, between two Markdown cells, a claim no cell backs."""
    nb = json.loads(path.read_text())
    cells = nb["cells"]
    i = next(
        i
        for i in range(1, len(cells))
        if cells[i]["cell_type"] == cells[i - 1]["cell_type"] == "markdown"
    )
    planted = copy.deepcopy(nb)
    planted["cells"].insert(i, _md("planted", "The closed loop loses 12 % less than CC-CV."))
    found = unbacked_claims(_write(tmp_path, planted["cells"]))
    assert [c.cell for c in found] == ["planted"] or "planted" in {c.cell for c in found}
    assert {c.kind for c in found if c.cell == "planted"} == {"percentage"}


def test_kinds_of_claim_and_what_is_not_one(tmp_path):
    cells = [
        _md("a", "MSCC loses more than CC-CV. It ends at 0.8966. The loss rises by 3 %."),
        _md("b", "Which one loses less? The cell is charged from SOC 0.2 to 0.9."),
        _md("c", "**Objectives.** Compare two charges and say which is better."),
        _md("d", "# A heading with 0.534 in it"),
    ]
    claims = find_claims(json.loads(_write(tmp_path, cells).read_text()))
    assert [(c.cell, c.kind) for c in claims] == [
        ("a", "comparison"),
        ("a", "number"),
        ("a", "percentage"),
    ]
    assert all(c.backed_by is None for c in claims)


def test_an_asserting_neighbour_a_marker_or_a_given_backs_a_claim(tmp_path):
    cells = [
        _code("calc", "x = 2\nassert x > 1"),
        _md("after", "Two is larger than one."),
        _md("far", "Recall: two is larger than one. <!-- backed: calc -->"),
        _md(
            "input",
            "<!-- given -->\nThe bound is 0.93, the paper's (Table 1).\n\nIt is 4.20 V, lower than 4.25.",
        ),
        _code("prints", "print(2)"),
        _md("before-print", "Two exceeds one."),
    ]
    path = _write(tmp_path, cells)
    by_cell = {
        c.cell + ":" + c.sentence[:6]: c.backed_by
        for c in find_claims(json.loads(path.read_text()))
    }
    assert by_cell["after:Two is"] == "calc"
    assert by_cell["far:Recall"] == "calc"
    assert by_cell["input:The bo"] == "given"  # the line marker covers its paragraph only
    assert by_cell["input:It is "] is None
    assert by_cell["before-print:Two ex"] is None  # a neighbour that asserts nothing
    assert {c.cell for c in unbacked_claims(path)} == {"input", "before-print"}


def test_a_marker_must_name_an_asserting_code_cell(tmp_path):
    cells = [
        _code("quiet", "print(1)"),
        _md("m1", "One is less than two. <!-- backed: quiet -->"),
        _md("m2", "One is less than two. <!-- backed: nowhere -->"),
    ]
    problems = {c.cell: c.problem for c in unbacked_claims(_write(tmp_path, cells))}
    assert "asserts nothing" in problems["m1"] and "no such code cell" in problems["m2"]
    with pytest.raises(ValueError, match="malformed marker"):
        unbacked_claims(_write(tmp_path, [_md("bad", "Less. <!-- backed -->")]))


def test_the_command_lists_each_lectures_claims_and_fails_on_an_unbacked_one(tmp_path, capsys):
    from agecharge_edu.cli import main

    folder = tmp_path / "lectures"
    folder.mkdir()
    cells = [_code("c", "assert 1 < 2"), _md("m", "One is less than two.")]
    (folder / "01-a.ipynb").write_text(_write(tmp_path, cells).read_text())
    assert main(["check-lectures", "--source", str(folder)]) == 0
    assert (
        "01-a.ipynb: 1 claims, 1 backed by a cell, 0 given, 0 unbacked" in capsys.readouterr().out
    )
    cells.append(_md("n", "Three is more than two."))
    (folder / "02-b.ipynb").write_text(_write(tmp_path, cells[1:]).read_text())
    assert main(["check-lectures", "--source", str(folder)]) == 1
    out = capsys.readouterr().out
    assert "02-b.ipynb: 2 claims, 0 backed by a cell, 0 given, 2 unbacked" in out
    assert "cell n: Three is more than two." in out
