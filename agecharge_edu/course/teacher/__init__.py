"""For teachers: every exercise's answer, worked solution and model answer.

The student's self-check (:func:`agecharge_edu.course.exercises.check`) does not import
this package: the answers are not one call away from the lecture. A teacher prints the
notes with ``agecharge-edu teacher-notes`` or :func:`teacher_notes`; the texts live in
one module per lecture (``teacher.lectureNN``).
"""

from __future__ import annotations

import importlib

from agecharge_edu.course.exercise_sets import MODULES
from agecharge_edu.course.exercise_sets.base import Discussion, Exercise
from agecharge_edu.course.exercises import EXERCISES

__all__ = ["solution", "teacher_notes", "worked_solution"]

#: One module of answers per lecture, named as its module of exercises (``lectureNN``).
_MODULES = tuple(
    importlib.import_module(f"{__name__}.{m.__name__.rpartition('.')[2]}") for m in MODULES
)
_WORKED = {k: v for m in _MODULES for k, v in m.WORKED.items()}
_MODEL_ANSWERS = {k: v for m in _MODULES for k, v in m.MODEL_ANSWERS.items()}


def _exercise(key) -> Exercise | Discussion:
    if key not in EXERCISES:
        raise ValueError(f"no exercise {key!r}; the exercises are {sorted(EXERCISES)}")
    return EXERCISES[key]


def _text(value) -> str:
    """A worked text or model answer: written out, or computed when asked for."""
    return value() if callable(value) else value


def solution(key: str) -> float | str:
    """The answer of exercise ``key``: the toolkit's reference number of an
    :class:`~agecharge_edu.course.exercises.Exercise`, the model answer (text) of a
    :class:`~agecharge_edu.course.exercises.Discussion`.

    Parameters
    ----------
    key : str
        The exercise, e.g. ``"05.1"``.

    Raises
    ------
    ValueError
        If there is no such exercise.
    """
    ex = _exercise(key)
    if isinstance(ex, Discussion):
        return _text(_MODEL_ANSWERS[key])
    return float(ex.reference())


def worked_solution(key: str) -> str:
    """The worked solution of exercise ``key``, with its reference number.

    Parameters
    ----------
    key : str
        The exercise, e.g. ``"05.1"``.
    """
    ex = _exercise(key)
    if isinstance(ex, Discussion):
        return solution(key)
    text = f"{solution(key):.6g} {ex.unit}"
    return f"{_text(_WORKED[key])}\n\nAnswer: {text}."


def teacher_notes(lecture: str | None = None) -> str:
    """Every exercise's question and worked solution as Markdown, a teacher's notebook.

    Parameters
    ----------
    lecture : str, optional
        ``"01"`` .. ``"09"``: that lecture's exercises only (default: all).

    Raises
    ------
    ValueError
        If ``lecture`` names no lecture with exercises.
    """
    keys = [k for k in EXERCISES if lecture is None or k.startswith(f"{lecture}.")]
    if not keys:
        raise ValueError(f"lecture must be one of {sorted({k[:2] for k in EXERCISES})}")
    parts = []
    for key in keys:
        ex = EXERCISES[key]
        unit = f" [{ex.unit}]" if isinstance(ex, Exercise) else " (discussion)"
        parts.append(f"**Exercise {key}.**{unit} {ex.question}\n\n{worked_solution(key)}")
    return "\n\n".join(parts) + "\n"
