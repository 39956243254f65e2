"""`MavFmuBase`: the project base class of every mav-igc FMU (pythonfmu 0.7.0, FMI 2.0 CS).

What it adds over `pythonfmu.Fmi2Slave` (the why: src/mavigc/fmi/README.md):

* `add_real/add_integer/add_boolean/add_string`: variables bound to attributes of the same
  name with FMI-legal defaults; every Real has a unit of `UNITS`, optionally min, max,
  nominal and a display unit;
* `to_xml()`: what `fmpy validate` needs (UnitDefinitions, units, ModelStructure with
  Outputs and InitialUnknowns, truthful CoSimulation flags, DefaultExperiment) and the
  metadata `mavigc.fmi.build` hands in;
* the FMI 2.0 co-simulation state machine and the causality/variability rules: a call the
  standard forbids is refused with a log message naming the call, the variable and the
  rule (fmi2Discard for fmi2DoStep, fmi2Fatal otherwise: the only statuses pythonfmu
  0.7.0 lets Python return; the instance is kept alive so later calls never crash);
* hooks instead of the raw callbacks (`step`, `setup`, `enter_initialization`,
  `exit_initialization`, `finish`, `snapshot`, `restore`); an exception in a hook reaches
  the host's logger with its type, message and a short traceback;
* full FMU state: variables, `snapshot()` and the state machine.

Vendored into every FMU under a per-FMU package name (`mavigc.fmi.build`): it imports
only the standard library, pythonfmu and `mavigc.fmi.*`.
"""

from __future__ import annotations

import json
import keyword
import math
import traceback
from abc import abstractmethod
from collections.abc import Iterable
from operator import attrgetter
from typing import Any, ClassVar
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Slave
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability
from pythonfmu.variables import Boolean, Integer, Real, ScalarVariable, String

from mavigc.fmi.component import SampleClock  # noqa: F401 - re-exported
from mavigc.fmi.errors import FmuDefinitionError, FmuStateError, InputError

__all__ = ["DISPLAY_UNITS", "UNITS", "FmuCallError", "MavFmuBase", "SampleClock",
           "settable_states", "unit_definitions"]

# Unit name -> SI base-unit exponents (FMI 2.0 <BaseUnit> attributes; `factor` for
# non-SI units such as "deg"). "1" is dimensionless.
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

# Unit -> display unit -> factor (FMI 2.0 <DisplayUnit>: display = factor * value).
DISPLAY_UNITS: dict[str, dict[str, float]] = {
    "rad": {"deg": 180.0 / math.pi},
    "rad/s": {"deg/s": 180.0 / math.pi},
    "m/s": {"km/h": 3.6},
}

# FMI log category used for every refusal and exception report (declared by pythonfmu).
ERROR_CATEGORY = "logStatusError"

# FMI 2.0 co-simulation states (FMI 2.0.4 section 4.2.4). STEP is slaveInitialized /
# stepComplete; FAILED is stepFailed (a step hook raised: state may be half-updated).
INSTANTIATED, INITIALIZATION, STEP, FAILED, TERMINATED, FATAL = range(6)
STATE_NAMES = ("Instantiated", "Initialization Mode", "stepComplete", "stepFailed",
               "Terminated", "Fatal")

# Objects pythonfmu's C++ wrapper has released but still points at after an exception
# (instance, its class, its log queue; see the module docstring). Never emptied.
_PINNED: list = []

_CAUSALITIES = {c.name: c for c in Fmi2Causality}
_VARIABILITIES = {v.name: v for v in Fmi2Variability}
_INITIALS = {i.name: i for i in Fmi2Initial}
_TYPE_DEFAULTS = {Real: 0.0, Integer: 0, Boolean: False, String: ""}
_TRACEBACK_FRAMES = 4
# FMI 2.0 section 2.2.7: variabilities each causality may have.
_LEGAL_VARIABILITY = {
    Fmi2Causality.parameter: {Fmi2Variability.fixed, Fmi2Variability.tunable},
    Fmi2Causality.calculatedParameter: {Fmi2Variability.fixed, Fmi2Variability.tunable},
    Fmi2Causality.input: {Fmi2Variability.discrete, Fmi2Variability.continuous},
    Fmi2Causality.output: {Fmi2Variability.constant, Fmi2Variability.discrete,
                           Fmi2Variability.continuous},
    Fmi2Causality.local: set(Fmi2Variability),
}
# relative tolerance on communication points and step sizes [1]: far above float
# rounding of t_k = k * h (1e-16), far below any real mistake
_TIME_RTOL = 1e-9
_INF = math.inf
_isfinite = math.isfinite
# FMI references quoted in the messages
_RULE_STATES = "FMI 2.0 section 4.2.4, co-simulation state machine"
_RULE_SET = "FMI 2.0 section 4.2.4: fmi2Set* is allowed"
_RULE_STEP = "FMI 2.0 section 4.2.2"


