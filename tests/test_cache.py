"""Caches that heal: a truncated or garbled cache entry is set aside (``<name>.corrupt``),
named in one warning and recomputed, to the same numbers, and nothing else is touched.

The entries are written by the real writers (a sweep case, the paper's surrogate, a
validation run, the course's copied folders) and damaged on disk; nothing is mocked.
"""

import json
import os
import shutil
import tempfile
import warnings
import zipfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from agecharge_edu import storage
from agecharge_edu.studies.sweep import Case, cached_row, load_series, run_case

#: Two cheap cases (a CC-CV charge takes about a second): the one damaged, and a
#: neighbour whose entry must stay untouched.
CASE = Case("cccv", "i_min=0", 67.0, None, 100)
OTHER = Case("cccv", "i_min=0", 100.0, None, 100)

#: The columns that differ between two runs of the same case.
TIMING = ("wall_time_s",)

FAST = settings(
    max_examples=10,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """A sweep cache holding CASE and OTHER, run once per module: (folder, rows, series)."""
    folder = tmp_path_factory.mktemp("clean-sweep")
    rows = {case: run_case(case, str(folder)) for case in (CASE, OTHER)}
    series = {case: load_series(case, str(folder)) for case in (CASE, OTHER)}
    return folder, rows, series


def _same_row(a: dict, b: dict) -> bool:
    strip = lambda row: {k: v for k, v in row.items() if k not in TIMING}  # noqa: E731
    return strip(a) == strip(b)


def _same_series(a: dict, b: dict) -> bool:
    return set(a) == set(b) and all(np.array_equal(a[k], b[k]) for k in a)


def _mtimes(folder, but: str) -> dict:
    return {p.name: p.stat().st_mtime_ns for p in folder.iterdir() if not p.name.startswith(but)}


def _truncate(path, size: int) -> bytes:
    data = path.read_bytes()[:size]
    path.write_bytes(data)
    return data


def _garble(path, at: int, byte: int = 0xFF) -> bytes:
    data = bytearray(path.read_bytes())
    data[at % len(data)] = byte
    path.write_bytes(bytes(data))
    return bytes(data)


def _cache_warnings(caught) -> list:
    return [w for w in caught if issubclass(w.category, storage.CacheEntryWarning)]


def _rerun_damaged(clean, suffix: str, damage) -> None:
    """Copy the clean cache, damage CASE's ``suffix`` file with ``damage(path)``, run
    CASE again, and check that it healed: the same row and series as the clean run, one
    warning naming the file, the damaged bytes kept in ``<name>.corrupt``, OTHER's
    entry untouched."""
    source, rows, series = clean
    with tempfile.TemporaryDirectory() as tmp:
        folder = shutil.copytree(source, os.path.join(tmp, "sweep"))
        import pathlib

        folder = pathlib.Path(folder)
        path = folder / (CASE.key() + suffix)
        damaged = damage(path)
        before = _mtimes(folder, CASE.key())
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            row = run_case(CASE, str(folder))
        assert _same_row(row, rows[CASE])
        assert _same_series(load_series(CASE, str(folder)), series[CASE])
        assert _same_row(cached_row(CASE, str(folder)), rows[CASE])  # rewritten, readable
        found = _cache_warnings(caught)
        assert len(found) == 1, [str(w.message) for w in caught]
        message = str(found[0].message)
        assert str(path) in message and "recomputed" in message
        assert (folder / (path.name + ".corrupt")).read_bytes() == damaged  # kept aside
        assert _mtimes(folder, CASE.key()) == before  # OTHER was not recomputed
        assert _same_row(run_case(OTHER, str(folder)), rows[OTHER])


# -- truncated and garbled sweep entries ----------------------------------------------


def test_a_truncated_sweep_row_is_set_aside_and_recomputed(clean):
    _rerun_damaged(clean, ".json", lambda p: _truncate(p, 100))


def test_a_truncated_sweep_series_is_set_aside_and_its_case_recomputed(clean):
    _rerun_damaged(clean, ".npz", lambda p: _truncate(p, 1000))


@pytest.mark.slow
@FAST
@given(fraction=st.floats(0.0, 1.0, exclude_max=True))
def test_a_sweep_row_truncated_at_any_byte_heals(clean, fraction):
    size = (clean[0] / (CASE.key() + ".json")).stat().st_size
    _rerun_damaged(clean, ".json", lambda p: _truncate(p, int(fraction * size)))


@pytest.mark.slow
@FAST
@given(fraction=st.floats(0.0, 1.0, exclude_max=True))
def test_a_sweep_series_truncated_at_any_byte_heals(clean, fraction):
    size = (clean[0] / (CASE.key() + ".npz")).stat().st_size
    _rerun_damaged(clean, ".npz", lambda p: _truncate(p, int(fraction * size)))


@pytest.mark.slow
@FAST
@given(at=st.integers(0, 10**6))
def test_a_sweep_row_with_a_garbled_byte_heals(clean, at):
    """A byte that is no UTF-8 anywhere in the row (digits flipped into other digits
    would be a valid row: no reader can tell)."""
    _rerun_damaged(clean, ".json", lambda p: _garble(p, at))


@pytest.mark.slow
@FAST
@given(at=st.integers(0, 10**6), byte=st.integers(0, 255))
def test_a_sweep_series_with_a_flipped_byte_heals_or_reads_the_same(clean, at, byte):
    """Any byte of the compressed series changed: either the archive says so (its
    CRC, its structure) and the case is recomputed, or the change touched no array
    (a time stamp in a zip header) and the series reads back the same."""
    source, rows, series = clean
    with tempfile.TemporaryDirectory() as tmp:
        folder = shutil.copytree(source, os.path.join(tmp, "sweep"))
        path = os.path.join(folder, CASE.key() + ".npz")
        with open(path, "rb") as fh:
            data = bytearray(fh.read())
        data[at % len(data)] ^= byte or 1
        with open(path, "wb") as fh:
            fh.write(bytes(data))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            row = run_case(CASE, folder)
            again = load_series(CASE, folder)
        assert _same_row(row, rows[CASE]) and _same_series(again, series[CASE])
        found = _cache_warnings(caught)
        assert len(found) <= 1
        if found:
            assert path in str(found[0].message) and os.path.exists(path + ".corrupt")


def test_a_sweep_row_of_another_case_is_not_taken_for_this_one(clean):
    """A readable row whose labels are not its case's (a file copied over another):
    it fails its check, is set aside and the case is recomputed."""

    def swap(path):
        other = path.with_name(OTHER.key() + ".json").read_bytes()
        path.write_bytes(other)
        return other

    _rerun_damaged(clean, ".json", swap)


def test_a_row_without_its_series_is_run_again(clean):
    source, rows, _ = clean
    folder = shutil.copytree(source, source.parent / "no-series")
    (folder / (CASE.key() + ".npz")).unlink()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert _same_row(run_case(CASE, str(folder)), rows[CASE])
    assert len(_cache_warnings(caught)) == 1
    assert (folder / (CASE.key() + ".json.corrupt")).exists()


def test_the_series_of_a_case_never_run_is_still_not_found(tmp_path):
    with pytest.raises(FileNotFoundError):
        load_series(CASE, str(tmp_path))
    assert cached_row(CASE, str(tmp_path)) is None


# -- the course's copied folders -------------------------------------------------------


def test_an_unreadable_stamp_is_a_miss_and_the_folder_is_copied_again(tmp_path):
    source = tmp_path / "src"
    source.mkdir()
    (source / "a.txt").write_text("a")
    target = tmp_path / "copy"
    assert storage.copy_tree(source, target, "v1")
    assert not storage.copy_tree(source, target, "v1")
    (target / ".stamp").write_bytes(b"\xff\xfe v1")  # not UTF-8
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert storage.copy_tree(source, target, "v1")
    assert len(_cache_warnings(caught)) == 1
    assert (target / ".stamp").read_text() == "v1" and (target / "a.txt").read_text() == "a"


# -- the surrogate and its validation --------------------------------------------------


def test_a_truncated_surrogate_is_identified_again(
    surrogate, surrogate_cache, tmp_path, monkeypatch
):
    from agecharge_edu.plant.dfn import DFN
    from agecharge_edu.surrogate.identification import identify

    (source,) = surrogate_cache.glob("surrogate-paper-*.npz")
    monkeypatch.setenv("AGECHARGE_CACHE", str(tmp_path))
    path = tmp_path / source.name
    path.write_bytes(source.read_bytes()[:1000])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        again = identify(DFN(), kind="paper")
    found = _cache_warnings(caught)
    assert len(found) == 1 and str(path) in str(found[0].message)
    assert (tmp_path / (source.name + ".corrupt")).read_bytes() == source.read_bytes()[:1000]
    assert again.fingerprint == surrogate.fingerprint
    for name in ("A", "B", "C", "D", "soc_grid", "h_grid", "residual_std"):
        assert np.array_equal(getattr(again, name), getattr(surrogate, name)), name
    assert again.loss_correction == surrogate.loss_correction
    with np.load(path) as fresh, np.load(source) as clean_arrays:  # the same file again
        assert set(fresh.files) >= set(clean_arrays.files)
        for name in clean_arrays.files:
            assert np.array_equal(fresh[name], clean_arrays[name]), name
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # read back now: no warning, no identification
        assert identify(DFN(), kind="paper").fingerprint == surrogate.fingerprint


def test_a_garbled_validation_entry_is_set_aside_and_validated_again(
    surrogate, tmp_path, monkeypatch
):
    from agecharge_edu.surrogate import validation

    monkeypatch.setenv("AGECHARGE_CACHE", str(tmp_path))
    monkeypatch.setattr(validation, "_ERROR_RANGES", {})
    first = validation.cached_error_range(surrogate)
    (path,) = (tmp_path / "validation").glob("errors-*.json")
    text = path.read_text()
    path.write_text(text[: len(text) // 2])
    monkeypatch.setattr(validation, "_ERROR_RANGES", {})  # a new process
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        again = validation.cached_error_range(surrogate)
    assert again == first
    found = _cache_warnings(caught)
    assert len(found) == 1 and str(path) in str(found[0].message)
    assert (path.parent / (path.name + ".corrupt")).read_text() == text[: len(text) // 2]


def test_zipfile_errors_are_what_a_truncated_npz_raises(tmp_path):
    """The reason today's readers stop: numpy passes zipfile's BadZipFile through."""
    path = tmp_path / "a.npz"
    np.savez(path, x=np.arange(100.0))
    path.write_bytes(path.read_bytes()[:50])
    with pytest.raises(zipfile.BadZipFile):
        np.load(path)
    json_path = tmp_path / "a.json"
    json_path.write_text(json.dumps({"status": "ok"})[:5])
    with pytest.raises(json.JSONDecodeError), open(json_path) as fh:
        json.load(fh)
