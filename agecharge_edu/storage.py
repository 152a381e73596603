"""Files: the one atomic writer, the one cache reader, and the cache folders.

Every file the package writes goes through :func:`atomic_write` (a temporary file
renamed over the destination: an interrupted run leaves the old file or the new one).
Every cache entry is read back through :func:`read_cached`: a damaged entry is a miss,
moved aside to ``<name>.corrupt`` with a :class:`CacheEntryWarning`, so a damaged file
never stops a run.
"""

from __future__ import annotations

import errno
import os
import tempfile
import warnings
import zipfile

from agecharge_edu._version import __version__
from agecharge_edu.config import cache_root

__all__ = [
    "CORRUPT_SUFFIX",
    "VERSION_SUFFIX",
    "CacheEntryWarning",
    "DiskFullError",
    "atomic_write",
    "cache_dir",
    "copy_tree",
    "load_npz",
    "read_cached",
    "record_version",
    "replace_tree",
    "set_aside",
    "stage_dir",
    "write_text",
]

#: The suffix a damaged cache entry is moved aside with (``surrogate-....npz.corrupt``).
CORRUPT_SUFFIX = ".corrupt"

#: The suffix of the file beside a cache entry naming the version that wrote it.
VERSION_SUFFIX = ".version"

#: The errors of a write that found no room: no space, a file-size limit, a quota.
_FULL = frozenset({errno.ENOSPC, errno.EFBIG, errno.EDQUOT})


class DiskFullError(OSError):
    """A write found no room in its folder (``ENOSPC``, ``EFBIG``, ``EDQUOT``)."""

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
        The destination, in an existing folder.
    write : callable
        ``write(tmp)`` writes the content to the temporary path ``tmp`` (a ``str``).
    suffix : str
        The temporary file's suffix (e.g. ``".tmp.npz"``).

    Raises
    ------
    DiskFullError
        The write found no room; the destination is left as it was.
    """
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=suffix)
    except OSError as exc:
        if exc.errno in _FULL:
            raise _no_room(exc, path, folder) from exc
        raise
    try:  # from here an interrupt (Ctrl-C) removes the temporary file
        os.close(fd)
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
    """Copy the folder ``source`` to ``target`` (whole) unless it has the same ``stamp``.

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
    if read_cached(os.path.join(target, ".stamp"), _read_utf8) == stamp:
        return False  # an unreadable stamp is a miss: set aside, then copied again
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
    """A fresh, empty staging folder beside the folder ``target``, for :func:`replace_tree`.

    Parameters
    ----------
    target : str or os.PathLike
        The folder to be written; its parent must exist.

    Returns
    -------
    str
        The staging folder's path (``.NAME.XXXXXX`` beside ``target``).
    """
    parent, name = os.path.split(os.path.abspath(os.fspath(target)))
    return tempfile.mkdtemp(prefix=f".{name}.", dir=parent)


def replace_tree(staging, target) -> None:
    """Put the complete folder ``staging`` in the place of ``target`` (never half-written).

    Parameters
    ----------
    staging : str or os.PathLike
        A folder beside ``target`` (:func:`stage_dir`).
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
    """A cache folder: ``folder`` if given, else the cache root joined with ``parts``.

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


class CacheEntryWarning(UserWarning):
    """A cache entry could not be read or failed its check: it was moved aside."""


