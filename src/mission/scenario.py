"""Scenario files (TOML) -> a validated, frozen `Scenario` -> a runnable `System`.

The format is described in scenarios/README.md. Everything is checked before
anything runs: unknown keys, missing keys, wrong types, non-finite numbers, the
waypoint list, the FMU files and whether each FMU fits its role. Every problem
is a `ScenarioError` with one line naming the file and the key, e.g.::

    scenarios/x.toml: key 'supervisor.waypoints[2]': expected [north, east] or [north,
    east, altitude] numbers, got 'a'

Upper bounds (scenarios/README.md), so a typo cannot ask for petabytes or overflow a
clock after the FMUs started: `duration` and `stop.stall_time` at most `MAX_DURATION`,
at most `MAX_TICKS` base ticks per run (checked in `build_system`, where the tick is
known).
"""

from __future__ import annotations

import errno
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from environment.dryden import LOW_ALTITUDE_RANGE
from environment.noise import MAX_SEED
from environment.params import DEFAULTS as ENVIRONMENT_DEFAULTS
from environment.params import W20_PRESETS
from environment.stepper import format_gusts
from fmikit.datafile import read_toml, show_path
from fmikit.errors import FileReadError, InputError
from master.result import RunOptions, Threshold
from master.system import (
    SCHEMES,
    Component,
    Connection,
    Interface,
    System,
    interface_of_declaration,
    read_interface,
    resolve,
)
from mission.errors import InterfaceMismatchError, ScenarioError
from mission.roles import (
    OPTIONAL_ROLES,
    ROLES,
    check_role,
    default_connections,
    default_order,
)
from plant.interface import PAPER_INITIAL
from sensors.params import ERROR_PARAMETERS as SENSOR_ERRORS

__all__ = [
    "ComponentSpec",
    "StopSpec",
    "OutputSpec",
    "Scenario",
    "load_scenario",
    "build_system",
    "supervisor_r_t",
    "waypoints_to_string",
    "MAX_DURATION",
    "MAX_TICKS",
]

#: the longest run a scenario may ask for [s] (a 53 g MAV flies about 15 min on a charge)
MAX_DURATION = 3600.0
#: the most base ticks of one run: the recorder keeps 8 bytes per output and tick (one
#: million ticks of the three FMUs' 43 outputs: 344 MB); 3600 s at 0.02 s are 180 000
MAX_TICKS = 1_000_000

_TOP_KEYS = {"name", "description", "duration", "h_ref", "stop", "plant", "controller",
             "supervisor", "system", "output", "environment", "sensors"}
_STOP_KEYS = {"stall_speed", "stall_time", "min_altitude", "check_finite"}
_COMPONENT_KEYS = {"fmu", "step", "parameters"}
_ENVIRONMENT_KEYS = {"seed", "wind", "wind_speed", "wind_from_deg", "wind_down", "shear",
                     "shear_altitude", "turbulence", "w20", "sigma", "scale_length", "altitude",
                     "airspeed", "turbulence_axis_deg", "gust"}
_SENSORS_KEYS = {"seed", "errors", "gps_period", "gps_latency"}
_ROLE_EXTRA = {"supervisor": {"waypoints", "r_t"}, "controller": {"gain_file"},
               "plant": {"initial_velocity"},
               "environment": _ENVIRONMENT_KEYS, "sensors": _SENSORS_KEYS}
_SYSTEM_KEYS = {"order", "connections", "validate", "scheme"}
_OUTPUT_KEYS = {"dir", "plots"}


@dataclass(frozen=True)
class ComponentSpec:
    role: str
    fmu: Path  # resolved, exists (unless the scenario was loaded without FMU checks)
    fmu_key: str  # the scenario key it came from, for messages
    step: float | None
    parameters: Mapping[str, Any]
    fmu_given: bool = False  # the scenario named the FMU (else the role's default file)
    keys: Mapping[str, str] = field(default_factory=dict)  # parameter -> scenario key set it


