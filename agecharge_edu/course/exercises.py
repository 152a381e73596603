"""The lectures' exercises and their self-checks, for students.

An :class:`Exercise` has a number for an answer: ``check("05.1", answer)`` compares it
with the toolkit's reference within a tolerance and says "correct" or raises an
``AssertionError`` with a hint (never the answer). A :class:`Discussion` has an argument
for an answer. The exercises live in :mod:`agecharge_edu.course.exercise_sets`. The
answers, worked solutions and model answers are for teachers, in
:mod:`agecharge_edu.course.teacher`, which this module does not import.
"""

from __future__ import annotations

import math

from agecharge_edu.course.exercise_sets import ALL
from agecharge_edu.course.exercise_sets.base import Discussion, Exercise

__all__ = ["EXERCISES", "Discussion", "Exercise", "check"]

#: Every exercise, by key.
EXERCISES = {e.key: e for e in ALL}


def _exercise(key) -> Exercise | Discussion:
    if key not in EXERCISES:
        raise ValueError(f"no exercise {key!r}; the exercises are {sorted(EXERCISES)}")
    return EXERCISES[key]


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
    ref = float(ex.reference())
    tol = max(ex.rel * abs(ref), ex.abs)
    if abs(value - ref) > tol:
        raise AssertionError(
            f"Exercise {key}: {value:g} {ex.unit} is not within {tol:.3g} {ex.unit} of the "
            f"reference. Hint: {ex.hint}"
        )
    print(f"Exercise {key}: correct ({value:g} {ex.unit}).")
    return True
