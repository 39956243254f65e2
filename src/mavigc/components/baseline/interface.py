"""The BaselineController's interface, declared once (`DECLARATION`).

A controller in the IGC's place: the three command outputs exactly as the IGC declares
them (names, types, units, limits: the limits come from the packaged law file, the paper's
degrees), the IGC's sample period, and as inputs only signals the plant (or the sensors)
and the supervisor publish, by their names there. Parameter defaults come from the packaged
data files (their one home).
"""

from __future__ import annotations

import math

from mavigc.components.baseline.params import GUIDANCE_CHOICES, SAMPLE_PERIOD, load_params
from mavigc.components.plant.paper import INITIAL_ALTITUDE
from mavigc.fmi.component import Declaration, integer, real, string

__all__ = ["DECLARATION", "DEFAULTS", "SAMPLE_PERIOD"]

#: the packaged law parameters (baseline/data/baseline.toml), SI units and radians
DEFAULTS = load_params()
_P = DEFAULTS


def _deg(a: float) -> str:
    return f"{math.degrees(a):.0f}"


DECLARATION = Declaration(
    model_name="BaselineController",
    role="controller",
    description=("Conventional separated guidance and control (successive loop closure): PN "
                 "or L1 guidance to a bank command, bank through the rudder with a yaw "
                 "damper, TECS-like energy control (pitch: airspeed, throttle: altitude)"),
    step=SAMPLE_PERIOD,
    variable_step=False,
    variables=(
        real("q", "input", "rad/s", "body pitch rate (plant or sensors)", 0.0),
        real("theta", "input", "rad", "pitch angle, 3-2-1 Euler (plant or sensors)",
             _P.theta_trim),
        real("h", "input", "m", "altitude, h = -down (plant or sensors)", INITIAL_ALTITUDE),
        real("r", "input", "rad/s", "body yaw rate (plant or sensors)", 0.0),
        real("phi", "input", "rad", "roll angle, 3-2-1 Euler (plant or sensors)",
             _P.phi_trim),
        real("airspeed", "input", "m/s", "airspeed Va (plant or sensors)", _P.airspeed),
        real("gps_v_north", "input", "m/s", "GPS ground velocity north, NED (L1's Vg)",
             _P.airspeed),
        real("gps_v_east", "input", "m/s", "GPS ground velocity east, NED (L1's Vg)", 0.0),
        real("miss_distance", "input", "m",
             "d = r_a sin(rho) from the supervisor (PN); > 0: waypoint to the right", 0.0),
        real("rho", "input", "rad", "LOS angle relative to the velocity from the supervisor "
             "(L1 past the waypoint)", 0.0),
        real("range", "input", "m", "r_a from the supervisor", _P.reference_range),
        integer("mode", "input", "0 = IGC, 1 = roll-hold, from the supervisor (PN)", 0),
        real("phi_ref", "input", "rad", "roll reference in roll-hold mode (PN)", 0.0),
        real("h_ref", "input", "m", "altitude reference from the supervisor",
             INITIAL_ALTITUDE),
        real("cross_track", "input", "m",
             "distance from the current leg from the supervisor (L1); > 0: right", 0.0),
        real("track_angle_error", "input", "rad",
             "course minus the leg's bearing from the supervisor (L1)", 0.0),
        real("elevator_cmd", "output", "rad",
             f"elevator servo command, saturated [{_deg(_P.elevator_min)}, "
             f"{_deg(_P.elevator_max)}] deg", min=_P.elevator_min, max=_P.elevator_max,
             display_unit="deg"),
        real("rudder_cmd", "output", "rad",
             f"rudder servo command, saturated [{_deg(_P.rudder_min)}, "
             f"{_deg(_P.rudder_max)}] deg", min=_P.rudder_min, max=_P.rudder_max,
             display_unit="deg"),
        real("thrust_cmd", "output", "N",
             f"thrust command, saturated [{_P.thrust_min:g}, {_P.thrust_max:g}] N",
             min=_P.thrust_min, max=_P.thrust_max),
        real("sample_period", "local", "s", "law sample period (a constant)", SAMPLE_PERIOD,
             variability="constant"),
        string("guidance", "parameter",
               "lateral guidance: 'pn' (the IGC's PN to the waypoint) or 'l1' (L1 path "
               f"following); one of {GUIDANCE_CHOICES}", "pn"),
        string("param_file", "parameter",
               "law parameter file (TOML, baseline/data/baseline.toml's keys); '' = the "
               "packaged one", ""),
    ),
)