@dataclass(frozen=True)
class StopSpec:
    stall_speed: float = 6.0  # [m/s] paper table 1
    stall_time: float = 2.0  # [s]
    min_altitude: float = 0.0  # [m] ground contact when h <= this
    check_finite: bool = True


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
    waypoints: tuple[tuple[float, float], ...]  # (north, east) [m]; altitudes: parameter
    r_t: float | None  # [m]
    order: tuple[str, ...]
    connections: tuple[Connection, ...]
    validate: bool
    output: OutputSpec
    scheme: str = "gauss-seidel"
    raw: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False)

    def component(self, role: str) -> ComponentSpec:
        return next(c for c in self.components if c.role == role)


class _Ctx:
    def __init__(self, path: Path):
        self.path = path

    def err(self, key: str, what: str) -> ScenarioError:
        return ScenarioError(f"{self.path}: key '{key}': {what}")

    def table(self, data: Any, key: str, allowed: set[str]) -> dict:
        if not isinstance(data, dict):
            raise self.err(key, f"expected a table, got {_show(data)}")
        unknown = sorted(set(data) - allowed)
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
            raise self.err(full, f"expected a number, got {_show(v)}")
        if not math.isfinite(v):
            raise self.err(full, f"expected a finite number, got {v}")
        if positive and v <= 0:
            raise self.err(full, f"expected a number > 0, got {v}")
        if nonneg and v < 0:
            raise self.err(full, f"expected a number >= 0, got {v}")
        if at_most is not None and v > at_most:
            raise self.err(full, f"expected at most {at_most:g}, got {v:g}")
        return float(v)

    def string(self, data: dict, key: str, full: str, default: Any = ...) -> str:
        if key not in data:
            if default is ...:
                raise self.err(full, "missing")
            return default
        v = data[key]
        if not isinstance(v, str):
            raise self.err(full, f"expected a string, got {_show(v)}")
        return v

    def vector(self, data: dict, key: str, full: str, n: int, positive=False,
               nonneg=False) -> tuple[float, ...]:
        v = data[key]
        if not isinstance(v, list) or len(v) != n or not all(
                isinstance(x, int | float) and not isinstance(x, bool) for x in v):
            raise self.err(full, f"expected a list of {n} numbers, got {_show(v)}")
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
            raise self.err(full, f"expected true or false, got {_show(v)}")
        return v


def _show(v: Any) -> str:
    return repr(v) if not isinstance(v, (dict, list)) else type(v).__name__ + " " + repr(v)[:40]


def repo_root(start: Path) -> Path:
    """The nearest ancestor of `start` holding pyproject.toml (else the cwd)."""
    for p in [start, *start.parents]:
        if (p / "pyproject.toml").is_file():
            return p
    return Path.cwd()


def _resolve_file(ctx: _Ctx, value: str, key: str, what: str) -> Path:
    p = Path(value)
    base = ctx.path.parent
    candidates = [p] if p.is_absolute() else [base / p, repo_root(base.resolve()) / p,
                                               Path.cwd() / p]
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
    hint = " (build the FMUs: python build_fmus.py --out fmus)" if what == "FMU" else ""
    raise ctx.err(key, f"{what} file '{value}' not found (looked in {looked}){hint}")


def waypoints_to_string(waypoints) -> str:
    """[(n, e) or (n, e, h), ...] -> "n1,e1;n2,e2,h2" (the supervisor's `waypoints`
    parameter), repr-exact."""
    return ";".join(",".join(repr(float(x)) for x in wp) for wp in waypoints)


