"""Files are written atomically, and the environment's settings live in one place."""

import os
import stat

import pytest

from agecharge_edu import config
from agecharge_edu.storage import DiskFullError, atomic_write, cache_dir, write_text


def test_an_interrupted_write_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "table.csv"
    write_text(path, "old\n")

    def half(tmp):
        with open(tmp, "w") as fh:
            fh.write("ne")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_write(path, half)
    assert path.read_text() == "old\n"
    assert os.listdir(tmp_path) == ["table.csv"]


def test_a_write_that_finds_no_room_names_the_folder_and_leaves_nothing(tmp_path):
    """A real EFBIG: this process's file-size limit (RLIMIT_FSIZE; CPython ignores
    SIGXFSZ, so the write fails with OSError) lowered below the file's size."""
    resource = pytest.importorskip("resource")
    path = tmp_path / "table.csv"
    write_text(path, "old\n")
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (4096, hard))
    try:
        with pytest.raises(DiskFullError, match=f"cannot write table.csv in {tmp_path}: .*free"):
            write_text(path, "x" * 100_000)
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
    assert path.read_text() == "old\n" and os.listdir(tmp_path) == ["table.csv"]


def test_the_error_of_a_full_disk_keeps_its_cause(tmp_path):
    import errno

    def full(tmp):
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(DiskFullError, match="its disk is full") as info:
        atomic_write(tmp_path / "a.npz", full)
    assert info.value.errno == errno.ENOSPC and isinstance(info.value, OSError)
    assert isinstance(info.value.__cause__, OSError) and info.value.__cause__.errno == errno.ENOSPC
    assert os.listdir(tmp_path) == []


def test_a_written_file_has_the_usual_permissions(tmp_path):
    umask = os.umask(0o022)
    try:
        write_text(tmp_path / "a.txt", "x")
    finally:
        os.umask(umask)
    assert stat.S_IMODE(os.stat(tmp_path / "a.txt").st_mode) == 0o644  # not mkstemp's 0600


def test_the_cache_folder_follows_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("AGECHARGE_CACHE", str(tmp_path / "c"))
    assert cache_dir("sweep", create=False) == str(tmp_path / "c" / "sweep")
    assert not (tmp_path / "c").exists()
    assert (
        cache_dir("sweep") == str(tmp_path / "c" / "sweep") and (tmp_path / "c" / "sweep").is_dir()
    )
    assert cache_dir("sweep", folder=tmp_path / "mine") == str(tmp_path / "mine")


def test_quick_mode_is_set_for_a_block_and_restored(monkeypatch):
    monkeypatch.delenv("AGECHARGE_QUICK", raising=False)
    with config._quick_mode():
        assert config._is_quick() and os.environ["AGECHARGE_QUICK"] == "1"
        with config._quick_mode(False):
            assert not config._is_quick()
        assert config._is_quick()
    assert "AGECHARGE_QUICK" not in os.environ


def test_the_figures_folder_defaults_to_the_repository(monkeypatch, tmp_path):
    monkeypatch.delenv("AGECHARGE_FIGURES", raising=False)
    assert (config.figures_dir() / "pareto.csv").exists()
    monkeypatch.setenv("AGECHARGE_FIGURES", str(tmp_path))
    assert config.figures_dir() == tmp_path


def test_without_a_folder_beside_the_package_the_clone_is_found_from_the_working_directory(
    monkeypatch, tmp_path
):
    """A regular install (the package in site-packages) run from a clone, or a lecture's
    kernel in the clone's lectures/, still finds the committed figures."""
    monkeypatch.delenv("AGECHARGE_FIGURES", raising=False)
    site = tmp_path / "site-packages" / "agecharge_edu"
    site.mkdir(parents=True)
    monkeypatch.setattr(config, "__file__", str(site / "config.py"))
    clone = tmp_path / "clone"
    (clone / "figures").mkdir(parents=True)
    (clone / "lectures").mkdir()
    monkeypatch.chdir(clone)
    assert config.figures_dir() == clone / "figures"
    monkeypatch.chdir(clone / "lectures")
    assert config.figures_dir() == clone / "figures"
    monkeypatch.chdir(tmp_path)
    assert config.figures_dir() == tmp_path / "site-packages" / "figures"  # none: as before


def test_a_kernel_draws_inline_in_the_mode_asked(monkeypatch):
    monkeypatch.setenv("MPLBACKEND", "Agg")
    env = config.kernel_environment(True)
    assert env["MPLBACKEND"] == config._INLINE_BACKEND and env["AGECHARGE_QUICK"] == "1"
    assert os.environ["MPLBACKEND"] == "Agg"  # this process is left alone
    assert config.kernel_environment(False)["AGECHARGE_QUICK"] == "0"


def test_a_kernel_runs_its_blas_on_one_thread_unless_told_otherwise(monkeypatch):
    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    monkeypatch.setenv("OMP_NUM_THREADS", "3")
    env = config.kernel_environment(True)
    assert env["OPENBLAS_NUM_THREADS"] == "1" and env["MKL_NUM_THREADS"] in (
        "1",
        os.environ.get("MKL_NUM_THREADS"),
    )
    assert env["OMP_NUM_THREADS"] == "3"  # what the user set is kept


def test_a_folder_is_copied_whole_once_per_stamp(tmp_path):
    from agecharge_edu.storage import copy_tree

    source = tmp_path / "source"
    (source / "sub").mkdir(parents=True)
    (source / "sub" / "a.js").write_text("one")
    target = tmp_path / "site" / "assets"
    target.parent.mkdir()
    assert copy_tree(source, target, "v1") is True
    assert (target / "sub" / "a.js").read_text() == "one"
    (target / "stale.js").write_text("left by an older copy")
    assert copy_tree(source, target, "v1") is False  # up to date: untouched
    assert (target / "stale.js").exists()
    (source / "sub" / "a.js").write_text("two")
    assert copy_tree(source, target, "v2") is True  # a new stamp: a fresh, whole copy
    assert (target / "sub" / "a.js").read_text() == "two" and not (target / "stale.js").exists()
    assert sorted(p.name for p in target.parent.iterdir()) == ["assets"]  # nothing left over
    with pytest.raises(FileNotFoundError):
        copy_tree(tmp_path / "missing", target, "v3")
    assert (target / "sub" / "a.js").read_text() == "two"  # a failed copy keeps the old one
    assert sorted(p.name for p in target.parent.iterdir()) == ["assets"]
