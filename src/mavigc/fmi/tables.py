"""Typed reading of a parsed TOML document, every problem one line naming file and key.

`Reader(path)` checks tables and values of a scenario or campaign file::

    reader.table(data, "environment", allowed)      # unknown keys refused
    reader.number(data, "wind_speed", "environment.wind_speed", 0.0, nonneg=True)

and raises `TableError` (an InputError: exit code 2 at the CLI) with the message
``<file>: key '<key>': <what>``. `Setter` puts a component's FMU parameters from its
scenario section's keys, remembering which key set each (for later messages). Standard
library only.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from mavigc.fmi.errors import InputError

__all__ = ["Reader", "Setter", "TableError", "show"]


class TableError(InputError):
    """A key of a document has a wrong value (names the file and the key)."""


def show(v: Any) -> str:
    """`v` for a message: repr, or the type and the first characters of a table or list."""
    return repr(v) if not isinstance(v, (dict, list)) else type(v).__name__ + " " + repr(v)[:40]


class Reader:
    """Reads values of the document of `path`; `error` is the exception class raised."""

    def __init__(self, path: Path | str, error: type[InputError] = TableError):
        self.path = Path(path)
        self.error = error

    def err(self, key: str, what: str) -> InputError:
        return self.error(f"{self.path}: key '{key}': {what}")

    def table(self, data: Any, key: str, allowed: set[str]) -> dict:
        if not isinstance(data, dict):
            raise self.err(key, f"expected a table, got {show(data)}")
        unknown = sorted(set(data) - set(allowed))
        if unknown:
            full = f"{key}.{unknown[0]}" if key else unknown[0]
            raise self.err(full, f"unknown key (allowed: {', '.join(sorted(allowed))})")
        return data

    def number(self, data: dict, key: str, full: str, default: Any = ..., positive=False,
               nonneg=False, at_most: float | None = None) -> float:
        if key not in data:
            if default is ...:
                raise self.err(full, "missing")
            return default
        v = data[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.err(full, f"expected a number, got {show(v)}")
        if not math.isfinite(v):
            raise self.err(full, f"expected a finite number, got {v}")
        if positive and v <= 0:
            raise self.err(full, f"expected a number > 0, got {v}")
        if nonneg and v < 0:
            raise self.err(full, f"expected a number >= 0, got {v}")
        if at_most is not None and v > at_most:
            raise self.err(full, f"expected at most {at_most:g}, got {v:g}")
        return float(v)

    def integer(self, data: dict, key: str, full: str, lo: int, hi: int,
                default: Any = ...) -> int:
        if key not in data:
            if default is ...:
                raise self.err(full, "missing")
            return default
        v = data[key]
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise self.err(full, f"expected an integer in [{lo}, {hi}], got {show(v)}")
        return v

    def string(self, data: dict, key: str, full: str, default: Any = ...) -> str:
        if key not in data:
            if default is ...:
                raise self.err(full, "missing")
            return default
        v = data[key]
        if not isinstance(v, str):
            raise self.err(full, f"expected a string, got {show(v)}")
        return v

    def choice(self, data: dict, key: str, full: str, choices: tuple[str, ...],
               default: Any = ...) -> str:
        v = self.string(data, key, full, default)
        if v not in choices:
            raise self.err(full, f"expected one of {', '.join(map(repr, choices))}, got {v!r}")
        return v

    def vector(self, data: dict, key: str, full: str, n: int, positive=False,
               nonneg=False) -> tuple[float, ...]:
        v = data[key]
        if not isinstance(v, list) or len(v) != n or not all(
                isinstance(x, int | float) and not isinstance(x, bool) for x in v):
            raise self.err(full, f"expected a list of {n} numbers, got {show(v)}")
        if not all(math.isfinite(x) for x in v):
            raise self.err(full, f"expected finite numbers, got {v}")
        if positive and not all(x > 0 for x in v):
            raise self.err(full, f"expected numbers > 0, got {v}")
        if nonneg and not all(x >= 0 for x in v):
            raise self.err(full, f"expected numbers >= 0, got {v}")
        return tuple(float(x) for x in v)

    def boolean(self, data: dict, key: str, full: str, default: bool) -> bool:
        v = data.get(key, default)
        if not isinstance(v, bool):
            raise self.err(full, f"expected true or false, got {show(v)}")
        return v


class Setter:
    """Sets FMU parameters from a section's keys into `params`, refusing one also given
    in `[<role>.parameters]`; `keys` maps each parameter set to the key that set it."""

    def __init__(self, reader: Reader, role: str, data: dict, params: dict):
        self.reader, self.role, self.params, self.keys = reader, role, params, {}
        given = data.get("parameters", {})
        self.given = set(given) if isinstance(given, dict) else set()

    def __call__(self, name: str, value, key: str, default: bool = False) -> None:
        """Set parameter `name` from key `key` (relative to the section, or a top-level
        key given as "/h_ref"). default: a derived value that an explicit
        `[<role>.parameters]` entry overrides silently."""
        if name in self.given:
            if default:
                return  # a derived default never overrides an explicit FMU parameter
            raise self.reader.err(f"{self.role}.parameters.{name}",
                                  f"set by '{self.full(key)}'; give it once")
        self.params[name] = value
        self.keys[name] = self.full(key)

    def full(self, key: str) -> str:
        return key[1:] if key.startswith("/") else f"{self.role}.{key}"
