"""`MavPlantSlave`: the MAV plant as an FMI 2.0 co-simulation FMU (pythonfmu 0.7.0).

Thin on purpose: inputs are copied into the input vector, `plant.integrate.advance_sampled`
advances the state with a fixed substep on an integer grid, outputs are copied out.
Physics lives in `plant.dynamics`; frames and units in `plant/README.md`.

Timing: no direct feedthrough. During doStep(t, dt) the inputs set before the call are
held; the outputs afterwards are the state at t + dt. GPS position is sampled at
k * gps_period (the state at that instant, on the substep grid) and held between fixes.
Saturated-time counters add dt whenever a command is at or beyond its limit during a step.
"""

from __future__ import annotations

import math

from fmikit.base import MavFmuBase
from fmikit.errors import InputError
from plant.dynamics import air_data, at_limits, saturate_inputs
from plant.integrate import advance_sampled, uses_kernel
from plant.paper import INITIAL_ALTITUDE, PAPER_TRIM
from plant.params import load_params
from plant.state import N_STATES, STATE_UNITS, S

__all__ = ["MavPlantSlave", "PAPER_INITIAL", "DEFAULT_GPS_PERIOD", "DEFAULT_SUBSTEP"]

#: paper, table "Initial conditions used for the non-linear simulation" (plant.paper), at
#: the missions' 20 m; rates, heading and position zero
PAPER_INITIAL = {"u": PAPER_TRIM["u"], "v": PAPER_TRIM["v"], "w": PAPER_TRIM["w"],
                 "p": 0.0, "q": 0.0, "r": 0.0, "phi": PAPER_TRIM["phi"],
                 "theta": PAPER_TRIM["theta"], "psi": 0.0, "north": 0.0, "east": 0.0,
                 "h": INITIAL_ALTITUDE, "elevator": PAPER_TRIM["elevator"],
                 "rudder": PAPER_TRIM["rudder"]}

_STATE_OUTPUTS = (("north", S.NORTH, "position north of home, NED"),
                  ("east", S.EAST, "position east of home, NED"),
                  ("h", S.H, "altitude above home (= -down)"),
                  ("u", S.U, "body-x velocity relative to NED, body axes"),
                  ("v", S.V, "body-y velocity relative to NED, body axes"),
                  ("w", S.W, "body-z velocity relative to NED, body axes"),
                  ("p", S.P, "roll rate, body axes"),
                  ("q", S.Q, "pitch rate, body axes"),
                  ("r", S.R, "yaw rate, body axes"),
                  ("phi", S.PHI, "roll angle, 3-2-1 Euler"),
                  ("theta", S.THETA, "pitch angle, 3-2-1 Euler"),
                  ("psi", S.PSI, "yaw angle, 3-2-1 Euler, clockwise from north"),
                  ("elevator", S.DE, "elevator servo position"),
                  ("rudder", S.DR, "rudder servo position (positive: nose right)"))
#: GPS sample period [s]: the paper's 1 Hz GPS
DEFAULT_GPS_PERIOD = 1.0
#: RK4 substep, at most [s]: within 5e-5 of each signal's scale of DOP853 (tests/test_plant.py)
DEFAULT_SUBSTEP = 0.005
#: init_<name> parameter -> state slot (the state outputs are the initialisable states)
_SLOT = {name: slot for name, slot, _desc in _STATE_OUTPUTS}


