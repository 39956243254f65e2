"""A component, declared once: its interface (`Declaration`) and its pure stepper (`Stepper`).

Every mav-igc component (plant, controller, supervisor, and any added later) is two things:

* a `Declaration`: model name, default role, default step, and its variables (`Var`: name,
  causality, type, unit, description, start, optional min/max/display unit). It is the one
  definition of the component's interface: the FMU class registers its variables from it
  (`mavigc.fmi.slave.StepperSlave`), the mission layer builds the role it plays from it, the
  in-process loop (`cosim.direct`) takes its names from it, and a test holds each README's
  variable table to it (`Declaration.markdown_table`);
* a `Stepper`: plain functions in python-control's ``(t, x, u, params)`` order, with no FMI
  in them::

      params        = configure(values)           # parameter values by name -> params
      x             = initial(t0, u, params)      # state at the start time t0 [s]
      y             = output(t, x, u, params)     # outputs (an `Outputs` tuple)
      x_next, y     = step(t, dt, x, u, params)   # advance over [t, t + dt) [s]

  u is the component's `Inputs` named tuple (declaration order), y its `Outputs` named
  tuple. `step` returns the outputs at t + dt with the inputs held over the step (no direct
  feedthrough: y depends on u only through the state, except for pass-through values the
  FMU declares as such). `calculated(params)` gives the calculatedParameter values;
  `save(x)` / `restore(data, params)` turn the state into JSON-serialisable data and back
  (FMU state get/set and serialization).

This module imports only the standard library: the in-process loop and the analysis tools
use it without pythonfmu, and it is vendored into every FMU.
"""

from __future__ import annotations

import math
from collections import namedtuple
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, NamedTuple

from mavigc.fmi.errors import FmuDefinitionError, InputError

__all__ = ["CAUSALITIES", "TYPES", "Var", "Declaration", "Stepper", "SampleClock", "real",
           "integer", "boolean", "string", "ParameterError", "check_finite_inputs", "held_output",
           "FileCache", "SampledLaw", "flat_state"]

CAUSALITIES = ("input", "output", "parameter", "calculatedParameter", "local")
TYPES = ("Real", "Integer", "Boolean", "String")
_PY_TYPES = {"Real": float, "Integer": int, "Boolean": bool, "String": str}


class ParameterError(InputError):
    """A parameter value a component cannot use (names the parameter and the value)."""


@dataclass(frozen=True)
class Var:
    """One variable of a component's interface.

    name: FMI variable name (a Python identifier).
    causality: "input" | "output" | "parameter" | "calculatedParameter" | "local" (e.g. a
        constant the component reports, such as a fixed sample period).
    type: "Real" | "Integer" | "Boolean" | "String".
    unit: SI unit of a Real (a key of `mavigc.fmi.base.UNITS`); None for the other types.
    description: one line; the FMU's description attribute and the README table's text.
    start: start value (inputs and parameters need one; for outputs the value before
        initialisation).
    variability: None for the FMI default of the causality ("fixed" for parameters,
        "continuous" Reals / "discrete" others), or "constant" / "tunable" / "discrete".
    min, max: the variable's range (Reals and Integers, inclusive: FMI's min <= value <=
        max), written to the modelDescription (FMI 2.0 and 3.0). A bound the component
        checks strictly (r_t > 0) is declared as its infimum (min = 0) and the description
        says "> 0"; the component still refuses the bound itself.
    nominal: the magnitude of a Real (> 0), for a solver's scaling or a plot's axes.
    display_unit: a non-SI unit for display ("deg"), written to the modelDescription.
    step_multiple: a period [s] the component samples on its communication steps (the
        plant's GPS): a host must give a whole number of steps (`mission.precheck` refuses
        another before anything starts; the component itself would sample off the grid).
    """

    name: str
    causality: str
    type: str
    unit: str | None
    description: str
    start: Any = None
    variability: str | None = None
    min: float | None = None
    max: float | None = None
    display_unit: str | None = None
    nominal: float | None = None
    step_multiple: bool = False

    def __post_init__(self) -> None:
        if not (isinstance(self.name, str) and self.name.isidentifier()):
            raise FmuDefinitionError(f"variable name {self.name!r} must be an identifier")
        if self.causality not in CAUSALITIES:
            raise FmuDefinitionError(f"variable {self.name!r}: causality {self.causality!r} "
                                     f"is not one of {CAUSALITIES}")
        if self.type not in TYPES:
            raise FmuDefinitionError(f"variable {self.name!r}: type {self.type!r} is not one "
                                     f"of {TYPES}")
        if (self.type == "Real") != (self.unit is not None):
            raise FmuDefinitionError(f"variable {self.name!r}: a Real needs a unit and only "
                                     f"a Real has one (type {self.type}, unit {self.unit!r})")
        if not self.description:
            raise FmuDefinitionError(f"variable {self.name!r} has no description")
        if self.causality in ("input", "parameter") and self.start is None:
            raise FmuDefinitionError(f"{self.causality} {self.name!r} needs a start value")
        self._check_range()

    def _check_range(self) -> None:
        bounds = {k: getattr(self, k) for k in ("min", "max", "nominal")
                  if getattr(self, k) is not None}
        if not bounds:
            return
        if self.type not in ("Real", "Integer"):
            raise FmuDefinitionError(f"variable {self.name!r}: a {self.type} has no "
                                     f"{'/'.join(bounds)}")
        if self.nominal is not None and self.type != "Real":
            raise FmuDefinitionError(f"variable {self.name!r}: only a Real has a nominal")
        for key, value in bounds.items():
            ok = isinstance(value, int | float) and not isinstance(value, bool) \
                and math.isfinite(value)
            if self.type == "Integer":
                ok = ok and float(value).is_integer()
            if not ok or (key == "nominal" and value <= 0):
                raise FmuDefinitionError(f"variable {self.name!r}: {key} must be a finite "
                                         f"{'integer' if self.type == 'Integer' else 'number'}"
                                         f"{' > 0' if key == 'nominal' else ''}, got {value!r}")
        lo = -math.inf if self.min is None else self.min
        hi = math.inf if self.max is None else self.max
        if lo > hi:
            raise FmuDefinitionError(f"variable {self.name!r}: min {self.min!r} > max "
                                     f"{self.max!r}")
        if self.start is not None and not lo <= self.default <= hi:
            raise FmuDefinitionError(f"variable {self.name!r}: start {self.start!r} is outside "
                                     f"[{self.min}, {self.max}]")

    @property
    def default(self) -> Any:
        """The start value, or the type's zero when none is declared."""
        if self.start is not None:
            return self.start
        return _PY_TYPES[self.type]()