def load_scenario(path: Path | str, check_fmus: bool = True, *,
                  data: Mapping[str, Any] | None = None) -> Scenario:
    """Read and validate a scenario file (structure, values, FMU files).

    check_fmus=False skips the FMU file look-up (used to test the format alone).
    data: the parsed document to validate instead of reading `path` (a scenario built in
    memory, e.g. one run of a campaign); `path` still names it in messages and anchors
    its relative file names.
    """
    path = Path(path)
    ctx = _Ctx(path)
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
    h_ref = ctx.number(raw, "h_ref", "h_ref", 20.0)

    st = ctx.table(raw.get("stop", {}), "stop", _STOP_KEYS)
    stop = StopSpec(
        stall_speed=ctx.number(st, "stall_speed", "stop.stall_speed", 6.0, nonneg=True),
        stall_time=ctx.number(st, "stall_time", "stop.stall_time", 2.0, nonneg=True,
                              at_most=MAX_DURATION),
        min_altitude=ctx.number(st, "min_altitude", "stop.min_altitude", 0.0),
        check_finite=ctx.boolean(st, "check_finite", "stop.check_finite", True),
    )

    components = []
    waypoints: tuple[tuple[float, float], ...] = ()
    r_t = None
    initial_velocity = "air"
    for role, spec in ROLES.items():
        if role in OPTIONAL_ROLES and role not in raw:
            continue  # calm air / perfect sensors: the mission as without the component
        data = ctx.table(raw.get(role, {}), role, _COMPONENT_KEYS | _ROLE_EXTRA[role])
        fmu_key = f"{role}.fmu"
        fmu_value = ctx.string(data, "fmu", fmu_key, f"fmus/{spec.fmu_name}.fmu")
        fmu = Path(fmu_value)  # resolved after every key is checked
        step = ctx.number(data, "step", f"{role}.step", None, positive=True,
                          at_most=MAX_DURATION)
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
            raise ctx.err(full, f"expected a number, true/false or a string, got {_show(v)}")
        if role == "supervisor":
            given = _waypoints(ctx, data, stop.min_altitude)
            params["waypoints"] = waypoints_to_string(given)
            waypoints = tuple(wp[:2] for wp in given)
            if "r_t" in data:
                r_t = ctx.number(data, "r_t", "supervisor.r_t", positive=True)
                params["r_t"] = r_t
        if role == "supervisor":
            params["h_ref_default"] = h_ref
        if role == "plant":
            initial_velocity = ctx.string(data, "initial_velocity", "plant.initial_velocity",
                                          "air")
            if initial_velocity not in ("air", "ground"):
                raise ctx.err("plant.initial_velocity", "expected 'air' (init_u, v, w "
                              "relative to the air mass) or 'ground' (relative to NED), got "
                              f"{initial_velocity!r}")
        if role == "controller":
            if "gain_file" in data:
                gf = ctx.string(data, "gain_file", "controller.gain_file")
                params["gain_file"] = gf  # resolved after every key is checked
        for k in ("waypoints", "r_t", "gain_file", "h_ref_default"):
            if k in data.get("parameters", {}):
                where = "h_ref" if k == "h_ref_default" else f"{role}.{k}"
                raise ctx.err(f"{role}.parameters.{k}", f"set it as '{where}' instead")
        keys: dict[str, str] = {}
        if role == "environment":
            keys = _environment(ctx, data, params, h_ref)
        elif role == "sensors":
            keys = _sensors(ctx, data, params)
        components.append(ComponentSpec(role, fmu, fmu_key, step, MappingProxyType(params),
                                        "fmu" in data, MappingProxyType(keys)))
    present = tuple(c.role for c in components)
    if initial_velocity == "air":
        components = _air_relative_start(ctx, components)
    if "environment" in present:
        plant_params = next(c for c in components if c.role == "plant").parameters
        fed = sorted(set(plant_params) & {"wind_north", "wind_east", "wind_down"})
        if fed:
            raise ctx.err(f"plant.parameters.{fed[0]}", "the [environment] feeds the plant's "
                          "wind inputs; give the wind there ('environment.wind') instead")

    sy = ctx.table(raw.get("system", {}), "system", _SYSTEM_KEYS)
    order = default_order(present)
    if "order" in sy:
        o = sy["order"]
        if not isinstance(o, list) or sorted(map(str, o)) != sorted(present) or not all(
                isinstance(x, str) for x in o):
            raise ctx.err("system.order", f"expected a list of the roles {sorted(present)} "
                          f"each once, got {_show(o)}")
        order = tuple(o)
    connections = default_connections(present)
    if "connections" in sy:
        cons = sy["connections"]
        if not isinstance(cons, list):
            raise ctx.err("system.connections", f"expected a list, got {_show(cons)}")
        parsed = []
        for i, c in enumerate(cons):
            key = f"system.connections[{i}]"
            if (not isinstance(c, list) or len(c) != 2 or not all(isinstance(x, str) for x in c)
                    or not all("." in x for x in c)):
                raise ctx.err(key, f"expected ['role.output', 'role.input'], got {_show(c)}")
            parsed.append(Connection.parse(c[0], c[1]))
            if parsed[-1].from_role not in present or parsed[-1].to_role not in present:
                raise ctx.err(key, f"unknown role in {c} (roles: {sorted(present)})")
        connections = tuple(parsed)
    validate = ctx.boolean(sy, "validate", "system.validate", True)
    scheme = ctx.string(sy, "scheme", "system.scheme", "gauss-seidel")
    if scheme not in SCHEMES:
        raise ctx.err("system.scheme", f"expected one of {', '.join(SCHEMES)}, got {scheme!r}")

    ou = ctx.table(raw.get("output", {}), "output", _OUTPUT_KEYS)
    out_dir = ctx.string(ou, "dir", "output.dir", None)
    output = OutputSpec(dir=Path(out_dir) if out_dir else None,
                        plots=ctx.boolean(ou, "plots", "output.plots", True))
    resolved = []
    for c in components:  # gain files relative to the scenario, whichever loop flies it
        fmu = _resolve_file(ctx, str(c.fmu), c.fmu_key, "FMU") if check_fmus else c.fmu
        params = dict(c.parameters)
        for var, key in (("gain_file", "controller.gain_file"),
                         ("rollhold_gain_file", "controller.parameters.rollhold_gain_file")):
            if c.role == "controller" and isinstance(params.get(var), str) and params[var]:
                params[var] = str(_resolve_file(ctx, params[var], key, "gain"))
        resolved.append(ComponentSpec(c.role, fmu, c.fmu_key, c.step,
                                      MappingProxyType(params), c.fmu_given, c.keys))
    components = resolved
    return Scenario(path=path, name=name, description=description, duration=duration,
                    h_ref=h_ref, stop=stop, components=tuple(components),
                    waypoints=waypoints, r_t=r_t, order=order, connections=connections,
                    validate=validate, output=output, raw=raw, scheme=scheme)


