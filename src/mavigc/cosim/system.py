"""The co-simulation system as data: components, connections, stepping order and scheme, tick.

A `System` is plain frozen data built from a scenario file (or by hand in a test); the
executors only run it: `cosim.engine` through FMI (fmpy), `cosim.direct` in process on
the components' steppers. It knows nothing of missions or roles beyond their names.
Time lives on an integer grid:

* every component step is expressed as an integer number of nanoseconds
  (`step_ns`), and rejected if it is not one to within 1e-6 ns;
* the base tick is the gcd of those integers, ``tick_ns = gcd(step_ns...)``;
* master time is ``t_k = k * tick_ns * 1e-9`` (never accumulated);
* a component with step ``h`` is stepped at every tick ``k`` with
  ``k % (h / tick) == 0``, over ``[t_k, t_k + h)``.

Schemes: "gauss-seidel" steps the due components one after the other in `order`, each
reading the latest outputs (a component later in the order sees outputs already advanced
this tick); "jacobi" gives every due component the outputs as they were at the start of the
tick (what parallel masters such as libcosim do: one extra sample on every connection
against Gauss-Seidel's forward edges).

Each component carries its `Interface` once resolved (`resolve`: read from the FMU's
modelDescription, or built from a `mavigc.fmi.component.Declaration`), and optionally a
`mavigc.fmi.component.Stepper` for in-process execution. Connection checks
(`check_connections`) refuse a connection when a name does not exist, the causality is not
output -> input, the types differ or the units differ.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

from mavigc.cosim.errors import ConnectionCheckError, FmuLoadError, SystemError_

__all__ = [
    "NS_PER_S",
    "SCHEMES",
    "resolve",
    "interface_of_declaration",
    "Variable",
    "Interface",
    "Component",
    "Connection",
    "System",
    "read_interface",
    "check_fmu_archive",
    "seconds_to_ns",
    "check_connections",
    "init_passes",
]

log = logging.getLogger(__name__)

NS_PER_S = 1_000_000_000  # [ns/s]
MAX_SECONDS = 2**62 / NS_PER_S  # [s] about 146 years: any time on the grid fits 64 bits
SCHEMES = ("gauss-seidel", "jacobi")


@dataclass(frozen=True)
class Variable:
    """One scalar variable of an FMU, as read from its modelDescription."""

    name: str
    vr: int
    type: str  # "Real" | "Integer" | "Boolean" | "String"
    causality: str  # "input" | "output" | "parameter" | "local" | ...
    variability: str
    initial: str | None
    unit: str | None
    start: Any = None


@dataclass(frozen=True)
class Interface:
    """What an FMU offers: its variables by name, and its DefaultExperiment step."""

    path: Path
    model_name: str
    model_identifier: str
    guid: str
    variables: Mapping[str, Variable]
    step: float | None  # DefaultExperiment stepSize [s], None if absent
    md: Any = field(default=None, repr=False, compare=False)  # fmpy ModelDescription
    variable_step: bool = True  # canHandleVariableCommunicationStepSize
    fmi_version: str = "2.0"  # "2.0" or "3.0": the engine picks the API by it


#: FMI 3.0 types as the FMI 2.0 names the system speaks in (a 2.0 output connects to a
#: 3.0 input of the same kind)
FMI3_TYPE_NAMES = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean",
                   "String": "String"}


@dataclass(frozen=True)
class Component:
    """One FMU instance in the system.

    role: unique name of the component in the system ("plant", "controller", ...).
    fmu: path to the .fmu file.
    parameters: start values by variable name (parameters, or inputs that are not
        connected), applied in the phase fmpy's rules allow.
    step: communication step [s]; must be an integer multiple of the system tick.
    interface: what the component offers (None until `resolve` reads it from `fmu`).
    stepper: its in-process model (`mavigc.fmi.component.Stepper`) for `cosim.direct`; None
        for a component that only exists as an FMU.
    """

    role: str
    fmu: Path | None
    parameters: Mapping[str, Any] = field(default_factory=dict)
    step: float = 0.02
    interface: Interface | None = field(default=None, repr=False, compare=False)
    stepper: Any = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.fmu is not None:
            object.__setattr__(self, "fmu", Path(self.fmu))
        object.__setattr__(self, "parameters", MappingProxyType(dict(self.parameters)))

    @property
    def step_ns(self) -> int:
        return seconds_to_ns(self.step, f"component '{self.role}' step")


@dataclass(frozen=True)
class Connection:
    """``from_role.from_var -> to_role.to_var`` (an output feeding an input)."""

    from_role: str
    from_var: str
    to_role: str
    to_var: str

    @classmethod
    def parse(cls, source: str, target: str) -> Connection:
        """Build from ``"plant.h"``, ``"controller.h"`` (the role is before the first dot)."""
        try:
            fr, fv = source.split(".", 1)
            tr, tv = target.split(".", 1)
        except ValueError:
            raise ConnectionCheckError(
                f"connection {source!r} -> {target!r}: expected 'role.variable' on both sides"
            ) from None
        return cls(fr, fv, tr, tv)

    def __str__(self) -> str:
        return f"{self.from_role}.{self.from_var} -> {self.to_role}.{self.to_var}"


@dataclass(frozen=True)
class System:
    """Components, connections and the Gauss-Seidel stepping order.

    order: roles in the order they are stepped within one tick; every component
        appears exactly once.
    scheme: "gauss-seidel" (each reads the latest outputs, in `order`) or "jacobi"
        (each due component reads the outputs of the start of the tick).
    """

    components: tuple[Component, ...]
    connections: tuple[Connection, ...]
    order: tuple[str, ...]
    scheme: str = "gauss-seidel"

    def __post_init__(self) -> None:
        if self.scheme not in SCHEMES:
            raise SystemError_(f"system: scheme {self.scheme!r} is not one of {SCHEMES}")
        object.__setattr__(self, "components", tuple(self.components))
        object.__setattr__(self, "connections", tuple(self.connections))
        object.__setattr__(self, "order", tuple(self.order))
        roles = [c.role for c in self.components]
        dup = sorted({r for r in roles if roles.count(r) > 1})
        if dup:
            raise SystemError_(f"system: duplicate component role(s) {dup}")
        if sorted(self.order) != sorted(roles):
            raise SystemError_(
                f"system: stepping order {list(self.order)} must list every component "
                f"role exactly once (roles: {roles})"
            )
        for c in self.components:
            _ = c.step_ns  # validates the step
            if c.step <= 0:
                raise SystemError_(f"component '{c.role}': step must be > 0 s, got {c.step}")

    def component(self, role: str) -> Component:
        for c in self.components:
            if c.role == role:
                return c
        raise KeyError(role)

    @property
    def tick_ns(self) -> int:
        """Base tick [ns] = gcd of all component steps in integer nanoseconds."""
        return math.gcd(*(c.step_ns for c in self.components))

    @property
    def tick(self) -> float:
        """Base tick [s]."""
        return self.tick_ns / NS_PER_S

    def period_ticks(self, role: str) -> int:
        """How many base ticks one step of `role` spans."""
        return self.component(role).step_ns // self.tick_ns

    def n_ticks(self, duration: float) -> int:
        """Number of base ticks in `duration` [s]; it must be a multiple of the tick."""
        d_ns = seconds_to_ns(duration, "duration")
        if d_ns % self.tick_ns:
            raise SystemError_(
                f"duration {duration} s is not an integer multiple of the base tick "
                f"{self.tick} s"
            )
        return d_ns // self.tick_ns

    def time(self, k: int) -> float:
        """Master time [s] of tick k: k * tick, computed from integers."""
        return k * self.tick_ns / NS_PER_S


def seconds_to_ns(seconds: float, what: str) -> int:
    """Seconds -> integer nanoseconds; refuse values that are not on the ns grid."""
    if not isinstance(seconds, (int, float)) or not math.isfinite(seconds):
        raise SystemError_(f"{what}: expected a finite number of seconds, got {seconds!r}")
    if abs(seconds) > MAX_SECONDS:  # beyond this the nanosecond grid overflows 64 bits
        raise SystemError_(f"{what}: {seconds:g} s is more than the {MAX_SECONDS:g} s the "
                           "master's nanosecond clock holds")
    ns = round(seconds * NS_PER_S)
    if abs(seconds * NS_PER_S - ns) > max(1e-3, abs(ns) * 1e-12):  # float noise only
        raise SystemError_(f"{what}: {seconds} s is not a whole number of nanoseconds")
    return ns


def read_interface(path: Path | str, validate: bool = True) -> Interface:
    """Read an FMU's modelDescription into an `Interface`.

    validate=True runs fmpy's XSD and semantic checks; a failure is an `FmuLoadError`
    naming the file and the problems. Plain pythonfmu 0.7.0 FMUs fail it (no
    InitialUnknowns); FMUs built on `mavigc.fmi.base` pass.
    """
    path = Path(path)
    try:
        if not path.is_file():
            what = "is a folder, expected an .fmu file" if path.is_dir() else "FMU file not found"
            raise FmuLoadError(f"{path}: {what}")
        st = path.stat()
        key = (str(path.resolve()), st.st_size, st.st_mtime_ns, st.st_ino, bool(validate))
    except OSError as exc:  # a name too long for the file system
        raise FmuLoadError(f"{_show(path)}: {exc.strerror or exc}") from None
    known = _INTERFACES.get(key)
    if known is None:
        known = _INTERFACES[key] = _read_interface(path, validate)
    return known if known.path == path else replace(known, path=path)


#: (resolved path, size, mtime, inode, validate) -> Interface: an FMU file read once per
#: process (a campaign helper flies the same FMUs hundreds of times; the XSD validation
#: and the parse cost 5-20 ms each)
_INTERFACES: dict[tuple, Interface] = {}


def _read_interface(path: Path, validate: bool) -> Interface:
    from fmpy import read_model_description
    from fmpy.model_description import ValidationError

    names = _archive_names(path)
    try:
        md = read_model_description(str(path), validate=validate)
    except ValidationError as exc:
        problems = "; ".join(str(p) for p in getattr(exc, "problems", [])) or str(exc)
        raise FmuLoadError(f"{path}: modelDescription does not validate: {problems}") from None
    except Exception as exc:  # zip or XML errors
        raise FmuLoadError(f"{path}: cannot read modelDescription: {exc}") from None
    if md.coSimulation is None:
        raise FmuLoadError(f"{path}: not a co-simulation FMU")
    check_fmu_archive(path, md, names)
    fmi3 = str(md.fmiVersion).startswith("3")
    variables = {
        v.name: Variable(
            name=v.name,
            vr=int(v.valueReference),
            type=FMI3_TYPE_NAMES.get(v.type, v.type) if fmi3 else v.type,
            causality=v.causality,
            variability=v.variability,
            initial=v.initial,
            unit=v.unit if v.unit is not None else (
                v.declaredType.unit if v.declaredType is not None else None
            ),
            start=v.start,
        )
        for v in md.modelVariables
        if not (fmi3 and v.causality == "independent")  # FMI 3.0's time
    }
    step = None
    if md.defaultExperiment is not None and md.defaultExperiment.stepSize is not None:
        step = float(md.defaultExperiment.stepSize)
    return Interface(
        path=path,
        model_name=md.modelName,
        model_identifier=md.coSimulation.modelIdentifier,
        guid=md.guid,
        variables=MappingProxyType(variables),
        step=step,
        md=md,
        variable_step=bool(md.coSimulation.canHandleVariableCommunicationStepSize),
        fmi_version="3.0" if fmi3 else "2.0",
    )


def _show(path) -> str:
    from mavigc.fmi.datafile import show_path

    return show_path(path)


def _archive_names(path: Path) -> set[str]:
    """The member names of the FMU archive; FmuLoadError if it is no zip, has no
    modelDescription.xml, or cannot be read."""
    import zipfile

    try:
        with zipfile.ZipFile(path) as zf:
            names = set(zf.namelist())
    except zipfile.BadZipFile:
        raise FmuLoadError(f"{path}: not an FMU (not a zip archive)") from None
    except OSError as exc:
        raise FmuLoadError(f"{path}: cannot read the FMU ({exc.strerror or exc})") from None
    if "modelDescription.xml" not in names:
        raise FmuLoadError(f"{path}: not an FMU (no modelDescription.xml in the archive)")
    return names


def _elf_machine(head: bytes) -> tuple[int, int] | None:
    """(class, machine) of an ELF header (class 1: 32-bit, 2: 64-bit), else None."""
    if len(head) < 20 or head[:4] != b"\x7fELF":
        return None
    order = "little" if head[5] == 1 else "big"
    return head[4], int.from_bytes(head[18:20], order)


def _host_elf() -> tuple[int, int] | None:
    import sys

    try:
        with open(sys.executable, "rb") as f:
            return _elf_machine(f.read(64))
    except OSError:
        return None


def _importable_here(name: str, names: set[str]) -> bool:
    """Module `name` is in the FMU's resources/ or on this interpreter's path."""
    import importlib.machinery
    import sys

    res = f"resources/{name}"
    if f"{res}.py" in names or f"{res}/__init__.py" in names or any(
            n.startswith(f"{res}.") and n.endswith((".so", ".pyd")) for n in names):
        return True
    if name in sys.builtin_module_names:
        return True
    try:
        return (importlib.machinery.FrozenImporter.find_spec(name) is not None
                or importlib.machinery.PathFinder.find_spec(name) is not None)
    except (ImportError, ValueError):
        return False


def _slave_imports(tree) -> list[tuple[str, int]]:
    """Top-level module names the slave script imports (absolute imports outside a
    `try`), with their line."""
    import ast

    out: list[tuple[str, int]] = []

    def visit(node, in_try: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                continue  # imported when called, if ever
            if isinstance(child, ast.Import) and not in_try:
                out.extend((a.name.split(".")[0], child.lineno) for a in child.names)
            elif isinstance(child, ast.ImportFrom) and not in_try and child.level == 0:
                out.append((child.module.split(".")[0], child.lineno))
            visit(child, in_try or isinstance(child, ast.Try))

    visit(tree, False)
    return out


def check_fmu_archive(path: Path | str, md=None, names: set[str] | None = None) -> None:
    """Refuse an FMU that cannot run in this process, before anything is loaded (a
    pythonfmu FMU without its slave script segfaults at fmi2Instantiate): it must be a zip
    with modelDescription.xml, a co-simulation binary for this platform (and for this
    machine: an ELF binary's class and machine must be those of this interpreter), and,
    when pythonfmu made it (resources/slavemodule.txt, or its generationTool), the slave
    module slavemodule.txt names in resources/, valid Python, whose imports are in
    resources/ or on this interpreter's path. `FmuLoadError` naming the file and what is
    missing."""
    import ast
    import sys
    import zipfile

    import fmpy

    path = Path(path)
    if names is None:
        names = _archive_names(path)
    if md is None:
        from fmpy import read_model_description

        try:
            md = read_model_description(str(path), validate=False)
        except Exception as exc:  # XML errors
            raise FmuLoadError(f"{path}: cannot read modelDescription: {exc}") from None
    if md.coSimulation is None:
        raise FmuLoadError(f"{path}: not a co-simulation FMU")
    mid = md.coSimulation.modelIdentifier
    folder = fmpy.platform_tuple if str(md.fmiVersion).startswith("3") else fmpy.platform
    binary = f"binaries/{folder}/{mid}{fmpy.sharedLibraryExtension}"
    if binary not in names:
        others = sorted({n.split("/")[1] for n in names
                         if n.startswith("binaries/") and n.count("/") >= 2 and n.split("/")[2]})
        has = f"it has binaries for {', '.join(others)} only" if others else "it has no binaries"
        raise FmuLoadError(f"{path}: no binary for this platform ({binary} is missing; "
                           f"{has})")
    with zipfile.ZipFile(path) as zf:
        head = zf.open(binary).read(64)
        if sys.platform.startswith("linux"):
            elf, host = _elf_machine(head), _host_elf()
            if elf is None:
                raise FmuLoadError(f"{path}: {binary} is not a shared library (no ELF header)")
            if host is not None and elf != host:
                raise FmuLoadError(f"{path}: {binary} is built for another machine (ELF class "
                                   f"{elf[0]}, machine {elf[1]}; this Python is class "
                                   f"{host[0]}, machine {host[1]})")
        tool = (md.generationTool or "").lower()
        if "resources/slavemodule.txt" not in names:
            if "pythonfmu" in tool:
                raise FmuLoadError(f"{path}: resources/slavemodule.txt is missing (pythonfmu "
                                   "needs it to find the slave class)")
            return
        module = zf.read("resources/slavemodule.txt").decode("utf-8", "replace").strip()
        script = f"resources/{module}.py"
        if not module or script not in names:
            raise FmuLoadError(f"{path}: the Python slave module {script} named by "
                               "resources/slavemodule.txt is missing")
        source = zf.read(script)
    try:
        tree = ast.parse(source, filename=script)
    except (SyntaxError, ValueError) as exc:
        line = getattr(exc, "lineno", None)
        raise FmuLoadError(f"{path}: the Python slave module {script} is not valid Python"
                           + (f" (line {line})" if line else "")) from None
    for name, line in _slave_imports(tree):
        if not _importable_here(name, names):
            raise FmuLoadError(f"{path}: the Python slave module {script} imports '{name}' "
                               f"(line {line}), which is neither in resources/ nor installed "
                               "in this Python")


def check_connections(system: System, interfaces: Mapping[str, Interface]) -> None:
    """Refuse connections that cannot work; raise `ConnectionCheckError` on the first.

    Checks: both roles exist, both variable names exist, the source is an output and
    the target an input, types are equal, units are equal where both sides declare one
    (an FMU that declares none, such as a plain pythonfmu one, is taken at its word: the
    mission layer warns), and no input is fed twice.
    """
    fed: dict[tuple[str, str], Connection] = {}
    for con in system.connections:
        for role, var, side in ((con.from_role, con.from_var, "source"),
                                (con.to_role, con.to_var, "target")):
            if role not in interfaces:
                raise ConnectionCheckError(
                    f"connection {con}: {side} component '{role}' is not in the system"
                )
            if var not in interfaces[role].variables:
                raise ConnectionCheckError(
                    f"connection {con}: {interfaces[role].path.name} ({role}) has no "
                    f"variable '{var}'"
                )
        src = interfaces[con.from_role].variables[con.from_var]
        dst = interfaces[con.to_role].variables[con.to_var]
        if src.causality != "output":
            raise ConnectionCheckError(
                f"connection {con}: source '{con.from_role}.{src.name}' has causality "
                f"'{src.causality}', expected 'output'"
            )
        if dst.causality != "input":
            raise ConnectionCheckError(
                f"connection {con}: target '{con.to_role}.{dst.name}' has causality "
                f"'{dst.causality}', expected 'input'"
            )
        if src.type != dst.type:
            raise ConnectionCheckError(
                f"connection {con}: types differ ({src.type} -> {dst.type})"
            )
        if src.unit is not None and dst.unit is not None and src.unit != dst.unit:
            raise ConnectionCheckError(
                f"connection {con}: units differ ({src.unit or 'no unit'} -> "
                f"{dst.unit or 'no unit'})"
            )
        if src.type == "String":
            raise ConnectionCheckError(f"connection {con}: String connections are not supported")
        key = (con.to_role, con.to_var)
        if key in fed:
            raise ConnectionCheckError(
                f"connection {con}: input '{con.to_role}.{con.to_var}' is already fed by "
                f"{fed[key]}"
            )
        fed[key] = con


def _fmi_defaults(var) -> tuple[str, str | None]:
    """FMI 2.0 default (variability, initial) of a declared variable (as mavigc.fmi.base
    registers it)."""
    if var.causality in ("parameter", "calculatedParameter"):
        return (var.variability or "fixed",
                "exact" if var.causality == "parameter" else "calculated")
    if var.variability == "constant":
        return "constant", "exact"
    variability = var.variability or ("continuous" if var.type == "Real" else "discrete")
    return variability, None if var.causality == "input" else "calculated"


def interface_of_declaration(declaration) -> Interface:
    """The `Interface` an FMU built from `declaration` (a `mavigc.fmi.component.Declaration`)
    has: value references in declaration order, FMI default variability and initial."""
    variables = {}
    for vr, v in enumerate(declaration.variables):
        variability, initial = _fmi_defaults(v)
        start = v.start if v.causality in ("input", "parameter") else None
        variables[v.name] = Variable(name=v.name, vr=vr, type=v.type, causality=v.causality,
                                     variability=variability, initial=initial, unit=v.unit,
                                     start=start)
    return Interface(path=Path(f"<{declaration.model_name} declaration>"),
                     model_name=declaration.model_name,
                     model_identifier=declaration.model_name, guid="",
                     variables=MappingProxyType(variables), step=declaration.step,
                     variable_step=declaration.variable_step)


def resolve(system: System, validate: bool = True) -> System:
    """`system` with every component's interface known and checked.

    A component without an interface gets its FMU's (`read_interface`, fmpy validation
    when `validate`) or, with no FMU, its stepper's declaration. Then the connections
    (`check_connections`) and the start values (each names a variable that can take one
    and that no connection feeds) are checked; problems raise an InputError subclass
    naming the component and the variable.
    """
    from dataclasses import replace

    comps = []
    for c in system.components:
        itf = c.interface
        if itf is None:
            if c.fmu is not None:
                itf = read_interface(c.fmu, validate=validate)
            elif c.stepper is not None:
                itf = interface_of_declaration(c.stepper.declaration)
            else:
                raise SystemError_(f"component '{c.role}': neither an FMU nor a stepper")
        comps.append(replace(c, interface=itf))
    system = replace(system, components=tuple(comps))
    interfaces = {c.role: c.interface for c in system.components}
    check_connections(system, interfaces)
    for c in system.components:
        _check_start_values(c, system)
    return system


def _check_start_values(c: Component, system: System) -> None:
    itf = c.interface
    connected = {con.to_var for con in system.connections if con.to_role == c.role}
    for name, value in c.parameters.items():
        var = itf.variables.get(name)
        if var is None:
            raise ConnectionCheckError(f"component '{c.role}': {itf.path.name} has no "
                                       f"variable '{name}' (start value {value!r})")
        if name in connected:
            raise ConnectionCheckError(f"component '{c.role}': '{name}' is a connected "
                                       f"input; it cannot also get a start value ({value!r})")
        settable = var.causality in ("parameter", "input") or (
            var.variability != "constant" and var.initial in ("exact", "approx"))
        if not settable:
            raise ConnectionCheckError(f"component '{c.role}': '{name}' ({var.causality}, "
                                       f"{var.variability}) cannot be given a start value")


def init_passes(system: System) -> int:
    """Outputs -> inputs passes at initialisation: one per component, so the initial
    values travel a chain of every component (plant -> sensors -> supervisor -> controller)
    before the first step; both executors do exactly this many."""
    return len(system.components)
