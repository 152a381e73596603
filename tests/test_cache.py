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
from agecharge_edu._version import __version__
from agecharge_edu.studies.sweep import Case, cached_row, load_series, run_case

#: Two cheap cases (CC-CV charges close to the shortest it can reach, 41 min: each is a
#: fraction of a second, and the damaged one is computed again in most tests): the one
#: damaged, and a neighbour whose entry must stay untouched.
CASE = Case("cccv", "i_min=0", 50.0, None, 100)
OTHER = Case("cccv", "i_min=0", 55.0, None, 100)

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
@pytest.mark.parametrize("suffix", [".json", ".npz"], ids=["row", "series"])
@FAST
@given(fraction=st.floats(0.0, 1.0, exclude_max=True))
def test_a_sweep_entry_truncated_at_any_byte_heals(clean, suffix, fraction):
    size = (clean[0] / (CASE.key() + suffix)).stat().st_size
    _rerun_damaged(clean, suffix, lambda p: _truncate(p, int(fraction * size)))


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


def test_run_cases_goes_on_past_a_truncated_row(clean, tmp_path):
    """The path ``agecharge-edu reproduce`` takes: the sweep runs on, and its rows are
    the clean run's (it stopped with a JSONDecodeError before)."""
    from agecharge_edu.studies.sweep import run_cases

    source, rows, _ = clean
    folder = shutil.copytree(source, tmp_path / "sweep")
    _truncate(folder / (OTHER.key() + ".json"), 10)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        got = run_cases([CASE, OTHER], jobs=1, cache_dir=str(folder), progress=False)
    assert all(_same_row(a, rows[c]) for a, c in zip(got, (CASE, OTHER), strict=True))
    assert len(_cache_warnings(caught)) == 1
    assert (folder / (OTHER.key() + ".json.corrupt")).exists()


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


def test_a_series_found_damaged_when_viewed_is_recomputed_with_its_row(clean, tmp_path):
    """``view`` (the figures, the explorer) reads the series after the run: damaged
    then, it is set aside with its row (FileNotFoundError, as for a case never run),
    and the next run computes the case again, to the same numbers."""
    from agecharge_edu.studies.sweep import view

    source, rows, series = clean
    folder = shutil.copytree(source, tmp_path / "sweep")
    _truncate(folder / (CASE.key() + ".npz"), 1000)
    with pytest.warns(storage.CacheEntryWarning) as caught, pytest.raises(FileNotFoundError):
        view(CASE, str(folder))
    assert len(caught) == 1 and (folder / (CASE.key() + ".json.corrupt")).exists()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing left to warn about: a plain miss
        assert _same_row(run_case(CASE, str(folder)), rows[CASE])
    assert _same_series(load_series(CASE, str(folder)), series[CASE])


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
    assert (tmp_path / source.name.replace(".npz", ".version")).read_text() == __version__
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # read back now: no warning, no identification
        assert identify(DFN(), kind="paper").fingerprint == surrogate.fingerprint


