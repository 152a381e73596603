"""The test tiers (CONTRIBUTING.md): ``pytest -m "not slow"`` leaves out every slow group,
and a misspelt marker is an error, not a silent new group."""

import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).parents[1]


def _collect(*args, cwd=ROOT):
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
    )
    return done.returncode, [ln for ln in done.stdout.splitlines() if "::" in ln], done


@pytest.mark.slow  # two collections of the whole suite
def test_the_fast_tier_leaves_out_lectures_browser_pybamm_and_identifications():
    code, fast, done = _collect("-m", "not slow")
    assert code == 0, done.stdout[-2000:] + done.stderr[-2000:]
    code, everything, _ = _collect()
    assert set(fast) < set(everything) and len(fast) > len(everything) / 2
    left_out = set(everything) - set(fast)
    for group in ("tests/test_browser.py::", "tests/physics/", "tests/test_course.py::"):
        members = {t for t in everything if t.startswith(group)}
        assert members and members <= left_out, group
    executes = {t for t in everything if "test_lecture_executes_in_quick_mode" in t}
    assert executes and executes <= left_out
    # a test that asks for an identified surrogate is slow whoever asks first
    assert not any(
        "test_observer_designs.py::test_every_design_in_the_registry_builds" in t for t in fast
    )
    # and so is one whose sweep case plans on the default (scheduled) surrogate
    assert not any(
        "test_registry_observer.py::test_a_registered_design_is_a_cli" in t for t in fast
    )


def test_a_misspelt_marker_is_an_error(pytester):
    """Collected by pytest in this process (``pytester``: its own folder, this
    repository's pyproject.toml, no conftest), as a fresh ``pytest`` there would."""
    pytester.makefile(".toml", pyproject=(ROOT / "pyproject.toml").read_text())
    pytester.makepyfile(test_x="import pytest\n\n\n@pytest.mark.slwo\ndef test_x():\n    pass\n")
    done = pytester.runpytest_inprocess("--collect-only", "-q", "-p", "no:cacheprovider")
    assert done.ret != 0
    assert "'slwo' not found in `markers`" in done.stdout.str() + done.stderr.str()
