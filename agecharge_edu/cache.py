"""What the disk cache holds, and clearing it: the logic of ``agecharge-edu cache``.

The cache folder (:func:`agecharge_edu.config.cache_root`) holds the identified
surrogates (``surrogate-<kind>-<key>.npz``), the sweep's cases (``sweep/<key>.json``
and ``.npz``), the validation errors (``validation/errors-<key>.json``) and damaged
entries set aside (``<name>.corrupt``). ``<stem>.version`` beside an entry names the
package version that wrote it; an entry without one counts as older. Files that are not
the package's are listed and left alone.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass

from agecharge_edu._version import __version__
from agecharge_edu.config import cache_root
from agecharge_edu.storage import CORRUPT_SUFFIX, VERSION_SUFFIX

__all__ = [
    "CacheEntry",
    "cache_entries",
    "describe",
    "human_size",
    "remove",
    "select",
]

#: The kinds of entry, in the order of the listing, with their headings.
_GROUPS = {
    "surrogate": "Surrogates",
    "sweep": "Sweep cases",
    "validation": "Validation entries",
    "corrupt": "Corrupt entries (set aside; recomputed when next needed)",
    "temporary": "Temporary files (of writes that were interrupted, or are under way)",
    "other": "Other files (not the package's: left alone)",
}

_KEY = "[0-9a-f]{20}"
_PATTERNS = (  # (group, folder, file name): the file's stem names the entry
    ("surrogate", "", re.compile(rf"^surrogate-(?P<label>[a-z]+)-{_KEY}\.(npz|version)$")),
    ("sweep", "sweep", re.compile(rf"^(?P<label>{_KEY})\.(json|npz|version)$")),
    ("validation", "validation", re.compile(rf"^errors-(?P<label>{_KEY})\.(json|version)$")),
)
_TEMPORARY = re.compile(r"^tmp[^/]*\.tmp(\.npz)?$")  # storage.atomic_write's, left by a kill


@dataclass(frozen=True)
class CacheEntry:
    """One entry of the cache: the files of one surrogate, sweep case or validation run,
    or one single file.

    Attributes
    ----------
    group : str
        A key of ``_GROUPS``.
    label : str
        The surrogate's kind, the entry's key, or the file's path in the cache folder.
    files : tuple of str
        Its files' paths.
    size : int
        Their size [bytes].
    version : str or None
        The package version that wrote it, None when unknown.
    complete : bool
        False for a sweep case with a series but no row, or a version file alone.
    """

    group: str
    label: str
    files: tuple
    size: int
    version: str | None
    complete: bool = True

    @property
    def name(self) -> str:
        """The entry's main file name (not its ``.version``)."""
        names = sorted(os.path.basename(f) for f in self.files)
        return ([n for n in names if not n.endswith(VERSION_SUFFIX)] or names)[0]


def cache_entries(root=None) -> list:
    """Every entry of the cache folder ``root``, in the order of ``_GROUPS``.

    Parameters
    ----------
    root : str or os.PathLike, optional
        The cache folder; default :func:`agecharge_edu.config.cache_root`.

    Returns
    -------
    list of CacheEntry

    Raises
    ------
    NotADirectoryError
        If ``root`` is a file.
    """
    root = os.path.abspath(os.fspath(root if root is not None else cache_root()))
    if os.path.exists(root) and not os.path.isdir(root):
        raise NotADirectoryError(f"{root} is a file, not a cache folder")
    stems, singles = {}, []
    for folder, dirs, files in os.walk(root):
        dirs.sort()
        rel = os.path.relpath(folder, root).replace(os.sep, "/")
        rel = "" if rel == "." else rel
        for name in sorted(files):
            path = os.path.join(folder, name)
            for group, where, pattern in _PATTERNS:
                match = pattern.match(name)
                if match and rel == where:
                    stem = (group, match["label"], os.path.splitext(path)[0])
                    stems.setdefault(stem, []).append(path)
                    break
            else:
                if name.endswith(CORRUPT_SUFFIX):
                    group = "corrupt"
                elif _TEMPORARY.match(name):
                    group = "temporary"
                else:
                    group = "other"
                label = f"{rel}/{name}" if rel else name
                singles.append(CacheEntry(group, label, (path,), _size(path), None))
    entries = [_entry(group, label, stem, files) for (group, label, stem), files in stems.items()]
    order = list(_GROUPS)
    return sorted(entries + singles, key=lambda e: (order.index(e.group), e.label, e.files))


def _entry(group, label, stem, files) -> CacheEntry:
    version_file = stem + VERSION_SUFFIX
    main = [f for f in files if f != version_file]
    complete = bool(main) and (group != "sweep" or stem + ".json" in main)
    if not main:  # a version file whose entry is gone (removed by hand, or set aside)
        group, label = "other", os.path.basename(version_file)
    return CacheEntry(
        group,
        label,
        tuple(sorted(files)),
        sum(_size(f) for f in files),
        _version_of(version_file) if version_file in files else None,
        complete,
    )


