"""The IgcController's interface, declared once (`DECLARATION`).

The FMU registers its variables from it, the mission layer builds the controller role from
it, the in-process loop takes its names from it, and tests hold README.md's table to it.
The command limits in the descriptions and min/max are those of the packaged gain file
(which the design takes from the plant data file), not a copy.
"""

from __future__ import annotations

import math

from mavigc.components.igc.gains import SAMPLE_PERIOD, load_gain_file
from mavigc.components.plant.paper import INITIAL_ALTITUDE, PAPER_TRIM
from mavigc.fmi.component import Declaration, boolean, integer, real, string

__all__ = ["DECLARATION", "LAW_OPTIONS", "LAW_SWITCHES"]

_GAIN = load_gain_file(None, "igc")
#: the law's reference-shaping and transfer options, their defaults (`igc.law`
#: LawParams takes them from here): issue 10's measured choices, README "Law"
LAW_OPTIONS = {"climb_rate_max": 1.0, "h_error_max": 3.0, "transfer_time": 1.0}
#: the law's on/off departures from the paper (issue 21), their defaults: true = ours,
#: false = the paper's form (README "Law")
LAW_SWITCHES = {"range_scaling": True, "rollhold_feedforward": True}
_R0 = float(_GAIN.doc.get("reference_range", 0.0))  # r0 [m]: y_d = d at the start
_LO, _HI = _GAIN.u_min.tolist(), _GAIN.u_max.tolist()


def _deg(a: float) -> str:
    return f"{math.degrees(a):.0f}"


DECLARATION = Declaration(
    model_name="IgcController",
    role="controller",
    description=("Integrated guidance and control law U = U_trim + F (Y - Y_trim - R), "
                 "static output feedback H-infinity gain, IGC / roll-hold modes, saturated"),
    step=SAMPLE_PERIOD,
    variable_step=False,
    variables=(
        real("q", "input", "rad/s", "body pitch rate", 0.0),
        real("theta", "input", "rad", "pitch angle (3-2-1 Euler)", 0.0),
        real("h", "input", "m", "altitude (h = -down)", INITIAL_ALTITUDE),
        real("p", "input", "rad/s", "body roll rate", 0.0),
        real("r", "input", "rad/s", "body yaw rate", 0.0),
        real("phi", "input", "rad", "roll angle (3-2-1 Euler)", 0.0),
        real("miss_distance", "input", "m",
             "d = r_a sin(rho) from the supervisor; > 0: waypoint to the right", 0.0),
        real("phi_ref", "input", "rad", "roll reference in roll-hold mode", 0.0),
        real("h_ref", "input", "m", "altitude reference", INITIAL_ALTITUDE),
        integer("mode", "input", "0 = IGC, 1 = roll-hold (from the supervisor)", 0, min=0,
                max=1),
        real("range", "input", "m",
             "r_a from the supervisor: scales the miss distance, y_d = d (r0/max(r_a, r0))^2",
             _R0, min=0.0),
        real("airspeed", "input", "m/s",
             "airspeed Va (the eighth measured output of an 8-output gain)",
             PAPER_TRIM["airspeed"], min=0.0, nominal=PAPER_TRIM["airspeed"]),
        integer("waypoint_index", "input",
                "current waypoint from the supervisor (a change starts a bumpless transfer)",
                0, min=0),
        real("elevator_cmd", "output", "rad",
             f"elevator servo command, trim + feedback, saturated [{_deg(_LO[0])}, "
             f"{_deg(_HI[0])}] deg", min=_LO[0], max=_HI[0], display_unit="deg"),
        real("rudder_cmd", "output", "rad",
             f"rudder servo command, trim + feedback, saturated [{_deg(_LO[1])}, "
             f"{_deg(_HI[1])}] deg", min=_LO[1], max=_HI[1], display_unit="deg"),
        real("thrust_cmd", "output", "N",
             f"thrust command, saturated [{_LO[2]:g}, {_HI[2]:g}] N", min=_LO[2], max=_HI[2]),
        real("sample_period", "local", "s",
             "law sample period (a constant; every gain file must be designed for it)",
             SAMPLE_PERIOD, variability="constant"),
        real("climb_rate_max", "parameter", "m/s",
             "rate limit of the shaped altitude reference (0: none)",
             LAW_OPTIONS["climb_rate_max"], min=0.0),  # >= 0: law.law_options
        real("h_error_max", "parameter", "m",
             "altitude error fed back clipped to +- this (0: none)", LAW_OPTIONS["h_error_max"],
             min=0.0),
        real("transfer_time", "parameter", "s",
             "bumpless transfer: a switch's command offset decays to 0 over this (0: off)",
             LAW_OPTIONS["transfer_time"], min=0.0),
        string("gain_file", "parameter",
               "IGC gain file (JSON, mav-igc-gain/1); '' = built-in resource", ""),
        string("rollhold_gain_file", "parameter",
               "roll-hold gain file; '' = built-in resource", ""),
        boolean("range_scaling", "parameter",
                "y_d = d (r0/max(r_a, r0))^2 with the gain's r0 (false: y_d = d, the paper's)",
                LAW_SWITCHES["range_scaling"]),
        boolean("rollhold_feedforward", "parameter",
                "roll-hold reference through the steady banked turn (false: phi_ref on phi "
                "alone, the paper's)", LAW_SWITCHES["rollhold_feedforward"]),
    ),
)
