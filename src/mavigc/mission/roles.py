"""The roles of a mission, the contract a component must meet to fill one, and the wiring.

Roles and their components come from `mavigc.registry`. The contract of a role
(docs/components.md, generated from here):

* **required outputs**: what the plant reads from the role and what the mission's stop
  conditions read (`required_outputs`); a controller must publish elevator_cmd,
  rudder_cmd and thrust_cmd, and nothing else;
* **inputs**: any signal another component publishes, by name (`default_connections`
  wires an input to the one present component that has an output of that name; the
  flight software reads the sensors' measurement of a plant output when sensors fly);
* a variable that shares a name with a signal or variable of the role's own component
  must have its causality and type; a unit that is declared must match, an absent one is
  accepted with a warning (`unit_warnings`; plain pythonfmu cannot declare units);
* the parameters a scenario sets (the section keys, `[role.parameters]`) are checked
  only when the scenario sets them (`mission.scenario`);
* the step: an FMU that cannot handle a variable step must run at its own stepSize.

`check_role` raises `InterfaceMismatchError` whose message lists one difference per line.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from functools import cache
from types import MappingProxyType

from mavigc.cosim.system import Connection, Interface, interface_of_declaration
from mavigc.mission.errors import InterfaceMismatchError, ScenarioError
from mavigc.mission.stops import STOP_SIGNALS
from mavigc.registry import ROLES as _ROLES
from mavigc.registry import components, default_component

__all__ = [
    "Expected",
    "RoleSpec",
    "ROLES",
    "DEFAULT_CONNECTIONS",
    "DEFAULT_ORDER",
    "OPTIONAL_ROLES",
    "SENSED",
    "check_role",
    "default_connections",
    "default_order",
    "interface_diff",
    "missing_inputs",
    "required_outputs",
    "unit_warnings",
    "signals",
]


@dataclass(frozen=True)
class Expected:
    """One variable of a role's own component: what a replacement's namesake must be."""

    type: str
    causality: str
    unit: str | None = None


@dataclass(frozen=True)
class RoleSpec:
    """A role: its default component and what a component filling it must offer.

    variables: the inputs and outputs of the role's default component (name -> Expected);
    required: the outputs every component in the role must have (`required_outputs`);
    parameters: the parameters a scenario sets through the section's own keys.
    """

    role: str
    fmu_name: str
    variables: Mapping[str, Expected]
    step: float | None = 0.02
    component: str = ""
    required: tuple[str, ...] = ()
    parameters: tuple[str, ...] = field(default_factory=tuple)
    optional: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "variables", MappingProxyType(dict(self.variables)))

    def stepper(self):
        """The default component's stepper (imported on first use)."""
        return components()[self.component].stepper


def _spec(role) -> RoleSpec:
    unit = default_component(role.name)
    decl = unit.declaration
    wanted = [v for v in decl.variables if v.causality in ("input", "output")]
    return RoleSpec(role.name, decl.model_name,
                    {v.name: Expected(v.type, v.causality, v.unit) for v in wanted},
                    decl.step, unit.name, required_outputs(role.name),
                    tuple(unit.section.parameters), role.optional)


@cache
def required_outputs(role: str) -> tuple[str, ...]:
    """The outputs a component in `role` must publish: those the plant reads from it in
    the default wiring, and those the stop conditions read."""
    plant = default_component("plant")
    mine = default_component(role).declaration
    need = list(plant.declaration.inputs) if role != "plant" else []
    out = [n for n in mine.outputs if n in need]
    out += [s.split(".", 1)[1] for s in STOP_SIGNALS if s.split(".", 1)[0] == role
            and s.split(".", 1)[1] not in out]
    return tuple(out)


ROLES: Mapping[str, RoleSpec] = MappingProxyType({r.name: _spec(r) for r in _ROLES})
#: roles a scenario may leave out (then the mission flies in calm air, perfect sensors)
OPTIONAL_ROLES: tuple[str, ...] = tuple(r.name for r in _ROLES if r.optional)
#: the stepping order of the required roles (supervisor, controller, plant)
DEFAULT_ORDER: tuple[str, ...] = tuple(r.name for r in _ROLES if not r.optional)
_ONBOARD = frozenset(r.name for r in _ROLES if r.onboard)


