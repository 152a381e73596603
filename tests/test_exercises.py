"""The lectures' exercises: every reference is computable, and the self-check accepts
the reference, refuses a wrong answer with a hint, and waits for an attempt."""

import json
import math
import pathlib

import pytest

from agecharge_edu.course.exercises import EXERCISES, Discussion, Exercise, check
from agecharge_edu.course.teacher import solution, teacher_notes, worked_solution

LECTURES = sorted((pathlib.Path(__file__).parents[1] / "lectures").glob("[0-9][0-9]-*.ipynb"))


@pytest.fixture(autouse=True)
def figures(monkeypatch):
    # exercises of lecture 06 read the committed full sweep
    monkeypatch.setenv("AGECHARGE_FIGURES", str(pathlib.Path(__file__).parents[1] / "figures"))


NUMERIC = sorted(k for k, e in EXERCISES.items() if isinstance(e, Exercise))
DISCUSSIONS = sorted(k for k, e in EXERCISES.items() if isinstance(e, Discussion))


@pytest.mark.slow
@pytest.mark.parametrize("key", NUMERIC)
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


@pytest.mark.slow  # DFN charges and the paper's surrogate, identified in the session's cache
def test_references_are_physical():
    assert 0 < solution("01.1") < 100  # a 2C CC-CV meets 4.2 V before SOC 0.9: a CV share
    assert 1 < solution("01.2") < 4  # the loss grows with the current, less than squared
    # a 5-mV eta2 bias in eq. (13): exp(2 alpha_c2 F 0.005 / (R T)) - 1, alpha_c2 = 0.5, 298.15 K
    assert solution("02.1") == pytest.approx(
        100 * (math.exp(96485.33 * 0.005 / (8.314 * 298.15)) - 1), rel=1e-3
    )
    # the eta2 row's free run errs far more than its one-step-ahead prediction
    assert solution("02.2") > 3
    assert solution("04.1") == pytest.approx(0.2 + 5.0 * 1800 / 3600 / 5.153, abs=0.03)
    assert solution("03.1") < 0  # a charge depletes the electrolyte at the negative end
    assert 0 < solution("03.2") < 0.05  # the slowest mode at SOC 0.8: an integrator over 1 h
    from agecharge_edu.course.exercise_sets._shared import surrogate
    from agecharge_edu.estimation.filters import noise_model

    sqrt_r = 1e3 * float(noise_model(surrogate())[1][0, 0]) ** 0.5
    assert sqrt_r < solution("04.2") < 1.1 * sqrt_r  # the innovation: the residual and a bit


@pytest.mark.parametrize("path", LECTURES, ids=[p.stem for p in LECTURES])
def test_every_lecture_ends_with_two_or_three_self_checked_exercises(path):
    cells = json.loads(path.read_text())["cells"]
    code = "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "code")
    lecture = path.name[:2]
    keys = [k for k in NUMERIC if k.startswith(lecture + ".")]
    assert 2 <= len(keys) <= 3, f"{path.name}: {len(keys)} exercises"
    for key in keys:
        assert f'check("{key}"' in code, f"{path.name} does not self-check {key}"


@pytest.mark.parametrize("path", LECTURES, ids=[p.stem for p in LECTURES])
def test_every_lecture_asks_a_discussion_question_with_a_model_answer(path):
    """Understanding, not look-up: at least one derivation or explanation per lecture,
    printed in the lecture by ``check(key)``, with a teacher's model answer."""
    cells = json.loads(path.read_text())["cells"]
    code = "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "code")
    keys = [k for k in DISCUSSIONS if k.startswith(path.name[:2] + ".")]
    assert keys, f"{path.name} has no discussion exercise"
    for key in keys:
        assert f'check("{key}")' in code, f"{path.name} does not ask {key}"
        assert len(solution(key)) > 80, f"{key}: the model answer is too thin"


def test_a_discussion_prints_its_question_and_refuses_an_answer(capsys):
    key = DISCUSSIONS[0]
    assert check(key) is False
    assert "(discussion)" in capsys.readouterr().out
    with pytest.raises(ValueError, match="discussion"):
        check(key, 1.0)
    assert worked_solution(key) == solution(key)


@pytest.mark.slow  # it computes every reference
def test_the_teacher_notes_hold_every_answer():
    notes = teacher_notes()
    for key in EXERCISES:
        assert f"**Exercise {key}.**" in notes
    with pytest.raises(ValueError, match="lecture must be"):
        teacher_notes("99")


@pytest.mark.slow
def test_lecture_06_1_is_the_first_order_cost_of_the_tolerance():
    import numpy as np

    from agecharge_edu.charging.result import SOC_TOLERANCE
    from agecharge_edu.course.exercise_sets.lecture06 import cccv_at_target

    result, at = cccv_at_target()
    assert at.how in ("interpolated", "extended") and at.marginal_Ah > 0
    # the secant over the last 0.002 of SOC, read off the trajectory directly
    traj = result.trajectory
    below = np.interp(0.9 - SOC_TOLERANCE, traj.soc, traj.q_loss)
    assert at.q_loss_Ah - below == pytest.approx(SOC_TOLERANCE * at.marginal_Ah, rel=1e-9)
    assert 0 < solution("06.1") < 10


def test_lecture_07_exercises_are_what_a_students_explorer_gives(plant, surrogate):
    from agecharge_edu.course.explorer import Explorer

    loop = Explorer(plant).update(
        strategy="closed-loop",
        t_final_min=67.0,
        n_intervals=20,
        surrogate="paper (eq. 24)",
        observer="paper",
        gamma=0.995,
    )
    assert solution("07.1") == pytest.approx(loop.soc_est[-1] - loop.final_soc, rel=1e-6)
    assert solution("07.1") < -3 * EXERCISES["07.1"].abs  # behind the truth: the account's sign