#: display units a host shows a Real in unless told otherwise (angles in degrees)
DEFAULT_DISPLAY_UNITS = {"rad": "deg", "rad/s": "deg/s"}


def real(name: str, causality: str, unit: str, description: str, start: Any = None,
         **kw: Any) -> Var:
    """A Real `Var` (unit required); angles and rates display in deg, deg/s by default."""
    kw.setdefault("display_unit", DEFAULT_DISPLAY_UNITS.get(unit))
    return Var(name, causality, "Real", unit, description, start, **kw)


def integer(name: str, causality: str, description: str, start: Any = None, **kw: Any) -> Var:
    """An Integer `Var`."""
    return Var(name, causality, "Integer", None, description, start, **kw)


def boolean(name: str, causality: str, description: str, start: Any = None, **kw: Any) -> Var:
    """A Boolean `Var`."""
    return Var(name, causality, "Boolean", None, description, start, **kw)


def string(name: str, causality: str, description: str, start: Any = None, **kw: Any) -> Var:
    """A String `Var`."""
    return Var(name, causality, "String", None, description, start, **kw)


@dataclass(frozen=True)
class Declaration:
    """The interface of one component: the single definition everything else derives from.

    model_name: FMU modelName and modelIdentifier ("MavPlant").
    role: the role it plays in a mission ("plant", "controller", "supervisor", ...).
    description: the FMU's description.
    step: default communication step [s] (DefaultExperiment stepSize).
    variable_step: canHandleVariableCommunicationStepSize (False: only `step` itself).
    variables: in value-reference order (the FMU registers them in this order).
    internal_step: the fixed period [s] the component samples at internally, at its
        default parameters, when it handles any communication step (a sampled component
        with variable_step = True); None: none, or `step` itself when variable_step is
        False. FMI 3.0's fixedInternalStepSize (`fixed_internal_step`).
    """

    model_name: str
    role: str
    description: str
    step: float
    variable_step: bool
    variables: tuple[Var, ...]
    internal_step: float | None = None
    _by_name: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self.model_name.isidentifier():
            raise FmuDefinitionError(f"model name {self.model_name!r} must be an identifier")
        object.__setattr__(self, "variables", tuple(self.variables))
        for v in self.variables:
            if v.name in self._by_name:
                raise FmuDefinitionError(f"{self.model_name}: variable {v.name!r} declared "
                                         "twice")
            self._by_name[v.name] = v
        if not (math.isfinite(self.step) and self.step > 0):
            raise FmuDefinitionError(f"{self.model_name}: step must be > 0 s, got {self.step}")

    @property
    def fixed_internal_step(self) -> float | None:
        """The component's fixed internal step [s] (FMI 3.0 fixedInternalStepSize): its
        own sample period, or None (an integrator that adapts to the step)."""
        if self.internal_step is not None:
            return self.internal_step
        return None if self.variable_step else self.step

    def var(self, name: str) -> Var:
        """The variable `name` (KeyError naming the component when unknown)."""
        try:
            return self._by_name[name]
        except KeyError:
            raise KeyError(f"{self.model_name} has no variable {name!r}") from None

    def names(self, causality: str) -> tuple[str, ...]:
        """Variable names of one causality, in declaration order."""
        return tuple(v.name for v in self.variables if v.causality == causality)

    @cached_property
    def inputs(self) -> tuple[str, ...]:
        return self.names("input")

    @cached_property
    def outputs(self) -> tuple[str, ...]:
        return self.names("output")

    @cached_property
    def parameters(self) -> tuple[str, ...]:
        return self.names("parameter")

    @cached_property
    def Inputs(self) -> type:  # noqa: N802 - a class
        """Named tuple of the inputs, in declaration order (what `Stepper` functions get);
        an input not given is its start value (as an unconnected FMU input)."""
        starts = self.start_values("input")
        return namedtuple(f"{self.model_name}Inputs", self.inputs,
                          defaults=[starts[n] for n in self.inputs])

    @cached_property
    def Outputs(self) -> type:  # noqa: N802 - a class
        """Named tuple of the outputs, in declaration order (what `Stepper` functions return)."""
        return namedtuple(f"{self.model_name}Outputs", self.outputs)

    @cached_property
    def real_inputs(self) -> tuple[int, ...]:
        """Positions in `Inputs` of the Real inputs (the ones checked for finiteness)."""
        return tuple(i for i, n in enumerate(self.inputs) if self._by_name[n].type == "Real")

    @cached_property
    def numeric_inputs(self) -> bool:
        """True when no input is a String (then `sum(u)` is a one-call finiteness test)."""
        return all(self._by_name[n].type != "String" for n in self.inputs)

    def start_values(self, causality: str | None = None) -> dict[str, Any]:
        """Start (or default) values by name, of one causality or of all variables."""
        return {v.name: v.default for v in self.variables
                if causality is None or v.causality == causality}

    def markdown_table(self) -> str:
        """The README variable table (name, causality, type, unit, start, description)."""
        rows = ["| variable | causality | type | unit | start | description |",
                "|---|---|---|---|---|---|"]
        for v in self.variables:
            start = "" if v.start is None or v.causality in ("output", "calculatedParameter") \
                else _show_start(v.start)
            rows.append(f"| `{v.name}` | {v.causality} | {v.type} | {v.unit or '-'} | "
                        f"{start} | {v.description} |")
        return "\n".join(rows)