def _measures(present: Mapping[str, object]) -> tuple[str | None, Mapping[str, str]]:
    """(the role of the present component that measures the plant, its mapping)."""
    for role in present:
        unit = default_component(role) if role in ROLES else None
        if unit is not None and unit.measures:
            return role, unit.measures
    return None, {}


#: plant output -> the sensors output that replaces it for the supervisor and controller
SENSED: Mapping[str, str] = default_component("sensors").measures


def default_order(roles: Iterable[str]) -> tuple[str, ...]:
    """Stepping order of `roles`: environment, sensors, supervisor, controller, plant
    (`mavigc.registry.ROLES`): in Gauss-Seidel the plant flies in the wind sampled at t_k
    and the flight software reads the sensors' samples at t_k (Jacobi gives every input
    the previous tick's outputs: there the sensors add one tick)."""
    roles = set(roles)
    return tuple(r.name for r in _ROLES if r.name in roles)


def _declared(roles) -> dict[str, Interface]:
    if isinstance(roles, Mapping):
        return dict(roles)
    return {r: interface_of_declaration(default_component(r).declaration) for r in roles}


def default_connections(roles) -> tuple[Connection, ...]:
    """The wiring by name of `roles`: names (their default components) or role ->
    `Interface` (the FMUs a system flies).

    Each input of each component, in stepping order, reads the one other present
    component with an output of its name; an onboard reader (supervisor, controller)
    reads the sensors' measurement of a plant output when the sensors fly (`SENSED`),
    and the others read the truth. An input nobody present publishes is left unconnected
    (`missing_inputs` tells whether that is allowed). Raises ScenarioError if two
    components publish one name.
    """
    itfs = _declared(roles)
    meter, measures = _measures(itfs)
    measured = set(measures.values())
    cons = []
    for reader in default_order(itfs) + tuple(r for r in itfs if r not in ROLES):
        for name, var in itfs[reader].variables.items():
            if var.causality != "input":
                continue
            if reader in _ONBOARD and meter is not None and name in measures:
                cons.append(Connection(meter, measures[name], reader, name))
                continue
            found = [r for r, itf in itfs.items() if r != reader
                     and _is_output(itf, name) and not (r == meter and name in measured)]
            if len(found) > 1:
                raise ScenarioError(f"input {reader}.{name}: published by {found}; give the "
                                    "wiring in [system] connections")
            if found:
                cons.append(Connection(found[0], name, reader, name))
    return tuple(cons)


def _is_output(itf: Interface, name: str) -> bool:
    var = itf.variables.get(name)
    return var is not None and var.causality == "output"


@cache
def signals() -> Mapping[str, tuple[str, ...]]:
    """Every output any registered component publishes: name -> the roles publishing it."""
    out: dict[str, list[str]] = {}
    for unit in components().values():
        for name in unit.declaration.outputs:
            out.setdefault(name, [])
            if unit.role not in out[name]:
                out[name].append(unit.role)
    return MappingProxyType({k: tuple(v) for k, v in out.items()})


def missing_inputs(itfs: Mapping[str, Interface],
                   connections: Iterable[Connection]) -> list[str]:
    """Inputs of the system's components that nothing feeds and that may not stay at their
    start value, one readable line each.

    Allowed unfed: an input of a component's declared `optional_inputs`, and one that
    only a role absent from the system publishes (calm air, perfect sensors). Not allowed:
    one that a present role's component was expected to publish, or that no registered
    component publishes at all (a typo, or a signal we do not have).
    """
    fed = {(c.to_role, c.to_var) for c in connections}
    present = set(itfs)
    lines = []
    for role, itf in itfs.items():
        unit = _unit_of(role, itf)
        optional = set(unit.optional_inputs) if unit is not None else set()
        for name, var in itf.variables.items():
            if var.causality != "input" or (role, name) in fed or name in optional:
                continue
            by = [r for r in signals().get(name, ()) if r != role]
            if by and not set(by) & present:
                continue
            if by:
                lines.append(f"{role}.{name}: role '{by[0]}' publishes '{name}', but "
                             f"{itfs[by[0]].path.name} has no output of that name")
            else:
                have = sorted(f"{r}.{n}" for r, i in itfs.items() if r != role
                              for n, v in i.variables.items() if v.causality == "output")
                lines.append(f"{role}.{name}: no component publishes '{name}' (signals: "
                             f"{', '.join(have)})")
    return lines


