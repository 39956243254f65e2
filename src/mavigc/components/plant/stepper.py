"""The MavPlant as a pure discrete-time stepper (`STEPPER`), no FMI.

`step(t, dt, x, u, cfg)`: the inputs u are held over [t, t + dt) (zero-order hold, the
commands saturated once); `plant.integrate.advance_sampled` advances the 16 states with
ceil(dt / substep) equal RK4 substeps on an integer grid; GPS position is sampled at
t0 + k * gps_period (the state at that instant, on the substep grid) and held between
fixes, with the ground velocity (north, east) of that state; each saturation timer adds
dt when its command is at or beyond its limit. The outputs are the state at t + dt, with
the air data and the applied thrust for the inputs held over the step. Physics in
`plant.dynamics`; frames and units in `plant/README.md`.
"""

from __future__ import annotations

import math
from operator import itemgetter
from typing import Any, NamedTuple

from mavigc.components.plant.dynamics import air_data, body_velocity_in_wind, ground_velocity
from mavigc.components.plant.integrate import advance_sampled, uses_kernel
from mavigc.components.plant.interface import DECLARATION, STATE_OUTPUTS
from mavigc.components.plant.params import PlantParams, default_params_path, load_params
from mavigc.components.plant.state import N_STATES, S
from mavigc.fmi.component import FileCache, ParameterError, Stepper

__all__ = ["Config", "PlantState", "STEPPER", "configure", "with_params"]

_Outputs = DECLARATION.Outputs
_new = tuple.__new__  # the Outputs tuple without _make's length check (built right here)
_STATE_OUT = itemgetter(*(slot for slot, _desc in STATE_OUTPUTS.values()))
#: an FMU never compiles on its host (it loads the kernel it ships, else runs Python); a
#: host process (the in-process loop, the tools) compiles on first use into its cache
_HOST = not __name__.startswith("mavigc_")


class Config(NamedTuple):
    """What the stepper functions get as `params`."""

    plant: PlantParams
    x0: tuple  # initial state, 16 values in `plant.state.S` order
    substep: float  # [s], at most
    gps_period: float  # [s]
    limits: tuple  # (elevator_min, elevator_max, rudder_min, ..., thrust_max) [rad, N]
    air_relative: bool = True  # x0's u, v, w relative to the air mass (add the start wind)


class PlantState(NamedTuple):
    """The stepper's state."""

    x: list  # 16 states, `plant.state.S` slots
    t0: float  # start time [s]; GPS instants are t0 + k * gps_period
    gps_k: int  # index of the next GPS instant
    gps_north: float  # last fix [m]
    gps_east: float
    gps_v_north: float  # ground velocity at the last fix [m/s]
    gps_v_east: float
    sat_elevator: float  # time with the command at or beyond its limit [s]
    sat_rudder: float
    sat_thrust: float


_DATA_FILES = FileCache()


def configure(values: dict[str, Any]) -> Config:
    """Parameters by FMU variable name -> `Config` (InputError naming a bad parameter)."""
    p = _DATA_FILES.get(values["param_file"] or default_params_path(), load_params)
    x = [0.0] * N_STATES
    for name, (slot, _desc) in STATE_OUTPUTS.items():
        value = values[f"init_{name}"]
        if not math.isfinite(value):
            raise ParameterError(f"parameter 'init_{name}' must be finite, got {value!r}")
        x[slot] = float(value)
    for name in ("gps_period", "substep"):
        value = values[name]
        if not (math.isfinite(value) and value > 0):
            raise ParameterError(f"parameter '{name}' must be a positive number of s, "
                                 f"got {value!r}")
    return with_params(Config(None, tuple(x), float(values["substep"]),
                              float(values["gps_period"]), (),
                              bool(values["air_relative_start"])), p)


def with_params(cfg: Config, p: PlantParams) -> Config:
    """`cfg` flying the plant data `p` (e.g. a dispersed copy): the limits follow."""
    return cfg._replace(plant=p, limits=(p.elevator_min, p.elevator_max, p.rudder_min,
                                         p.rudder_max, p.thrust_min, p.thrust_max))


