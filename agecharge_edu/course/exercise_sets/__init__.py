"""The lectures' exercises, one module per lecture (``lectureNN.EXERCISES``).

:mod:`agecharge_edu.course.exercises` collects them and checks the answers.
"""

from __future__ import annotations

from agecharge_edu.course.exercise_sets import (
    lecture01,
    lecture02,
    lecture03,
    lecture04,
    lecture05,
    lecture06,
    lecture07,
    lecture08,
    lecture09,
)

#: The lectures' modules, in order.
MODULES = (
    lecture01,
    lecture02,
    lecture03,
    lecture04,
    lecture05,
    lecture06,
    lecture07,
    lecture08,
    lecture09,
)

#: Every exercise, in lecture order.
ALL = tuple(e for m in MODULES for e in m.EXERCISES)
