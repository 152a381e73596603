"""The lectures' exercises: every reference is computable, and the self-check accepts
the reference, refuses a wrong answer with a hint, and waits for an attempt."""

import pathlib

import nbformat
import pytest

from agecharge_edu.exercises import EXERCISES, check, solution

LECTURES = sorted((pathlib.Path(__file__).parents[1] / "lectures").glob("[0-9][0-9]-*.ipynb"))


@pytest.fixture(autouse=True)
def figures(monkeypatch):
    # exercises of lecture 06 read the committed full sweep
    monkeypatch.setenv("AGECHARGE_FIGURES", str(pathlib.Path(__file__).parents[1] / "figures"))


@pytest.mark.parametrize("key", sorted(EXERCISES))
def test_the_self_check_accepts_the_reference_and_refuses_a_wrong_answer(key, capsys):
    ref = solution(key)
    ex = EXERCISES[key]
    tol = max(ex.rel * abs(ref), ex.abs)
    assert check(key, ref) is True
    assert check(key, ref + 0.9 * tol) is True  # inside the tolerance
    wrong = ref + max(3 * tol, 0.5 * abs(ref), 1.0)
    with pytest.raises(AssertionError, match="Hint") as info:
        check(key, wrong)
    shown = f"{ref:.6g}"
    if len(shown.replace("-", "").replace(".", "")) >= 4:
        assert shown not in str(info.value)  # the hint does not give the answer away
    assert check(key, None) is False
    assert "not attempted" in capsys.readouterr().out


def test_answers_that_are_not_numbers_are_named():
    with pytest.raises(ValueError, match="answer must be a number"):
        check("01.1", "sixty")
    with pytest.raises(ValueError, match="finite"):
        check("01.1", float("nan"))
    with pytest.raises(ValueError, match="no exercise"):
        check("99.9", 1.0)


def test_references_are_physical():
    assert 35 < solution("01.1") < 60  # 1C from SOC 0.2 to 0.9: 42 min at most plus rest
    assert 3.5 < solution("02.1") < 3.9  # the OCV of this cell at SOC 0.5
    assert solution("02.2") == int(solution("02.2")) >= 6
    assert solution("04.1") == pytest.approx(0.2 + 5.0 * 1800 / 3600 / 5.153, abs=0.03)


@pytest.mark.parametrize("path", LECTURES, ids=[p.stem for p in LECTURES])
def test_every_lecture_ends_with_two_or_three_self_checked_exercises(path):
    nb = nbformat.read(path, as_version=4)
    code = "\n".join(c.source for c in nb.cells if c.cell_type == "code")
    lecture = path.name[:2]
    keys = [k for k in EXERCISES if k.startswith(lecture + ".")]
    assert 2 <= len(keys) <= 3, f"{path.name}: {len(keys)} exercises"
    for key in keys:
        assert f'check("{key}"' in code, f"{path.name} does not self-check {key}"