def _air_relative_start(ctx: _Ctx, components: list[ComponentSpec]) -> list[ComponentSpec]:
    """plant.initial_velocity = "air": the plant's init_u, v, w (given or the paper's) are
    the body velocity relative to the air mass, so the ground-relative state the plant
    starts from adds the wind at t = 0 in body axes: the plant's wind_* parameters, or
    the environment's whole wind at its first sample (mean, shear, the turbulence's
    first draw, gusts: `_environment_wind_at_start`), so that a turbulent start is not a
    gust step. No wind: nothing changes."""
    by_role = {c.role: c for c in components}
    plant = by_role["plant"]
    src = by_role.get("environment")
    names = ("mean_wind_north", "mean_wind_east", "mean_wind_down") if src else (
        "wind_north", "wind_east", "wind_down")

    def number(spec: ComponentSpec, name: str, default: float) -> float:
        v = spec.parameters.get(name, default)
        if isinstance(v, bool) or not isinstance(v, int | float):
            key = spec.keys.get(name, f"{spec.role}.parameters.{name}")
            raise ctx.err(key, f"expected a number, got {_show(v)}")
        return float(v)

    wind = [number(src or plant, n, 0.0) for n in names]
    h0 = plant.parameters.get("init_h", PAPER_INITIAL["h"])
    if src is not None and isinstance(h0, int | float) and not isinstance(h0, bool):
        wind = _environment_wind_at_start(src, float(h0), wind)
    if not any(wind):
        return components  # (a bad init_* then gets the plant's own message)
    p = dict(plant.parameters)
    get = {n: number(plant, f"init_{n}", PAPER_INITIAL[n]) for n in PAPER_INITIAL}
    u, v, w = body_velocity_in_wind(get["u"], get["v"], get["w"], get["phi"], get["theta"],
                                    get["psi"], wind)
    p.update(init_u=u, init_v=v, init_w=w)
    keys = {**plant.keys, **{f"init_{n}": "plant.initial_velocity" for n in "uvw"}}
    new = ComponentSpec(plant.role, plant.fmu, plant.fmu_key, plant.step,
                        MappingProxyType(p), plant.fmu_given, MappingProxyType(keys))
    return [new if c is plant else c for c in components]


