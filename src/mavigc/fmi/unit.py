"""What a component folder exports: `ComponentUnit`, its one description (`COMPONENT`).

A component is one folder under `mavigc/components/<name>/`: declaration (`interface.py`),
stepper, FMU class, data, README, optionally native C (`c/*.c` + `native.py`) and a
scenario section (`scenario.py`). Its `component.py` describes it once::

    COMPONENT = ComponentUnit(
        name="supervisor", role="supervisor", package=__package__,
        slave="WaypointSupervisorSlave", native=native_spec("c/supervisor_model.c"),
        section=Section(keys=("waypoints", "r_t"), parameters={"waypoints": "waypoints",
                        "r_t": "r_t", "h_ref_default": "/h_ref"}))

Everything else learns of it from `mavigc.registry`: the builds (pythonfmu and native),
the roles, the scenario sections, the docs tables. References to code are
"module:NAME" strings resolved on first use, so reading the registry imports no numpy.

Host side only (the build specs import the builders): never imported inside an FMU.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

from mavigc.fmi.errors import FmuDefinitionError

if TYPE_CHECKING:  # the builders are imported by the builds only (a run needs neither)
    from mavigc.fmi.build import FmuSpec
    from mavigc.fmi.native.build import NativeSpec

__all__ = ["HOST_ONLY", "ComponentUnit", "NativeBuild", "Section", "resolve_ref"]

#: files inside component packages that run on the host only (tools importing other
#: packages: cvxpy, ...); never vendored into an FMU
HOST_ONLY = ("*/cli.py", "*/runcli.py", "*/calibrate.py", "*/report.py",
             "components/*/component.py", "components/*/scenario.py",
             "components/*/native.py", "components/*/design.py", "fmi/build*.py",
             "fmi/unit.py", "fmi/tables.py")


def resolve_ref(ref: str) -> Any:
    """The object a "package.module:NAME" reference names (imported on first use)."""
    module, _, name = ref.partition(":")
    return getattr(importlib.import_module(module), name)


@dataclass(frozen=True)
class Section:
    """The keys a component's scenario section (`[<role>]`) takes beside fmu, step and
    parameters, and the function translating them into FMU parameters.

    keys: the section's own keys (e.g. the supervisor's "waypoints", "r_t").
    parameters: FMU parameter -> the key that sets it (relative to the section, or
        "/h_ref" for a top-level key); a scenario gives them by the key, never under
        `[<role>.parameters]`; a replacement FMU must have them only when set.
    translate: "module:function" with the signature
        ``translate(reader, data, put, context)`` (`mavigc.fmi.tables`): reads `data` (the
        section) with `reader`, sets parameters with ``put(name, value, key)`` and may
        read `context` (the scenario's top-level values: h_ref, min_altitude).
    """

    keys: tuple[str, ...] = ()
    parameters: Mapping[str, str] = field(default_factory=dict)
    translate: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "keys", tuple(self.keys))
        object.__setattr__(self, "parameters", MappingProxyType(dict(self.parameters)))


@dataclass(frozen=True)
class NativeBuild:
    """The native C build of a component: `model_c` (relative to the component folder),
    `generate` ("module:function" of its generated C, usually in `native.py`), the shell's
    C files it also uses, resources and notes (see `mavigc.fmi.native.build.NativeSpec`);
    `compiled_in`: the parameters whose data the C has compiled in (the build refuses any
    value but ""), so a run that sets one flies another build."""

    model_c: str
    generate: str | None = None
    uses: tuple[str, ...] = ()
    resources: tuple[tuple[str, str], ...] = ()
    notes: tuple[str, ...] = ()
    stateful: bool = True
    compiled_in: tuple[str, ...] = ()


@dataclass(frozen=True)
class ComponentUnit:
    """One component, described once.

    name: the folder under mavigc/components (and the name `component = "..."` selects).
    role: the role it plays in a mission ("plant", "controller", ...; `mavigc.registry`).
    package: its package (`__package__` of its component.py).
    slave: the class name of its FMU slave in `fmu.py`.
    uses: other packages its FMU vendors (the documented facts of the aircraft, and
        mavigc.fmi, which every FMU vendors).
    data: data-file patterns relative to the folder, shipped in the pythonfmu FMU.
    native: its native C build, or None.
    replaces: for a component that measures the plant (sensors): "module:NAME" of a
        mapping truth output -> the output of this component that onboard readers
        (supervisor, controller) read instead when it is present.
    optional_inputs: inputs that keep their start value when no present component
        publishes them (the plant's wind without an environment).
    section: its scenario-section keys.
    fmu_native: the pythonfmu build's compiled parts ((folder, "module:function")).
    margins: "module:function" of its linear loop's margins, ``margins(parameters) ->
        {"level": {"elevator": {"gain_db", "phase_deg"}, "rudder", "thrust", "all",
        "delay_samples"}, "design": {...}}`` (a controller with a linear design: the
        `mav-igc modes --closed-loop --margins` machinery); None: it has none.
    """

    name: str
    role: str
    package: str
    slave: str
    uses: tuple[str, ...] = ()
    data: tuple[str, ...] = ("data/*",)
    native: NativeBuild | None = None
    replaces: str | None = None
    optional_inputs: tuple[str, ...] = ()
    section: Section = field(default_factory=Section)
    fmu_native: tuple[tuple[str, str], ...] = ()
    margins: str | None = None

    def __post_init__(self) -> None:
        if not self.package.startswith("mavigc.components.") and not self.package.isidentifier():
            raise FmuDefinitionError(f"component {self.name!r}: package {self.package!r}")

    # ------------------------------------------------------------------ code it names
    @property
    def declaration_ref(self) -> str:
        return f"{self.package}.interface:DECLARATION"

    @property
    def stepper_ref(self) -> str:
        return f"{self.package}.stepper:STEPPER"

    @property
    def declaration(self):
        """Its `mavigc.fmi.component.Declaration` (imported on first use)."""
        return resolve_ref(self.declaration_ref)

    @property
    def stepper(self):
        """Its `mavigc.fmi.component.Stepper` (imported on first use)."""
        return resolve_ref(self.stepper_ref)

    @property
    def measures(self) -> Mapping[str, str]:
        """truth output -> the output onboard readers read instead (empty: none)."""
        return MappingProxyType(dict(resolve_ref(self.replaces))) if self.replaces else \
            MappingProxyType({})

    @property
    def model_name(self) -> str:
        """The FMU's name (modelIdentifier): the declaration's model name."""
        return self.declaration.model_name

    # ------------------------------------------------------------------ builds
    def fmu_spec(self, model_name: str | None = None) -> FmuSpec:
        """The pythonfmu build of this component (`mavigc.fmi.build.build_fmu`)."""
        from mavigc.fmi.build import FmuSpec

        folder = self.package.replace(".", "/")
        return FmuSpec(model_name or self.model_name, f"{self.package}.fmu:{self.slave}",
                       (self.package, *self.uses, "mavigc.fmi"),
                       data=tuple(f"{folder}/{d}" for d in self.data), exclude=HOST_ONLY,
                       native=tuple((f"{folder}/{f}", h) for f, h in self.fmu_native))

    def native_spec(self) -> NativeSpec | None:
        """The native C build (`mavigc.fmi.native.build.build_native_fmu`), or None."""
        from mavigc.fmi.native.build import NativeSpec

        n = self.native
        if n is None:
            return None
        return NativeSpec(self.model_name, self.declaration_ref, n.model_c, generate=n.generate,
                          uses=n.uses, resources=n.resources, stateful=n.stateful,
                          notes=n.notes)