def test_a_garbled_validation_entry_is_set_aside_and_validated_again(
    surrogate, tmp_path, monkeypatch
):
    from agecharge_edu.surrogate import validation

    monkeypatch.setenv("AGECHARGE_CACHE", str(tmp_path))
    first = validation.cached_error_range(surrogate)
    (path,) = (tmp_path / "validation").glob("errors-*.json")
    text = path.read_text()
    path.write_text(text[: len(text) // 2])  # read from disk at every call, as a new process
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


# -- the reader itself -----------------------------------------------------------------


def _load_json(path):
    with open(path, encoding="utf-8") as fh:
        return json.load(fh)


def _raises(exc):
    def load(path):
        raise exc

    return load


def test_an_absent_entry_is_a_plain_miss(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert storage.read_cached(tmp_path / "none.json", _load_json) is None
    assert list(tmp_path.iterdir()) == []


def test_a_good_entry_is_read_and_left_alone(tmp_path):
    path = tmp_path / "row.json"
    path.write_text('{"status": "ok"}')
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert storage.read_cached(path, _load_json, lambda row: None) == {"status": "ok"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["row.json"]


@pytest.mark.parametrize(
    "error",
    [
        zipfile.BadZipFile("File is not a zip file"),
        EOFError("No data left in file"),
        json.JSONDecodeError("Expecting value", "", 0),
        UnicodeDecodeError("utf-8", b"\xff", 0, 1, "invalid start byte"),
        PermissionError("denied"),
        KeyError("soc_grid"),
        ValueError("Object arrays cannot be loaded when allow_pickle=False"),
        __import__("pickle").UnpicklingError("invalid load key"),
        SyntaxError("source code string cannot contain null bytes"),
    ],
    ids=lambda e: type(e).__name__,
)
def test_an_entry_that_cannot_be_read_is_moved_aside_with_one_warning(tmp_path, error):
    path = tmp_path / "entry.npz"
    path.write_bytes(b"damaged")
    with pytest.warns(storage.CacheEntryWarning) as caught:
        assert storage.read_cached(path, _raises(error)) is None
    assert len(caught) == 1
    message = str(caught[0].message)
    assert str(path) in message and type(error).__name__ in message and "recomputed" in message
    assert not path.exists() and (tmp_path / "entry.npz.corrupt").read_bytes() == b"damaged"


def test_an_entry_that_fails_its_check_is_moved_aside_and_an_old_corrupt_overwritten(tmp_path):
    path = tmp_path / "row.json"
    (tmp_path / "row.json.corrupt").write_text("an older damaged copy")
    path.write_text('{"status": 3}')
    with pytest.warns(storage.CacheEntryWarning, match="no status") as caught:
        got = storage.read_cached(
            path, _load_json, lambda row: None if isinstance(row["status"], str) else "no status"
        )
    assert got is None and len(caught) == 1
    assert (tmp_path / "row.json.corrupt").read_text() == '{"status": 3}'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["row.json.corrupt"]


def test_a_check_that_raises_is_a_failed_check(tmp_path):
    path = tmp_path / "row.json"
    path.write_text("[]")
    with pytest.warns(storage.CacheEntryWarning, match="TypeError"):
        assert storage.read_cached(path, _load_json, lambda row: row["status"]) is None


@pytest.mark.parametrize("interrupt", [KeyboardInterrupt, SystemExit])
def test_an_interrupt_while_reading_is_not_caught_and_moves_nothing(tmp_path, interrupt):
    path = tmp_path / "row.json"
    path.write_text('{"status": "ok"}')
    with pytest.raises(interrupt):
        storage.read_cached(path, _raises(interrupt()))
    assert path.read_text() == '{"status": "ok"}' and not (tmp_path / "row.json.corrupt").exists()


def test_load_npz_refuses_a_changed_byte_that_numpy_alone_reads_as_other_numbers(tmp_path):
    """A changed bit in a compressed member can decompress to other numbers without an
    error from ``numpy.load`` (the member's CRC is not checked when the read stops at
    the array's end); :func:`storage.load_npz` checks every CRC first."""
    import io

    path = tmp_path / "a.npz"
    clean = np.linspace(0.0, 1.0, 1000)
    np.savez_compressed(path, x=clean)
    data = path.read_bytes()
    silent = []
    for at in range(len(data)):
        for bit in (0x04, 0x10):
            changed = bytearray(data)
            changed[at] ^= bit
            try:
                with np.load(io.BytesIO(bytes(changed))) as loose:
                    if not np.array_equal(loose["x"], clean):
                        silent.append(bytes(changed))
            except Exception:  # numpy saw it: not the case looked for
                pass
    assert silent  # numpy alone reads some damaged archives as other numbers
    for changed in silent:
        path.write_bytes(changed)
        with pytest.raises(zipfile.BadZipFile):
            storage.load_npz(path)


def test_a_version_file_that_cannot_be_written_fails_nothing(tmp_path):
    assert storage.record_version(tmp_path / "row.json")
    assert (tmp_path / "row.version").read_text() == __version__
    assert not storage.record_version(tmp_path / "no-such-folder" / "row.json")


# -- the cache command -------------------------------------------------------------------


@pytest.fixture()
def filled(clean, tmp_path):
    """A cache folder: the clean sweep, a surrogate-like file, a validation entry, a
    corrupt entry, an entry of an older version, one of an unknown version, and a file
    that is not the package's."""
    root = tmp_path / "cache"
    sweep = shutil.copytree(clean[0], root / "sweep")
    (root / "surrogate-paper-0123456789abcdef0123.npz").write_bytes(b"x" * 2000)
    (root / "surrogate-paper-0123456789abcdef0123.version").write_text(__version__)
    (root / "surrogate-scheduled-aaaaaaaaaaaaaaaaaaaa.npz").write_bytes(b"x" * 10)
    (root / "validation").mkdir()
    (root / "validation" / "errors-bbbbbbbbbbbbbbbbbbbb.json").write_text("{}")
    (root / "validation" / "errors-bbbbbbbbbbbbbbbbbbbb.version").write_text("0.9.0")
    (sweep / "cccccccccccccccccccc.json.corrupt").write_text('{"sta')
    (sweep / "dddddddddddddddddddd.json").write_text("{}")
    (sweep / "dddddddddddddddddddd.version").write_text("0.9.0")
    (root / "notes.txt").write_text("mine")
    return root


def test_the_cache_lists_what_it_holds_by_version(filled):
    from agecharge_edu import cache

    entries = cache.cache_entries(filled)
    groups = [e.group for e in entries]
    assert groups.count("surrogate") == 2 and groups.count("sweep") == 3
    assert groups.count("validation") == 1 and groups.count("corrupt") == 1
    assert [e.label for e in entries if e.group == "other"] == ["notes.txt"]
    versions = {e.label: e.version for e in entries if e.group == "sweep"}
    assert versions[CASE.key()] == versions[OTHER.key()] == __version__  # written by run_case
    assert versions["dddddddddddddddddddd"] == "0.9.0"
    text = cache.describe(entries, filled)
    assert f"Cache folder: {filled}" in text and "Total size: " in text
    assert "paper      surrogate-paper-0123456789abcdef0123.npz  2.0 kB" in text
    assert f"version {__version__} (this one): 2" in text and "version 0.9.0: 1" in text
    assert "version unknown (counts as older)" in text
    assert "sweep/cccccccccccccccccccc.json.corrupt" in text and "notes.txt" in text


def test_is_older_compares_versions_as_numbers():
    from agecharge_edu.cache import _is_older

    assert _is_older("0.9.0", "0.10.0") and not _is_older("0.10.0", "0.10.0")
    assert not _is_older("0.11.0", "0.10.0") and _is_older(None, "0.10.0")


def _cli(argv, capsys):
    from agecharge_edu.cli import main

    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's usage errors
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


def test_the_cache_command_prints_the_folder_and_its_entries(filled, capsys, monkeypatch):
    monkeypatch.setenv("AGECHARGE_CACHE", str(filled))
    code, out, _ = _cli(["cache"], capsys)
    assert code == 0 and f"Cache folder: {filled}" in out and "Sweep cases: 3" in out
    assert _cli(["cache", "--cache", str(filled)], capsys)[1] == out
    assert (filled / "notes.txt").exists()  # listing changes nothing


def test_clear_older_than_version_keeps_this_versions_entries(filled, capsys):
    code, out, _ = _cli(
        ["cache", "--cache", str(filled), "--clear", "--older-than-version"], capsys
    )
    assert code == 0 and "Removing the entries older than version" in out and "Removed " in out
    left = sorted(str(p.relative_to(filled)) for p in filled.rglob("*") if p.is_file())
    kept = [f"sweep/{case.key()}.{ext}" for case in (CASE, OTHER) for ext in ("json", "npz")]
    kept += [f"sweep/{case.key()}.version" for case in (CASE, OTHER)]
    kept += ["surrogate-paper-0123456789abcdef0123.npz"]
    kept += ["surrogate-paper-0123456789abcdef0123.version", "notes.txt"]
    assert left == sorted(kept)


def test_clear_corrupt_removes_only_the_corrupt_entries(filled, capsys):
    code, out, _ = _cli(["cache", "--cache", str(filled), "--clear-corrupt"], capsys)
    assert code == 0 and "Removed 1 files" in out
    assert (
        not list(filled.rglob("*.corrupt"))
        and (filled / "sweep" / "dddddddddddddddddddd.json").exists()
    )


def test_clear_removes_every_entry_of_the_package_and_nothing_else(filled, capsys):
    code, out, _ = _cli(["cache", "--cache", str(filled), "--clear"], capsys)
    assert code == 0 and "Removing every entry of the package:" in out
    assert sorted(p.name for p in filled.rglob("*")) == ["notes.txt"]
    code, out, _ = _cli(["cache", "--cache", str(filled)], capsys)
    assert code == 0 and "Other files" in out and "Sweep cases" not in out
    assert _cli(["cache", "--cache", str(filled / "new")], capsys)[1].count("does not exist yet")


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--older-than-version"], "argument --older-than-version: only with --clear"),
        (["--clear", "--clear-corrupt"], "argument --clear-corrupt: not allowed with"),
        (["--cache", "FILE"], "argument --cache: "),
    ],
)
def test_bad_cache_arguments_exit_2_naming_the_argument(argv, message, tmp_path, capsys):
    (tmp_path / "FILE").write_text("x")
    argv = [str(tmp_path / "FILE") if a == "FILE" else a for a in argv]
    code, out, err = _cli(["cache", *argv], capsys)
    assert code == 2 and message in err and "Traceback" not in err and out == ""


def test_a_cache_variable_naming_a_file_is_a_clear_error(tmp_path, capsys, monkeypatch):
    (tmp_path / "FILE").write_text("x")
    monkeypatch.setenv("AGECHARGE_CACHE", str(tmp_path / "FILE"))
    code, _, err = _cli(["cache", "--clear"], capsys)
    assert code == 2 and "AGECHARGE_CACHE" in err and "is a file" in err
    assert (tmp_path / "FILE").read_text() == "x"
