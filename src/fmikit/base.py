"""`MavFmuBase`: the project base class of every mav-igc FMU (pythonfmu 0.7.0, FMI 2.0 CS).

What it adds over `pythonfmu.Fmi2Slave` (see `src/fmikit/README.md` for the why):

* `add_real/add_integer/add_boolean/add_string` register a variable bound to an
  instance attribute of the same name, with FMI-legal causality/variability/initial
  defaults; every Real must carry a unit from `UNITS` (checked at construction).
* `to_xml()` writes what `fmpy validate` needs: `<UnitDefinitions>`, `unit=` on each
  Real, `ModelStructure/Outputs` with `dependencies=""` (no direct feedthrough),
  `ModelStructure/InitialUnknowns`, discrete Integer/Boolean outputs, descriptions
  and truthful `<CoSimulation>` capability flags.
* Hooks instead of the raw FMI callbacks: a subclass implements `step(t, dt)` and
  optionally `setup(t0)`, `enter_initialization()`, `exit_initialization()`,
  `finish()`, `snapshot()` and `restore(state)`. Exceptions raised in a hook are
  sent, with type, message and a short traceback, through the FMI logger before the
  call reports failure (`do_step` -> fmi2Discard; the others -> fmi2Fatal).
* `_get_fmu_state/_set_fmu_state` save and restore *all* state: registered
  variables plus whatever `snapshot()` returns (JSON-serialisable, deep-copied).
* `SampleClock` for components with a sample period on an integer tick grid, and
  `default_step_size` (class attribute) for `DefaultExperiment stepSize`.

This module is vendored into every FMU under a per-FMU package name (see
`fmikit.build`), so it may only import the standard library, pythonfmu and
`fmikit.*` (absolute, `from fmikit.x import y`).
"""

from __future__ import annotations

import json
import math
import traceback
from abc import abstractmethod
from operator import attrgetter
from typing import Any, ClassVar
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Slave
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability
from pythonfmu.variables import Boolean, Integer, Real, ScalarVariable, String

from fmikit.errors import FmuDefinitionError, FmuStateError, InputError

__all__ = ["UNITS", "FmuCallError", "MavFmuBase", "SampleClock"]

# Unit name -> SI base-unit exponents (FMI 2.0 <BaseUnit> attributes; `factor` for
# non-SI display units such as "deg"). "1" is dimensionless.
UNITS: dict[str, dict[str, float]] = {
    "1": {},
    "s": {"s": 1},
    "1/s": {"s": -1},
    "1/s2": {"s": -2},
    "Hz": {"s": -1},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "deg": {"rad": 1, "factor": math.pi / 180.0},
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "kg/m3": {"kg": 1, "m": -3},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "W": {"kg": 1, "m": 2, "s": -3},
}

# FMI log category used for the exception reports (declared by pythonfmu's Fmi2Slave).
ERROR_CATEGORY = "logStatusError"

_CAUSALITIES = {c.name: c for c in Fmi2Causality}
_VARIABILITIES = {v.name: v for v in Fmi2Variability}
_INITIALS = {i.name: i for i in Fmi2Initial}
_TYPE_DEFAULTS = {Real: 0.0, Integer: 0, Boolean: False, String: ""}
_TRACEBACK_FRAMES = 4


class FmuCallError(RuntimeError):
    """Raised out of an FMI callback after the cause was logged; pythonfmu makes it fmi2Fatal."""


