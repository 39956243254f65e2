"""A campaign's files on disk: whole-file writes and the rows of runs.jsonl."""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

__all__ = ["read_rows", "write_atomic"]


def write_atomic(path: Path, text: str) -> None:
    """Write `path` whole or not at all (a temporary file, then a rename)."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def read_rows(path: Path, keep_track: bool = False) -> Iterator[dict]:
    """The rows of a runs.jsonl, first row per index; a torn or bad line is skipped."""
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
            if idx in seen:
                continue
            seen.add(idx)
            if not keep_track:
                row.pop("track", None)
            yield row