def read_cached(path, load, check=None, also=()):
    """A cache entry read back, or None on a miss (absent, unreadable or failing ``check``).

    An entry that ``load`` cannot read (any exception) or that ``check`` rejects is
    first moved aside (:func:`set_aside`).

    Parameters
    ----------
    path : str or os.PathLike
        The entry's file.
    load : callable
        ``load(path)`` returns the entry's value (``path`` a ``str``).
    check : callable, optional
        ``check(value)`` returns None for a good entry, else the reason (``str``).
    also : sequence of str or os.PathLike
        Other files of the same entry, moved aside with it when it is damaged.

    Returns
    -------
    object or None
        ``load(path)``, or None on a miss.

    Warns
    -----
    CacheEntryWarning
        When the entry is damaged, naming it and where it was moved.

    Examples
    --------
    >>> import json, os, tempfile, warnings
    >>> def load(path):
    ...     with open(path, encoding="utf-8") as fh:
    ...         return json.load(fh)
    >>> path = os.path.join(tempfile.mkdtemp(), "row.json")
    >>> read_cached(path, load) is None  # absent: a plain miss
    True
    >>> with open(path, "w") as fh:
    ...     _ = fh.write('{"status": "o')  # a truncated entry
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     read_cached(path, load) is None
    True
    >>> [w.category.__name__ for w in caught], os.path.exists(path + ".corrupt")
    (['CacheEntryWarning'], True)
    """
    path = os.fspath(path)
    if not os.path.lexists(path):
        return None
    try:
        value = load(path)
        reason = None if check is None else check(value)
    except FileNotFoundError:
        return None  # removed between the look and the read (a concurrent clear)
    except Exception as exc:  # any failure to read is a damaged entry
        reason = f"{type(exc).__name__}: {exc}"
    if reason is None:
        return value
    set_aside(path, str(reason), also)
    return None


def set_aside(path, reason: str, also=()) -> str:
    """Move a damaged cache entry aside to ``<name>.corrupt`` and warn once.

    Parameters
    ----------
    path : str or os.PathLike
        The damaged entry (it need not exist any more).
    reason : str
        What is wrong with it, for the warning.
    also : sequence of str or os.PathLike
        Files of the same entry to move aside with it.

    Returns
    -------
    str
        The ``.corrupt`` path of ``path``.

    Warns
    -----
    CacheEntryWarning
        Naming ``path``, ``reason`` and the copy kept.
    """
    path = os.fspath(path)
    kept = path + CORRUPT_SUFFIX
    moved, stuck = [], None
    for name in (path, *map(os.fspath, also)):
        try:
            os.replace(name, name + CORRUPT_SUFFIX)
            moved.append(name)
        except FileNotFoundError:
            pass  # already moved by a concurrent reader, or never there
        except OSError as exc:  # e.g. a read-only folder: the rewrite will tell
            stuck = stuck or f"{os.path.basename(name)} could not be moved aside ({exc})"
    others = [os.path.basename(name) for name in moved if name != path]
    where = f"it was moved aside to {os.path.basename(kept)}" if path in moved else stuck
    warnings.warn(
        f"cache entry {path} cannot be used ({reason}); {where or 'it is gone'}"
        + (f" (with {', '.join(others)})" if others else "")
        + " and will be recomputed",
        CacheEntryWarning,
        stacklevel=3,
    )
    return kept


def load_npz(path) -> dict:
    """The arrays of an ``.npz`` file, every member's CRC checked first (no pickles).

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    dict
        ``{name: ndarray}``.

    Raises
    ------
    zipfile.BadZipFile
        If a member's CRC does not match (or the archive is not a zip).
    """
    import numpy as np

    with zipfile.ZipFile(path) as archive:
        bad = archive.testzip()
    if bad is not None:
        raise zipfile.BadZipFile(f"member {bad!r} fails its CRC check")
    with np.load(path, allow_pickle=False) as data:
        return {name: data[name] for name in data.files}


def _version_path(path) -> str:
    """The file naming the version of the cache entry ``path``: ``<stem>.version``."""
    return os.path.splitext(os.fspath(path))[0] + VERSION_SUFFIX


def record_version(path) -> bool:
    """Write the package version beside the cache entry ``path``, for ``agecharge-edu cache``.

    Parameters
    ----------
    path : str or os.PathLike
        The cache entry just written.

    Returns
    -------
    bool
        Whether it was written (a failure leaves an entry of unknown version).
    """
    try:
        write_text(_version_path(path), __version__)
    except OSError:
        return False
    return True


def _read_utf8(path) -> str:
    with open(path, encoding="utf-8") as fh:
        return fh.read()
