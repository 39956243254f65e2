"""The WaypointSupervisor's interface, declared once (`DECLARATION`).

The FMU registers its variables from it, the mission layer builds the supervisor role from
it, the in-process loop takes its names from it, and tests hold README.md's table to it.
Parameter start values come from the packaged data file `data/supervisor.toml` (their one
home, with units and sources), so an FMU parameter's default is the file's value.
"""

from __future__ import annotations

from math import pi

from mavigc.components.supervisor.params import format_waypoints, load_params
from mavigc.fmi.component import Declaration, boolean, integer, real, string

__all__ = ["DECLARATION", "DEFAULTS"]

#: the packaged defaults (supervisor/data/supervisor.toml), SI units and radians
DEFAULTS = load_params()

DECLARATION = Declaration(
    model_name="WaypointSupervisor",
    role="supervisor",
    description=("Waypoint supervisor, Algorithm I of Harikumar et al.: guidance geometry "
                 "(rho, range, miss distance), roll-hold/IGC mode, waypoint switching"),
    step=DEFAULTS.sample_period,
    variable_step=True,
    internal_step=DEFAULTS.sample_period,  # Algorithm I runs at k * sample_period
    variables=(
        real("gps_north", "input", "m", "GPS north position, NED, held between fixes", 0.0),
        real("gps_east", "input", "m", "GPS east position, NED, held between fixes", 0.0),
        real("psi", "input", "rad", "heading clockwise from north", 0.0),
        real("gps_v_north", "input", "m/s", "GPS ground velocity north, NED, at the last fix",
             0.0),
        real("gps_v_east", "input", "m/s", "GPS ground velocity east, NED, at the last fix",
             0.0),
        real("miss_distance", "output", "m",
             "d = r_a sin(rho), eq. (Glawd); > 0: waypoint to the right"),
        real("rho", "output", "rad",
             "LOS angle relative to the velocity, eq. (rho1), (-pi, pi]; > 0: right",
             min=-pi, max=pi),
        real("range", "output", "m", "r_a, distance to the current waypoint, eq. (ra1)",
             min=0.0),
        integer("mode", "output", "0 = IGC, 1 = roll-hold (|rho| > rho_switch)", min=0, max=1),
        real("phi_ref", "output", "rad",
             "roll reference: sgn(rho) phi_r in roll-hold, 0 in IGC / after the end"),
        integer("waypoint_index", "output", "current waypoint, 0-based", min=0),
        boolean("mission_complete", "output", "all waypoints reached or skipped"),
        integer("n_reached", "output", "number of waypoints reached (r_a < r_t)", min=0),
        integer("n_infeasible", "output",
                "number of waypoints skipped as infeasible, eq. (rcons4)", min=0),
        integer("n_missed", "output", "number of missed-waypoint events (fly-by)", min=0),
        integer("last_event", "output",
                "most recent event: 0 none, 1 reached, 2 infeasible, 3 missed", min=0, max=3),
        real("course", "output", "rad",
             "the chi used: course over ground (GPS course propagated with psi) or psi"),
        real("h_ref", "output", "m",
             "altitude reference: the current waypoint's altitude, else h_ref_default"),
        real("cross_track", "output", "m",
             "distance from the current leg's line (previous waypoint, or the start, to the "
             "current one); > 0: right of the leg"),
        real("track_angle_error", "output", "rad",
             "course minus the current leg's bearing, (-pi, pi]; > 0: velocity right of the "
             "leg"),
        string("waypoints", "parameter", "waypoints 'n1,e1;n2,e2;...' [m], NED",
               format_waypoints(DEFAULTS.waypoints)),
        real("r_t", "parameter", "m", "reach threshold on r_a", DEFAULTS.r_t, min=0.0),
        real("R_min", "parameter", "m",
             "minimum turn radius for the feasibility test, eq. (rcons4)", DEFAULTS.R_min,
             min=0.0),
        real("phi_r", "parameter", "rad", "roll-hold bank magnitude", DEFAULTS.phi_r,
             min=0.0),
        real("rho_switch", "parameter", "rad",
             "|rho| above which roll-hold is used (paper: 20 deg)", DEFAULTS.rho_switch,
             min=0.0, max=pi),
        real("sample_period", "parameter", "s", "supervisor sample period",
             DEFAULTS.sample_period, min=0.0),
        string("on_missed", "parameter",
               "after a missed waypoint: 'continue' (paper) or 'advance'", DEFAULTS.on_missed),
        string("reach_check", "parameter",
               "test r_a < r_t in 'igc' mode only (paper) or in 'any' mode",
               DEFAULTS.reach_check),
        integer("missed_samples", "parameter",
                "consecutive r_a increases after its minimum that declare a miss",
                DEFAULTS.missed_samples, min=1),
        real("missed_margin", "parameter", "m",
             "r_a must exceed its minimum by this much to declare a miss",
             DEFAULTS.missed_margin, min=0.0),
        string("chi_source", "parameter",
               "chi for rho: 'course' (over ground, from GPS) or 'heading' (paper: psi)",
               DEFAULTS.chi_source),
        real("rho_hysteresis", "parameter", "rad",
             "IGC -> roll-hold only above rho_switch + this", DEFAULTS.rho_hysteresis,
             min=0.0, max=pi),
        string("feasibility", "parameter",
               "test eq. (rcons4) in 'igc' mode only (paper) or 'always'",
               DEFAULTS.feasibility),
        string("missed_arming", "parameter",
               "arm the missed detector after IGC mode ('igc') or on closing ('closing')",
               DEFAULTS.missed_arming),
        real("h_ref_default", "parameter", "m",
             "altitude reference for waypoints without an altitude", DEFAULTS.h_ref_default),
        boolean("rollhold_extend", "parameter",
                "roll-hold flies wings level while the waypoint is inside its turn circle",
                DEFAULTS.rollhold_extend),
        real("R_rollhold", "parameter", "m",
             "roll-hold turn radius; 0: airspeed^2 / (g tan phi_r)", 0.0, min=0.0),
        real("airspeed", "parameter", "m/s", "airspeed of the derived roll-hold turn radius",
             DEFAULTS.airspeed, min=0.0),
        real("rollhold_margin", "parameter", "m", "hysteresis of the roll-hold extension",
             DEFAULTS.rollhold_margin, min=0.0),
        string("feasibility_sin", "parameter",
               "eq. (rcons4) with sin|rho| ('abs') or the paper's printed sin(rho) ('signed')",
               DEFAULTS.feasibility_sin),
        string("reach_position", "parameter",
               "reach test on the held GPS fix ('fix', paper) or also on the fix propagated "
               "with its ground velocity ('propagated')", DEFAULTS.reach_position),
        real("propagation_max", "parameter", "s",
             "longest time after a fix that its propagated position is used",
             DEFAULTS.propagation_max, min=0.0),
        string("feasibility_target", "parameter",
               "eq. (rcons4) on the waypoint ('point', paper) or on its r_t disc ('disc')",
               DEFAULTS.feasibility_target),
        boolean("rollhold_tight", "parameter",
                "roll-hold banks at the R_min limit while the waypoint is inside the phi_r "
                "circle", DEFAULTS.rollhold_tight),
    ),
)