class MavPlantSlave(MavFmuBase):
    """Nonlinear 6-DOF 150 mm MAV with servos, actuator limits and a 1 Hz GPS."""

    description = ("150 mm MAV (Harikumar et al.): nonlinear 6-DOF rigid body, coupled "
                   "aerodynamics with propeller torque, gyroscopic and slipstream effects, "
                   "second-order servos, actuator limits, GPS held between fixes")
    default_step_size = 0.02
    early_outputs = True  # initial outputs readable in initialization mode
    can_handle_variable_step = True

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name, unit, desc in (("elevator_cmd", "rad", "elevator servo command"),
                                 ("rudder_cmd", "rad", "rudder servo command (+ nose right)"),
                                 ("thrust_cmd", "N", "thrust command")):
            self.add_real(name, "input", unit, desc, start=PAPER_TRIM[name[:-4]])
        for name in ("wind_north", "wind_east", "wind_down"):
            self.add_real(name, "input", "m/s", f"steady wind {name[5:]}, relative to NED",
                          start=0.0)
        for name, slot, desc in _STATE_OUTPUTS:
            self.add_real(name, "output", STATE_UNITS[slot], desc, start=PAPER_INITIAL[name])
        self.add_real("airspeed", "output", "m/s", "airspeed Va", start=PAPER_TRIM["airspeed"])
        self.add_real("alpha", "output", "rad", "angle of attack", start=PAPER_TRIM["alpha"])
        self.add_real("beta", "output", "rad", "sideslip angle", start=PAPER_TRIM["beta"])
        self.add_real("thrust", "output", "N", "applied (saturated) thrust",
                      start=PAPER_TRIM["thrust"])
        self.add_real("gps_north", "output", "m", "GPS north, held between fixes", start=0.0)
        self.add_real("gps_east", "output", "m", "GPS east, held between fixes", start=0.0)
        for name in ("elevator", "rudder", "thrust"):
            self.add_real(f"sat_time_{name}", "output", "s",
                          f"time with the {name} command at or beyond its limit", start=0.0)
        for key, value in PAPER_INITIAL.items():
            self.add_real(f"init_{key}", "parameter", STATE_UNITS[_SLOT[key]],
                          f"initial {key} (default: the paper's initial conditions)",
                          start=value)
        self.add_real("gps_period", "parameter", "s", "GPS sample period",
                      start=DEFAULT_GPS_PERIOD)
        self.add_real("substep", "parameter", "s", "RK4 integration substep (at most)",
                      start=DEFAULT_SUBSTEP)
        self.add_integer("compiled_kernel", "calculatedParameter",
                         "1: the compiled RK4 kernel shipped in the FMU runs; 0: the "
                         "Python stepper (no kernel for this platform; same results)",
                         start=0)
        self.add_string("param_file", "parameter",
                        "plant data file; empty: the packaged mav150.toml", start="")
        self._params = None
        self._x: list[float] = []
        self._gps_k = 1  # index of the next GPS instant
        self._t0 = 0.0

    # -------------------------------------------------------------- FMI hooks
    def setup(self, t0: float) -> None:
        self._t0 = t0

    def exit_initialization(self) -> None:
        self._params = load_params(self.param_file or None)
        x = [0.0] * N_STATES
        for key, slot in _SLOT.items():
            value = getattr(self, f"init_{key}")
            if not math.isfinite(value):
                raise InputError(f"parameter 'init_{key}' must be finite, got {value!r}")
            x[slot] = value
        for name in ("gps_period", "substep"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InputError(f"parameter '{name}' must be a positive number of s, "
                                 f"got {value!r}")
        self._x = x
        # which RK4 runs (same results either way); a variable, not a log message: pythonfmu
        # 0.7.0 corrupts its heap at exit when a message is queued while the host has
        # logging off (measured: 4 of 20 fmpy.simulate_fmu runs aborted)
        self.compiled_kernel = int(uses_kernel(self._params, allow_compile=False) is not None)
        self._gps_k = 1  # next GPS instant is gps_k * gps_period after t0
        self.gps_north, self.gps_east = x[S.NORTH], x[S.EAST]
        self.sat_time_elevator = self.sat_time_rudder = self.sat_time_thrust = 0.0
        self._publish(self._inputs())

    def step(self, t: float, dt: float) -> bool:
        u = self._inputs()
        if not math.isfinite(sum(u)):  # a NaN or inf anywhere makes the sum non-finite
            for name, value in zip(("elevator_cmd", "rudder_cmd", "thrust_cmd", "wind_north",
                                    "wind_east", "wind_down"), u, strict=True):
                if not math.isfinite(value):
                    raise InputError(f"input '{name}' is not finite ({value!r}) at "
                                     f"t = {t:.4f} s")
        p = self._params
        x, self._gps_k, fix = advance_sampled(self._x, u, t - self._t0, dt, self.substep,
                                              self.gps_period, self._gps_k, p,
                                              allow_compile=False)
        if fix is not None:
            self.gps_north, self.gps_east = fix[S.NORTH], fix[S.EAST]
        if not math.isfinite(sum(x)) and not all(math.isfinite(v) for v in x):
            raise FloatingPointError(f"plant state became non-finite at t = {t + dt:.4f} s")
        self._x = x
        sat_e, sat_r, sat_t = at_limits(u, p)
        if sat_e:
            self.sat_time_elevator += dt
        if sat_r:
            self.sat_time_rudder += dt
        if sat_t:
            self.sat_time_thrust += dt
        self._publish(u)
        return True

    # -------------------------------------------------------------- helpers
    def _inputs(self) -> tuple[float, ...]:
        return (self.elevator_cmd, self.rudder_cmd, self.thrust_cmd, self.wind_north,
                self.wind_east, self.wind_down)

    def _publish(self, u) -> None:
        x = self._x
        for name, slot, _desc in _STATE_OUTPUTS:
            setattr(self, name, x[slot])
        _, _, _, va, alpha, beta = air_data(x[S.U], x[S.V], x[S.W], x[S.PHI], x[S.THETA],
                                            x[S.PSI], u[3], u[4], u[5])
        self.airspeed, self.alpha, self.beta = va, alpha, beta
        self.thrust = saturate_inputs(u, self._params)[2]

    def snapshot(self) -> dict:
        return {"x": list(self._x), "gps_k": self._gps_k, "t0": self._t0,
                "gps": [self.gps_north, self.gps_east],
                "sat": [self.sat_time_elevator, self.sat_time_rudder, self.sat_time_thrust],
                "param_file": self.param_file}

    def restore(self, state: dict) -> None:
        if self._params is None:
            self._params = load_params(state["param_file"] or None)
        self._x = [float(v) for v in state["x"]]
        self._gps_k = int(state["gps_k"])
        self._t0 = float(state["t0"])
        self.gps_north, self.gps_east = state["gps"]
        self.sat_time_elevator, self.sat_time_rudder, self.sat_time_thrust = state["sat"]
        self._publish(self._inputs())
