"""The plant's state at the start of a scenario, from its parameters (test helper)."""

from mavigc.components.plant.state import S
from mavigc.components.plant.stepper import STEPPER

WIND = ("wind_north", "wind_east", "wind_down")


def start_velocity(parameters):
    """(u, v, w) [m/s, relative to NED, body axes] the MavPlant starts from with these
    parameters (the scenario's plant parameters; wind_* as its start inputs)."""
    p = dict(parameters)
    wind = {k: float(p.pop(k, 0.0)) for k in WIND}
    cfg = STEPPER.configure(STEPPER.parameter_values(p))
    x = STEPPER.initial(0.0, STEPPER.declaration.Inputs(**{**_zero_inputs(), **wind}), cfg).x
    return x[S.U], x[S.V], x[S.W]


def _zero_inputs():
    return {v.name: v.default for v in STEPPER.declaration.variables if v.causality == "input"}