def _environment_wind_at_start(env: ComponentSpec, h0: float, mean: list) -> list[float]:
    """The wind [north, east, down] the environment gives at t = 0 for an aircraft at h0
    [m]: the mean wind, the shear at h0, the turbulence's first (stationary) draw and any
    gust, from mav-igc's environment model with the scenario's parameters (what the
    MavEnvironment FMU and the in-process loop output at their first sample). Parameters
    it cannot take (another environment FMU's, or bad values, which that component's
    initialisation reports): the mean wind."""
    from environment.stepper import STEPPER

    try:
        cfg = STEPPER.configure(STEPPER.parameter_values(dict(env.parameters)))
        u = STEPPER.declaration.Inputs(h=h0)
        y = STEPPER.output(0.0, STEPPER.initial(0.0, u, cfg), u, cfg)
    except (TypeError, ValueError):  # (InputError is one) the component names what is wrong
        return mean
    return [float(y.wind_north), float(y.wind_east), float(y.wind_down)]


def body_velocity_in_wind(ur: float, vr: float, wr: float, phi: float, theta: float,
                          psi: float, wind) -> tuple[float, float, float]:
    """Body velocity relative to NED [m/s] (body axes) of an aircraft whose velocity
    relative to the air is (ur, vr, wr) (body axes) in the wind (north, east, down) [m/s]
    relative to NED, expressed in NED: v_ground = v_air + R_bn wind (3-2-1 Euler), the
    wind triangle of `plant.dynamics.air_data` solved the other way (exactly: its
    subtraction of the negated wind)."""
    from plant.dynamics import air_data

    u, v, w, *_ = air_data(ur, vr, wr, phi, theta, psi, *(-float(c) for c in wind))
    return u, v, w


def _waypoints(ctx: _Ctx, data: dict, floor: float) -> tuple[tuple[float, ...], ...]:
    if "waypoints" not in data:
        raise ctx.err("supervisor.waypoints", "missing (a list of [north, east] or "
                      "[north, east, altitude] in metres)")
    wps = data["waypoints"]
    if not isinstance(wps, list):
        raise ctx.err("supervisor.waypoints",
                      f"expected a list of [north, east] pairs, got {_show(wps)}")
    if len(wps) < 1:
        raise ctx.err("supervisor.waypoints", "expected at least one waypoint, got none")
    out = []
    for i, wp in enumerate(wps):
        key = f"supervisor.waypoints[{i}]"
        ok = isinstance(wp, list) and len(wp) in (2, 3) and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in wp)
        if not ok:
            bad = wp
            if isinstance(wp, list):
                bad = next((x for x in wp if isinstance(x, bool) or not isinstance(
                    x, (int, float))), wp)
            raise ctx.err(key, f"expected [north, east] or [north, east, altitude] numbers, "
                          f"got {_show(bad)}")
        if not all(math.isfinite(x) for x in wp):
            raise ctx.err(key, f"expected finite numbers, got {wp}")
        n, e = float(wp[0]), float(wp[1])
        if out and out[-1][:2] == (n, e):
            raise ctx.err(key, f"duplicate of waypoint {i - 1} ({n:g}, {e:g})")
        if len(wp) == 3 and not float(wp[2]) > floor:
            raise ctx.err(key, f"altitude {float(wp[2]):g} m is at or below the ground "
                               f"(stop.min_altitude = {floor:g} m)")
        out.append((n, e) if len(wp) == 2 else (n, e, float(wp[2])))
    return tuple(out)


def _check_types(ctx: _Ctx, spec: ComponentSpec, itf: Interface) -> None:
    for k, v in spec.parameters.items():
        key = f"{spec.role}.parameters.{k}"
        if k == "waypoints":
            key = "supervisor.waypoints"
        elif k in ("r_t", "gain_file"):
            key = f"{spec.role}.{k}"
        elif k == "h_ref_default":
            key = "h_ref"
        key = spec.keys.get(k, key)
        var = itf.variables.get(k)
        if var is None:
            raise ctx.err(key, f"{itf.path.name} ({spec.role}) has no variable '{k}'")
        if var.causality not in ("parameter", "input"):
            raise ctx.err(key, f"'{k}' in {itf.path.name} is an {var.causality}, "
                          "not a parameter or input")
        want = {"Real": (int, float), "Integer": (int,), "Boolean": (bool,),
                "String": (str,)}[var.type]
        if (isinstance(v, bool) and var.type != "Boolean") or not isinstance(v, want):
            raise ctx.err(key, f"'{k}' is a {var.type} in {itf.path.name}, got {_show(v)}")


