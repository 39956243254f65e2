"""Scenario files (TOML) -> a validated, frozen `Scenario` -> a runnable `System`.

The format is described in scenarios/README.md. Everything is checked before anything
runs: unknown, missing or wrong-typed keys, non-finite numbers, the FMU files, whether each
FMU fits its role (`mission.roles`) and whether every input can be fed. Every problem is a
`ScenarioError` naming the file and the key, e.g.::

    scenarios/x.toml: key 'supervisor.waypoints[2]': expected [north, east] or [north,
    east, altitude] numbers, got 'a'

A role's section takes `fmu`, `component` (a registered component by name), `step`,
`parameters` and the keys of its component's `Section` (`mavigc.fmi.unit`), which that
component translates into its FMU parameters (`mavigc/components/<name>/scenario.py`).
Upper bounds, so a typo cannot ask for petabytes or overflow a clock: `duration` and
`stop.stall_time` at most `MAX_DURATION`, at most `MAX_TICKS` base ticks per run.
"""

from __future__ import annotations

import errno
import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from mavigc.components.plant.paper import INITIAL_ALTITUDE
from mavigc.cosim.result import RunOptions
from mavigc.cosim.system import (
    SCHEMES,
    Component,
    Connection,
    Interface,
    System,
    interface_of_declaration,
    read_interface,
    resolve,
)
from mavigc.fmi.datafile import read_toml, show_path
from mavigc.fmi.errors import FileReadError, InputError
from mavigc.fmi.tables import Reader, Setter, show
from mavigc.fmi.unit import resolve_ref
from mavigc.mission.errors import InterfaceMismatchError, ScenarioError
from mavigc.mission.roles import (
    ROLES,
    check_role,
    default_connections,
    default_order,
    missing_inputs,
    unit_warnings,
)
from mavigc.mission.stops import StopSpec, mission_stops
from mavigc.registry import component as registered
from mavigc.registry import components, default_component, of_role

__all__ = [
    "ComponentSpec",
    "StopSpec",
    "OutputSpec",
    "Scenario",
    "load_scenario",
    "build_system",
    "mission_stops",
    "reach_radius",
    "scenario_r_t",
    "supervisor_r_t",
    "MAX_DURATION",
    "MAX_TICKS",
]

log = logging.getLogger(__name__)

#: the longest run a scenario may ask for [s] (a 53 g MAV flies about 15 min on a charge)
MAX_DURATION = 3600.0
#: the most base ticks of one run: a recording in memory (the API, campaigns) keeps 8 bytes
#: per output and tick (one million ticks of the three FMUs' 43 outputs: 344 MB); `mav-igc
#: run` streams its rows to disk instead (mission/README.md, "Memory"); 3600 s at 0.02 s
#: are 180 000
MAX_TICKS = 1_000_000

#: the roles in the order their components are listed (instantiated, recorded)
_ROLE_ORDER = tuple(dict.fromkeys(u.role for u in components().values()))
_OPTIONAL = frozenset(r for r, s in ROLES.items() if s.optional)
_TOP_KEYS = {"name", "description", "duration", "h_ref", "stop", "system", "output",
             *_ROLE_ORDER}
_STOP_KEYS = {"stall_speed", "stall_time", "min_altitude", "check_finite"}
_COMPONENT_KEYS = {"fmu", "component", "step", "parameters"}
_SYSTEM_KEYS = {"order", "connections", "validate", "scheme"}
_OUTPUT_KEYS = {"dir", "plots"}


@dataclass(frozen=True)
class ComponentSpec:
    role: str
    fmu: Path  # resolved, exists (unless the scenario was loaded without FMU checks)
    fmu_key: str  # the scenario key it came from, for messages
    step: float | None
    parameters: Mapping[str, Any]
    fmu_given: bool = False  # the scenario named the FMU (else the component's own file)
    keys: Mapping[str, str] = field(default_factory=dict)  # parameter -> scenario key set it
    component: str = ""  # the registered component flying the role (in process, sections)


