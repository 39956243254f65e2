"""Output-path checks done before any work, so a bad --out costs nothing and says why.

Each check refuses, with one `OutputPathError` line naming the option and the path: a file
in the way (above the path, or the path itself of the wrong kind), a name longer than the
file system allows (including the temporary siblings our atomic writers make next to it:
`reserve` characters), and a place we cannot write (a read-only file system, /sys, no
permission). Writability is probed by creating and removing an empty folder in the
nearest existing folder, so nothing is left on disk.

Host-side helpers of the CLI commands (standard library only, as all of mavigc.fmi)."""

from __future__ import annotations

import errno
import os
import tempfile
from pathlib import Path

from mavigc.fmi.errors import OutputPathError

__all__ = ["check_file_out", "check_dir_out", "check_writable", "name_max"]

_PATH_MAX = 4096  # Linux; os.pathconf gives the same where it answers


def _show(path: Path) -> str:
    from mavigc.fmi.datafile import show_path

    return show_path(path)


def _kind(path: Path, option: str) -> str | None:
    """'dir', 'file', 'other' or None (missing); OutputPathError for a name too long."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return None
    except NotADirectoryError:
        return None  # a file above it: reported by _parents_are_folders
    except OSError as exc:
        if exc.errno == errno.ENAMETOOLONG:
            raise OutputPathError(f"{option} {_show(path)}: the name is too long for the file "
                                  f"system ({len(str(path))} characters)") from None
        raise OutputPathError(f"{option} {_show(path)}: cannot use it ({exc.strerror})"
                              ) from None
    import stat

    return "dir" if stat.S_ISDIR(st.st_mode) else "file" if stat.S_ISREG(st.st_mode) \
        else "other"


def name_max(folder: Path | str) -> int:
    """The longest file name [bytes] the file system of `folder` (existing) allows."""
    try:
        return int(os.pathconf(folder, "PC_NAME_MAX"))
    except (OSError, ValueError):
        return 255


def _nearest_existing(path: Path, option: str) -> Path:
    for p in [path, *path.parents]:
        if _kind(p, option) == "dir":
            return p
    return Path.cwd()


def _check_lengths(path: Path, option: str, reserve: int) -> None:
    """Every name of `path` that does not exist yet fits the file system (the last one
    with `reserve` more characters), and so does the whole path."""
    full = Path(os.path.abspath(path))
    if len(os.fsencode(str(full))) + reserve >= _PATH_MAX:
        raise OutputPathError(f"{option} {_show(path)}: the path is too long for the file "
                              f"system ({len(str(full))} characters, at most "
                              f"{_PATH_MAX - 1 - reserve})")
    base = _nearest_existing(full, option)
    limit = name_max(base)
    for p in [full, *full.parents]:
        if p == base:
            break
        extra = reserve if p == full else 0
        n = len(os.fsencode(p.name))
        if n + extra > limit:
            raise OutputPathError(
                f"{option} {_show(path)}: the name {_show(p.name)!r} is too long for the file "
                f"system ({n} bytes; at most {limit - extra} here"
                + (f", as {extra} are needed for the temporary sibling" if extra else "")
                + ")")


def check_writable(path: Path | str, option: str = "--out",
                   shown: Path | str | None = None) -> Path:
    """We can create files and folders at `path`: probed in the nearest existing folder of
    `path` and its parents (an empty folder made and removed there). `shown`: the path
    the user gave, for the message (default `path`)."""
    path = Path(path)
    base = _nearest_existing(path, option)
    try:
        probe = tempfile.mkdtemp(prefix=".mav-igc-probe-", dir=base)
    except OSError as exc:
        raise OutputPathError(f"{option} {_show(shown or path)}: cannot write in "
                              f"{_show(base)} ({exc.strerror or exc})") from None
    os.rmdir(probe)
    return path


def _parents_are_folders(path: Path, option: str) -> None:
    for parent in path.parents:
        kind = _kind(parent, option)
        if kind is not None and kind != "dir":
            raise OutputPathError(f"{option} {_show(path)}: {_show(parent)} is a file, not a "
                                  "folder")


def check_file_out(path: Path | str, option: str = "--out", reserve: int = 16) -> Path:
    """`path` can be written as a file: not a folder, no file in the way above it, a name
    the file system takes (with `reserve` characters for a temporary sibling), in a place
    we can write."""
    path = Path(path)
    _parents_are_folders(path, option)
    if _kind(path, option) == "dir":
        raise OutputPathError(f"{option} {_show(path)}: is a folder, expected a file name")
    _check_lengths(path, option, reserve)
    check_writable(path.parent, option, shown=path)
    return path


def check_dir_out(path: Path | str, option: str = "--out", reserve: int = 0,
                  replace: bool = False) -> Path:
    """`path` can be used as an output folder: not a file, no file in the way above it, a
    name the file system takes, writable. replace=True: the folder is written as a
    temporary sibling (its name `reserve` characters longer) and renamed over `path`, so
    its parent must be writable too."""
    path = Path(path)
    _parents_are_folders(path, option)
    kind = _kind(path, option)
    if kind is not None and kind != "dir":
        raise OutputPathError(f"{option} {_show(path)}: is a file, expected a folder")
    _check_lengths(path, option, reserve)
    check_writable(path, option)
    if replace:
        check_writable(path.parent, option, shown=path)
    return path
