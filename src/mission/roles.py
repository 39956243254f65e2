"""The roles of a mission (plant, controller, supervisor) and how they are wired.

Each role is what one of our components declares (`plant.interface`, `controller.interface`,
`supervisor.interface`: the one definition of each interface): a replacement FMU must offer
every input and output of the role's declaration with the same causality, type and unit,
plus the parameters a scenario sets for that role (`waypoints`, `r_t`, `gain_file`).
`check_role(interface, spec)` compares an FMU (the built one or a replacement) against its
role before anything runs and raises `InterfaceMismatchError` with a readable,
line-per-difference diff. Extra variables in the FMU are allowed (they are simply not
connected).

`DEFAULT_CONNECTIONS` is the built-in wiring of the three roles and `DEFAULT_ORDER` the
default stepping order (supervisor, controller, plant).

Two roles are optional (`OPTIONAL_ROLES`): "environment" (wind into the plant) and
"sensors" (between the plant's truth and the supervisor and controller). A mission without
them is wired and ordered exactly as before; `default_connections(roles)` and
`default_order(roles)` give the wiring and order of any set of roles.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from controller.interface import DECLARATION as CONTROLLER
from environment.interface import DECLARATION as ENVIRONMENT
from fmikit.component import Declaration, Stepper
from master.system import Connection, Interface
from mission.errors import InterfaceMismatchError
from plant.interface import DECLARATION as PLANT
from sensors.interface import DECLARATION as SENSORS
from sensors.interface import TRUTH as SENSOR_TRUTH
from sensors.params import CHANNELS as SENSOR_CHANNELS
from supervisor.interface import DECLARATION as SUPERVISOR

__all__ = [
    "Expected",
    "RoleSpec",
    "ROLES",
    "DEFAULT_CONNECTIONS",
    "DEFAULT_ORDER",
    "OPTIONAL_ROLES",
    "SENSED",
    "default_connections",
    "default_order",
    "interface_diff",
    "check_role",
    "role_of",
]


@dataclass(frozen=True)
class Expected:
    """One variable a role must have."""

    type: str
    causality: str
    unit: str | None = None


@dataclass(frozen=True)
class RoleSpec:
    """Role name, default FMU file name, expected variables, step [s] and our stepper."""

    role: str
    fmu_name: str
    variables: Mapping[str, Expected]
    step: float | None = 0.02
    stepper_path: str = ""  # "package.module:NAME" of our in-process model of the role
    required_parameters: tuple[str, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        object.__setattr__(self, "variables", MappingProxyType(dict(self.variables)))

    def stepper(self) -> Stepper:
        """Our stepper for this role (imported on first use)."""
        module, _, name = self.stepper_path.partition(":")
        return getattr(importlib.import_module(module), name)


def role_of(decl: Declaration, parameters: tuple[str, ...], stepper_path: str) -> RoleSpec:
    """The role a declaration plays: its inputs and outputs, plus `parameters`."""
    wanted = [v for v in decl.variables
              if v.causality in ("input", "output") or v.name in parameters]
    return RoleSpec(decl.role, decl.model_name,
                    {v.name: Expected(v.type, v.causality, v.unit) for v in wanted},
                    decl.step, stepper_path, tuple(parameters))


ROLES: Mapping[str, RoleSpec] = MappingProxyType({
    "plant": role_of(PLANT, (), "plant.stepper:STEPPER"),
    "controller": role_of(CONTROLLER, ("gain_file",), "controller.stepper:STEPPER"),
    "supervisor": role_of(SUPERVISOR, ("waypoints", "r_t"), "supervisor.stepper:STEPPER"),
    "environment": role_of(ENVIRONMENT, ("seed",), "environment.stepper:STEPPER"),
    "sensors": role_of(SENSORS, ("seed",), "sensors.stepper:STEPPER"),
})

#: roles a scenario may leave out (then the mission flies in calm air, perfect sensors)
OPTIONAL_ROLES: tuple[str, ...] = ("environment", "sensors")

DEFAULT_ORDER: tuple[str, ...] = ("supervisor", "controller", "plant")

DEFAULT_CONNECTIONS: tuple[Connection, ...] = tuple(
    Connection.parse(a, b)
    for a, b in [
        ("plant.gps_north", "supervisor.gps_north"),
        ("plant.gps_east", "supervisor.gps_east"),
        ("plant.psi", "supervisor.psi"),
        ("plant.gps_v_north", "supervisor.gps_v_north"),
        ("plant.gps_v_east", "supervisor.gps_v_east"),
        ("plant.q", "controller.q"),
        ("plant.theta", "controller.theta"),
        ("plant.h", "controller.h"),
        ("plant.p", "controller.p"),
        ("plant.r", "controller.r"),
        ("plant.phi", "controller.phi"),
        ("supervisor.miss_distance", "controller.miss_distance"),
        ("supervisor.mode", "controller.mode"),
        ("supervisor.phi_ref", "controller.phi_ref"),
        ("supervisor.h_ref", "controller.h_ref"),
        ("supervisor.range", "controller.range"),
        ("supervisor.waypoint_index", "controller.waypoint_index"),
        ("plant.airspeed", "controller.airspeed"),
        ("controller.elevator_cmd", "plant.elevator_cmd"),
        ("controller.rudder_cmd", "plant.rudder_cmd"),
        ("controller.thrust_cmd", "plant.thrust_cmd"),
    ]
)


#: plant output -> the sensors output that replaces it for the supervisor and controller
SENSED: Mapping[str, str] = MappingProxyType({
    **{g: g for g in ("gps_north", "gps_east", "gps_v_north", "gps_v_east")},
    **{c: f"{c}_meas" for c in SENSOR_CHANNELS}})

_FULL_ORDER = ("environment", "sensors", "supervisor", "controller", "plant")


def default_order(roles) -> tuple[str, ...]:
    """Stepping order of `roles`: environment, sensors, supervisor, controller, plant.

    Environment and sensors come first, so in Gauss-Seidel the plant flies in the wind
    sampled at t_k and the supervisor and controller read the sensors' samples of the
    plant outputs at t_k: with zero errors and calm air, exactly the values the direct
    connections give. (Jacobi gives every input the previous tick's outputs, so there
    the sensors add one tick between the plant and its readers.)
    """
    roles = set(roles)
    return tuple(r for r in _FULL_ORDER if r in roles)


def default_connections(roles) -> tuple[Connection, ...]:
    """The default wiring of `roles` (the three required ones plus any optional ones).

    sensors: every plant truth output it reads -> sensors (north, east, h, u, v, w, p, q,
    r, phi, theta, psi), and the supervisor's and controller's plant inputs come from the
    sensors instead (`SENSED`). environment: environment.wind_* -> plant.wind_*,
    plant.h -> environment.h.
    """
    roles = set(roles)
    cons = []
    for c in DEFAULT_CONNECTIONS:
        if "sensors" in roles and c.from_role == "plant" and c.from_var in SENSED:
            c = Connection("sensors", SENSED[c.from_var], c.to_role, c.to_var)
        cons.append(c)
    if "sensors" in roles:
        cons += [Connection("plant", name, "sensors", name) for name in SENSOR_TRUTH]
    if "environment" in roles:
        cons += [Connection("environment", f"wind_{a}", "plant", f"wind_{a}")
                 for a in ("north", "east", "down")]
        cons.append(Connection("plant", "h", "environment", "h"))
    return tuple(cons)


def interface_diff(interface: Interface, spec: RoleSpec, step: float | None = None) -> list[str]:
    """Differences between an FMU's interface and its role, one readable line each.

    step: the step the system will use for this role [s]; an FMU that cannot handle a
    variable communication step must run at its DefaultExperiment stepSize.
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
    if want_step is not None and interface.step is not None and not interface.variable_step:
        if abs(interface.step - want_step) > 1e-12:
            lines.append(
                f"~ step: role '{spec.role}' runs at {want_step} s, the FMU has a fixed step "
                f"of {interface.step} s (DefaultExperiment stepSize)"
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