@dataclass(frozen=True)
class OutputSpec:
    dir: Path | None = None
    plots: bool = True


@dataclass(frozen=True)
class Scenario:
    path: Path
    name: str
    description: str
    duration: float  # [s]
    h_ref: float  # [m]
    stop: StopSpec
    components: tuple[ComponentSpec, ...]
    order: tuple[str, ...]
    connections: tuple[Connection, ...]
    validate: bool
    output: OutputSpec
    scheme: str = "gauss-seidel"
    raw: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False)
    connections_given: bool = False  # [system] connections (else: wired by name at build)

    def component(self, role: str) -> ComponentSpec:
        return next(c for c in self.components if c.role == role)

    @property
    def waypoints(self) -> tuple[tuple[float, float], ...]:
        """(north, east) [m] of the supervisor's waypoints (altitudes: the parameter)."""
        from mavigc.components.supervisor.params import parse_waypoints

        text = self.component("supervisor").parameters.get("waypoints", "")
        return tuple((w.north, w.east) for w in parse_waypoints(text)) if text else ()


class _Context:
    """What a component's section may read of the rest of the scenario (`Section`): the
    top-level altitude reference h_ref [m] and the ground, stop.min_altitude [m]."""

    def __init__(self, h_ref: float, min_altitude: float):
        self.h_ref, self.min_altitude = h_ref, min_altitude
        self.files: list = []  # (role, parameter, key, what): resolved at the end

    def file(self, parameter: str, key: str, what: str) -> None:
        """Resolve parameter `parameter` (a path) relative to the scenario, once every key
        is checked; `key` names it in messages, `what` says what it is ("gain")."""
        self.files.append((parameter, key, what))


def repo_root(start: Path) -> Path:
    """The nearest ancestor of `start` holding pyproject.toml (else the cwd)."""
    for p in [start, *start.parents]:
        if (p / "pyproject.toml").is_file():
            return p
    return Path.cwd()


def install_root() -> Path | None:
    """The mav-igc checkout this code runs from (an editable install, the repository:
    pyproject.toml beside src/mavigc), else None (an installed package)."""
    here = Path(__file__).resolve()
    root = here.parents[3] if len(here.parents) > 3 else None
    if root is not None and (root / "pyproject.toml").is_file() and (
            root / "src" / "mavigc").is_dir():
        return root
    return None


def lookup_bases(base: Path) -> list[Path]:
    """Where a relative file name in a scenario is looked for, in order: the scenario's
    folder, the repository holding it, the repository mav-igc runs from (a scenario
    copied out of the repository still finds fmus/...), the working folder."""
    bases = [base, repo_root(base.resolve()), install_root(), Path.cwd()]
    return [b for b in dict.fromkeys(bases) if b is not None]


def _fmu_hint(value: str) -> str:
    """What to do about an FMU that is found nowhere: the same file name elsewhere in the
    repository's fmus/ (another build), or the build command that makes it."""
    name = Path(value).name
    native = "native" in Path(value).parts
    roots = [r for r in dict.fromkeys([install_root(), Path.cwd()]) if r is not None]
    found = [p for r in roots for p in sorted((r / "fmus").rglob(name))
             if (r / "fmus").is_dir() and p.is_file()]
    if found:
        return f" ({found[0]} exists: give that path, or a path relative to the scenario)"
    how = "mav-igc build --native --out fmus/native" if native else "mav-igc build --out fmus"
    return (f" (build the {'native ' if native else ''}FMUs in the working folder: {how}, "
            "or give the path of one you have)")


def _resolve_file(ctx: Reader, value: str, key: str, what: str) -> Path:
    p = Path(value)
    base = ctx.path.parent
    candidates = [p] if p.is_absolute() else [b / p for b in lookup_bases(base)]
    folder = None
    for c in candidates:
        try:
            if c.is_file():
                return c.resolve()
            if folder is None and c.is_dir():
                folder = c
        except OSError as exc:  # a name too long for the file system, a loop of links
            why = ("the name is too long for the file system" if exc.errno == errno.ENAMETOOLONG
                   else exc.strerror or str(exc))
            raise ctx.err(key, f"{what} file '{show_path(value)}': {why}") from None
    if folder is not None:
        raise ctx.err(key, f"{what} file '{value}' is a folder ({folder}), expected a file")
    looked = ", ".join(dict.fromkeys(str(c) for c in candidates))
    hint = _fmu_hint(value) if what == "FMU" else ""
    raise ctx.err(key, f"{what} file '{value}' not found (looked in {looked}){hint}")


