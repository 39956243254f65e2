"""One writer per output: a lock held by every command that writes a result.

`hold(path, option)` takes an exclusive, non-blocking `flock` on ``.<name>.lock`` beside
`path` (the output folder or file) for as long as the block runs; a second command that
wants to write `path` meanwhile (`mav-igc run --out`, a campaign or its `--resume`,
`design --out`, `build --out`, `export-ssp --out`) is refused with one line naming the
path and the process that holds it (`OutputBusyError`, exit 2), before it does any work.

The lock lives beside the output, not in it: `run` replaces its folder as a whole by a
rename, and a fresh campaign folder must be empty. The file is removed when the block
ends; a holder killed with SIGKILL leaves it behind, unlocked (the kernel releases a
flock with the process): the next writer takes it over and removes it. A lock file that
was removed between our open and our flock is detected (inode check) and opened again.
Parent folders the lock had to create are removed again when they are still empty, so a
refused or failed command leaves nothing behind. Local file systems and NFS (Linux
emulates flock there with byte-range locks).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import sys
from collections.abc import Iterator
from pathlib import Path

from mavigc.fmi.errors import OutputPathError

__all__ = ["OutputBusyError", "hold", "lock_path", "remove_empty"]


class OutputBusyError(OutputPathError):
    """Another process is writing this output."""


def lock_path(path: Path | str) -> Path:
    path = Path(os.path.abspath(path))
    return path.with_name(f".{path.name}.lock")


def _holder(fd: int) -> str:
    try:
        text = os.pread(fd, 200, 0).decode("utf-8", "replace").strip()
    except OSError:
        text = ""
    return f" ({text})" if text else ""


@contextlib.contextmanager
def hold(path: Path | str, option: str = "--out", what: str | None = None) -> Iterator[Path]:
    """Hold the output lock of `path` for the block (module doc); yields the lock file.

    what: the writer, stored in the lock file for the message another writer gets
    (default: the command line of this process).
    """
    path = Path(path)
    lock = lock_path(path)
    made = [p for p in reversed(lock.parents) if not p.exists()]
    try:
        lock.parent.mkdir(parents=True, exist_ok=True)
        fd = _acquire(lock, path, option)
    except BaseException:
        remove_empty(made)
        raise
    try:
        me = what or " ".join([Path(sys.argv[0]).name, *sys.argv[1:]])[:150]
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"pid {os.getpid()}: {me}\n".encode(), 0)
        except OSError:
            pass  # the lock holds without its note (a full disk)
        yield lock
    finally:
        with contextlib.suppress(OSError):
            os.unlink(lock)  # while still held: nobody takes a lock we are removing
        os.close(fd)
        remove_empty(made)


def _acquire(lock: Path, path: Path, option: str) -> int:
    for _ in range(100):
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        except OSError as exc:
            why = ("the name is too long for the file system" if exc.errno == errno.ENAMETOOLONG
                   else exc.strerror or str(exc))
            raise OutputPathError(f"{option} {path}: cannot create its lock file {lock.name} "
                                  f"({why})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            who = _holder(fd)
            os.close(fd)
            raise OutputBusyError(f"{option} {path}: another mav-igc is writing it{who}; "
                                  f"wait until it ends or choose another {option}") from None
        except OSError as exc:  # a file system without locks: go on unlocked, say nothing
            if exc.errno in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS):
                return fd
            os.close(fd)
            raise
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(lock))
        except FileNotFoundError:
            same = False
        if same:
            return fd
        os.close(fd)  # the holder removed it between our open and our flock: again
    raise OutputBusyError(f"{option} {path}: its lock file {lock} keeps changing; is another "
                          "mav-igc starting and stopping on it?")


def remove_empty(folders: list[Path]) -> None:
    """Remove the folders a failed write created (deepest first), if still empty."""
    for p in reversed(folders):
        try:
            p.rmdir()
        except OSError:
            pass
