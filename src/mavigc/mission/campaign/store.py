"""A campaign's files on disk: whole-file writes and the rows of runs.jsonl."""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

__all__ = ["read_rows", "write_atomic", "write_via"]


def write_atomic(path: Path, text: str | bytes) -> None:
    """Write `path` whole or not at all (a temporary file, then a rename). An OSError
    (a full disk) names `path`, not the temporary file."""
    def write(tmp: Path) -> None:
        with open(tmp, "wb" if isinstance(text, bytes) else "w",
                  **({} if isinstance(text, bytes) else {"encoding": "utf-8"})) as f:
            f.write(text)

    write_via(path, write)


def write_via(path: Path, write: Callable[[Path], None]) -> None:
    """`write(tmp)` fills a temporary file next to `path`, which then replaces `path` in
    one rename: `path` is whole or untouched. An OSError names `path`; the temporary is
    removed on any failure."""
    try:
        fd, name = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, str(path)) from None
    os.close(fd)
    tmp = Path(name)
    try:
        write(tmp)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise OSError(exc.errno, exc.strerror, str(path)) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _lost_connection(row: dict) -> bool:
    """A row written for a run cut off by a lost Dask scheduler (before issue 22 such runs
    were recorded as "crashed"): not a result; the run is done again."""
    reason = str(row.get("reason") or "")
    return row.get("status") == "crashed" and reason.startswith("Dask task failed:") and (
        "scheduler-connection-lost" in reason or "ClosedClientError" in reason)


def read_rows(path: Path, keep_track: bool = False) -> Iterator[dict]:
    """The rows of a runs.jsonl, first row per index; a torn or bad line is skipped, and so
    is a run cut off by a lost Dask scheduler (`_lost_connection`)."""
    seen: set[int] = set()
    if not path.is_file():
        return
    with open(path, encoding="utf-8") as f:
        for line in f:
            if not line.endswith("\n"):
                break  # torn last line
            try:
                row = json.loads(line)
                idx = int(row["index"])
            except (ValueError, KeyError, TypeError):
                continue
            if idx in seen or _lost_connection(row):
                continue
            seen.add(idx)
            if not keep_track:
                row.pop("track", None)
            yield row