def load_scenario(path: Path | str, check_fmus: bool = True, *,
                  data: Mapping[str, Any] | None = None) -> Scenario:
    """Read and validate a scenario file (structure, values, FMU files).

    check_fmus=False skips the FMU file look-up (used to test the format alone).
    data: the parsed document to validate instead of reading `path` (a scenario built in
    memory, e.g. one run of a campaign); `path` still names it in messages and anchors
    its relative file names.
    """
    path = Path(path)
    ctx = Reader(path, ScenarioError)
    if data is not None:
        raw = dict(data)
    else:
        try:  # not found, a folder, not UTF-8, not TOML, a name too long: one line
            raw = read_toml(path, "scenario file")
        except FileReadError as exc:
            raise ScenarioError(str(exc)) from None
    ctx.table(raw, "", _TOP_KEYS)
    name = ctx.string(raw, "name", "name")
    if not name or "/" in name or "\\" in name or name.startswith("."):
        raise ctx.err("name", f"expected a plain, non-empty name, got {name!r}")
    description = ctx.string(raw, "description", "description", "")
    duration = ctx.number(raw, "duration", "duration", positive=True, at_most=MAX_DURATION)
    h_ref = ctx.number(raw, "h_ref", "h_ref", INITIAL_ALTITUDE)
    stop = _stop(ctx, raw)
    context = _Context(h_ref, stop.min_altitude)
    components = [_component(ctx, raw, role, context) for role in _ROLE_ORDER
                  if not (role in _OPTIONAL and role not in raw)]
    present = tuple(c.role for c in components)
    given = "connections" in raw.get("system", {}) if isinstance(raw.get("system"),
                                                                  dict) else False
    order, connections, validate, scheme = _system(ctx, raw, components)
    if not given:
        _check_start_values(ctx, components, connections)
    ou = ctx.table(raw.get("output", {}), "output", _OUTPUT_KEYS)
    out_dir = ctx.string(ou, "dir", "output.dir", None)
    output = OutputSpec(dir=Path(out_dir) if out_dir else None,
                        plots=ctx.boolean(ou, "plots", "output.plots", True))
    components = _resolve_files(ctx, components, context, check_fmus)
    del present
    return Scenario(path=path, name=name, description=description, duration=duration,
                    h_ref=h_ref, stop=stop, components=tuple(components), order=order,
                    connections=connections, validate=validate, output=output, raw=raw,
                    scheme=scheme, connections_given=given)


def _stop(ctx: Reader, raw: dict) -> StopSpec:
    st = ctx.table(raw.get("stop", {}), "stop", _STOP_KEYS)
    d = StopSpec()
    return StopSpec(
        stall_speed=ctx.number(st, "stall_speed", "stop.stall_speed", d.stall_speed,
                               nonneg=True),
        stall_time=ctx.number(st, "stall_time", "stop.stall_time", d.stall_time, nonneg=True,
                              at_most=MAX_DURATION),
        min_altitude=ctx.number(st, "min_altitude", "stop.min_altitude", d.min_altitude),
        check_finite=ctx.boolean(st, "check_finite", "stop.check_finite", d.check_finite),
    )