class FmuCallError(RuntimeError):
    """Raised out of an FMI callback after the cause was logged; pythonfmu makes it fmi2Fatal."""


def _enum(table: dict, value: Any, what: str, name: str):
    if value is None or not isinstance(value, str):
        return value
    try:
        return table[value]
    except KeyError:
        raise FmuDefinitionError(
            f"variable {name!r}: unknown {what} {value!r}; expected one of {sorted(table)}"
        ) from None


def settable_states(var: ScalarVariable) -> frozenset[int]:
    """States in which FMI 2.0 lets a host call fmi2Set* on `var` (section 4.2.4 table).

    Instantiated: variability != constant with initial exact/approx, or an input.
    Initialization Mode: variability != constant with initial exact, or an input.
    stepComplete: an input, or a parameter with variability tunable.
    Never: outputs and locals computed by the FMU (initial calculated), constants,
    calculatedParameters; nothing after a failed step, fmi2Terminate or fmi2Fatal.
    """
    if var.variability == Fmi2Variability.constant:
        return frozenset()
    states = set()
    is_input = var.causality == Fmi2Causality.input
    if is_input or var.initial in (Fmi2Initial.exact, Fmi2Initial.approx):
        states.add(INSTANTIATED)
    if is_input or var.initial == Fmi2Initial.exact:
        states.add(INITIALIZATION)
    if is_input or (var.causality == Fmi2Causality.parameter
                    and var.variability == Fmi2Variability.tunable):
        states.add(STEP)
    return frozenset(states)


def unit_definitions(units: Iterable[tuple[str, str | None]]) -> Element | None:
    """<UnitDefinitions> for the Real variables' (unit, displayUnit or None) pairs: each
    unit once, sorted, with its base-unit exponents (UNITS) and display units
    (DISPLAY_UNITS); None when there are no units."""
    displays: dict[str, set[str]] = {}
    for unit, shown in units:
        displays.setdefault(unit, set())
        if shown:
            displays[unit].add(shown)
    if not displays:
        return None
    defs = Element("UnitDefinitions")
    for name in sorted(displays):
        unit = SubElement(defs, "Unit", name=name)
        SubElement(unit, "BaseUnit", {k: repr(float(v)) if k == "factor" else str(v)
                                      for k, v in UNITS[name].items()})
        for shown in sorted(displays[name]):
            SubElement(unit, "DisplayUnit", name=shown, factor=repr(DISPLAY_UNITS[name][shown]))
    return defs


def _kind(var: ScalarVariable) -> str:
    """'an output', 'a fixed parameter', ... for messages."""
    c = var.causality.name
    if var.causality in (Fmi2Causality.parameter, Fmi2Causality.calculatedParameter):
        c = f"{var.variability.name} {c}"
    elif var.variability == Fmi2Variability.constant:
        c = f"constant {c}"
    return ("an " if c[0] in "aeiou" else "a ") + c