def _calculated(cfg: Config) -> dict[str, int]:
    # which RK4 runs (same results either way); a variable, not a log message: pythonfmu
    # 0.7.0 corrupts its heap at exit when a message is queued while the host has
    # logging off (measured: 4 of 20 fmpy.simulate_fmu runs aborted)
    return {"compiled_kernel": int(uses_kernel(cfg.plant, allow_compile=_HOST) is not None)}


def _initial(t0: float, u, cfg: Config) -> PlantState:
    x = list(cfg.x0)
    if cfg.air_relative:  # init_u, v, w relative to the air: add the wind at t0
        x[_U], x[_V], x[_W] = body_velocity_in_wind(x[_U], x[_V], x[_W], x[_PHI], x[_THETA],
                                                    x[_PSI], u[3], u[4], u[5])
    return PlantState(x, float(t0), 1, x[S.NORTH], x[S.EAST], *_fix_velocity(x), 0.0, 0.0,
                      0.0)


def _fix_velocity(x) -> tuple[float, float]:
    return ground_velocity(x[_U], x[_V], x[_W], x[_PHI], x[_THETA], x[_PSI])


# state slots as plain ints (an IntEnum member lookup costs more than the indexing)
_U, _V, _W, _PHI, _THETA, _PSI = int(S.U), int(S.V), int(S.W), int(S.PHI), int(S.THETA), \
    int(S.PSI)
_NORTH, _EAST = int(S.NORTH), int(S.EAST)


def _output(t: float, s: PlantState, u, cfg: Config) -> tuple:
    x = s.x
    _, _, _, va, alpha, beta = air_data(x[_U], x[_V], x[_W], x[_PHI], x[_THETA], x[_PSI],
                                        u[3], u[4], u[5])
    lo, hi = cfg.limits[4:]
    th = u[2]
    th = lo if th < lo else hi if th > hi else th  # the applied thrust (saturate_inputs)
    return _new(_Outputs, _STATE_OUT(x) + (va, alpha, beta, th, s.gps_north, s.gps_east,
                                           s.gps_v_north, s.gps_v_east, s.sat_elevator,
                                           s.sat_rudder, s.sat_thrust))


def _step(t: float, dt: float, s: PlantState, u, cfg: Config):
    x, gps_k, fix = advance_sampled(s.x, u, t - s.t0, dt, cfg.substep, cfg.gps_period,
                                    s.gps_k, cfg.plant, allow_compile=_HOST)
    if not math.isfinite(sum(x)) and not all(math.isfinite(v) for v in x):
        raise FloatingPointError(f"plant state became non-finite at t = {t + dt:.4f} s")
    if fix is None:
        gn, ge, gvn, gve = s.gps_north, s.gps_east, s.gps_v_north, s.gps_v_east
    else:
        gn, ge, (gvn, gve) = fix[_NORTH], fix[_EAST], _fix_velocity(fix)
    e_lo, e_hi, r_lo, r_hi, t_lo, t_hi = cfg.limits  # at a limit: as `at_limits`
    s = PlantState(x, s.t0, gps_k, gn, ge, gvn, gve,
                   s.sat_elevator if e_lo < u[0] < e_hi else s.sat_elevator + dt,
                   s.sat_rudder if r_lo < u[1] < r_hi else s.sat_rudder + dt,
                   s.sat_thrust if t_lo < u[2] < t_hi else s.sat_thrust + dt)
    return s, _output(t + dt, s, u, cfg)


def _save(s: PlantState) -> dict:
    return {"x": list(s.x), "rest": list(s[1:])}


def _restore(data: dict, cfg: Config) -> PlantState:
    t0, gps_k, *rest = data["rest"]
    return PlantState([float(v) for v in data["x"]], float(t0), int(gps_k),
                      *(float(v) for v in rest))


STEPPER = Stepper(declaration=DECLARATION, configure=configure, initial=_initial,
                  output=_output, step=_step, calculated=_calculated, save=_save,
                  restore=_restore)