class SampleClock:
    """Sample instants k * period (k integer) of a discrete component, in seconds.

    The instants are found on an integer grid, never by accumulating `t += dt`, so a
    1 s GPS sampled by a 0.02 s master hits exactly every 50th step.

    Args:
        period: sample period [s], > 0.
        rel_tol: tolerance on a step boundary as a fraction of `period` [1]; an instant
            within `rel_tol * period` of t is treated as t (float rounding of t_k = k*h).
    """

    def __init__(self, period: float, rel_tol: float = 1e-9):
        if not (math.isfinite(period) and period > 0.0):
            raise FmuDefinitionError(f"sample period must be finite and > 0 s, got {period!r}")
        self.period = float(period)
        self.rel_tol = rel_tol

    def ticks(self, t: float, dt: float) -> range:
        """Integers k with k * period in [t, t + dt) [s], with the rounding tolerance."""
        lo = math.ceil(t / self.period - self.rel_tol)
        hi = math.ceil((t + dt) / self.period - self.rel_tol)
        return range(lo, hi)

    def is_multiple(self, dt: float) -> bool:
        """True if the step dt [s] is a positive integer number of periods."""
        n = round(dt / self.period)
        return n >= 1 and abs(dt - n * self.period) <= self.rel_tol * self.period * max(n, 1)


def _enum(table: dict, value: Any, what: str, name: str):
    if value is None or not isinstance(value, str):
        return value
    try:
        return table[value]
    except KeyError:
        raise FmuDefinitionError(
            f"variable {name!r}: unknown {what} {value!r}; expected one of {sorted(table)}"
        ) from None