def build_system(scenario: Scenario, direct: bool = False,
                 steppers: Mapping[str, Any] | None = None) -> tuple[System, RunOptions]:
    """The scenario's `System` (every interface resolved and checked) and its run options.

    direct=False: each role runs the FMU the scenario names (or the role's default file),
    checked against its role. direct=True: each role runs its stepper in process
    (`master.direct`); a role whose FMU the scenario names explicitly must be ours (its
    modelName that of the role's declaration), else the in-process loop would silently
    fly another model. steppers: role -> `fmikit.component.Stepper` to run instead of the
    role's own (direct=True only; e.g. an open-loop stand-in).
    Raises `ScenarioError` / `InterfaceMismatchError` naming the scenario file and key.
    """
    ctx = _Ctx(scenario.path)
    comps = []
    for spec in scenario.components:
        role = ROLES[spec.role]
        stepper = None
        if direct:
            given = (steppers or {}).get(spec.role)
            stepper = given if given is not None else role.stepper()
            itf = interface_of_declaration(stepper.declaration)
            if spec.fmu_given and given is None:
                _check_ours(ctx, spec, stepper.declaration.model_name)
            fmu = None
        else:
            try:
                itf = read_interface(spec.fmu, validate=scenario.validate)
            except InputError as exc:
                raise ctx.err(spec.fmu_key, str(exc)) from None
            fmu = spec.fmu
        step = spec.step if spec.step is not None else (itf.step or role.step)
        try:
            check_role(itf, role, step)
        except InterfaceMismatchError as exc:
            raise InterfaceMismatchError(
                f"{scenario.path}: key '{spec.fmu_key}': {exc}", exc.diff) from None
        _check_types(ctx, spec, itf)
        comps.append(Component(spec.role, fmu, dict(spec.parameters), step, interface=itf,
                               stepper=stepper))
    try:
        system = resolve(System(components=tuple(comps), connections=scenario.connections,
                                order=scenario.order, scheme=scenario.scheme))
        n_ticks = system.n_ticks(scenario.duration)
    except InputError as exc:
        raise ScenarioError(f"{scenario.path}: {exc}") from None
    if n_ticks > MAX_TICKS:
        raise ctx.err("duration", f"{scenario.duration:g} s are {n_ticks} ticks of "
                      f"{system.tick:g} s, more than the {MAX_TICKS} a run may have")
    return system, RunOptions(duration=scenario.duration, stop=mission_stops(scenario.stop),
                              check_finite=scenario.stop.check_finite,
                              validate=scenario.validate)


def _check_ours(ctx: _Ctx, spec: ComponentSpec, model_name: str) -> None:
    fmu = spec.fmu if spec.fmu.is_absolute() and spec.fmu.is_file() else _resolve_file(
        ctx, str(spec.fmu), spec.fmu_key, "FMU")
    try:
        itf = read_interface(fmu, validate=False)
    except InputError as exc:
        raise ctx.err(spec.fmu_key, str(exc)) from None
    if itf.model_name != model_name:
        raise ctx.err(spec.fmu_key, f"the in-process loop runs {model_name} for role "
                      f"'{spec.role}', but {itf.path.name} is {itf.model_name}; run it "
                      "through the FMU master instead")


def mission_stops(st: StopSpec) -> tuple[Threshold, ...]:
    """The mission's stop conditions: complete, ground contact, stall held."""
    return (Threshold("supervisor.mission_complete", "true", outcome="complete",
                      reason="all waypoints done"),
            Threshold("plant.h", "<=", st.min_altitude, 0.0, "failed",
                      f"ground contact (h <= {st.min_altitude:g} m)"),
            Threshold("plant.airspeed", "<", st.stall_speed, st.stall_time, "failed",
                      f"stall (airspeed < {st.stall_speed:g} m/s for more than "
                      f"{st.stall_time:g} s)"))


def supervisor_r_t(system: System) -> float | None:
    """The reach radius the supervisor flies with: the scenario's, else its FMU default."""
    c = system.component("supervisor")
    if "r_t" in c.parameters:
        return float(c.parameters["r_t"])
    var = c.interface.variables.get("r_t")
    return float(var.start) if var is not None and var.start is not None else None


