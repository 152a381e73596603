"""The lectures' exercises and their self-checks.

An :class:`Exercise` has a number for an answer: ``check("05.1", answer)`` compares it
with the toolkit's reference within a tolerance and says "correct" or raises an
``AssertionError`` with a hint (never the answer). A :class:`Discussion` has an argument
for an answer. Teachers get :func:`solution`, :func:`worked_solution` and
:func:`teacher_notes`. The exercises live in :mod:`agecharge_edu.course.exercise_sets`.
"""

from __future__ import annotations

import math

from agecharge_edu.course.exercise_sets import ALL
from agecharge_edu.course.exercise_sets.base import Discussion, Exercise

__all__ = [
    "EXERCISES",
    "Discussion",
    "Exercise",
    "check",
    "solution",
    "teacher_notes",
    "worked_solution",
]

#: Every exercise, by key.
EXERCISES = {e.key: e for e in ALL}


def _exercise(key) -> Exercise | Discussion:
    if key not in EXERCISES:
        raise ValueError(f"no exercise {key!r}; the exercises are {sorted(EXERCISES)}")
    return EXERCISES[key]


def solution(key: str) -> float | str:
    """The answer of exercise ``key``: the toolkit's reference number of an
    :class:`Exercise`, the model answer (text) of a :class:`Discussion`."""
    ex = _exercise(key)
    if isinstance(ex, Discussion):
        return ex.answer
    return float(ex.reference())


def worked_solution(key: str) -> str:
    """The worked solution of exercise ``key`` for teachers, with its reference number."""
    ex = _exercise(key)
    if isinstance(ex, Discussion):
        return ex.answer
    value = solution(key)
    text = f"{value:.6g} {ex.unit}"
    return f"{ex.worked}\n\nAnswer: {text}." if ex.worked else f"Answer: {text}."


def teacher_notes(lecture: str | None = None) -> str:
    """Every exercise's question and worked solution as Markdown, a teacher's notebook.

    Parameters
    ----------
    lecture : str, optional
        ``"01"`` .. ``"08"``: that lecture's exercises only (default: all).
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


def check(key: str, answer=None) -> bool:
    """Self-check an answer.

    Parameters
    ----------
    key : str
        The exercise, e.g. ``"05.1"``.
    answer : float or None
        ``None``: not attempted yet (prints the question, returns False).

    Returns
    -------
    bool
        True if the answer is within the tolerance.

    Raises
    ------
    AssertionError
        If the answer is wrong (with a hint, not the answer).
    ValueError
        Unknown ``key``, a non-finite answer, or an answer to a discussion.
    """
    ex = _exercise(key)
    if isinstance(ex, Discussion):
        if answer is not None:
            raise ValueError(
                f"exercise {key} is a discussion: it has no self-check (answer must be None); "
                "your teacher has its model answer"
            )
        print(f"Exercise {key} (discussion): {ex.question}")
        return False
    if answer is None:
        print(f"Exercise {key} (not attempted yet): {ex.question} [{ex.unit}]")
        return False
    try:
        value = float(answer)
    except (TypeError, ValueError):
        raise ValueError(f"answer must be a number in {ex.unit}, got {answer!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"answer must be a finite number in {ex.unit}, got {answer!r}")
    ref = solution(key)
    tol = max(ex.rel * abs(ref), ex.abs)
    if abs(value - ref) > tol:
        raise AssertionError(
            f"Exercise {key}: {value:g} {ex.unit} is not within {tol:.3g} {ex.unit} of the "
            f"reference. Hint: {ex.hint}"
        )
    print(f"Exercise {key}: correct ({value:g} {ex.unit}).")
    return True