def _unit_of(role: str, itf: Interface):
    """The registered component `itf` is (by model name), else None."""
    for unit in components().values():
        if unit.role == role and unit.model_name == itf.model_name:
            return unit
    return None


def interface_diff(interface: Interface, spec: RoleSpec,
                   step: float | None = None) -> list[str]:
    """Differences that keep an FMU out of its role, one readable line each.

    step: the step the system will use for this role [s]; an FMU that cannot handle a
    variable communication step must run at its DefaultExperiment stepSize.
    """
    lines: list[str] = []
    for name in spec.required:
        if name not in interface.variables:
            exp = spec.variables[name]
            lines.append(f"- {name}: missing (role '{spec.role}' must publish it: output "
                         f"{exp.type} [{exp.unit or '-'}])")
    for name, var in interface.variables.items():
        exp = spec.variables.get(name)
        if exp is None or var.causality not in ("input", "output"):
            continue
        problems = []
        if var.causality != exp.causality:
            problems.append("causality")
        if var.type != exp.type:
            problems.append("type")
        if exp.unit is not None and var.unit is not None and var.unit != exp.unit:
            problems.append("unit")
        if problems:
            lines.append(f"~ {name}: expected {exp.causality} {exp.type} [{exp.unit or '-'}], "
                         f"got {var.causality} {var.type} [{var.unit or '-'}] "
                         f"({', '.join(problems)} differ)")
    want_step = step if step is not None else spec.step
    if want_step is not None and interface.step is not None and not interface.variable_step:
        if abs(interface.step - want_step) > 1e-12:
            lines.append(
                f"~ step: role '{spec.role}' runs at {want_step} s, the FMU has a fixed step "
                f"of {interface.step} s (DefaultExperiment stepSize)"
            )
    return lines


def unit_warnings(itfs: Mapping[str, Interface],
                  connections: Iterable[Connection]) -> list[str]:
    """One line per component that declares no unit on a connected Real whose other end
    has one (plain pythonfmu cannot declare units): the value is taken in that unit."""
    bare: dict[str, list[str]] = {}
    for c in connections:
        src = itfs[c.from_role].variables.get(c.from_var)
        dst = itfs[c.to_role].variables.get(c.to_var)
        if src is None or dst is None or src.type != "Real":
            continue
        if dst.unit is None and src.unit is not None:
            bare.setdefault(c.to_role, []).append(f"{c.to_var} [{src.unit}]")
        elif src.unit is None and dst.unit is not None:
            bare.setdefault(c.from_role, []).append(f"{c.from_var} [{dst.unit}]")
    return [f"{itfs[role].path.name} ({role}) declares no unit for {', '.join(names)}: "
            "taken in those units" for role, names in bare.items()]


def check_role(interface: Interface, spec: RoleSpec, step: float | None = None,
               where: str = "") -> None:
    """Raise `InterfaceMismatchError` (a headline, then one difference per line) if the
    FMU does not fit."""
    diff = interface_diff(interface, spec, step)
    if diff:
        prefix = f"{where}: " if where else ""
        raise InterfaceMismatchError(
            f"{prefix}{interface.path} does not fit role '{spec.role}' "
            f"({len(diff)} difference(s)):\n  " + "\n  ".join(diff), diff)


#: the wiring of the three required roles' default components
DEFAULT_CONNECTIONS: tuple[Connection, ...] = default_connections(DEFAULT_ORDER)