# ----------------------------------------------------------------------------- optional roles
def _seed(ctx: _Ctx, data: dict, full: str) -> int:
    v = data["seed"]
    if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= MAX_SEED:
        raise ctx.err(full, f"expected an integer in [0, {MAX_SEED}], got {_show(v)}")
    return v


class _Setter:
    """Sets FMU parameters from scenario keys, refusing one also given in `parameters`."""

    def __init__(self, ctx: _Ctx, role: str, data: dict, params: dict):
        self.ctx, self.role, self.params, self.keys = ctx, role, params, {}
        self.given = set(data.get("parameters", {}))

    def __call__(self, name: str, value, key: str, default: bool = False) -> None:
        if name in self.given:
            if default:
                return  # a derived default never overrides an explicit FMU parameter
            raise self.ctx.err(f"{self.role}.parameters.{name}",
                               f"set by '{self.role}.{key}'; give it once")
        self.params[name] = value
        self.keys[name] = f"{self.role}.{key}"


_GUST_KEYS = {"start", "duration", "length", "amplitude", "direction"}


def _environment(ctx: _Ctx, data: dict, params: dict, h_ref: float) -> dict[str, str]:
    """The [environment] keys (scenarios/README.md) -> MavEnvironment parameters, into
    `params`; returns parameter -> scenario key (for messages)."""
    put = _Setter(ctx, "environment", data, params)
    if "seed" in data:
        put("seed", _seed(ctx, data, "environment.seed"), "seed")
    polar = {"wind_speed", "wind_from_deg", "wind_down"} & set(data)
    if "wind" in data and polar:
        raise ctx.err("environment.wind", "give either 'wind' = [north, east, down] or "
                      f"'wind_speed' and 'wind_from_deg', not both (also got {sorted(polar)})")
    mean = None
    if "wind" in data:
        mean = ctx.vector(data, "wind", "environment.wind", 3)
        put("mean_wind_north", mean[0], "wind")
        put("mean_wind_east", mean[1], "wind")
        put("mean_wind_down", mean[2], "wind")
    elif polar:
        speed = ctx.number(data, "wind_speed", "environment.wind_speed", 0.0, nonneg=True)
        if speed > 0 and "wind_from_deg" not in data:
            raise ctx.err("environment.wind_from_deg", "missing (the direction the wind "
                          "blows from, clockwise from north [deg])")
        frm = math.radians(ctx.number(data, "wind_from_deg", "environment.wind_from_deg", 0.0))
        mean = (-speed * math.cos(frm), -speed * math.sin(frm),
                ctx.number(data, "wind_down", "environment.wind_down", 0.0))
        put("mean_wind_north", mean[0], "wind_speed")
        put("mean_wind_east", mean[1], "wind_speed")
        put("mean_wind_down", mean[2], "wind_down")
    if "shear" in data:
        sn, se = ctx.vector(data, "shear", "environment.shear", 2)
        put("shear_north", sn, "shear")
        put("shear_east", se, "shear")
    shear_alt = ctx.number(data, "shear_altitude", "environment.shear_altitude", h_ref)
    put("shear_altitude", shear_alt, "shear_altitude" if "shear_altitude" in data else "h_ref",
        default="shear_altitude" not in data)
    if "turbulence" in data and "w20" in data:
        raise ctx.err("environment.w20", "give either 'turbulence' (a MIL-F-8785C severity) "
                      "or 'w20', not both")
    if "turbulence" in data:
        level = ctx.string(data, "turbulence", "environment.turbulence")
        if level not in W20_PRESETS:
            raise ctx.err("environment.turbulence", f"expected one of "
                          f"{', '.join(W20_PRESETS)}, got {level!r}")
        put("w20", W20_PRESETS[level], "turbulence")
    if "w20" in data:
        put("w20", ctx.number(data, "w20", "environment.w20", nonneg=True), "w20")
    if "sigma" in data:
        for a, v in zip("uvw", ctx.vector(data, "sigma", "environment.sigma", 3, nonneg=True),
                        strict=True):
            put(f"sigma_{a}", v, "sigma")
    if "scale_length" in data:
        for a, v in zip("uvw", ctx.vector(data, "scale_length", "environment.scale_length", 3,
                                          positive=True), strict=True):
            put(f"scale_{a}", v, "scale_length")
    altitude = ctx.number(data, "altitude", "environment.altitude", h_ref, positive=True)
    alt_key = "altitude" if "altitude" in data else "h_ref"
    turbulent = params.get("w20", 0.0) > 0 or any(params.get(f"sigma_{a}", -1.0) > 0
                                                  for a in "uvw")
    lo, hi = LOW_ALTITUDE_RANGE
    if turbulent and "scale_length" not in data and "altitude" not in put.given and not (
            lo <= altitude <= hi):
        raise ctx.err(f"environment.{alt_key}" if alt_key == "altitude" else "h_ref",
                      f"the MIL-F-8785C low-altitude turbulence needs an altitude in "
                      f"[{lo:.3f}, {hi:.1f}] m (10 to 1000 ft), got {altitude:g} m")
    put("altitude", altitude, alt_key, default=alt_key == "h_ref")
    if "airspeed" in data:
        put("airspeed", ctx.number(data, "airspeed", "environment.airspeed", positive=True),
            "airspeed")
    if "turbulence_axis_deg" in data:
        put("turbulence_axis", math.radians(ctx.number(
            data, "turbulence_axis_deg", "environment.turbulence_axis_deg")),
            "turbulence_axis_deg")
    elif mean is not None and (mean[0] != 0.0 or mean[1] != 0.0):
        put("turbulence_axis", math.atan2(mean[1], mean[0]), "wind", default=True)
    if "gust" in data:
        airspeed = params.get("airspeed", ENVIRONMENT_DEFAULTS["airspeed"])
        put("gusts", format_gusts(_gusts(ctx, data["gust"], airspeed)), "gust")
    return put.keys


