"""The docstrings' examples run: every module of the package with an ``Examples``
section (or any ``>>>``) is run by :mod:`doctest` (a new module is picked up by the walk,
without being listed here), with NumPy-friendly options."""

import doctest
import importlib
import io
import pkgutil

import pytest

import agecharge_edu

#: Every module of the package.
MODULES = [agecharge_edu] + [
    importlib.import_module(info.name)
    for info in pkgutil.walk_packages(agecharge_edu.__path__, "agecharge_edu.")
]
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def _tests(module) -> list:
    """The module's doctests that have examples (its own objects, not re-exports)."""
    finder = doctest.DocTestFinder(exclude_empty=True)
    return [t for t in finder.find(module, module.__name__) if t.examples]


WITH_EXAMPLES = {m.__name__: m for m in MODULES if _tests(m)}


def test_the_walk_finds_the_modules_with_examples():
    assert {
        "agecharge_edu.charging.problem",
        "agecharge_edu.charging.strategies",
        "agecharge_edu.plant.dfn",
    } <= set(WITH_EXAMPLES)


@pytest.mark.parametrize("name", sorted(WITH_EXAMPLES))
def test_the_examples_run(name):
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    report = io.StringIO()
    for test in _tests(WITH_EXAMPLES[name]):
        runner.run(test, out=report.write)
    result = runner.summarize(verbose=False)
    assert result.attempted > 0
    assert result.failed == 0, report.getvalue()


def test_a_wrong_example_fails():
    def wrong():
        """>>> 1 + 1
        3
        """

    (test,) = doctest.DocTestFinder().find(wrong, "wrong", globs={})
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    runner.run(test, out=lambda _: None)
    assert runner.summarize(verbose=False).failed == 1
