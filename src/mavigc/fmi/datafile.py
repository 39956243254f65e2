"""Reading our data files (scenarios, plant and supervisor data, gain files, campaigns).

The components' data files are `{value, unit, source}` tables with one reader,
`read_entries` (what each entry must be: an `Entry`). One reader for every file a user
hands us, so each way a file can be wrong gives the same one-line `FileReadError` naming the
file (exit code 2 at the CLI; fmi2Error with the text
inside an FMU), never a traceback:

    missing, a folder, not a regular file (a FIFO, a device), unreadable (permissions),
    a name too long for the file system, larger than `MAX_BYTES`, not UTF-8 (the byte,
    its offset and line), not valid TOML / JSON (the parser's line and column).

What the document holds (keys, types, units) is the caller's to check; its messages name
the key. Standard library only: shipped inside every FMU that reads a data file.
"""

from __future__ import annotations

import errno
import json
import math
import os
import stat
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mavigc.fmi.errors import FileReadError, InputError

__all__ = ["MAX_BYTES", "read_bytes", "read_text", "read_toml", "read_json", "show_path",
           "FileReadError", "DataFileError", "Entry", "UNIT_SCALE", "UNIT_SI", "read_entries"]

#: the largest data file we read [bytes]; ours are a few kB (a scenario, a gain file)
MAX_BYTES = 16 * 1024 * 1024


def show_path(path: Path | str, limit: int = 160) -> str:
    """`path` for a one-line message: whole up to `limit` characters, else its start and
    end around the number of characters left out."""
    text = str(path)
    if len(text) <= limit:
        return text
    keep = (limit - 20) // 2
    return f"{text[:keep]}...({len(text) - 2 * keep} characters)...{text[-keep:]}"


def _os_error(path: Path, what: str, exc: OSError) -> FileReadError:
    where = show_path(path)
    if exc.errno == errno.ENOENT:
        return FileReadError(f"{where}: {what} not found")
    if exc.errno == errno.EISDIR:
        return FileReadError(f"{where}: {what} is a folder, expected a file")
    if exc.errno == errno.ENOTDIR:
        return FileReadError(f"{where}: {what} not found (a part of the path is a file, "
                             "not a folder)")
    if exc.errno == errno.ENAMETOOLONG:
        return FileReadError(f"{where}: {what}: the file name is too long for the file "
                             f"system ({len(str(path))} characters)")
    return FileReadError(f"{where}: cannot read {what} ({exc.strerror or exc})")


def read_bytes(path: Path | str, what: str = "file") -> bytes:
    """The bytes of the regular file `path` (at most `MAX_BYTES`); `what` names it in
    messages ("scenario file", "gain file", ...)."""
    path = Path(path)
    try:
        st = os.stat(path)
        if stat.S_ISDIR(st.st_mode):
            raise FileReadError(f"{show_path(path)}: {what} is a folder, expected a file")
        if not stat.S_ISREG(st.st_mode):
            raise FileReadError(f"{show_path(path)}: {what} is not a regular file")
        if st.st_size > MAX_BYTES:
            raise FileReadError(f"{show_path(path)}: {what} is {st.st_size} bytes, more than "
                                f"the {MAX_BYTES} a data file may have")
        with open(path, "rb") as f:
            data = f.read(MAX_BYTES + 1)
    except OSError as exc:
        raise _os_error(path, what, exc) from None
    if len(data) > MAX_BYTES:  # grew while we read it
        raise FileReadError(f"{show_path(path)}: {what} is more than {MAX_BYTES} bytes")
    return data