def _gusts(ctx: _Ctx, gusts, airspeed: float) -> list[tuple[float, ...]]:
    if not isinstance(gusts, list):
        raise ctx.err("environment.gust", "expected [[environment.gust]] tables, got "
                      f"{_show(gusts)}")
    out = []
    for i, g in enumerate(gusts):
        key = f"environment.gust[{i}]"
        g = ctx.table(g, key, _GUST_KEYS)
        start = ctx.number(g, "start", f"{key}.start", nonneg=True)
        if ("duration" in g) == ("length" in g):
            raise ctx.err(f"{key}.duration", "give exactly one of 'duration' [s] (the whole "
                          "gust) and 'length' [m] (d_m, the distance to the peak)")
        if "duration" in g:
            duration = ctx.number(g, "duration", f"{key}.duration", positive=True)
        else:
            duration = 2.0 * ctx.number(g, "length", f"{key}.length", positive=True) / airspeed
        amplitude = ctx.number(g, "amplitude", f"{key}.amplitude", nonneg=True)
        if "direction" not in g:
            raise ctx.err(f"{key}.direction", "missing ([north, east, down] of the gust "
                          "velocity; normalised)")
        d = ctx.vector(g, "direction", f"{key}.direction", 3)
        norm = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        if norm == 0.0:
            raise ctx.err(f"{key}.direction", "expected a non-zero vector, got [0, 0, 0]")
        out.append((start, duration, *(amplitude * x / norm for x in d)))
    return out


def _sensors(ctx: _Ctx, data: dict, params: dict) -> dict[str, str]:
    """The [sensors] keys (scenarios/README.md) -> MavSensors parameters, into `params`;
    returns parameter -> scenario key (for messages)."""
    put = _Setter(ctx, "sensors", data, params)
    if "seed" in data:
        put("seed", _seed(ctx, data, "sensors.seed"), "seed")
    errors = ctx.string(data, "errors", "sensors.errors", "typical")
    if errors not in ("typical", "none"):
        raise ctx.err("sensors.errors", f"expected 'typical' or 'none', got {errors!r}")
    if errors == "none":  # every error 0; explicit [sensors.parameters] still win
        for name in SENSOR_ERRORS:
            put(name, 0.0, "errors", default=True)
    if "gps_period" in data:
        put("gps_period", ctx.number(data, "gps_period", "sensors.gps_period", positive=True),
            "gps_period")
    if "gps_latency" in data:
        put("gps_latency", ctx.number(data, "gps_latency", "sensors.gps_latency",
                                      nonneg=True), "gps_latency")
    return put.keys
