"""The optional parts of mav-igc (pyproject's optional-dependencies) and what says they
are missing: `design` (cvxpy, clarabel: `mav-igc design`) and `plots` (matplotlib).

`require(extra, what)` raises `MissingExtraError` (one line naming the extra and the pip
command; the CLI exits 1) when a module of the extra cannot be imported; `missing(extra)`
names the first such module (None: all there). `extra_of(module)` maps a module name a
`ModuleNotFoundError` carries to its extra, so an import deep in a command says the same.
"""

from __future__ import annotations

import importlib.util

__all__ = ["EXTRAS", "MissingExtraError", "require", "missing", "extra_of", "install_hint"]

EXTRAS = {"design": ("cvxpy", "clarabel"), "plots": ("matplotlib",)}


class MissingExtraError(Exception):
    """A command needs an extra that is not installed."""


def install_hint(extra: str) -> str:
    return f"pip install 'mav-igc[{extra}]'"


def missing(extra: str) -> str | None:
    for module in EXTRAS[extra]:
        try:
            if importlib.util.find_spec(module) is None:
                return module
        except (ImportError, ValueError):
            return module
    return None


def extra_of(module: str | None) -> str | None:
    top = (module or "").split(".")[0]
    return next((e for e, mods in EXTRAS.items() if top in mods), None)


def require(extra: str, what: str) -> None:
    module = missing(extra)
    if module is not None:
        raise MissingExtraError(f"{what} needs the {extra} extra ({module} is not installed): "
                                f"{install_hint(extra)}")
