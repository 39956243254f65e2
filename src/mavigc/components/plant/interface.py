"""The MavPlant's interface, declared once (`DECLARATION`).

The FMU registers its variables from it, the mission layer builds the plant role from it,
the in-process loop takes its names from it, and tests hold README.md's table to it.
`STATE_OUTPUTS` ties each state output to its slot of the state vector (`plant.state.S`);
the `init_<name>` parameters are the initial values of exactly those slots.
"""

from __future__ import annotations

from math import pi

from mavigc.components.plant.dynamics import ground_velocity
from mavigc.components.plant.paper import (
    CONTROL_PERIOD,
    GPS_PERIOD,
    INITIAL_ALTITUDE,
    PAPER_TRIM,
)
from mavigc.components.plant.state import STATE_UNITS, S
from mavigc.fmi.component import Declaration, boolean, integer, real, string

__all__ = ["DECLARATION", "STATE_OUTPUTS", "PAPER_INITIAL", "DEFAULT_GPS_PERIOD",
           "DEFAULT_SUBSTEP"]

#: state output name -> (state slot, description); in output order
STATE_OUTPUTS = {
    "north": (S.NORTH, "position north of home, NED"),
    "east": (S.EAST, "position east of home, NED"),
    "h": (S.H, "altitude above home (= -down)"),
    "u": (S.U, "body-x velocity relative to NED, body axes"),
    "v": (S.V, "body-y velocity relative to NED, body axes"),
    "w": (S.W, "body-z velocity relative to NED, body axes"),
    "p": (S.P, "roll rate, body axes"),
    "q": (S.Q, "pitch rate, body axes"),
    "r": (S.R, "yaw rate, body axes"),
    "phi": (S.PHI, "roll angle, 3-2-1 Euler"),
    "theta": (S.THETA, "pitch angle, 3-2-1 Euler"),
    "psi": (S.PSI, "yaw angle, 3-2-1 Euler, clockwise from north"),
    "elevator": (S.DE, "elevator servo position"),
    "rudder": (S.DR, "rudder servo position (positive: nose right)"),
}

#: paper, table "Initial conditions used for the non-linear simulation" (plant.paper), at
#: the missions' 20 m; rates, heading and position zero (init_<name> parameter defaults)
PAPER_INITIAL = {"u": PAPER_TRIM["u"], "v": PAPER_TRIM["v"], "w": PAPER_TRIM["w"],
                 "p": 0.0, "q": 0.0, "r": 0.0, "phi": PAPER_TRIM["phi"],
                 "theta": PAPER_TRIM["theta"], "psi": 0.0, "north": 0.0, "east": 0.0,
                 "h": INITIAL_ALTITUDE, "elevator": PAPER_TRIM["elevator"],
                 "rudder": PAPER_TRIM["rudder"]}
#: GPS sample period [s]: the paper's 1 Hz GPS
DEFAULT_GPS_PERIOD = GPS_PERIOD
#: RK4 substep, at most [s]: within 5e-5 of each signal's scale of DOP853 (tests/test_plant.py)
DEFAULT_SUBSTEP = 0.005


#: nominal magnitudes (a solver's scaling, a plot's axes): the paper's trim and altitude
_NOMINAL = {"u": PAPER_TRIM["u"], "h": INITIAL_ALTITUDE}

#: the ground velocity (north, east) [m/s] of the initial state
_V0 = ground_velocity(*(PAPER_INITIAL[n] for n in ("u", "v", "w", "phi", "theta", "psi")))


def _unit(name: str) -> str:
    return STATE_UNITS[STATE_OUTPUTS[name][0]]


DECLARATION = Declaration(
    model_name="MavPlant",
    role="plant",
    description=("150 mm MAV (Harikumar et al.): nonlinear 6-DOF rigid body, coupled "
                 "aerodynamics with propeller torque, gyroscopic and slipstream effects, "
                 "second-order servos, actuator limits, GPS held between fixes"),
    step=CONTROL_PERIOD,
    variable_step=True,
    variables=(
        real("elevator_cmd", "input", "rad", "elevator servo command", PAPER_TRIM["elevator"]),
        real("rudder_cmd", "input", "rad", "rudder servo command (+ nose right)",
             PAPER_TRIM["rudder"]),
        real("thrust_cmd", "input", "N", "thrust command", PAPER_TRIM["thrust"]),
        *(real(f"wind_{axis}", "input", "m/s", f"steady wind {axis}, relative to NED", 0.0)
          for axis in ("north", "east", "down")),
        *(real(name, "output", _unit(name), desc, PAPER_INITIAL[name],
               nominal=_NOMINAL.get(name))
          for name, (_slot, desc) in STATE_OUTPUTS.items()),
        # air data: |(u, v, w) - wind| >= 0, alpha = atan2, beta = asin (dynamics.air_data)
        real("airspeed", "output", "m/s", "airspeed Va", PAPER_TRIM["airspeed"], min=0.0,
             nominal=PAPER_TRIM["airspeed"]),
        real("alpha", "output", "rad", "angle of attack", PAPER_TRIM["alpha"], min=-pi,
             max=pi),
        real("beta", "output", "rad", "sideslip angle", PAPER_TRIM["beta"], min=-pi / 2,
             max=pi / 2),
        real("thrust", "output", "N", "applied (saturated) thrust", PAPER_TRIM["thrust"],
             nominal=PAPER_TRIM["thrust"]),
        real("gps_north", "output", "m", "GPS north, held between fixes", 0.0),
        real("gps_east", "output", "m", "GPS east, held between fixes", 0.0),
        real("gps_v_north", "output", "m/s",
             "GPS ground velocity north, NED, at the fix, held between fixes",
             _V0[0]),
        real("gps_v_east", "output", "m/s",
             "GPS ground velocity east, NED, at the fix, held between fixes", _V0[1]),
        *(real(f"sat_time_{name}", "output", "s",
               f"time with the {name} command at or beyond its limit", 0.0, min=0.0)
          for name in ("elevator", "rudder", "thrust")),
        *(real(f"init_{name}", "parameter", _unit(name),
               f"initial {name} (default: the paper's initial conditions)", value)
          for name, value in PAPER_INITIAL.items()),
        # > 0 (stepper.configure): min is the infimum
        real("gps_period", "parameter", "s",
             "GPS sample period (> 0, a whole number of communication steps)",
             DEFAULT_GPS_PERIOD, min=0.0, step_multiple=True),
        real("substep", "parameter", "s", "RK4 integration substep (at most; > 0)",
             DEFAULT_SUBSTEP, min=0.0),
        integer("compiled_kernel", "calculatedParameter",
                "1: the compiled RK4 kernel shipped in the FMU runs; 0: the Python stepper "
                "(no kernel for this platform; same results)", 0, min=0, max=1),
        string("param_file", "parameter", "plant data file; empty: the packaged mav150.toml",
               ""),
        boolean("air_relative_start", "parameter",
                "true: init_u, init_v, init_w are relative to the air mass (the wind inputs "
                "at the start are added); false: relative to NED", True),
    ),
)
