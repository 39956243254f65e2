"""Parameters of the waypoint supervisor (Algorithm I) and the waypoint-list parser.

Everything here is SI with angles in radians. Degrees appear only in the data file
(`supervisor/data/supervisor.toml`, entries with ``unit = "deg"``), converted on load.

Waypoints are points in the local NED flat-earth frame (the paper's X_I north, Y_I east),
relative to the home location, in metres. The paper's guidance is two-dimensional (section
III) and its altitude is held by the controller; as an extension a waypoint may carry an
altitude [m] (the altitude reference while it is the current waypoint, output `h_ref`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from mavigc.components.plant.paper import (
    CONTROL_PERIOD,
    INITIAL_ALTITUDE,
    PAPER_TRIM,
    REACH_RADIUS,
    ROLL_HOLD_BANK,
    ROLL_HOLD_SWITCH,
)
from mavigc.fmi.datafile import DataFileError, Entry, parse_toml, read_entries, read_text
from mavigc.fmi.errors import FileReadError, InputError

__all__ = [
    "DEFAULT_PARAM_FILE",
    "DEFAULT_WAYPOINTS",
    "G0",
    "ON_MISSED_CHOICES",
    "REACH_CHECK_CHOICES",
    "CHI_SOURCE_CHOICES",
    "flight_extensions",
    "FEASIBILITY_CHOICES",
    "MISSED_ARMING_CHOICES",
    "FEASIBILITY_SIN_CHOICES",
    "REACH_POSITION_CHOICES",
    "FEASIBILITY_TARGET_CHOICES",
    "SupervisorParamError",
    "SupervisorParams",
    "Waypoint",
    "WaypointParseError",
    "format_waypoints",
    "load_params",
    "min_turn_radius",
    "parse_waypoints",
]

G0 = 9.80665
"""Standard gravity [m/s^2]."""

ON_MISSED_CHOICES = ("continue", "advance")
REACH_CHECK_CHOICES = ("igc", "any")
CHI_SOURCE_CHOICES = ("course", "heading")
FEASIBILITY_CHOICES = ("igc", "always")
MISSED_ARMING_CHOICES = ("igc", "closing")
FEASIBILITY_SIN_CHOICES = ("signed", "abs")
REACH_POSITION_CHOICES = ("fix", "propagated")
FEASIBILITY_TARGET_CHOICES = ("point", "disc")

DEFAULT_PARAM_FILE = "supervisor.toml"

DEFAULT_WAYPOINTS = "80,0;80,100;80,200;-20,200;-20,100;-20,0;80,0"
"""The paper's 100 m x 200 m rectangle (section V; first waypoint (80,0)), flown clockwise
through the corners and the mid-points of the long sides [m, NED]. Same as the data file."""


class WaypointParseError(InputError):
    """The waypoint text is malformed. Names the entry (1-based position) and its text."""

    def __init__(self, reason: str, position: int | None = None, entry: str | None = None,
                 source: str = "waypoints"):
        self.reason = reason
        self.position = position
        self.entry = entry
        self.source = source
        where = f"{source}" if position is None else f"{source} entry {position} ({entry!r})"
        super().__init__(
            f"{where}: {reason}; expected 'north,east;north,east;...' in metres (NED)"
        )


class SupervisorParamError(InputError):
    """A supervisor parameter (file key or FMU parameter) is unknown, missing or invalid."""


@dataclass(frozen=True)
class Waypoint:
    """A waypoint in the local NED frame.

    north: position north of home [m] (the paper's x_f, X_I axis).
    east:  position east of home [m] (the paper's y_f, Y_I axis).
    altitude: altitude reference while this is the current waypoint [m]; NaN (default) =
           the supervisor's `h_ref_default` parameter (an extension: the paper's guidance is 2-D).
    """

    north: float
    east: float
    altitude: float = math.nan

    def __eq__(self, other):  # NaN altitudes compare equal (a waypoint equals itself)
        if not isinstance(other, Waypoint):
            return NotImplemented
        same_alt = (self.altitude == other.altitude
                    or (math.isnan(self.altitude) and math.isnan(other.altitude)))
        return self.north == other.north and self.east == other.east and same_alt

    def __hash__(self):
        return hash((self.north, self.east, None if math.isnan(self.altitude)
                     else self.altitude))


def _parse_number(text: str, what: str, position: int, entry: str, source: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise WaypointParseError(f"{what} {text.strip()!r} is not a number", position,
                                 entry, source) from None
    if not math.isfinite(value):
        raise WaypointParseError(f"{what} {text.strip()!r} is not finite", position, entry,
                                 source)
    return value


def parse_waypoints(text: str, source: str = "waypoints") -> tuple[Waypoint, ...]:
    """Parse ``"n1,e1;n2,e2;..."`` (metres, NED) into waypoints; an entry may carry a third
    number, its altitude ``"n,e,h"`` [m] (an extension, see `Waypoint`).

    Whitespace around numbers is ignored and one trailing ``;`` is allowed. Raises
    `WaypointParseError` (an `InputError`) naming the 1-based entry and its text for: an
    empty list, an empty entry, an entry without two or three comma-separated fields, a
    non-numeric or non-finite number, and a waypoint at the position of its predecessor (a
    zero-length leg, for which the guidance geometry is undefined).
    """
    if not isinstance(text, str):
        raise WaypointParseError(f"expected a string, got {type(text).__name__}", source=source)
    body = text.strip()
    if body.endswith(";"):
        body = body[:-1]
    if not body.strip():
        raise WaypointParseError("the waypoint list is empty", source=source)
    waypoints: list[Waypoint] = []
    for position, raw in enumerate(body.split(";"), start=1):
        entry = raw.strip()
        if not entry:
            raise WaypointParseError("empty entry", position, raw, source)
        parts = entry.split(",")
        if len(parts) not in (2, 3):
            raise WaypointParseError(
                f"needs 2 comma-separated numbers (north,east) or 3 (north,east,altitude), "
                f"got {len(parts)}", position, entry, source)
        north = _parse_number(parts[0], "north", position, entry, source)
        east = _parse_number(parts[1], "east", position, entry, source)
        alt = (_parse_number(parts[2], "altitude", position, entry, source)
               if len(parts) == 3 else math.nan)
        wp = Waypoint(north=north, east=east, altitude=alt)
        if waypoints and (wp.north, wp.east) == (waypoints[-1].north, waypoints[-1].east):
            raise WaypointParseError(
                f"duplicates entry {position - 1} (zero-length leg)", position, entry, source)
        waypoints.append(wp)
    return tuple(waypoints)


def format_waypoints(waypoints: tuple[Waypoint, ...]) -> str:
    """Inverse of `parse_waypoints` (repr-exact floats; the altitude only when given)."""
    return ";".join(f"{wp.north!r},{wp.east!r}" + ("" if math.isnan(wp.altitude)
                                                   else f",{wp.altitude!r}")
                    for wp in waypoints)


def min_turn_radius(airspeed: float, phi_max: float, g: float = G0) -> float:
    """Minimum level-turn radius R_min = Va^2 / (g tan phi_max) [m].

    airspeed: Va [m/s]; phi_max: largest allowed bank angle [rad], 0 < phi_max < pi/2.
    (Coordinated level turn: a_c = g tan phi, radius Va^2 / a_c.)
    """
    if not (airspeed > 0.0 and 0.0 < phi_max < 0.5 * np.pi):
        raise SupervisorParamError(
            f"min_turn_radius: need airspeed > 0 and 0 < phi_max < pi/2, got "
            f"airspeed={airspeed}, phi_max={phi_max}")
    return airspeed**2 / (g * math.tan(phi_max))


def flight_extensions(params: SupervisorParams | None = None) -> dict[str, Any]:
    """The flight configuration's departures from the paper: the fields of `params` (the
    data file, `load_params()`, when None) whose value differs from the paper's defaults
    of SupervisorParams (for the same waypoints). Derived, not listed: the data file is
    their one home."""
    params = load_params() if params is None else params
    paper = SupervisorParams(waypoints=params.waypoints)  # (derived fields derived alike)
    return {f.name: getattr(params, f.name) for f in fields(SupervisorParams)
            if getattr(params, f.name) != getattr(paper, f.name)}


@dataclass(frozen=True)
class SupervisorParams:
    """Parameters of Algorithm I.

    waypoints:      the mission, in order (NED, m).
    r_t:            reach threshold on the range r_a [m] (Algorithm I STEP III).
    R_min:          minimum turn radius [m] used in the feasibility test, paper eq. (rcons4).
    phi_r:          roll-hold bank magnitude [rad], 0 < phi_r (paper: 10 deg).
    rho_switch:     |rho| above which the roll-hold mode is used [rad] (paper: 20 deg).
    on_missed:      "continue" (paper: keep trying, only report) or "advance" (skip it).
    reach_check:    "igc" (paper: r_a < r_t tested only in the IGC branch, STEP III) or
                    "any" (tested first, in every mode, so a waypoint is never called
                    infeasible inside r_t).
    missed_samples: consecutive increases of r_a after its minimum that declare a miss [-].
    missed_margin:  r_a must also exceed its minimum by this much [m].
    sample_period:  the supervisor's sample period [s] (FMU step; not used by the logic).
    chi_source:     "heading" (paper: chi ~ psi) or "course" (rho from the course over
                    ground, the GPS velocity's direction propagated between fixes with the
                    heading change).
    rho_hysteresis: IGC -> roll-hold only when |rho| > rho_switch + rho_hysteresis; roll-hold
                    -> IGC when |rho| <= rho_switch (the paper's threshold) [rad].
    feasibility:    "igc" (paper: eq. (rcons4) only in STEP II's IGC branch) or "always"
                    (also tested in roll-hold).
    missed_arming:  "igc" (the detector is armed once IGC mode was used on this approach) or
                    "closing" (armed once r_a has fallen by missed_margin from its largest
                    value on this approach, in any mode).
    h_ref_default:  altitude reference for waypoints without an altitude [m].
    feasibility_sin: "signed" (paper eq. (rcons4) as printed: r_a > 2 R_min sin rho, which
                    a waypoint to the left, rho < 0, always passes) or "abs" (r_a > 2 R_min
                    sin|rho|, symmetric).
    rollhold_extend: in roll-hold, fly wings level while the waypoint lies inside the
                    roll-hold turn circle (r_a < 2 R_rollhold sin|rho|, where the turn can
                    never point at it), and turn again once it is outside by
                    rollhold_margin: a loop instead of an orbit (False: the paper's turn).
    R_rollhold:     radius of the roll-hold turn [m]; 0 (default): Va^2 / (g tan phi_r) at
                    `airspeed` (37 m at 8 m/s, 10 deg), so it follows phi_r.
    airspeed:       the airspeed the roll-hold turn radius refers to [m/s].
    rollhold_margin: hysteresis of the extension [m].
    reach_position: "fix" (paper: r_a < r_t on the GPS fix as held between the 1 Hz fixes)
                    or "propagated" (also at the closest approach of the fix propagated to
                    the sample time with its ground velocity, p = p_fix + v_fix (t - t_fix):
                    a pass within r_t registers whichever second the 1 Hz fixes fall on).
    propagation_max: the propagated position is used up to this long after the fix was
                    first seen [s] (a GPS outage guard: no dead reckoning beyond it).
    feasibility_target: "point" (paper eq. (rcons4): the waypoint itself must lie outside
                    the R_min turn circle on its side, r_a > 2 R_min sin|rho|) or "disc"
                    (infeasible only when the whole r_t disc around the waypoint lies
                    inside that circle, |w - c| < R_min - r_t: a disc the aircraft can
                    enter without a loop is not skipped).
    rollhold_tight: in roll-hold, bank at the limit the feasibility test assumes,
                    atan(airspeed^2 / (g R_min)) (20 deg), instead of phi_r while the
                    waypoint lies inside the phi_r turn circle but is feasible at R_min
                    (latched for the rest of the roll-hold episode); the extension then
                    flies wings level only while it is infeasible at R_min (False: phi_r;
                    no effect unless R_min < R_rollhold).

    The field defaults are the paper's Algorithm I; the data file `data/supervisor.toml`
    (`load_params`, the FMU's parameter start values) turns on the documented extensions
    that make it robust (`flight_extensions()` lists them).
    """

    waypoints: tuple[Waypoint, ...]
    r_t: float = REACH_RADIUS
    R_min: float = PAPER_TRIM["airspeed"]**2 / (G0 * math.tan(2.0 * ROLL_HOLD_BANK))
    phi_r: float = ROLL_HOLD_BANK
    rho_switch: float = ROLL_HOLD_SWITCH
    on_missed: str = "continue"
    reach_check: str = "igc"
    missed_samples: int = 3
    missed_margin: float = 2.0
    sample_period: float = CONTROL_PERIOD
    chi_source: str = "heading"
    rho_hysteresis: float = 0.0
    feasibility: str = "igc"
    missed_arming: str = "igc"
    h_ref_default: float = INITIAL_ALTITUDE
    rollhold_extend: bool = False
    R_rollhold: float = 0.0
    airspeed: float = PAPER_TRIM["airspeed"]
    rollhold_margin: float = 5.0
    feasibility_sin: str = "signed"
    reach_position: str = "fix"
    propagation_max: float = 2.0
    feasibility_target: str = "point"
    rollhold_tight: bool = False

    def __post_init__(self):
        if isinstance(self.waypoints, str):
            object.__setattr__(self, "waypoints", parse_waypoints(self.waypoints))
        else:
            object.__setattr__(self, "waypoints", tuple(self.waypoints))
        if not self.waypoints:
            raise SupervisorParamError("waypoints: the waypoint list is empty")
        for position, wp in enumerate(self.waypoints, start=1):
            if not (isinstance(wp, Waypoint) and math.isfinite(wp.north)
                    and math.isfinite(wp.east) and not math.isinf(wp.altitude)):
                raise SupervisorParamError(f"waypoints: entry {position} ({wp!r}) is not a "
                                           f"Waypoint with finite north/east")
            prev = self.waypoints[position - 2] if position > 1 else None
            if prev is not None and (wp.north, wp.east) == (prev.north, prev.east):
                raise SupervisorParamError(f"waypoints: entry {position} ({wp!r}) duplicates "
                                           f"entry {position - 1}")
        for name in ("r_t", "R_min", "phi_r", "rho_switch", "missed_margin", "sample_period",
                     "rho_hysteresis", "h_ref_default", "R_rollhold", "rollhold_margin",
                     "airspeed", "propagation_max"):
            value = getattr(self, name)
            if not isinstance(value, int | float) or not math.isfinite(value):
                raise SupervisorParamError(f"{name}: must be a finite number, got {value!r}")
        for name in ("r_t", "R_min", "phi_r", "sample_period"):
            if getattr(self, name) <= 0.0:
                raise SupervisorParamError(f"{name}: must be > 0, got {getattr(self, name)!r}")
        if not 0.0 < self.rho_switch < np.pi:
            raise SupervisorParamError(f"rho_switch: must be in (0, pi) rad, got "
                                       f"{self.rho_switch!r}")
        if self.R_rollhold < 0.0 or self.rollhold_margin < 0.0 or self.airspeed <= 0.0:
            raise SupervisorParamError(f"R_rollhold and rollhold_margin must be >= 0 m and "
                                       f"airspeed > 0 m/s, got {self.R_rollhold!r}, "
                                       f"{self.rollhold_margin!r}, {self.airspeed!r}")
        if self.R_rollhold == 0.0 and 0.0 < self.phi_r < np.pi / 2:  # derived (the default)
            object.__setattr__(self, "R_rollhold", min_turn_radius(self.airspeed, self.phi_r))
        if not isinstance(self.rollhold_extend, bool):
            raise SupervisorParamError(f"rollhold_extend: must be true or false, got "
                                       f"{self.rollhold_extend!r}")
        if not isinstance(self.rollhold_tight, bool):
            raise SupervisorParamError(f"rollhold_tight: must be true or false, got "
                                       f"{self.rollhold_tight!r}")
        if self.propagation_max < 0.0:
            raise SupervisorParamError(f"propagation_max: must be >= 0 s, got "
                                       f"{self.propagation_max!r}")
        if not 0.0 <= self.rho_hysteresis < np.pi - self.rho_switch:
            raise SupervisorParamError(f"rho_hysteresis: must be in [0, pi - rho_switch) rad, "
                                       f"got {self.rho_hysteresis!r}")
        for name, choices in (("chi_source", CHI_SOURCE_CHOICES),
                              ("feasibility", FEASIBILITY_CHOICES),
                              ("missed_arming", MISSED_ARMING_CHOICES),
                              ("feasibility_sin", FEASIBILITY_SIN_CHOICES),
                              ("reach_position", REACH_POSITION_CHOICES),
                              ("feasibility_target", FEASIBILITY_TARGET_CHOICES)):
            if getattr(self, name) not in choices:
                raise SupervisorParamError(f"{name}: must be one of {choices}, got "
                                           f"{getattr(self, name)!r}")
        if self.missed_margin < 0.0:
            raise SupervisorParamError(f"missed_margin: must be >= 0, got {self.missed_margin!r}")
        if isinstance(self.missed_samples, bool) or not isinstance(self.missed_samples, int) \
                or self.missed_samples < 1:
            raise SupervisorParamError(
                f"missed_samples: must be an integer >= 1, got {self.missed_samples!r}")
        if self.on_missed not in ON_MISSED_CHOICES:
            raise SupervisorParamError(
                f"on_missed: must be one of {ON_MISSED_CHOICES}, got {self.on_missed!r}")
        if self.reach_check not in REACH_CHECK_CHOICES:
            raise SupervisorParamError(
                f"reach_check: must be one of {REACH_CHECK_CHOICES}, got {self.reach_check!r}")

    @classmethod
    def from_mapping(cls, mapping: dict[str, Any], source: str = "parameters"
                     ) -> SupervisorParams:
        """Build from a plain mapping, rejecting unknown keys (named with `source`)."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(mapping) - known)
        if unknown:
            raise SupervisorParamError(
                f"{source}: unknown supervisor parameter(s) {unknown}; known: {sorted(known)}")
        try:
            return cls(**mapping)
        except TypeError as exc:  # missing required key (waypoints)
            raise SupervisorParamError(f"{source}: {exc}") from None


_TEXT_KEYS = ("waypoints", "on_missed", "reach_check", "chi_source", "feasibility",
              "missed_arming", "feasibility_sin", "reach_position", "feasibility_target")
_FLAG_KEYS = ("rollhold_extend", "rollhold_tight")
_FILE_KEYS = ("waypoints", "phi_max", "on_missed", "reach_check", "missed_samples",
              "missed_margin", "chi_source", "rho_hysteresis", "feasibility", "missed_arming",
              "rollhold_extend", "rollhold_margin", "feasibility_sin", "reach_position",
              "propagation_max", "feasibility_target", "rollhold_tight")
_SCHEMA = {k: Entry(text=k in _TEXT_KEYS, flag=k in _FLAG_KEYS) for k in _FILE_KEYS}


def load_params(path: str | Path | None = None, **overrides: Any) -> SupervisorParams:
    """Load `SupervisorParams` from a TOML file of ``{value, unit, source}`` tables.

    path: file to read; None = the packaged `supervisor/data/supervisor.toml`.
    overrides: `SupervisorParams` field values (SI, radians) applied after loading, e.g.
    ``waypoints="0,100"`` or ``R_min=25.0``. R_min is derived from the file's ``airspeed``
    and ``phi_max`` as Va^2/(g tan phi_max) unless overridden.
    Unknown, missing or non-finite keys raise `SupervisorParamError` naming file and key.
    """
    if path is None:
        # __package__, not a literal: the FMU builder vendors this package under another name
        text = resources.files(__package__).joinpath("data", DEFAULT_PARAM_FILE).read_text()
        source = f"supervisor/data/{DEFAULT_PARAM_FILE}"
    else:
        source = str(path)
        try:
            text = read_text(path, "supervisor data file")
        except FileReadError as exc:
            raise SupervisorParamError(f"cannot read {exc}") from None
    try:
        values = read_entries(parse_toml(text, source, "supervisor data file"), source,
                              _SCHEMA)
    except (DataFileError, FileReadError) as exc:
        raise SupervisorParamError(str(exc)) from None
    phi_max = values.pop("phi_max")
    values["R_min"] = min_turn_radius(overrides.get("airspeed", PAPER_TRIM["airspeed"]), phi_max)
    values["waypoints"] = parse_waypoints(values["waypoints"], f"{source}: waypoints")
    values.update(overrides)
    return SupervisorParams.from_mapping(values, source)