def _component(ctx: Reader, raw: dict, role: str, context: _Context) -> ComponentSpec:
    """One role's section: its component, FMU, step, parameters and own keys."""
    data = raw.get(role, {})
    if not isinstance(data, dict):
        raise ctx.err(role, f"expected a table, got {show(data)}")
    unit = _chosen(ctx, data, role)
    ctx.table(data, role, _COMPONENT_KEYS | set(unit.section.keys))
    fmu_key = f"{role}.fmu"
    fmu_value = ctx.string(data, "fmu", fmu_key, f"fmus/{unit.model_name}.fmu")
    step = ctx.number(data, "step", f"{role}.step", None, positive=True, at_most=MAX_DURATION)
    params = dict(ctx.table(data.get("parameters", {}), f"{role}.parameters",
                            set(data.get("parameters", {})) if isinstance(
                                data.get("parameters", {}), dict) else set()))
    for k, v in params.items():
        full = f"{role}.parameters.{k}"
        if isinstance(v, bool) or isinstance(v, str):
            continue
        if isinstance(v, (int, float)):
            if not math.isfinite(v):
                raise ctx.err(full, f"expected a finite number, got {v}")
            continue
        raise ctx.err(full, f"expected a number, true/false or a string, got {show(v)}")
    put = Setter(ctx, role, data, params)
    for k, key in unit.section.parameters.items():
        if k in params:
            raise ctx.err(f"{role}.parameters.{k}", f"set it as '{put.full(key)}' instead")
    if unit.section.translate:
        start = len(context.files)
        resolve_ref(unit.section.translate)(ctx, data, put, context)
        context.files[start:] = [(role, *f) for f in context.files[start:]]
    return ComponentSpec(role, Path(fmu_value), fmu_key, step, MappingProxyType(params),
                         "fmu" in data, MappingProxyType(put.keys), unit.name)


def _chosen(ctx: Reader, data: dict, role: str):
    """The registered component flying `role`: `component = "..."`, else the default."""
    if "component" not in data:
        return default_component(role)
    name = ctx.string(data, "component", f"{role}.component")
    names = [u.name for u in of_role(role)]
    if name not in names:
        raise ctx.err(f"{role}.component", f"expected one of {', '.join(map(repr, names))} "
                      f"(the components that fly the {role} role), got {name!r}")
    return registered(name)


def _system(ctx: Reader, raw: dict, components: list[ComponentSpec]):
    """[system]: order, connections (default: wired by name), validate, scheme."""
    present = tuple(c.role for c in components)
    sy = ctx.table(raw.get("system", {}), "system", _SYSTEM_KEYS)
    order = default_order(present)
    if "order" in sy:
        o = sy["order"]
        if not isinstance(o, list) or sorted(map(str, o)) != sorted(present) or not all(
                isinstance(x, str) for x in o):
            raise ctx.err("system.order", f"expected a list of the roles {sorted(present)} "
                          f"each once, got {show(o)}")
        order = tuple(o)
    if "connections" in sy:
        connections = _connections(ctx, sy["connections"], present)
    else:
        try:
            connections = default_connections(
                {c.role: interface_of_declaration(registered(c.component).declaration)
                 for c in components})
        except ScenarioError as exc:
            raise ctx.err("system.connections", str(exc)) from None
    validate = ctx.boolean(sy, "validate", "system.validate", True)
    scheme = ctx.string(sy, "scheme", "system.scheme", "gauss-seidel")
    if scheme not in SCHEMES:
        raise ctx.err("system.scheme", f"expected one of {', '.join(SCHEMES)}, got {scheme!r}")
    return order, connections, validate, scheme


def _connections(ctx: Reader, cons: Any, present: tuple[str, ...]) -> tuple[Connection, ...]:
    if not isinstance(cons, list):
        raise ctx.err("system.connections", f"expected a list, got {show(cons)}")
    parsed = []
    for i, c in enumerate(cons):
        key = f"system.connections[{i}]"
        if (not isinstance(c, list) or len(c) != 2 or not all(isinstance(x, str) for x in c)
                or not all("." in x for x in c)):
            raise ctx.err(key, f"expected ['role.output', 'role.input'], got {show(c)}")
        parsed.append(Connection.parse(c[0], c[1]))
        if parsed[-1].from_role not in present or parsed[-1].to_role not in present:
            raise ctx.err(key, f"unknown role in {c} (roles: {sorted(present)})")
    return tuple(parsed)