class MavFmuBase(Fmi2Slave):
    """Base class of every mav-igc co-simulation FMU.

    Class attributes a subclass may set:
        default_step_size: DefaultExperiment stepSize [s] (None: no DefaultExperiment).
        can_handle_variable_step: `canHandleVariableCommunicationStepSize`; set False
            for a fixed-period discrete component.
        direct_feedthrough: False (default) writes `dependencies=""` on every output.
            Set True if an output depends on an input of the same step.
        description: model description text.
        early_outputs: True runs `exit_initialization` already at
            fmi2EnterInitializationMode too (an InputError there is deferred to exit), so
            the initial outputs can be read in initialization mode.

    Hooks (override; none is called by the host directly):
        step(t, dt): advance from t to t + dt [s]. Return None/True for success,
            False to reject the step (fmi2Discard, nothing logged).
        setup(t0): called by fmi2SetupExperiment with the start time [s].
        enter_initialization() / exit_initialization(): fmi2Enter/ExitInitializationMode;
            parameters set by the master are visible in `exit_initialization`.
        finish(): fmi2Terminate.
        snapshot() -> dict / restore(state): internal state not held in registered
            variables (integrator state, held samples, indices). Override both;
            `canGetAndSetFMUstate` is declared true only if both are overridden.
    """

    default_step_size: ClassVar[float | None] = None
    can_handle_variable_step: ClassVar[bool] = True
    direct_feedthrough: ClassVar[bool] = False
    description: ClassVar[str | None] = None
    early_outputs: ClassVar[bool] = False

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._units: dict[str, str] = {}
        self._failure: str | None = None
        self._vr_plans: dict[tuple, tuple[tuple[str, ...], Any]] = {}
        if self.default_step_size is not None:
            self.default_experiment = DefaultExperiment(
                start_time=0.0, step_size=self.default_step_size
            )

    # ------------------------------------------------------------------ registration
    def add_real(
        self,
        name: str,
        causality: str | Fmi2Causality,
        unit: str,
        description: str,
        variability: str | Fmi2Variability | None = None,
        initial: str | Fmi2Initial | None = None,
        start: Any = None,
    ) -> Real:
        """Register Real `name` bound to `self.<name>`; `unit` must be a key of UNITS.

        `start` (if not None) is assigned to the attribute; it becomes the XML start
        value where FMI requires one (inputs, parameters, initial exact/approx).
        """
        if not unit or not isinstance(unit, str):
            raise FmuDefinitionError(f"Real {name!r} of {type(self).__name__} has no unit")
        if unit not in UNITS:
            raise FmuDefinitionError(
                f"Real {name!r}: unit {unit!r} is not in fmikit.base.UNITS {sorted(UNITS)}"
            )
        var = self._add(Real, name, causality, description, variability, initial, start)
        self._units[name] = unit
        return var

    def add_integer(self, name, causality, description, variability=None, initial=None,
                    start=None) -> Integer:
        """Register Integer `name` (outputs and locals are `discrete`); no unit in FMI 2.0."""
        return self._add(Integer, name, causality, description, variability, initial, start)

    def add_boolean(self, name, causality, description, variability=None, initial=None,
                    start=None) -> Boolean:
        """Register Boolean `name` (outputs and locals are `discrete`)."""
        return self._add(Boolean, name, causality, description, variability, initial, start)

    def add_string(self, name, causality, description, variability=None, initial=None,
                   start=None) -> String:
        """Register String `name` (typically a fixed parameter such as a file name)."""
        return self._add(String, name, causality, description, variability, initial, start)

    def _add(self, cls, name, causality, description, variability, initial, start):
        if not (isinstance(name, str) and name.isidentifier()):
            raise FmuDefinitionError(f"variable name {name!r} must be a Python identifier")
        if not description:
            raise FmuDefinitionError(f"variable {name!r} has no description")
        if any(v.name == name for v in self.vars.values()):
            raise FmuDefinitionError(f"variable {name!r} registered twice")
        causality = _enum(_CAUSALITIES, causality, "causality", name)
        if not isinstance(causality, Fmi2Causality):
            raise FmuDefinitionError(f"variable {name!r}: causality {causality!r} is not valid")
        variability = _enum(_VARIABILITIES, variability, "variability", name)
        initial = _enum(_INITIALS, initial, "initial", name)
        variability, initial = self._defaults(cls, causality, variability, initial)
        if start is not None:
            setattr(self, name, start)
        elif not hasattr(self, name):
            setattr(self, name, _TYPE_DEFAULTS[cls])
        var = cls(name, causality=causality, description=description,
                  variability=variability, initial=initial)
        self.register_variable(var, nested=False)
        return var

    @staticmethod
    def _defaults(cls, causality, variability, initial):
        """FMI 2.0 defaults per causality; Integer/Boolean/String are never continuous."""
        continuous = Fmi2Variability.continuous if cls is Real else Fmi2Variability.discrete
        if causality in (Fmi2Causality.parameter, Fmi2Causality.calculatedParameter):
            variability = variability or Fmi2Variability.fixed
            default_initial = (Fmi2Initial.exact if causality == Fmi2Causality.parameter
                               else Fmi2Initial.calculated)
        else:
            variability = variability or continuous
            default_initial = None if causality == Fmi2Causality.input else Fmi2Initial.calculated
        if cls is not Real and variability == Fmi2Variability.continuous:
            raise FmuDefinitionError(f"{cls.__name__} variables cannot be continuous")
        if causality == Fmi2Causality.input:
            if initial is not None:
                raise FmuDefinitionError("inputs take no `initial` attribute (FMI 2.0)")
            return variability, None
        return variability, initial or default_initial

    # ------------------------------------------------------------------ hooks
    @abstractmethod
    def step(self, t: float, dt: float) -> bool | None:
        """Advance the component from t to t + dt [s]."""

    def setup(self, t0: float) -> None:
        """fmi2SetupExperiment hook; t0 is the start time [s]."""

    def enter_initialization(self) -> None:
        """fmi2EnterInitializationMode hook."""

    def exit_initialization(self) -> None:
        """fmi2ExitInitializationMode hook: parameters are final, build derived state."""

    def finish(self) -> None:
        """fmi2Terminate hook."""

    def snapshot(self) -> dict:
        """Internal state not held in registered variables, JSON-serialisable."""
        raise NotImplementedError

    def restore(self, state: dict) -> None:
        """Inverse of `snapshot()`: restore exactly the internal state."""
        raise NotImplementedError

    @classmethod
    def supports_state(cls) -> bool:
        """True if the subclass overrides both `snapshot` and `restore`."""
        return (cls.snapshot is not MavFmuBase.snapshot
                and cls.restore is not MavFmuBase.restore)

    # ------------------------------------------------------------------ logging
    def log(self, msg: str, status: Fmi2Status = Fmi2Status.ok, category: str | None = None,
            debug=None) -> None:
        """Queue `msg` for the FMI logger with '%' escaped as '%%'.

        pythonfmu hands the text to fmi2CallbackLogger as the printf *format* string
        (FMI 2.0 says hosts format it; fmpy's logger proxy does), so a bare '%' such as
        "100% s" is read as a conversion and crashes the host. Escaping makes it literal.
        """
        super().log(msg.replace("%", "%%"), status=status, category=category)

    def _report(self, call: str, exc: BaseException) -> str:
        """Log `exc` (type, message, last frames) with status fmi2Error; return the text."""
        frames = "".join(traceback.format_tb(exc.__traceback__)[-_TRACEBACK_FRAMES:])
        text = (f"{type(self).__name__} '{self.instance_name}' {call} failed: "
                f"{type(exc).__name__}: {exc}\nTraceback (last frames):\n{frames}")
        self.log(text.rstrip(), status=Fmi2Status.error, category=ERROR_CATEGORY)
        return text

    def _guarded(self, call: str, fn, *args):
        """Run a non-step hook; on an exception log it and raise FmuCallError (-> fmi2Fatal)."""
        try:
            return fn(*args)
        except Exception as exc:
            self._failure = self._report(call, exc).splitlines()[0]
            raise FmuCallError(self._failure) from exc

    # ------------------------------------------------------------------ FMI callbacks
    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None):
        self._guarded("fmi2SetupExperiment", self.setup, start_time)

    def enter_initialization_mode(self):
        self._guarded("fmi2EnterInitializationMode", self._enter_initialization)

    def _enter_initialization(self) -> None:
        self.enter_initialization()
        if self.early_outputs:
            # outputs valid in initialization mode (FMI 2.0 lets a host read them there), so
            # a master's outputs -> inputs pass hands on real initial values, not zeros
            try:
                self.exit_initialization()
            except InputError:
                pass  # a host may still set parameters in initialization mode: exit decides

    def exit_initialization_mode(self):
        self._guarded("fmi2ExitInitializationMode", self.exit_initialization)

    def terminate(self):
        self._guarded("fmi2Terminate", self.finish)

    def do_step(self, current_time: float, step_size: float) -> bool:
        """fmi2DoStep: run `step`; an exception is logged and the step returns fmi2Discard.

        After a failure every further doStep is refused (Discard, logged) until
        fmi2Reset: the state may be half-updated, so continuing would be silent garbage.
        """
        if self._failure is not None:
            self.log(f"doStep at t={current_time!r} s refused: instance failed earlier "
                     f"({self._failure}); call fmi2Reset", status=Fmi2Status.error,
                     category=ERROR_CATEGORY)
            return False
        try:
            ok = self.step(current_time, step_size)
        except Exception as exc:
            self._failure = self._report(f"fmi2DoStep(t={current_time!r} s, dt={step_size!r} s)",
                                         exc).splitlines()[0]
            return False
        return ok is None or bool(ok)

    # get/set: pythonfmu's loops look every variable up and call a lambda per value; a
    # master asks for the same value-reference lists every step, so each list is checked
    # once and then served by one attrgetter (same values, same TypeError on a wrong type).
    def _plan(self, vrs, cls) -> tuple[tuple[str, ...], Any]:
        key = (cls, tuple(vrs))
        try:
            return self._vr_plans[key]
        except KeyError:
            pass
        names = []
        for vr in key[1]:
            var = self.vars.get(vr)
            if not isinstance(var, cls):
                raise TypeError(f"Variable with valueReference={vr} is not of type "
                                f"{cls.__name__}!")
            names.append(var.name)
        get = attrgetter(*names) if len(names) > 1 else (
            (lambda obj, _g=attrgetter(names[0]): (_g(obj),)) if names else (lambda obj: ()))
        plan = self._vr_plans[key] = (tuple(names), get)
        return plan

    def get_real(self, vrs):
        return [float(v) for v in self._plan(vrs, Real)[1](self)]

    def get_integer(self, vrs):
        return [int(v) for v in self._plan(vrs, Integer)[1](self)]

    def get_boolean(self, vrs):
        return [bool(v) for v in self._plan(vrs, Boolean)[1](self)]

    def set_real(self, vrs, values):
        for name, value in zip(self._plan(vrs, Real)[0], values, strict=True):
            setattr(self, name, value)

    def set_integer(self, vrs, values):
        for name, value in zip(self._plan(vrs, Integer)[0], values, strict=True):
            setattr(self, name, value)

    def set_boolean(self, vrs, values):
        for name, value in zip(self._plan(vrs, Boolean)[0], values, strict=True):
            setattr(self, name, value)

    def _get_fmu_state(self) -> dict[str, Any]:
        def capture():
            state = {
                "vars": {v.name: v.getter() for v in self.vars.values()
                         if v.variability != Fmi2Variability.constant},
                "internal": self.snapshot() if self.supports_state() else {},
                "failure": self._failure,
            }
            try:  # JSON round trip: proves serialisability and breaks aliasing
                return json.loads(json.dumps(state))
            except (TypeError, ValueError) as exc:
                raise FmuStateError(f"snapshot() of {type(self).__name__} is not "
                                    f"JSON-serialisable: {exc}") from exc
        return self._guarded("fmi2GetFMUstate", capture)

    def _set_fmu_state(self, state: dict[str, Any]):
        def apply():
            by_name = {v.name: v for v in self.vars.values()}
            for name, value in state["vars"].items():
                by_name[name].setter(value)
            if self.supports_state():
                self.restore(json.loads(json.dumps(state["internal"])))
            self._failure = state["failure"]
        self._guarded("fmi2SetFMUstate", apply)

    # ------------------------------------------------------------------ modelDescription
    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        """pythonfmu's XML plus units, InitialUnknowns, discrete outputs and true flags."""
        root = super().to_xml(model_options or {})
        stateful = str(self.supports_state()).lower()
        cs = root.find("CoSimulation")
        cs.set("needsExecutionTool", "false")
        cs.set("canHandleVariableCommunicationStepSize",
               str(self.can_handle_variable_step).lower())
        cs.set("canGetAndSetFMUstate", stateful)
        cs.set("canSerializeFMUstate", stateful)

        used = sorted(set(self._units.values()))
        if used:
            defs = Element("UnitDefinitions")
            for name in used:
                unit = SubElement(defs, "Unit", name=name)
                SubElement(unit, "BaseUnit", {k: repr(float(v)) if k == "factor" else str(v)
                                              for k, v in UNITS[name].items()})
            root.insert(list(root).index(cs) + 1, defs)  # schema order: after CoSimulation

        variables = list(self.vars.values())
        for node, var in zip(root.find("ModelVariables"), variables, strict=True):
            if isinstance(var, Real):
                node.find("Real").set("unit", self._units[var.name])

        root.remove(root.find("ModelStructure"))
        structure = SubElement(root, "ModelStructure")
        outputs = [i for i, v in enumerate(variables, 1) if v.causality == Fmi2Causality.output]
        if outputs:
            node = SubElement(structure, "Outputs")
            for i in outputs:
                attrib = {"index": str(i)}
                if not self.direct_feedthrough:
                    attrib["dependencies"] = ""
                SubElement(node, "Unknown", attrib)
        initial = [i for i, v in enumerate(variables, 1) if self._is_initial_unknown(v)]
        if initial:
            node = SubElement(structure, "InitialUnknowns")
            for i in initial:  # no `dependencies`: may depend on any parameter or input
                SubElement(node, "Unknown", {"index": str(i)})
        return root

    @staticmethod
    def _is_initial_unknown(var: ScalarVariable) -> bool:
        if var.causality == Fmi2Causality.calculatedParameter:
            return True
        return (var.causality == Fmi2Causality.output
                and var.initial in (Fmi2Initial.approx, Fmi2Initial.calculated))
