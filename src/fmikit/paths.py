"""Output-path checks done before any work, so a bad --out costs nothing and says why.

Host-side helpers of the CLI commands (standard library only, as all of fmikit)."""

from __future__ import annotations

from pathlib import Path

from fmikit.errors import OutputPathError

__all__ = ["check_file_out", "check_dir_out"]


def _parents_are_folders(path: Path, option: str) -> None:
    for parent in path.parents:
        if parent.exists() and not parent.is_dir():
            raise OutputPathError(f"{option} {path}: {parent} is a file, not a folder")


def check_file_out(path: Path | str, option: str = "--out") -> Path:
    """`path` can be written as a file: not a folder, no file in the way above it."""
    path = Path(path)
    _parents_are_folders(path, option)
    if path.is_dir():
        raise OutputPathError(f"{option} {path}: is a folder, expected a file name")
    return path


def check_dir_out(path: Path | str, option: str = "--out") -> Path:
    """`path` can be used as an output folder: not a file, no file in the way above it."""
    path = Path(path)
    _parents_are_folders(path, option)
    if path.exists() and not path.is_dir():
        raise OutputPathError(f"{option} {path}: is a file, expected a folder")
    return path