def _check_start_values(ctx: Reader, components: list[ComponentSpec],
                        connections: tuple[Connection, ...]) -> None:
    """A start value given for an input another component feeds: refused, naming both."""
    feeds = {(c.to_role, c.to_var): c for c in connections}
    for spec in components:
        for k in spec.parameters:
            con = feeds.get((spec.role, k))
            if con is not None:
                raise ctx.err(spec.keys.get(k, f"{spec.role}.parameters.{k}"),
                              f"the {con.from_role} feeds this input ({con}); give it in "
                              f"[{con.from_role}] instead")


def _resolve_files(ctx: Reader, components: list[ComponentSpec], context: _Context,
                   check_fmus: bool) -> list[ComponentSpec]:
    """FMU files and the components' files (gain files), relative to the scenario."""
    out = []
    for c in components:
        fmu = _resolve_file(ctx, str(c.fmu), c.fmu_key, "FMU") if check_fmus else c.fmu
        params = dict(c.parameters)
        for role, var, key, what in context.files:
            if role == c.role and isinstance(params.get(var), str) and params[var]:
                params[var] = str(_resolve_file(ctx, params[var], key, what))
        out.append(ComponentSpec(c.role, fmu, c.fmu_key, c.step, MappingProxyType(params),
                                 c.fmu_given, c.keys, c.component))
    return out


def _stale_hint(itf: Interface, name: str) -> str:
    """When `itf` is one of our components built before its declaration had `name` (a
    build older than the sources): say so and how to rebuild; else ''."""
    from mavigc.registry import components

    for unit in components().values():
        decl = unit.declaration
        if decl.model_name == itf.model_name and name in {v.name for v in decl.variables}:
            native = "native" in itf.path.parts
            return (f"; this version's {decl.model_name} has it: {itf.path} was built from "
                    f"older sources (rebuild: mav-igc build{' --native' if native else ''}"
                    f" --out {itf.path.parent})")
    return ""


def _check_types(ctx: Reader, spec: ComponentSpec, itf: Interface) -> None:
    for k, v in spec.parameters.items():
        key = spec.keys.get(k, f"{spec.role}.parameters.{k}")
        var = itf.variables.get(k)
        if var is None:
            raise ctx.err(key, f"{itf.path.name} ({spec.role}) has no variable '{k}'"
                          + _stale_hint(itf, k))
        if var.causality not in ("parameter", "input"):
            raise ctx.err(key, f"'{k}' in {itf.path.name} is an {var.causality}, "
                          "not a parameter or input")
        want = {"Real": (int, float), "Integer": (int,), "Boolean": (bool,),
                "String": (str,)}[var.type]
        if (isinstance(v, bool) and var.type != "Boolean") or not isinstance(v, want):
            raise ctx.err(key, f"'{k}' is a {var.type} in {itf.path.name}, got {show(v)}")


