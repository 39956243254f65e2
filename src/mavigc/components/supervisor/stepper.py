"""The WaypointSupervisor as a pure discrete-time stepper (`STEPPER`), no FMI.

Algorithm I (`supervisor.algorithm`) samples on the grid k * sample_period (default
0.02 s). `step(t, dt, x, u, cfg)` runs `algorithm.update` at every sample instant in
[t, t + dt) with the inputs u held (zero-order hold), then the outputs are recomputed from
the new state: after a step from t_k the outputs are the decision made from the inputs at
t_k, which a Gauss-Seidel master (supervisor, controller, plant) hands to the controller at
t_k. A step that contains no sample instant leaves state and outputs as they were.
"""

from __future__ import annotations

import math
from dataclasses import fields
from typing import Any, NamedTuple

from mavigc.components.supervisor.algorithm import SupervisorState, initial_state, output, update
from mavigc.components.supervisor.interface import DECLARATION
from mavigc.components.supervisor.params import SupervisorParams, parse_waypoints
from mavigc.fmi.component import SampleClock, Stepper, held_output

__all__ = ["Config", "Held", "STEPPER", "configure"]

_FIELDS = tuple(f.name for f in fields(SupervisorParams))


class Config(NamedTuple):
    """What the stepper functions get as `params`: Algorithm I's parameters and its clock."""

    params: SupervisorParams
    clock: SampleClock


def configure(values: dict[str, Any]) -> Config:
    """Parameters by FMU variable name -> `Config`; a bad value raises an InputError
    naming the parameter (`SupervisorParamError`, `WaypointParseError`)."""
    given = {k: v for k, v in values.items() if k in _FIELDS}
    given["waypoints"] = parse_waypoints(str(values["waypoints"]),
                                         source="parameter 'waypoints'")
    params = SupervisorParams.from_mapping(given, "parameters")
    return Config(params, SampleClock(params.sample_period))


class Held(NamedTuple):
    """The stepper's state: Algorithm I's state and the outputs held since its last sample."""

    state: SupervisorState
    y: tuple  # DECLARATION.Outputs


def _initial(t0: float, u, cfg: Config) -> Held:
    state = initial_state(cfg.params, u)
    return Held(state, output(t0, state, u, cfg.params))


def _step(t: float, dt: float, x: Held, u, cfg: Config):
    ticks = cfg.clock.ticks(t, dt)
    if len(ticks) == 0:
        return x, x.y  # no sample instant in [t, t + dt): state and outputs hold
    period, params = cfg.clock.period, cfg.params
    state = x.state
    for k in ticks:
        state = update(k * period, state, u, params)
    y = output(t, state, u, params)
    return Held(state, y), y


def _encode(v):
    return repr(v) if isinstance(v, float) and not math.isfinite(v) else v


def _decode(v):
    return float(v) if isinstance(v, str) else v


def _save(x: Held) -> dict:
    """Strict JSON: non-finite floats (NaN range_prev, inf range_min) as strings."""
    return {"state": {k: _encode(v) for k, v in x.state.to_dict().items()},
            "y": [_encode(v) for v in x.y]}


def _restore(data: dict, cfg: Config) -> Held:
    state = SupervisorState.from_dict({k: _decode(v) for k, v in data["state"].items()})
    return Held(state, DECLARATION.Outputs._make(_decode(v) for v in data["y"]))


STEPPER = Stepper(declaration=DECLARATION, configure=configure, initial=_initial,
                  output=held_output, step=_step, save=_save, restore=_restore)
