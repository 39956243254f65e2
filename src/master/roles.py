"""The three roles of a mission (plant, controller, supervisor) and their interfaces.

`ROLES` holds what each role must offer, copied from the FMU variable contract in
docs/develop.md. `check_role(interface, spec)` compares an FMU (the built one or a
replacement) against its role before anything runs and raises
`InterfaceMismatchError` with a readable, line-per-difference diff. Extra variables
in the FMU are allowed (they are simply not connected).

`DEFAULT_CONNECTIONS` is the built-in wiring of the three roles and
`DEFAULT_ORDER` the default stepping order (supervisor, controller, plant).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from master.errors import InterfaceMismatchError
from master.system import Connection, Interface

__all__ = [
    "Expected",
    "RoleSpec",
    "ROLES",
    "DEFAULT_CONNECTIONS",
    "DEFAULT_ORDER",
    "interface_diff",
    "check_role",
]


@dataclass(frozen=True)
class Expected:
    """One variable a role must have."""

    type: str
    causality: str
    unit: str | None = None


@dataclass(frozen=True)
class RoleSpec:
    """Role name, default FMU file name, expected variables and step [s]."""

    role: str
    fmu_name: str
    variables: Mapping[str, Expected]
    step: float | None = 0.02
    required_parameters: tuple[str, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        object.__setattr__(self, "variables", MappingProxyType(dict(self.variables)))


def _r(causality: str, unit: str | None) -> Expected:
    return Expected("Real", causality, unit)


def _i(causality: str) -> Expected:
    return Expected("Integer", causality, None)


_PLANT = {
    "elevator_cmd": _r("input", "rad"),
    "rudder_cmd": _r("input", "rad"),
    "thrust_cmd": _r("input", "N"),
    "wind_north": _r("input", "m/s"),
    "wind_east": _r("input", "m/s"),
    "wind_down": _r("input", "m/s"),
    **{n: _r("output", "m") for n in ("north", "east", "h", "gps_north", "gps_east")},
    **{n: _r("output", "m/s") for n in ("u", "v", "w", "airspeed")},
    **{n: _r("output", "rad/s") for n in ("p", "q", "r")},
    **{n: _r("output", "rad") for n in
       ("phi", "theta", "psi", "alpha", "beta", "elevator", "rudder")},
    "thrust": _r("output", "N"),
    "sat_time_elevator": _r("output", "s"),
    "sat_time_rudder": _r("output", "s"),
    "sat_time_thrust": _r("output", "s"),
}

_SUPERVISOR = {
    "gps_north": _r("input", "m"),
    "gps_east": _r("input", "m"),
    "psi": _r("input", "rad"),
    "miss_distance": _r("output", "m"),
    "rho": _r("output", "rad"),
    "range": _r("output", "m"),
    "mode": _i("output"),
    "phi_ref": _r("output", "rad"),
    "waypoint_index": _i("output"),
    "mission_complete": Expected("Boolean", "output"),
    "n_reached": _i("output"),
    "n_infeasible": _i("output"),
    "n_missed": _i("output"),
    "last_event": _i("output"),
    "waypoints": Expected("String", "parameter"),
    "r_t": _r("parameter", "m"),
}

_CONTROLLER = {
    "q": _r("input", "rad/s"),
    "p": _r("input", "rad/s"),
    "r": _r("input", "rad/s"),
    "theta": _r("input", "rad"),
    "phi": _r("input", "rad"),
    "h": _r("input", "m"),
    "miss_distance": _r("input", "m"),
    "mode": _i("input"),
    "phi_ref": _r("input", "rad"),
    "h_ref": _r("input", "m"),
    "elevator_cmd": _r("output", "rad"),
    "rudder_cmd": _r("output", "rad"),
    "thrust_cmd": _r("output", "N"),
    "gain_file": Expected("String", "parameter"),
}

ROLES: Mapping[str, RoleSpec] = MappingProxyType({
    "plant": RoleSpec("plant", "MavPlant", _PLANT),
    "controller": RoleSpec("controller", "IgcController", _CONTROLLER),
    "supervisor": RoleSpec("supervisor", "WaypointSupervisor", _SUPERVISOR),
})

DEFAULT_ORDER: tuple[str, ...] = ("supervisor", "controller", "plant")

DEFAULT_CONNECTIONS: tuple[Connection, ...] = tuple(
    Connection.parse(a, b)
    for a, b in [
        ("plant.gps_north", "supervisor.gps_north"),
        ("plant.gps_east", "supervisor.gps_east"),
        ("plant.psi", "supervisor.psi"),
        ("plant.q", "controller.q"),
        ("plant.theta", "controller.theta"),
        ("plant.h", "controller.h"),
        ("plant.p", "controller.p"),
        ("plant.r", "controller.r"),
        ("plant.phi", "controller.phi"),
        ("supervisor.miss_distance", "controller.miss_distance"),
        ("supervisor.mode", "controller.mode"),
        ("supervisor.phi_ref", "controller.phi_ref"),
        ("controller.elevator_cmd", "plant.elevator_cmd"),
        ("controller.rudder_cmd", "plant.rudder_cmd"),
        ("controller.thrust_cmd", "plant.thrust_cmd"),
    ]
)


def interface_diff(interface: Interface, spec: RoleSpec, step: float | None = None) -> list[str]:
    """Differences between an FMU's interface and its role, one readable line each.

    step: the step the system will use for this role [s]; compared against the FMU's
    DefaultExperiment stepSize when both are known.
    """
    lines: list[str] = []
    for name, exp in spec.variables.items():
        var = interface.variables.get(name)
        want = f"{exp.causality} {exp.type} [{exp.unit or '-'}]"
        if var is None:
            lines.append(f"- {name}: missing (role '{spec.role}' expects {want})")
            continue
        got = f"{var.causality} {var.type} [{var.unit or '-'}]"
        problems = []
        if var.causality != exp.causality:
            problems.append("causality")
        if var.type != exp.type:
            problems.append("type")
        if exp.unit is not None and var.unit != exp.unit:
            problems.append("unit")
        if problems:
            lines.append(f"~ {name}: expected {want}, got {got} ({', '.join(problems)} differ)")
    want_step = step if step is not None else spec.step
    if want_step is not None and interface.step is not None:
        if abs(interface.step - want_step) > 1e-12:
            lines.append(
                f"~ step: role '{spec.role}' runs at {want_step} s, FMU DefaultExperiment "
                f"stepSize is {interface.step} s"
            )
    return lines


def check_role(interface: Interface, spec: RoleSpec, step: float | None = None,
               where: str = "") -> None:
    """Raise `InterfaceMismatchError` (one-line message + diff) if the FMU does not fit."""
    diff = interface_diff(interface, spec, step)
    if diff:
        prefix = f"{where}: " if where else ""
        raise InterfaceMismatchError(
            f"{prefix}{interface.path} does not fit role '{spec.role}' "
            f"({len(diff)} difference(s)): " + "; ".join(diff),
            diff,
        )
