"""The two kinds of exercise: a number the toolkit checks, and a discussion."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["Discussion", "Exercise"]


@dataclass(frozen=True)
class Exercise:
    """An exercise whose answer is a number, self-checked against the toolkit.

    Attributes
    ----------
    key : str
        ``"NN.k"``: lecture ``NN``, exercise ``k``.
    question : str
    unit : str
    reference : callable
        Computes the answer with the toolkit (no argument).
    rel, abs : float
        Tolerance: ``|answer - reference| <= max(rel |reference|, abs)``.
    hint : str
        Shown when an answer is wrong (never the answer).

    The worked solution is for teachers, in :mod:`agecharge_edu.course.teacher`.
    """

    key: str
    question: str
    unit: str
    reference: Callable[[], float]
    rel: float = 0.0
    abs: float = 0.0
    hint: str = ""


@dataclass(frozen=True)
class Discussion:
    """An exercise whose answer is an argument (a derivation, an explanation).

    Attributes
    ----------
    key : str
        ``"NN.k"``.
    question : str

    The model answer is for teachers, in :mod:`agecharge_edu.course.teacher`.
    """

    key: str
    question: str
