"""Files: the one atomic writer, and the cache folders.

Every file the package writes (trajectories, charge results, surrogates, sweep rows,
figures, ``pareto.csv``, the course's pages) goes through :func:`atomic_write`: it
is written to a temporary file in the destination folder and renamed over the
destination, so an interrupted run leaves either the old file or the new one, never
half of one.
"""

from __future__ import annotations

import errno
import os
import tempfile

from agecharge_edu.config import cache_root

__all__ = [
    "DiskFullError",
    "atomic_write",
    "cache_dir",
    "copy_tree",
    "replace_tree",
    "stage_dir",
    "write_text",
]

#: The errors of a write that found no room: no space, a file-size limit, a quota.
_FULL = frozenset({errno.ENOSPC, errno.EFBIG, errno.EDQUOT})


class DiskFullError(OSError):
    """A write found no room in its folder (no space left, a file-size limit or a disk
    quota: ``ENOSPC``, ``EFBIG``, ``EDQUOT``). Its message names the folder and says to
    free space; :func:`atomic_write` raises it with the original error as
    ``__cause__``, having removed its temporary file."""

    def __str__(self):
        return str(self.strerror)


def _no_room(exc: OSError, path: str, folder: str) -> DiskFullError:
    why = {
        errno.ENOSPC: "its disk is full",
        errno.EFBIG: "the file-size limit (ulimit -f) is reached",
        errno.EDQUOT: "the disk quota is exceeded",
    }[exc.errno]
    return DiskFullError(
        exc.errno,
        f"cannot write {os.path.basename(path)} in {folder}: {why}; free space there "
        "(or choose another folder) and rerun: the files already written are kept",
    )


def atomic_write(path, write, suffix: str = ".tmp") -> None:
    """Write a file atomically: ``write(tmp)`` fills a temporary path, then it is renamed.

    Parameters
    ----------
    path : str or os.PathLike
        The destination. Its folder must exist.
    write : callable
        Called with the temporary file's path (a ``str``); it writes the content there.
    suffix : str
        The temporary file's suffix (e.g. ``".tmp.npz"`` for writers that add an
        extension otherwise).

    Notes
    -----
    The file gets the permissions a newly created file would (``0666`` less the
    umask), not ``mkstemp``'s ``0600``. On any exception the temporary file is
    removed and the destination is left as it was; a write that finds no room (a full
    disk, a file-size limit, a quota) raises :class:`DiskFullError`, naming the folder.
    """
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=suffix)
    except OSError as exc:
        if exc.errno in _FULL:
            raise _no_room(exc, path, folder) from exc
        raise
    os.close(fd)
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        write(tmp)
        os.replace(tmp, path)
    except BaseException as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError) and not isinstance(exc, DiskFullError) and exc.errno in _FULL:
            raise _no_room(exc, path, folder) from exc
        raise


def write_text(path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (UTF-8)."""

    def write(tmp):
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)

    atomic_write(path, write)


def copy_tree(source, target, stamp: str) -> bool:
    """Copy the folder ``source`` to ``target``, unless ``target`` holds a copy made with
    the same ``stamp`` (a version, say). The copy is made in a fresh temporary folder
    beside ``target`` and renamed into place, so ``target`` is never half-copied, and
    two builds at once do not share a staging folder.

    Parameters
    ----------
    source, target : str or os.PathLike
        Folders; ``target``'s parent must exist.
    stamp : str
        Written to ``target/.stamp``.

    Returns
    -------
    bool
        Whether it copied (False: ``target`` was up to date).
    """
    import shutil

    target = os.path.abspath(os.fspath(target))
    mark = os.path.join(target, ".stamp")
    if os.path.isfile(mark):
        with open(mark, encoding="utf-8") as fh:
            if fh.read() == stamp:
                return False
    staging = stage_dir(target)
    try:
        shutil.copytree(source, staging, dirs_exist_ok=True)
        with open(os.path.join(staging, ".stamp"), "w", encoding="utf-8") as fh:
            fh.write(stamp)  # inside the staging folder: renamed with it, whole
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    replace_tree(staging, target)
    return True


def stage_dir(target) -> str:
    """A fresh, empty staging folder beside the folder ``target`` (same file system),
    for :func:`replace_tree` to rename into place once it is complete.

    Parameters
    ----------
    target : str or os.PathLike
        The folder to be written; its parent must exist.

    Returns
    -------
    str
        The staging folder's path (``.NAME.XXXXXX`` beside ``target``): two builds at
        once get two.
    """
    parent, name = os.path.split(os.path.abspath(os.fspath(target)))
    return tempfile.mkdtemp(prefix=f".{name}.", dir=parent)


def replace_tree(staging, target) -> None:
    """Put the complete folder ``staging`` in the place of ``target``: the old ``target``
    (if any) is moved aside, ``staging`` renamed to ``target``, then the old one removed,
    so ``target`` is never half-written: between the two renames it is briefly absent,
    otherwise it is the old folder or the new one, whole.

    Parameters
    ----------
    staging : str or os.PathLike
        A folder beside ``target`` (:func:`stage_dir`); removed if the rename fails.
    target : str or os.PathLike
        The folder to replace (need not exist).
    """
    import shutil

    staging = os.fspath(staging)
    target = os.path.abspath(os.fspath(target))
    parent, name = os.path.split(target)
    old = None
    try:
        if os.path.exists(target):  # moved aside, then removed once the new one is in
            old = tempfile.mkdtemp(prefix=f".{name}.old.", dir=parent)
            os.replace(target, os.path.join(old, name))
        os.replace(staging, target)
    except BaseException:
        if old is not None and not os.path.exists(target):  # put the old copy back
            os.replace(os.path.join(old, name), target)
        shutil.rmtree(staging, ignore_errors=True)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def cache_dir(*parts: str, folder=None, create: bool = True) -> str:
    """A cache folder: ``folder`` if given, else :func:`agecharge_edu.config.cache_root`
    joined with ``parts`` (e.g. ``cache_dir("sweep")``).

    Parameters
    ----------
    *parts : str
        Sub-folders of the cache root.
    folder : str or os.PathLike, optional
        Use this folder instead (a user's ``--cache``).
    create : bool
        Create the folder if it does not exist.
    """
    path = os.fspath(folder) if folder is not None else os.path.join(cache_root(), *parts)
    if create:
        os.makedirs(path, exist_ok=True)
    return path
