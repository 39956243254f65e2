"""`StepperSlave`: the one FMU class of every component; it only copies values in and out.

A component's FMU script is a subclass that names its stepper::

    class MavPlantSlave(StepperSlave):
        stepper = STEPPER          # plant.stepper.STEPPER (declaration + functions)

Everything else comes from the stepper's `Declaration`: the variables are registered in
declaration order (so value references follow it), the description, the DefaultExperiment
step and canHandleVariableCommunicationStepSize. The FMI callbacks map onto the stepper:

    fmi2EnterInitializationMode  -> configure + initial + output (outputs readable there)
    fmi2ExitInitializationMode   -> configure + initial + output (parameters are final)
    fmi2DoStep(t, dt)            -> step (the call, the step size and the finiteness of
                                    the Real inputs are checked by
                                    `mavigc.fmi.base.MavFmuBase.do_step` before)
    fmi2Get/SetFMUstate          -> the stepper's save / restore of the state

Outputs are not copied into attributes after every step: the slave keeps the stepper's
`Outputs` tuple (`_y`); each output is a read-only-by-FMI property over it, and a get of
outputs only is served by one itemgetter over the tuple (the copy of the plant's 23
outputs into attributes cost about 12k instructions a step, measured with callgrind).

An exception in a stepper function reaches the host through the FMI logger (see
`mavigc.fmi.base`); an `InputError` (a bad parameter) at initialization names the parameter.
"""

from __future__ import annotations

from operator import attrgetter, itemgetter
from typing import Any, ClassVar

from mavigc.fmi.base import MavFmuBase
from mavigc.fmi.component import Stepper

__all__ = ["StepperSlave"]

_new = tuple.__new__  # a named tuple from a tuple of its length, without _make's check

_ADD = {"Real": "add_real", "Integer": "add_integer", "Boolean": "add_boolean",
        "String": "add_string"}


class StepperSlave(MavFmuBase):
    """FMI 2.0 co-simulation slave running a `mavigc.fmi.component.Stepper`."""

    stepper: ClassVar[Stepper]

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        decl = cls.stepper.declaration
        cls.description = decl.description
        cls.default_step_size = decl.step
        cls.can_handle_variable_step = decl.variable_step
        cls.early_outputs = True  # outputs readable in initialization mode
        cls._output_index = {n: i for i, n in enumerate(decl.outputs)}
        for name, i in cls._output_index.items():
            setattr(cls, name, property(_output_property(i),
                                        _output_setter(name)))

    def __init__(self, **kwargs: Any) -> None:
        decl = self.stepper.declaration
        self._y = decl.Outputs(*(decl.var(n).default for n in decl.outputs))
        super().__init__(**kwargs)
        for v in decl.variables:
            extra = {"unit": v.unit, "min": v.min, "max": v.max, "nominal": v.nominal,
                     "display_unit": v.display_unit} if v.type == "Real" else \
                {"min": v.min, "max": v.max} if v.type == "Integer" else {}
            start = None if v.causality == "output" else v.default  # held in _y already
            getattr(self, _ADD[v.type])(v.name, v.causality, description=v.description,
                                        variability=v.variability, start=start, **extra)
        self._decl = decl
        self._get_inputs = _getter(decl.inputs)
        self._get_parameters = _getter(decl.parameters)
        self._Inputs = decl.Inputs
        self._step = self.stepper.step
        self._output_names = decl.outputs
        self._params: Any = None
        self._x: Any = None
        self._t0 = 0.0

    # ---------------------------------------------------------------- copy in / out
    def _inputs(self) -> tuple:
        return _new(self._Inputs, self._get_inputs(self))

    def _plan_getter(self, names: list[str]):
        """A get of outputs only is served from the Outputs tuple by one itemgetter."""
        index = self._output_index
        if not (names and all(n in index for n in names)):
            return super()._plan_getter(names)
        pick = itemgetter(*(index[n] for n in names))
        if len(names) > 1:
            return lambda obj, _p=pick: _p(obj._y)
        return lambda obj, _p=pick: (_p(obj._y),)

    def _configure(self) -> None:
        values = dict(zip(self._decl.parameters, self._get_parameters(self), strict=True))
        self._params = self.stepper.configure(values)
        if self.stepper.calculated is not None:
            self.__dict__.update(self.stepper.calculated(self._params))

    # ---------------------------------------------------------------- hooks
    def setup(self, t0: float) -> None:
        self._t0 = float(t0)

    def exit_initialization(self) -> None:
        self._configure()
        u = self._inputs()
        s = self.stepper
        self._x = s.initial(self._t0, u, self._params)
        self._y = s.output(self._t0, self._x, u, self._params)

    def step(self, t: float, dt: float) -> bool:
        # (written out: the 50 Hz path of every FMU, each call and lookup ~0.1 us)
        self._x, self._y = self._step(t, dt, self._x, _new(self._Inputs, self._get_inputs(self)),
                                      self._params)
        return True

    def snapshot(self) -> dict:
        return {"x": self.stepper.save(self._x), "t0": self._t0}

    def restore(self, state: dict) -> None:
        self._t0 = float(state["t0"])
        self._configure()
        self._x = self.stepper.restore(state["x"], self._params)
        self._y = self.stepper.output(self._t0, self._x, self._inputs(), self._params)


def _output_property(i: int):
    def get(self):
        return self._y[i]
    return get


def _output_setter(name: str):
    """Only mavigc.fmi.base's FMU-state restore writes an output (the host cannot: refused)."""
    def set_(self, value):
        self._y = self._y._replace(**{name: value})
    return set_


def _getter(names: tuple[str, ...]):
    """attrgetter returning a tuple for any number of names (0 and 1 included)."""
    if not names:
        return lambda obj: ()
    if len(names) == 1:
        one = attrgetter(names[0])
        return lambda obj: (one(obj),)
    return attrgetter(*names)