def build_system(scenario: Scenario, direct: bool = False,
                 steppers: Mapping[str, Any] | None = None) -> tuple[System, RunOptions]:
    """The scenario's `System` (every interface resolved and checked) and its run options.

    direct=False: each role runs the FMU the scenario names (or its component's file),
    checked against its role. direct=True: each role runs its component's stepper in
    process (`cosim.direct`); an FMU the scenario names must be a registered component's
    (its modelName), else the in-process loop would silently fly another model.
    steppers: role -> `mavigc.fmi.component.Stepper` to run instead (direct=True only;
    e.g. a dispersed plant). Unless the scenario gives [system] connections, the inputs
    are wired by name from the interfaces flown. Raises `ScenarioError` /
    `InterfaceMismatchError` naming the scenario file and key.
    """
    ctx = Reader(scenario.path, ScenarioError)
    comps = []
    for spec in scenario.components:
        itf, stepper = _interface(ctx, scenario, spec, direct, (steppers or {}).get(spec.role))
        role = ROLES[spec.role]
        step = spec.step if spec.step is not None else (itf.step or role.step)
        try:
            check_role(itf, role, step)
        except InterfaceMismatchError as exc:
            raise InterfaceMismatchError(
                f"{scenario.path}: key '{spec.fmu_key}': {exc}", exc.diff) from None
        _check_types(ctx, spec, itf)
        comps.append(Component(spec.role, None if direct else spec.fmu, dict(spec.parameters),
                               step, interface=itf, stepper=stepper))
    itfs = {c.role: c.interface for c in comps}
    connections = scenario.connections
    if not scenario.connections_given:
        try:
            connections = default_connections(itfs)
        except ScenarioError as exc:
            raise ctx.err("system.connections", str(exc)) from None
        for line in unit_warnings(itfs, connections):
            log.warning("%s", line)
        unfed = missing_inputs(itfs, connections)
        if unfed:
            raise ScenarioError(f"{scenario.path}: {len(unfed)} input(s) nothing feeds:\n  "
                                + "\n  ".join(unfed))
    try:
        system = resolve(System(components=tuple(comps), connections=connections,
                                order=scenario.order, scheme=scenario.scheme))
        n_ticks = system.n_ticks(scenario.duration)
    except InputError as exc:
        raise ScenarioError(f"{scenario.path}: {exc}") from None
    if n_ticks > MAX_TICKS:
        raise ctx.err("duration", f"{scenario.duration:g} s are {n_ticks} ticks of "
                      f"{system.tick:g} s, more than the {MAX_TICKS} a run may have")
    from mavigc.mission.precheck import check_parameters

    check_parameters(scenario, system)  # what a component would refuse, before it starts
    return system, RunOptions(duration=scenario.duration, stop=mission_stops(scenario.stop),
                              check_finite=scenario.stop.check_finite,
                              validate=scenario.validate)


def _interface(ctx: Reader, scenario: Scenario, spec: ComponentSpec, direct: bool, given):
    """(the Interface the role flies, its stepper or None)."""
    if not direct:
        try:
            return read_interface(spec.fmu, validate=scenario.validate), None
        except InputError as exc:
            raise ctx.err(spec.fmu_key, str(exc)) from None
    unit = registered(spec.component)
    if spec.fmu_given and given is None:
        unit = _ours(ctx, spec)
    stepper = given if given is not None else unit.stepper
    return interface_of_declaration(stepper.declaration), stepper


def _ours(ctx: Reader, spec: ComponentSpec):
    """The registered component whose FMU `spec` names (the in-process loop flies it)."""
    fmu = spec.fmu if spec.fmu.is_absolute() and spec.fmu.is_file() else _resolve_file(
        ctx, str(spec.fmu), spec.fmu_key, "FMU")
    try:
        itf = read_interface(fmu, validate=False)
    except InputError as exc:
        raise ctx.err(spec.fmu_key, str(exc)) from None
    for unit in of_role(spec.role):
        if unit.model_name == itf.model_name:
            return unit
    raise ctx.err(spec.fmu_key, f"the in-process loop runs mav-igc's own components, but "
                  f"{itf.path.name} is {itf.model_name}; run it through the FMU master "
                  "instead")


def reach_radius(parameters: Mapping[str, Any], start: Any) -> float | None:
    """The reach radius r_t [m] a supervisor flies with: its `r_t` parameter as set, else
    `start` (its FMU's start value), else None (a supervisor without one)."""
    value = parameters.get("r_t", start)
    return float(value) if value is not None else None


def scenario_r_t(scenario: Scenario) -> float | None:
    """The reach radius a scenario's supervisor flies with (`reach_radius`, the start value
    of its component's declaration)."""
    spec = scenario.component("supervisor")
    var = next((v for v in registered(spec.component).declaration.variables
                if v.name == "r_t"), None)
    return reach_radius(spec.parameters, var.start if var is not None else None)


def supervisor_r_t(system: System) -> float | None:
    """The reach radius the system's supervisor flies with (`reach_radius`)."""
    c = system.component("supervisor")
    var = c.interface.variables.get("r_t")
    return reach_radius(c.parameters, var.start if var is not None else None)