def _size(path) -> int:
    try:
        return os.lstat(path).st_size
    except OSError:
        return 0


def _version_of(path):
    """The version a ``.version`` file names, None if it cannot be read."""
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read(100).strip()
    except (OSError, UnicodeDecodeError):
        return None
    return text if re.fullmatch(r"[0-9A-Za-z.+!-]+", text) else None


def _is_older(version, than: str = __version__) -> bool:
    """Whether ``version`` (None: unknown, older) is older than ``than`` (PEP 440)."""
    if version is None:
        return True
    if version == than:
        return False
    try:
        from packaging.version import InvalidVersion, Version
    except ImportError:  # pragma: no cover - packaging comes with pip
        return _numbers(version) < _numbers(than)
    try:
        return Version(version) < Version(than)
    except InvalidVersion:
        return _numbers(version) < _numbers(than)


def _numbers(version: str) -> tuple:
    return tuple(int(n) for n in re.findall(r"\d+", version))


def select(entries, older_than_version: bool = False, corrupt: bool = False) -> list:
    """The entries a clear removes.

    Parameters
    ----------
    entries : list of CacheEntry
    older_than_version : bool
        Only the package's entries of an older (or unknown) version.
    corrupt : bool
        Only the corrupt entries.

    Returns
    -------
    list of CacheEntry
        Never the other files (not the package's).
    """
    if corrupt:
        return [e for e in entries if e.group == "corrupt"]
    if older_than_version:
        kinds = ("surrogate", "sweep", "validation", "corrupt")
        return [e for e in entries if e.group in kinds and _is_older(e.version)]
    return [e for e in entries if e.group != "other"]


def remove(entries, root=None) -> tuple:
    """Remove the files of ``entries``, then the package's folders left empty.

    Parameters
    ----------
    entries : list of CacheEntry
    root : str or os.PathLike, optional
        The cache folder (kept); default :func:`agecharge_edu.config.cache_root`.

    Returns
    -------
    tuple of int
        ``(files, bytes)`` removed.
    """
    root = os.path.abspath(os.fspath(root if root is not None else cache_root()))
    count = size = 0
    for entry in entries:
        for path in entry.files:
            got = _size(path)
            try:
                os.remove(path)
            except FileNotFoundError:
                continue
            count, size = count + 1, size + got
    for _, folder, _ in _PATTERNS:
        if folder:
            try:
                os.rmdir(os.path.join(root, folder))
            except OSError:
                pass  # not empty (other files, or entries kept), or not there
    return count, size


def human_size(size: int) -> str:
    """A size in bytes as people read it: ``"512 B"``, ``"1.5 kB"``, ``"3.2 MB"``."""
    value = float(size)
    for unit in ("B", "kB", "MB", "GB"):
        if value < 1000.0 or unit == "GB":
            return f"{int(value)} {unit}" if unit == "B" else f"{value:.1f} {unit}"
        value /= 1000.0


def _version_label(version) -> str:
    if version is None:
        return "version unknown (counts as older)"
    return f"version {version}" + (" (this one)" if version == __version__ else "")


def describe(entries, root=None, details: bool = True, header: bool = True) -> str:
    """The listing ``agecharge-edu cache`` prints: the folder, its size, each group.

    Parameters
    ----------
    entries : list of CacheEntry
        Of :func:`cache_entries`.
    root : str or os.PathLike, optional
        The cache folder, for the heading.
    details : bool
        False: one line per group.
    header : bool
        False: the groups only (what a clear removes).

    Returns
    -------
    str
    """
    root = os.path.abspath(os.fspath(root if root is not None else cache_root()))
    files = sum(len(e.files) for e in entries)
    lines = [
        f"Cache folder: {root}" + ("" if os.path.isdir(root) else " (does not exist yet)"),
        f"Total size: {human_size(sum(e.size for e in entries))} in {files} files",
        f"Package version: {__version__}",
    ]
    lines = lines if header else []
    if not entries:
        lines.append("The cache is empty." if header else "nothing")
    for group, heading in _GROUPS.items():
        members = [e for e in entries if e.group == group]
        if not members:
            continue
        lines.append(f"{heading}: {len(members)}, {human_size(sum(e.size for e in members))}")
        if not details:
            continue
        if group == "surrogate":
            for e in members:
                lines.append(
                    f"  {e.label:<10} {e.name}  {human_size(e.size)}  {_version_label(e.version)}"
                )
        elif group in ("sweep", "validation"):
            by_version = {}
            for e in members:
                by_version.setdefault(e.version, []).append(e)
            ranked = sorted(by_version, key=lambda v: (v is None, _numbers(v or ""), v or ""))
            for version in ranked:
                group_of = by_version[version]
                unfinished = sum(not e.complete for e in group_of)
                note = f" ({unfinished} unfinished: a series without its row)" if unfinished else ""
                size = human_size(sum(e.size for e in group_of))
                lines.append(f"  {_version_label(version)}: {len(group_of)}, {size}{note}")
        else:
            for e in members:
                lines.append(f"  {e.label}  {human_size(e.size)}")
    return "\n".join(lines)
