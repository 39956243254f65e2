"""The one list of mav-igc's components and the roles they play.

Adding a component is one folder under `mavigc/components/` (with its `component.py`,
docs/develop.md "Adding a component") plus one line in `COMPONENTS`. The builds
(`mav-igc build`, pythonfmu and native), the roles and their contracts, the default
wiring and stepping order, the scenario sections and the docs tables all derive from here.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from types import MappingProxyType

__all__ = ["COMPONENTS", "ROLES", "Role", "component", "components", "default_component",
           "of_role"]


@dataclass(frozen=True)
class Role:
    """A slot of a mission's system.

    name: the role ("plant", "controller", ...), also the component's name in a System.
    optional: a scenario may leave it out (then the mission flies without it: calm air,
        perfect sensors).
    onboard: flight software: it reads what the sensors measure when sensors are present
        (the supervisor and the controller), not the plant's truth.
    """

    name: str
    optional: bool = False
    onboard: bool = False


#: the roles, in the default stepping order (Gauss-Seidel: each reads the latest outputs,
#: so the plant flies in the wind sampled at t_k and the flight software reads the
#: sensors' samples at t_k)
ROLES: tuple[Role, ...] = (
    Role("environment", optional=True),
    Role("sensors", optional=True),
    Role("supervisor", onboard=True),
    Role("controller", onboard=True),
    Role("plant"),
)

#: the components (folders of mavigc/components); the first of each role is its default
COMPONENTS: tuple[str, ...] = (
    "plant",
    "igc",
    "supervisor",
    "environment",
    "sensors",
    "baseline",
)


@cache
def components() -> Mapping[str, object]:
    """name -> `mavigc.fmi.unit.ComponentUnit` of every registered component."""
    units = {}
    for name in COMPONENTS:
        unit = importlib.import_module(f"mavigc.components.{name}.component").COMPONENT
        if unit.name != name:
            raise RuntimeError(f"mavigc/components/{name}/component.py describes {unit.name!r}")
        if unit.role not in {r.name for r in ROLES}:
            raise RuntimeError(f"component {name!r}: unknown role {unit.role!r}")
        units[name] = unit
    return MappingProxyType(units)


def component(name: str):
    """The registered component `name` (KeyError naming the known ones)."""
    units = components()
    if name not in units:
        raise KeyError(f"no component {name!r} (components: {', '.join(units)})")
    return units[name]


def of_role(role: str) -> tuple:
    """The registered components that can play `role`, the default first."""
    return tuple(u for u in components().values() if u.role == role)


def default_component(role: str):
    """The component a mission flies in `role` unless the scenario names another."""
    return of_role(role)[0]


def role(name: str) -> Role:
    """The `Role` called `name`."""
    return next(r for r in ROLES if r.name == name)