def decode(data: bytes, path: Path | str, what: str = "file") -> str:
    """UTF-8 text of `data` (a leading byte-order mark is dropped); FileReadError naming
    the first bad byte, its offset and line."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise FileReadError(f"{show_path(path)}: {what} is not UTF-8 text (byte "
                            f"0x{data[exc.start]:02x} at offset {exc.start}, line {line})"
                            ) from None


def read_text(path: Path | str, what: str = "file") -> str:
    """The UTF-8 text of `path` (see `read_bytes`, `decode`)."""
    return decode(read_bytes(path, what), path, what)


def parse_toml(text: str, path: Path | str, what: str = "file") -> dict[str, Any]:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise FileReadError(f"{show_path(path)}: {what} is not valid TOML ({exc})") from None


def read_toml(path: Path | str, what: str = "file") -> dict[str, Any]:
    """The parsed TOML document of `path`."""
    return parse_toml(read_text(path, what), path, what)


def read_json(path: Path | str, what: str = "file") -> Any:
    """The parsed JSON document of `path` (NaN and Infinity are read as Python's json
    reads them: the caller's checks name the key that holds one)."""
    text = read_text(path, what)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise FileReadError(f"{show_path(path)}: {what} is not valid JSON ({exc.msg} at "
                            f"line {exc.lineno} column {exc.colno})") from None
    except (ValueError, RecursionError) as exc:
        raise FileReadError(f"{show_path(path)}: {what} is not valid JSON ({exc})") from None


# ----------------------------------------------------------------- {value, unit, source}
KNOT = 1852.0 / 3600.0  # [m/s] international knot
FOOT = 0.3048  # [m] international foot

#: unit -> factor to SI (radians for angles) of a converted entry ("1", "" : plain numbers)
UNIT_SCALE: dict[str, float] = {
    "1": 1.0, "": 1.0, "s": 1.0, "ms": 1e-3, "m": 1.0, "ft": FOOT, "m/s": 1.0, "kt": KNOT,
    "1/s": 1.0, "rad": 1.0, "deg": math.pi / 180.0, "rad/s": 1.0,
    "deg/s": math.pi / 180.0, "deg/h": math.pi / 180.0 / 3600.0,
}


#: unit -> the SI unit it converts to (what `Entry.si` accepts)
UNIT_SI: dict[str, str] = {
    "1": "1", "": "1", "s": "s", "ms": "s", "m": "m", "ft": "m", "m/s": "m/s", "kt": "m/s",
    "1/s": "1/s", "rad": "rad", "deg": "rad", "rad/s": "rad/s", "deg/s": "rad/s",
    "deg/h": "rad/s",
}


class DataFileError(InputError):
    """A data file's entry is malformed (names the file and the key)."""


@dataclass(frozen=True)
class Entry:
    """What one `{value, unit, source}` entry of a data file must be.

    unit: the one unit the file must give, the value taken as it is; None: any unit of
        `UNIT_SCALE`, the value converted to SI (an int with unit "1" stays an int).
    si: with unit None, only the units that convert to this SI unit ("rad": rad or deg).
    text: the value may be text (kept as is) or, with `flag`, true/false.
    section: the [section] holding the key in a sectioned file (None: top level).
    """

    unit: str | None = None
    si: str | None = None
    text: bool = False
    flag: bool = False
    section: str | None = None


def read_entries(doc: Mapping[str, Any], origin: str, schema: Mapping[str, Entry],
                 optional_fields: tuple[str, ...] = (), skip: tuple[str, ...] = ()
                 ) -> dict[str, Any]:
    """The entries `schema` names, exactly these, from a parsed data file `doc`.

    Every entry is a table ``key = {value = ..., unit = "...", source = "..."}`` (plus the
    `optional_fields`), at the top level or in its `Entry.section`; top-level tables named
    in `skip` (a "meta" section) are ignored. Returns key -> value (SI). Raises
    `DataFileError` with one line ``<origin>: key '<key>': <what>`` for an unknown section
    or key, a missing key or field, a value of the wrong kind, a non-finite number, a unit
    other than the one required (or unknown) and an empty source.
    """
    sections = {e.section for e in schema.values() if e.section is not None}
    values: dict[str, Any] = {}

    def take(key: str, item: Any, section: str | None) -> None:
        full = f"{section}.{key}" if section else key
        if key not in schema or schema[key].section != section:
            raise DataFileError(f"{origin}: key '{full}': unknown key")
        values[key] = _value(origin, full, item, schema[key], optional_fields)

    for name, item in doc.items():
        if name in skip:
            continue
        if name in sections:
            if not isinstance(item, dict):
                raise DataFileError(f"{origin}: [{name}] must be a table")
            for key, entry in item.items():
                take(key, entry, name)
        elif sections and (not isinstance(item, dict) or "value" not in item):
            raise DataFileError(f"{origin}: unknown section [{name}]")
        else:
            take(name, item, None)
    missing = [k for k in schema if k not in values]
    if missing:
        sec = schema[missing[0]].section
        full = f"{sec}.{missing[0]}" if sec else missing[0]
        more = f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""
        raise DataFileError(f"{origin}: missing key '{full}'{more}")
    return {k: values[k] for k in schema}


def _value(origin: str, full: str, entry: Any, spec: Entry, optional: tuple[str, ...]):
    where = f"{origin}: key '{full}'"
    if not isinstance(entry, dict) or set(entry) - {"value", "unit", "source", *optional}:
        raise DataFileError(f"{where}: expected {{value = ..., unit = '...', source = '...'}}")
    for need in ("value", "unit", "source"):
        if need not in entry:
            raise DataFileError(f"{where}: missing '{need}'")
    value, unit = entry["value"], entry["unit"]
    if (isinstance(value, bool) and spec.flag) or (isinstance(value, str) and spec.text):
        out = value
    elif isinstance(value, bool) or not isinstance(value, int | float):
        raise DataFileError(f"{where}: value must be a number, got {value!r}")
    elif not math.isfinite(value):
        raise DataFileError(f"{where}: value must be finite, got {value!r}")
    elif spec.unit is not None:
        if unit != spec.unit:
            raise DataFileError(f"{where}: unit must be '{spec.unit}', got '{unit}'")
        out = float(value)
    elif unit not in UNIT_SCALE:
        raise DataFileError(f"{where}: unknown unit {unit!r} (known: "
                            f"{', '.join(u for u in UNIT_SCALE if u)})")
    elif spec.si is not None and UNIT_SI[unit] != spec.si:
        fits = [u for u, si in UNIT_SI.items() if si == spec.si and u]
        raise DataFileError(f"{where}: unit must be one of {', '.join(map(repr, fits))}, got "
                            f"{unit!r}")
    else:
        out = value if isinstance(value, int) and unit in ("1", "") else \
            float(value) * UNIT_SCALE[unit]
    if not str(entry["source"]).strip():
        raise DataFileError(f"{where}: empty source")
    return out