def _show_start(value: Any) -> str:
    if isinstance(value, str):
        return f'`"{value}"`' if len(value) <= 24 else "(see text)"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def _default_save(x: Any) -> Any:
    return x


def _default_restore(data: Any, params: Any) -> Any:
    return data


def flat_state(n: int, what: str) -> tuple[Callable[[tuple], list[float]],
                                            Callable[[list, Any], tuple]]:
    """`Stepper.save` / `restore` for a state that is a flat tuple of `n` floats (an FMU
    state serialised as its values); restore refuses another length, naming `what`."""
    def save(x: tuple) -> list[float]:
        return list(x)

    def restore(data: list, params: Any) -> tuple:
        x = tuple(float(v) for v in data)
        if len(x) != n:
            raise ParameterError(f"{what} state: {n} values expected, got {len(x)}")
        return x

    return save, restore


@dataclass(frozen=True)
class Stepper:
    """The pure discrete-time model of a component (see the module docstring)."""

    declaration: Declaration
    configure: Callable[[Mapping[str, Any]], Any]
    initial: Callable[[float, tuple, Any], Any]
    output: Callable[[float, Any, tuple, Any], tuple]
    step: Callable[[float, float, Any, tuple, Any], tuple[Any, tuple]]
    calculated: Callable[[Any], Mapping[str, Any]] | None = None
    save: Callable[[Any], Any] = _default_save
    restore: Callable[[Any, Any], Any] = _default_restore

    def parameter_values(self, given: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """The declaration's parameter start values with `given` applied (names checked)."""
        values = self.declaration.start_values("parameter")
        for name, value in (given or {}).items():
            if name not in values:
                raise ParameterError(f"{self.declaration.model_name} has no parameter "
                                     f"{name!r} (parameters: {', '.join(values)})")
            values[name] = value
        return values


class SampledLaw(NamedTuple):
    """What the stepper functions of a law sampled on a fixed grid get as `params`: the
    law's configuration (gains, options) and its sample clock."""

    law: Any
    clock: SampleClock


class FileCache:
    """Values built from a file, kept while the file is unchanged (path, mtime, size).

    A component reads its data file at every initialisation (an FMU publishes outputs at
    fmi2EnterInitializationMode and again at exit) and every new instance; parsing a
    TOML data file or a gain file costs milliseconds. `get(path, build)` returns the
    value `build(path)` made for the same file state, else builds it (a changed file is
    read again). The values must be immutable (frozen dataclasses).
    """

    def __init__(self, size: int = 8):
        self._size = size
        self._items: dict[tuple, Any] = {}

    def get(self, path, build: Callable[[Any], Any]) -> Any:
        """path: a file, or a tuple of files the value is built from (all must exist)."""
        import os

        try:
            key = tuple((os.fspath(f), st.st_mtime_ns, st.st_size, st.st_ino)
                        for f in (path if isinstance(path, tuple) else (path,))
                        for st in (os.stat(f),))
        except (OSError, TypeError, ValueError):
            return build(path)  # let the builder report what is wrong with the path
        try:
            return self._items[key]
        except KeyError:
            pass
        value = build(path)
        if len(self._items) >= self._size:
            self._items.pop(next(iter(self._items)))
        self._items[key] = value
        return value


def check_finite_inputs(declaration: Declaration, u: tuple, t: float) -> None:
    """Raise InputError naming the first Real input of u that is NaN or infinite.

    One `sum` over the inputs when they are all numeric (NaN and inf propagate; a sum that
    overflows to inf from finite values finds no culprit and passes), else per input."""
    if declaration.numeric_inputs and math.isfinite(sum(u)):
        return
    for i in declaration.real_inputs:
        if not math.isfinite(u[i]):
            raise InputError(f"input '{declaration.inputs[i]}' is not finite ({u[i]!r}) at "
                             f"t = {t:.4f} s")


def held_output(t: float, x: Any, u: Any, params: Any) -> Any:
    """`Stepper.output` of a sampled component whose state keeps the outputs it holds
    since its last sample (`x.y`)."""
    return x.y


class SampleClock:
    """Sample instants k * period (k integer) of a discrete component, in seconds.

    The instants are found on an integer grid, never by accumulating `t += dt`, so a
    1 s GPS sampled by a 0.02 s master hits exactly every 50th step.

    Args:
        period: sample period [s], > 0.
        rel_tol: tolerance on a step boundary as a fraction of `period` [1]; an instant
            within `rel_tol * period` of t is treated as t (float rounding of t_k = k*h).
    """

    __slots__ = ("period", "rel_tol")

    def __init__(self, period: float, rel_tol: float = 1e-9):
        if not (isinstance(period, (int, float)) and math.isfinite(period) and period > 0.0):
            raise ParameterError(f"sample period must be finite and > 0 s, got {period!r}")
        self.period = float(period)
        self.rel_tol = rel_tol

    def ticks(self, t: float, dt: float) -> range:
        """Integers k with k * period in [t, t + dt) [s], with the rounding tolerance."""
        lo = math.ceil(t / self.period - self.rel_tol)
        hi = math.ceil((t + dt) / self.period - self.rel_tol)
        return range(lo, hi)

    def first(self, t0: float) -> int:
        """The index of the first sample at or after the start time t0 >= 0 [s] (sample
        indices count from t = 0)."""
        if t0 < 0.0:
            raise ParameterError(f"start time must be >= 0 s (sample indices count from "
                                 f"t = 0), got {t0!r}")
        return self.ticks(t0, self.period)[0]

    def ahead(self, t: float, dt: float, k: int) -> range:
        """`ticks(t, dt)` of a stateful sampler whose state is at sample `k`: a step that
        goes back before k (a host that rewinds without restoring the state) raises."""
        ticks = self.ticks(t, dt)
        if len(ticks) and ticks[-1] < k:
            raise ParameterError(f"step from t = {t!r} s goes back to sample {ticks[-1]} "
                                 f"from {k}")
        return ticks

    def is_multiple(self, dt: float) -> bool:
        """True if the step dt [s] is a positive integer number of periods."""
        n = round(dt / self.period)
        return n >= 1 and abs(dt - n * self.period) <= self.rel_tol * self.period * max(n, 1)