class MavFmuBase(Fmi2Slave):
    """Base class of every mav-igc co-simulation FMU.

    Class attributes a subclass may set:
        default_step_size: DefaultExperiment stepSize [s] (None: no DefaultExperiment).
        default_stop_time: DefaultExperiment stopTime [s] (100 s: a component-level
            default; the paper's missions take 160 s (rectangle) and about 70 s
            (straight line), and a master sets its own duration).
        can_handle_variable_step: `canHandleVariableCommunicationStepSize`. Set False
            for a fixed-period discrete component: every fmi2DoStep must then use one
            constant step (FMI 2.0) that is a whole number of `fixed_step` periods.
        fixed_step: the period [s] such a component's steps must be multiples of
            (default: `default_step_size`); ignored when variable steps are allowed.
        direct_feedthrough: False (default) writes `dependencies=""` on every output.
            Set True if an output depends on an input of the same step.
        description: model description text.
        early_outputs: True runs `exit_initialization` already at
            fmi2EnterInitializationMode too (an InputError there is deferred to exit), so
            the initial outputs can be read in initialization mode.
        nonfinite_ok: names of Real inputs/parameters that may be NaN or +-inf; every
            other Real input and tunable parameter must be finite at each fmi2DoStep,
            and every other Real parameter at fmi2ExitInitializationMode.

    Set by `mavigc.fmi.build` in the generated FMU class (pythonfmu writes the first four
    into the modelDescription): author, version, license, copyright,
    generation_tool, host_requirements (a sentence appended to the description).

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
    default_stop_time: ClassVar[float | None] = 100.0
    can_handle_variable_step: ClassVar[bool] = True
    fixed_step: ClassVar[float | None] = None
    direct_feedthrough: ClassVar[bool] = False
    description: ClassVar[str | None] = None
    early_outputs: ClassVar[bool] = False
    nonfinite_ok: ClassVar[frozenset[str]] = frozenset()
    author: ClassVar[str | None] = None
    version: ClassVar[str | None] = None
    license: ClassVar[str | None] = None
    copyright: ClassVar[str | None] = None
    generation_tool: ClassVar[str | None] = None
    host_requirements: ClassVar[str | None] = None

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._units: dict[str, str] = {}
        self._real_attrs: dict[str, dict[str, Any]] = {}  # min/max/displayUnit per Real
        self._int_attrs: dict[str, dict[str, int]] = {}  # min/max per Integer
        self._failure: str | None = None
        self._fmi_stale = False  # inputs set in initialization mode since the outputs were made
        self._vr_plans: dict[tuple, tuple[tuple[str, ...], Any, frozenset[int]]] = {}
        # FMI state machine (names prefixed: subclasses use _t0, _state, ... themselves)
        self._fmi_state = INSTANTIATED
        self._fmi_t0 = 0.0          # start time from fmi2SetupExperiment [s]
        self._fmi_setup = False
        self._fmi_t_next = 0.0      # expected currentCommunicationPoint [s]
        self._fmi_dt: float | None = None  # the constant step of a fixed-step run [s]
        self._fmi_inputs = None     # s -> sum of the Real inputs checked at doStep
        self._fmi_input_names: dict[str, str] = {}  # name -> "input"/"tunable parameter"
        self._fmi_fixed = not self.can_handle_variable_step
        self._fmi_pinned = False
        if self.default_step_size is not None:
            self.default_experiment = DefaultExperiment(
                start_time=0.0, stop_time=self.default_stop_time,
                step_size=self.default_step_size)
        if not self.can_handle_variable_step and self._fixed_period() is None:
            raise FmuDefinitionError(
                f"{type(self).__name__}: can_handle_variable_step = False needs fixed_step "
                "or default_step_size (the period its steps must be multiples of)")

    @classmethod
    def _fixed_period(cls) -> float | None:
        return cls.fixed_step if cls.fixed_step is not None else cls.default_step_size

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
        *,
        min: float | None = None,  # noqa: A002 (the FMI attribute names)
        max: float | None = None,  # noqa: A002
        display_unit: str | None = None,
        nominal: float | None = None,
    ) -> Real:
        """Register Real `name` bound to `self.<name>`; `unit` must be a key of UNITS.

        `start` (if not None) is assigned to the attribute; it becomes the XML start
        value where FMI requires one (inputs, parameters, constants, initial
        exact/approx). `min`/`max` are in `unit` (FMI 2.0: the variable's range);
        `display_unit` (a key of DISPLAY_UNITS[unit], e.g. "deg" for "rad") tells tools
        how to show the value and adds the matching <DisplayUnit> to UnitDefinitions.
        """
        if not unit or not isinstance(unit, str):
            raise FmuDefinitionError(f"Real {name!r} of {type(self).__name__} has no unit")
        if unit not in UNITS:
            raise FmuDefinitionError(
                f"Real {name!r}: unit {unit!r} is not in mavigc.fmi.base.UNITS {sorted(UNITS)}"
            )
        attrs: dict[str, Any] = {}
        for key, value in (("min", min), ("max", max)):
            if value is not None:
                if not (isinstance(value, int | float) and math.isfinite(value)):
                    raise FmuDefinitionError(f"Real {name!r}: {key} must be a finite number, "
                                             f"got {value!r}")
                attrs[key] = float(value)
        if min is not None and max is not None and not min <= max:
            raise FmuDefinitionError(f"Real {name!r}: min {min!r} > max {max!r}")
        if nominal is not None:
            if not (isinstance(nominal, int | float) and math.isfinite(nominal)
                    and nominal > 0):
                raise FmuDefinitionError(f"Real {name!r}: nominal must be a finite number "
                                         f"> 0, got {nominal!r}")
            attrs["nominal"] = float(nominal)
        if display_unit is not None:
            if display_unit not in DISPLAY_UNITS.get(unit, {}):
                raise FmuDefinitionError(
                    f"Real {name!r}: display unit {display_unit!r} is not defined for unit "
                    f"{unit!r} (mavigc.fmi.base.DISPLAY_UNITS: {DISPLAY_UNITS.get(unit, {})})")
            attrs["displayUnit"] = display_unit
        var = self._add(Real, name, causality, description, variability, initial, start)
        value = getattr(self, name)
        if ScalarVariable.requires_start(var) and not (
                attrs.get("min", -math.inf) <= value <= attrs.get("max", math.inf)):
            raise FmuDefinitionError(f"Real {name!r}: start {value!r} is outside "
                                     f"[{attrs.get('min')}, {attrs.get('max')}]")
        self._units[name] = unit
        if attrs:
            self._real_attrs[name] = attrs
        return var

    def add_integer(self, name, causality, description, variability=None, initial=None,
                    start=None, *, min=None, max=None) -> Integer:  # noqa: A002
        """Register Integer `name` (outputs and locals are `discrete`); no unit in FMI 2.0;
        `min`/`max`: its range (inclusive)."""
        var = self._add(Integer, name, causality, description, variability, initial, start)
        attrs = {k: int(v) for k, v in (("min", min), ("max", max)) if v is not None}
        if attrs:
            self._int_attrs[name] = attrs
        return var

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
        if name.startswith("_fmi"):
            raise FmuDefinitionError(f"variable name {name!r}: '_fmi*' is reserved for "
                                     "MavFmuBase's own state")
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
        if variability not in _LEGAL_VARIABILITY[causality]:
            raise FmuDefinitionError(
                f"variable {name!r}: causality {causality.name} cannot have variability "
                f"{variability.name} (FMI 2.0 section 2.2.7; a constant is an output or local)")
        if variability == Fmi2Variability.constant and start is None and not hasattr(self, name):
            raise FmuDefinitionError(f"constant {name!r} needs a start value")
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
        elif variability == Fmi2Variability.constant:
            default_initial = Fmi2Initial.exact
        else:
            variability = variability or continuous
            default_initial = None if causality == Fmi2Causality.input else Fmi2Initial.calculated
        if cls is not Real and variability == Fmi2Variability.continuous:
            raise FmuDefinitionError(f"{cls.__name__} variables cannot be continuous")
        if causality == Fmi2Causality.input:
            if initial is not None:
                raise FmuDefinitionError("inputs take no `initial` attribute (FMI 2.0)")
            return variability, None
        if variability == Fmi2Variability.constant and initial not in (None, Fmi2Initial.exact):
            raise FmuDefinitionError("a constant has initial = exact (FMI 2.0 section 2.2.7)")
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

    def _error(self, text: str) -> str:
        self.log(text, status=Fmi2Status.error, category=ERROR_CATEGORY)
        return text

    def _who(self) -> str:
        return f"{type(self).__name__} '{self.instance_name}'"

    def _report(self, call: str, exc: BaseException) -> str:
        """Log `exc` (type, message, last frames) with status fmi2Error; return the text."""
        frames = "".join(traceback.format_tb(exc.__traceback__)[-_TRACEBACK_FRAMES:])
        text = (f"{self._who()} {call} failed: "
                f"{type(exc).__name__}: {exc}\nTraceback (last frames):\n{frames}")
        return self._error(text.rstrip())

    def _fatal(self, call: str, text: str, logged: bool = False,
               cause: BaseException | None = None):
        """Log `text` (unless already `logged`), enter state Fatal and raise FmuCallError.

        pythonfmu answers the exception with fmi2Fatal and releases one reference to the
        instance, its class and its log queue each, while keeping the pointers; a second
        release follows at fmi2FreeInstance or fmi2Reset. One pin per raise plus one for
        that last release keeps all three alive, however the host goes on.
        """
        if not logged:
            self._error(f"{self._who()} {call}: {text}")
        pins = (self, type(self), self.log_queue)
        _PINNED.extend(pins)
        if not self._fmi_pinned:
            _PINNED.extend(pins)
            self._fmi_pinned = True
        first = self._fmi_state != FATAL
        self._fmi_state = FATAL
        if first:
            self._failure = text.splitlines()[0]
        raise FmuCallError(text.splitlines()[0]) from cause

    def _expect(self, call: str, allowed: tuple[int, ...], what: str) -> None:
        """Raise (fmi2Fatal) unless the instance is in one of the `allowed` states."""
        state = self._fmi_state
        if state in allowed:
            return
        if state == FATAL:
            self._fatal(call, f"refused: the instance is in state Fatal since "
                              f"'{self._failure}'; FMI 2.0 (section 2.1.3) allows no further "
                              "call, not even fmi2FreeInstance")
        ok = " or ".join(STATE_NAMES[s] for s in allowed)
        self._fatal(call, f"called in state {STATE_NAMES[state]}; {what} is allowed only in "
                          f"state {ok} ({_RULE_STATES})")

    def _guarded(self, call: str, fn, *args):
        """Run a non-step hook; on an exception log it and raise (-> fmi2Fatal)."""
        try:
            return fn(*args)
        except FmuCallError:
            raise
        except Exception as exc:
            self._fatal(call, self._report(call, exc), logged=True, cause=exc)

    # ------------------------------------------------------------------ FMI callbacks
    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None):
        call = "fmi2SetupExperiment"
        self._expect(call, (INSTANTIATED,), call)
        if self._fmi_setup:
            self._fatal(call, f"called twice; {call} is allowed once, in state Instantiated "
                              f"({_RULE_STATES})")
        if not math.isfinite(start_time):
            self._fatal(call, f"startTime = {start_time!r} s is not finite")
        self._guarded(call, self.setup, start_time)
        self._fmi_t0 = float(start_time)
        self._fmi_setup = True

    def enter_initialization_mode(self):
        call = "fmi2EnterInitializationMode"
        self._expect(call, (INSTANTIATED,), call)
        self._guarded(call, self._enter_initialization)
        self._fmi_state = INITIALIZATION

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
        call = "fmi2ExitInitializationMode"
        self._expect(call, (INITIALIZATION,), call)
        self._check_finite(call)
        self._guarded(call, self.exit_initialization)
        self._bind_step_inputs()
        self._fmi_state = STEP
        self._fmi_t_next = self._fmi_t0
        self._fmi_dt = None

    def _step_inputs(self) -> list[ScalarVariable]:
        """The Real inputs and tunable Real parameters, i.e. what changes between steps."""
        return [v for v in self.vars.values()
                if isinstance(v, Real) and v.name not in self.nonfinite_ok
                and (v.causality == Fmi2Causality.input
                     or (v.causality == Fmi2Causality.parameter
                         and v.variability == Fmi2Variability.tunable))]

    def _bind_step_inputs(self) -> None:
        """One function returning the sum of the Real inputs: NaN or +-inf anywhere makes
        the sum non-finite, so the doStep check is one call (the culprit is named only on
        failure). Generated as `s.a + s.b + ...`: 3x faster than sum(attrgetter(...)(s))."""
        inputs = self._step_inputs()
        names = tuple(v.name for v in inputs)
        self._fmi_input_names = {v.name: "input" if v.causality == Fmi2Causality.input
                                 else "tunable parameter" for v in inputs}
        self._fmi_fixed = not self.can_handle_variable_step
        if not names:
            self._fmi_inputs = None
        elif any(keyword.iskeyword(n) for n in names):
            self._fmi_inputs = lambda obj, _g=attrgetter(*names, names[0]): sum(_g(obj))
        else:  # names are identifiers (checked at registration), so this is plain code
            self._fmi_inputs = eval("lambda s: " + " + ".join(f"s.{n}" for n in names))

    def _check_finite(self, call: str) -> None:
        """Raise (fmi2Fatal) if a Real parameter is NaN or +-inf.

        Inputs are checked at each fmi2DoStep instead, where the refusal can be
        fmi2Discard (closer to FMI's fmi2Error than the fmi2Fatal of this call)."""
        for v in self.vars.values():
            if (not isinstance(v, Real) or v.name in self.nonfinite_ok
                    or v.causality != Fmi2Causality.parameter):
                continue
            value = getattr(self, v.name)
            if not (isinstance(value, int | float) and math.isfinite(value)):
                self._fatal(call, f"{_kind(v)} '{v.name}' (vr {v.value_reference}) is "
                                  f"{value!r}, not a finite number; the component would "
                                  "compute from it (list it in nonfinite_ok if that is meant)")

    def terminate(self):
        call = "fmi2Terminate"
        self._expect(call, (STEP, FAILED), call)
        self._guarded(call, self.finish)
        self._fmi_state = TERMINATED

    def do_step(self, current_time: float, step_size: float) -> bool:
        """fmi2DoStep: check the call, run `step`; refusals and failures return fmi2Discard.

        Refused (Discard, logged, nothing computed): any state but stepComplete; a step
        that is not finite and > 0; a currentCommunicationPoint that is not where the
        last step ended (or startTime); in a fixed-step FMU a step that is not a whole
        number of periods or not the run's constant step; a non-finite Real input.
        After an exception in `step` every further doStep is refused until fmi2Reset or
        fmi2SetFMUstate: the state may be half-updated, so continuing would be garbage.
        """
        if self._fmi_state != STEP:
            return self._refuse_state(current_time, step_size)
        t_next = self._fmi_t_next
        if not (0.0 < step_size < _INF
                and abs(current_time - t_next) <= _TIME_RTOL * (1.0 + abs(t_next))):
            return self._refuse_time(current_time, step_size)
        if self._fmi_fixed and not self._fixed_step_ok(step_size):
            return self._refuse_fixed(current_time, step_size)
        total = self._fmi_inputs
        if total is not None and not _isfinite(total(self)):
            bad = [f"{self._fmi_input_names[n]} '{n}' = {v!r}" for n in self._fmi_input_names
                   if not _isfinite(v := getattr(self, n))]
            if bad:  # else: finite values whose sum overflowed
                return self._refuse(current_time, step_size, (
                    ", ".join(bad) + " is not finite; the step would compute garbage from it"))
        try:
            ok = self.step(current_time, step_size)
        except Exception as exc:
            self._failure = self._report(
                f"fmi2DoStep(t={current_time!r} s, dt={step_size!r} s)", exc).splitlines()[0]
            self._fmi_state = FAILED
            return False
        if ok is None or ok:
            self._fmi_t_next = current_time + step_size
            return True
        return False

    def _refuse(self, t: float, dt: float, why: str) -> bool:
        self._error(f"{self._who()} fmi2DoStep(t={t!r} s, dt={dt!r} s) refused: {why}; "
                    "nothing was computed, the state is unchanged (pythonfmu 0.7.0 can "
                    "answer only fmi2Discard here, not fmi2Error)")
        return False

    def _refuse_state(self, t: float, dt: float) -> bool:
        state = self._fmi_state
        if state == FATAL:
            self._fatal("fmi2DoStep", f"refused: the instance is in state Fatal since "
                                      f"'{self._failure}'; FMI 2.0 allows no further call")
        if state == FAILED:
            return self._refuse(t, dt, f"the instance failed earlier ({self._failure}); "
                                       "call fmi2Reset, or fmi2SetFMUstate to a saved state")
        return self._refuse(t, dt, f"called in state {STATE_NAMES[state]}; fmi2DoStep is "
                                   "allowed only after fmi2ExitInitializationMode and before "
                                   f"fmi2Terminate ({_RULE_STATES})")

    def _refuse_time(self, t: float, dt: float) -> bool:
        if not (0.0 < dt < math.inf):
            return self._refuse(t, dt, f"communicationStepSize must be finite and > 0 "
                                       f"({_RULE_STEP}; FMI 2.0 has no zero step: FMI 1.0 "
                                       "used one for event iteration, FMI 2.0 has "
                                       "initialization mode)")
        return self._refuse(t, dt, f"currentCommunicationPoint must be {self._fmi_t_next!r} s, "
                                   "where the last step ended (startTime before the first "
                                   f"step; {_RULE_STEP})")

    def _fixed_step_ok(self, dt: float) -> bool:
        first = self._fmi_dt
        if first is not None:
            return abs(dt - first) <= _TIME_RTOL * first
        period = self._fixed_period()
        n = round(dt / period)
        if n >= 1 and abs(dt - n * period) <= _TIME_RTOL * dt:
            self._fmi_dt = dt
            return True
        return False

    def _refuse_fixed(self, t: float, dt: float) -> bool:
        if self._fmi_dt is not None:
            why = (f"the communication step must stay {self._fmi_dt!r} s, the step of this "
                   "run (canHandleVariableCommunicationStepSize = false, FMI 2.0 section 4.3.1)")
        else:
            why = (f"the communication step must be a whole number of the component's "
                   f"{self._fixed_period()!r} s period (canHandleVariableCommunicationStepSize "
                   "= false; DefaultExperiment stepSize)")
        return self._refuse(t, dt, why)

    # get/set: pythonfmu's loops look every variable up and call a lambda per value; a
    # master asks for the same value-reference lists every step, so each list is checked
    # once and then served by one attrgetter; the states in which FMI lets the host set
    # all of the list's variables are computed with it.
    def _plan(self, vrs, cls, call) -> tuple[tuple[str, ...], Any, frozenset[int]]:
        key = (cls, tuple(vrs))
        try:
            return self._vr_plans[key]
        except KeyError:
            pass
        names, states = [], frozenset(range(len(STATE_NAMES)))
        for vr in key[1]:
            var = self.vars.get(vr)
            if var is None:
                known = f"0..{len(self.vars) - 1}" if self.vars else "none"
                self._fatal(call, f"unknown value reference {vr} ({type(self).__name__} "
                                  f"has value references {known}; FMI 2.0 section 2.2.7)")
            if not isinstance(var, cls):
                self._fatal(call, f"value reference {vr} is '{var.name}', a "
                                  f"{type(var).__name__}, not a {cls.__name__}: use "
                                  f"fmi2{'Set' if 'Set' in call else 'Get'}"
                                  f"{type(var).__name__}")
            names.append(var.name)
            states = states & settable_states(var)
        plan = self._vr_plans[key] = (tuple(names), self._plan_getter(names), states)
        return plan

    def _plan_getter(self, names: list[str]):
        """obj -> the values of `names` as a tuple (built once per value-reference list; a
        subclass that keeps some values elsewhere serves them from there)."""
        return attrgetter(*names) if len(names) > 1 else (
            (lambda obj, _g=attrgetter(names[0]): (_g(obj),)) if names else (lambda obj: ()))

    def _get(self, vrs, cls, call):
        if self._fmi_state == FATAL:
            self._expect(call, (), call)
        try:
            if self._fmi_stale and self._fmi_state == INITIALIZATION:
                # inputs were set in initialization mode: the initial outputs follow them,
                # so a master's outputs -> inputs passes settle a chain (plant -> sensors
                # -> supervisor -> controller)
                self._fmi_stale = False
                try:
                    self.exit_initialization()
                except InputError:
                    pass  # exit decides (a host may still set parameters)
            return self._plan(vrs, cls, call)[1](self)
        except FmuCallError:
            raise
        except Exception as exc:
            self._fatal(call, self._report(call, exc), logged=True, cause=exc)

    def _set(self, vrs, values, cls, call):
        try:
            names, _get, states = self._plan(vrs, cls, call)
            if self._fmi_state not in states:
                self._refuse_set(call, vrs, cls)
            for name, value in zip(names, values, strict=True):
                setattr(self, name, value)
            if self._fmi_state == INITIALIZATION and self.early_outputs:
                self._fmi_stale = True  # outputs follow the inputs set (`_get`)
        except FmuCallError:
            raise
        except Exception as exc:
            self._fatal(call, self._report(call, exc), logged=True, cause=exc)

    def _refuse_set(self, call, vrs, cls):
        state = self._fmi_state
        if state == FATAL:
            self._expect(call, (), call)
        for vr in vrs:
            var = self.vars[vr]
            if state in settable_states(var):
                continue
            where = f"'{var.name}' (vr {vr}) is {_kind(var)}"
            if not settable_states(var):
                rule = ("the FMU computes it; a host may set only inputs, parameters and "
                        "variables with initial exact/approx (FMI 2.0 section 2.2.7)"
                        if var.variability != Fmi2Variability.constant
                        else "a constant can never be set (FMI 2.0 section 2.2.7)")
            elif state in (FAILED, TERMINATED):
                rule = (f"in state {STATE_NAMES[state]} no fmi2Set* is allowed "
                        f"({_RULE_STATES})")
            elif state == STEP:
                rule = (f"after fmi2ExitInitializationMode only inputs and tunable "
                        f"parameters may be set ({_RULE_SET} in stepComplete for causality "
                        "input or tunable parameters)")
            else:
                rule = (f"in state {STATE_NAMES[state]} it cannot be set ({_RULE_SET} there "
                        "for initial exact/approx or inputs)")
            self._fatal(call, f"refused: {where}; {rule}; the value was not applied")

    def get_real(self, vrs):
        return list(map(float, self._get(vrs, Real, "fmi2GetReal")))

    def get_integer(self, vrs):
        return list(map(int, self._get(vrs, Integer, "fmi2GetInteger")))

    def get_boolean(self, vrs):
        return list(map(bool, self._get(vrs, Boolean, "fmi2GetBoolean")))

    def get_string(self, vrs):
        return [str(v) for v in self._get(vrs, String, "fmi2GetString")]

    def set_real(self, vrs, values):
        self._set(vrs, values, Real, "fmi2SetReal")

    def set_integer(self, vrs, values):
        self._set(vrs, values, Integer, "fmi2SetInteger")

    def set_boolean(self, vrs, values):
        self._set(vrs, values, Boolean, "fmi2SetBoolean")

    def set_string(self, vrs, values):
        self._set(vrs, values, String, "fmi2SetString")

    def _get_fmu_state(self) -> dict[str, Any]:
        call = "fmi2GetFMUstate"
        self._expect(call, (INSTANTIATED, INITIALIZATION, STEP, FAILED, TERMINATED), call)

        def capture():
            state = {
                "vars": {v.name: v.getter() for v in self.vars.values()
                         if v.variability != Fmi2Variability.constant},
                "internal": self.snapshot() if self.supports_state() else {},
                "failure": self._failure,
                "fmi": [self._fmi_state, self._fmi_t0, self._fmi_setup, self._fmi_t_next,
                        self._fmi_dt],
            }
            try:  # JSON round trip: proves serialisability and breaks aliasing
                return json.loads(json.dumps(state))
            except (TypeError, ValueError) as exc:
                raise FmuStateError(f"snapshot() of {type(self).__name__} is not "
                                    f"JSON-serialisable: {exc}") from exc
        return self._guarded(call, capture)

    def _set_fmu_state(self, state: dict[str, Any]):
        call = "fmi2SetFMUstate"
        self._expect(call, (INSTANTIATED, INITIALIZATION, STEP, FAILED, TERMINATED), call)

        def apply():
            by_name = {v.name: v for v in self.vars.values()}
            for name, value in state["vars"].items():
                setattr(self, by_name[name].name, value)  # constants are not in the state
            if self.supports_state():
                self.restore(json.loads(json.dumps(state["internal"])))
            self._failure = state["failure"]
            mode, t0, setup, t_next, dt = state["fmi"]
            if mode in (STEP, FAILED):
                self._bind_step_inputs()
            self._fmi_state, self._fmi_t0, self._fmi_setup = mode, t0, setup
            self._fmi_t_next, self._fmi_dt = t_next, dt
        self._guarded(call, apply)

    # ------------------------------------------------------------------ modelDescription
    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        """pythonfmu's XML plus units, InitialUnknowns, discrete outputs and true flags."""
        root = super().to_xml(model_options or {})
        cls = type(self)
        if cls.generation_tool:
            root.set("generationTool", cls.generation_tool)
        if cls.host_requirements:
            text = (root.get("description") or "").rstrip().rstrip(".")
            root.set("description", f"{text}. {cls.host_requirements}" if text
                     else cls.host_requirements)
        stateful = str(self.supports_state()).lower()
        cs = root.find("CoSimulation")
        # the host must embed CPython >= 3.11 with numpy (host_requirements): the
        # execution tool FMI 2.0 section 4.3.1 means, which runs the FMU's code
        cs.set("needsExecutionTool", "true")
        cs.set("canHandleVariableCommunicationStepSize",
               str(self.can_handle_variable_step).lower())
        cs.set("canGetAndSetFMUstate", stateful)
        cs.set("canSerializeFMUstate", stateful)

        defs = unit_definitions(
            (unit, self._real_attrs.get(name, {}).get("displayUnit"))
            for name, unit in self._units.items())
        if defs is not None:
            root.insert(list(root).index(cs) + 1, defs)  # schema order: after CoSimulation

        variables = list(self.vars.values())
        for node, var in zip(root.find("ModelVariables"), variables, strict=True):
            if isinstance(var, Real):
                real = node.find("Real")
                real.set("unit", self._units[var.name])
                for key, value in self._real_attrs.get(var.name, {}).items():
                    real.set(key, value if key == "displayUnit" else repr(value))
            elif isinstance(var, Integer) and var.name in self._int_attrs:
                node_int = node.find("Integer")
                for key, value in self._int_attrs[var.name].items():
                    node_int.set(key, str(value))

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