@pytest.mark.slow
def test_lecture_08_explorer_exercise_moves_the_binding_bound(plant, surrogate):
    from agecharge_edu.course.explorer import Explorer

    assert "v_max_V = 4.18" in EXERCISES["08.4"].question
    explorer = Explorer(plant)  # a fresh explorer: every other field at its default
    setting = dict(strategy="offline-surrogate", n_intervals=20)
    default = explorer.update(**setting, t_final_min=60.0)
    tight = explorer.update(**setting, t_final_min=60.0, v_max_V=4.18)
    assert default.delivered and tight.delivered
    at = (default.q_loss_at_target_Ah, tight.q_loss_at_target_Ah)  # both at SOC 0.9
    change = 100.0 * (at[1] - at[0]) / at[0]
    assert solution("08.4") == pytest.approx(change, rel=1e-6)
    assert abs(change) > 3 * EXERCISES["08.4"].abs  # the bound binds: not a guess of 0
    assert change > 0  # the sign discussion 08.5 explains
    assert "positive" in solution("08.5")


def test_lecture_08_capacity_falls_by_less_than_the_lithium_lost():
    ratio = solution("08.1")  # capacity lost per A h of lithium lost
    assert 0.9 < ratio < 1.0 - 3 * EXERCISES["08.1"].abs  # less than 1: not a guess of 1
    assert "SOC" in solution("08.3") and "learn_ageing" in solution("08.3")


@pytest.mark.slow
def test_lecture_05_a_binding_cap_raises_the_planned_loss():
    change = solution("05.2")  # the 70-min plan's peak exceeds 1C, so the cap binds
    assert change > 3 * EXERCISES["05.2"].abs
    assert change < 5.0  # the cap cuts the first intervals only


def test_the_students_check_does_not_import_the_answers():
    """The self-check a lecture imports leaves the teacher's package unloaded, and names
    no answer: the answers are not one call away from the student."""
    import subprocess
    import sys

    code = (
        "import sys, agecharge_edu.course.exercises as ex; "
        "assert 'agecharge_edu.course.teacher' not in sys.modules, 'imported'; "
        "assert not {'solution', 'worked_solution', 'teacher_notes'} & set(dir(ex)), 'exported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_every_exercise_has_a_worked_solution_or_a_model_answer():
    from agecharge_edu.course import teacher

    assert set(teacher._WORKED) == set(NUMERIC)
    assert set(teacher._MODEL_ANSWERS) == set(DISCUSSIONS)
    for key in NUMERIC:
        text = teacher._WORKED[key]
        text = text() if callable(text) else text
        assert len(text) > 80, f"{key}: the worked solution is too thin"
    for key in DISCUSSIONS:
        assert "when this was written" not in solution(key), key


def _above(path, key):
    """The lecture's Markdown and code above the cell that checks ``key``."""
    cells = json.loads(path.read_text())["cells"]
    out = []
    for cell in cells:
        source = "".join(cell["source"])
        if f'check("{key}"' in source:
            return "\n".join(out)
        out.append(source)
    raise AssertionError(f"{path.name} does not check {key}")


def _forms(value):
    """How a reference number could be quoted: 3 and 4 significant digits (two digits
    would match the lecture's settings, a 0.98 forgetting factor or an 80-min charge)."""
    forms = set()
    for digits in (3, 4):
        text = f"{value:.{digits}g}"
        if len(text.lstrip("-").replace(".", "").lstrip("0")) >= 3:  # 3+ informative digits
            forms.add(text)
    return forms


@pytest.mark.slow  # it computes every reference
@pytest.mark.parametrize("key", NUMERIC)
def test_no_exercise_has_its_answer_in_the_lecture_above_it(key):
    """An exercise is not a look-up of a number the lecture already wrote out."""
    import re

    path = next(p for p in LECTURES if p.name.startswith(key[:2]))
    above = _above(path, key)
    for form in _forms(solution(key)):
        pattern = rf"(?<![\d.]){re.escape(form)}(?![\d])"
        assert not re.search(pattern, above), f"{key}: its answer {form} is in the lecture above it"


@pytest.mark.slow  # it computes lecture 02's references
def test_the_teacher_notes_command_writes_one_lecture(tmp_path, capsys):
    from agecharge_edu.cli import main

    out = tmp_path / "notes.md"
    assert main(["teacher-notes", "--lecture", "02", "--output", str(out)]) == 0
    text = out.read_text()
    assert "**Exercise 02.1.**" in text and "**Exercise 01.1.**" not in text
    assert "Answer:" in text
    assert main(["teacher-notes", "--lecture", "99", "--output", str(out)]) == 2
    assert "lecture must be one of" in capsys.readouterr().err


def test_the_answer_check_catches_a_quoted_answer_and_not_a_setting(tmp_path):
    import re

    path = tmp_path / "01-x.ipynb"
    cells = [
        {"cell_type": "markdown", "source": ["At 80 min and gamma 0.98 the share is 80.31 %."]},
        {"cell_type": "code", "source": ['check("01.1", None)']},
    ]
    path.write_text(json.dumps({"cells": cells}))
    above = _above(path, "01.1")
    found = [f for f in _forms(80.31087) if re.search(rf"(?<![\d.]){re.escape(f)}(?![\d])", above)]
    assert found == ["80.31"]
    assert not [f for f in _forms(0.9811) if re.search(rf"(?<![\d.]){re.escape(f)}(?![\d])", above)]
