"""Algorithm I of Harikumar et al. (waypoint navigation in the IGC framework), pure logic.

Frames and conventions (see also `supervisor/README.md`):

- Local NED flat earth, origin at home: x = north (the paper's X_I), y = east (Y_I).
- psi, chi: heading and course angle, measured clockwise from north [rad] (NED, 3-2-1).
  The paper defines chi as the angle of the velocity vector from the X' (north) axis and
  assumes chi ~ psi (small sideslip, no wind). With chi_source = "course" (the data file's
  default) the supervisor uses the course over ground from the GPS velocity, propagated
  between fixes with psi; "heading" is the paper's chi = psi.
- sigma = atan2(x_f - x, y_f - y), paper eq. (sigma1): the angle of the line of sight (LOS)
  measured from the Y' (east) axis towards north. Written with the two-argument arctangent
  so it is correct in all four quadrants.
- rho = pi/2 - (chi + sigma), paper eq. (rho1), wrapped to (-pi, pi]. Since
  pi/2 - sigma = atan2(y_f - y, x_f - x) is the LOS bearing lambda (clockwise from north),
  rho = lambda - chi: the LOS bearing relative to the velocity vector.
  **rho > 0 <=> the waypoint is to the RIGHT of the velocity vector**, so a right turn
  (positive bank phi, chi increasing in NED) reduces it. Hence roll-hold uses
  phi_ref = sgn(rho) phi_r with positive = right wing down. At rho = pi exactly (waypoint
  dead astern) the wrap gives +pi and the turn is to the right.
- r_a = sqrt((x_f - x)^2 + (y_f - y)^2), eq. (ra1); d = r_a sin(rho), eq. (Glawd): the
  miss distance, positive when the waypoint is to the right.
- PN guidance: a_c = N Va^2 d / r_a^2 = N Va^2 sin(rho) / r_a, eq. (gdlawf); positive a_c
  turns right. The LOS rate is sigma_dot = -Va sin(rho) / r_a, eq. (losr).
- Feasibility: r_a > 2 R_min sin|rho|, eq. (rcons4) with N = 2. The paper writes sin(rho);
  the absolute value (feasibility_sin = "abs", the data file's) makes the test symmetric
  for left turns (rho < 0), where the literal form ("signed") always passes.

Algorithm I (section IV-B), evaluated once per sample in `update`:
  STEP I   compute rho (and r_a);
  STEP II  if |rho| > rho_switch: roll-hold, phi_ref = sgn(rho) phi_r;
           elif r_a > 2 R_min sin|rho|: IGC mode (controller eq. (igclaw)) -> STEP III;
           else: waypoint infeasible -> STEP IV;
  STEP III if r_a < r_t: waypoint reached -> STEP IV;
  STEP IV  switch to the next waypoint (after the last one: mission complete).
Documented extensions (each with the paper's behaviour as an option, README):
- chi_source = "course" (default): chi is the course over ground, the direction of the GPS
  velocity at the last fix, propagated between the 1 Hz fixes by the heading change
  (chi = psi + c, c = chi_gps - psi at the fix, the crab); "heading": chi = psi (paper);
- hysteresis: IGC -> roll-hold only when |rho| > rho_switch + rho_hysteresis, roll-hold ->
  IGC when |rho| <= rho_switch;
- reach_check = "any" (default): r_a < r_t is tested first, in every mode ("igc": STEP III);
- feasibility = "always": eq. (rcons4) is also tested in roll-hold ("igc", the default and
  the paper's: only in STEP II's IGC branch; rollhold_extend ends the orbit trap instead);
- a missed-waypoint detector (closest approach passed without the waypoint being
  registered), armed once r_a has fallen by missed_margin on the approach (missed_arming =
  "closing", any mode; "igc": once IGC mode was used), with on_missed = "continue" (paper:
  keep trying; a later reach counts as reached) or "advance";
- per-waypoint altitude: output h_ref is the current waypoint's altitude (else the h_ref_default
  parameter);
- rollhold_extend: in roll-hold, wings level (phi_ref = 0) while the waypoint lies inside
  the roll-hold turn circle (r_a < 2 R_rollhold sin|rho|, with hysteresis): a loop
  instead of an orbit;
- leg geometry for path following (outputs cross_track, track_angle_error; Algorithm I
  does not use them): the current leg runs from its start (the previous waypoint; for the
  first one the position at the start of the mission) to the current waypoint, bearing
  chi_leg = atan2(east, north) of that vector; cross_track e = (leg x position) / |leg|,
  > 0 right of the leg; track_angle_error = chi - chi_leg wrapped to (-pi, pi]. A leg of
  zero length (the mission starting on the first waypoint) takes the line of sight.

Signatures follow python-control: `update(t, x, u, params) -> x_next`,
`output(t, x, u, params) -> y`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from enum import IntEnum
from typing import Any, NamedTuple

from mavigc.components.supervisor.interface import DECLARATION
from mavigc.components.supervisor.params import G0, SupervisorParams, Waypoint

__all__ = [
    "Event",
    "Geometry",
    "Mode",
    "SupervisorInputs",
    "SupervisorOutputs",
    "SupervisorState",
    "guidance_geometry",
    "leg_geometry",
    "initial_state",
    "is_feasible",
    "feasibility_clearance",
    "propagated_range",
    "tight_bank",
    "output",
    "pn_acceleration",
    "update",
    "wrap_pi",
    "course_estimate",
    "MIN_COURSE_SPEED",
]


class Mode(IntEnum):
    """Supervisor mode (FMU output `mode`)."""

    IGC = 0        #: IGC controller with miss-distance feedback, |rho| <= rho_switch
    ROLL_HOLD = 1  #: constant roll command phi_ref = sgn(rho) phi_r (0 after completion)


class Event(IntEnum):
    """Waypoint events (FMU output `last_event`)."""

    NONE = 0
    REACHED = 1
    INFEASIBLE = 2
    MISSED = 3


class Geometry(NamedTuple):
    """Guidance geometry of section III for one waypoint (immutable; a NamedTuple, as
    the inputs and outputs: built every sample, 3x cheaper than a frozen dataclass).

    sigma:         LOS angle from the east (Y') axis towards north [rad], eq. (sigma1).
    rho:           LOS angle relative to the velocity, (-pi, pi], >0 = waypoint right [rad].
    range:         r_a, distance to the waypoint [m], eq. (ra1).
    miss_distance: d = r_a sin(rho) [m], eq. (Glawd).
    """

    sigma: float
    rho: float
    range: float
    miss_distance: float


#: Inputs of Algorithm I: gps_north, gps_east [m] (position fix in NED, held between GPS
#: fixes), psi [rad] (heading clockwise from north) and gps_v_north, gps_v_east [m/s] (the
#: GPS ground velocity at the last fix, NED, held). The named tuple of the declared inputs
#: (`supervisor.interface`).
SupervisorInputs = DECLARATION.Inputs


@dataclass(frozen=True)
class SupervisorState:
    """Discrete state of the supervisor (everything needed for snapshot/restore).

    waypoint_index:   current waypoint, 0-based (stays at the last one after completion).
    mode:             `Mode` decided at the last update.
    mission_complete: True once the last waypoint was reached, skipped or (advance) missed.
    n_reached, n_infeasible, n_missed: event counters [-].
    last_event:       most recent `Event` so far (sticky; NONE until the first event).
    last_event_time:  time of that event [s] (NaN if none).
    range_prev:       r_a at the previous update for this waypoint [m] (NaN: none yet).
    range_min:        smallest r_a seen since the waypoint became current or since the
                      last miss [m] (inf: none yet).
    n_increase:       consecutive increases of r_a since that minimum [-].
    armed:            True once the missed detector is armed on this approach (a miss needs
                      it; see `missed_arming`).
    range_max:        largest r_a on this approach [m] (-inf: none yet; arming "closing").
    crab:             chi - psi at the last GPS fix [rad] (chi_source "course"; 0 before).
    fix_north, fix_east, fix_v_north, fix_v_east: the last GPS fix seen (NaN: none), to
                      detect a new one.
    statuses:         per waypoint: 0 pending, 1 reached (also after a miss), 2 infeasible,
                      3 missed (final with on_missed="advance", else pending a late reach).
    extending:        roll-hold flies wings level (the waypoint inside the turn circle).
    leg_north, leg_east: start of the current leg [m, NED]: the previous waypoint, for the
                      first one the position at the start (`initial_state` with inputs;
                      home without).
    seen_north, seen_east, seen_time: the GPS position last seen and the sample time it
                      was first seen [m, m, s] (NaN: none yet), the origin of the
                      propagated position (reach_position "propagated").
    tight:            roll-hold banks at the R_min limit (rollhold_tight), latched for the
                      rest of the roll-hold episode on this waypoint.
    """

    waypoint_index: int = 0
    mode: int = int(Mode.IGC)
    mission_complete: bool = False
    n_reached: int = 0
    n_infeasible: int = 0
    n_missed: int = 0
    last_event: int = int(Event.NONE)
    last_event_time: float = math.nan
    range_prev: float = math.nan
    range_min: float = math.inf
    n_increase: int = 0
    armed: bool = False
    range_max: float = -math.inf
    crab: float = 0.0
    fix_north: float = math.nan
    fix_east: float = math.nan
    fix_v_north: float = math.nan
    fix_v_east: float = math.nan
    statuses: tuple = ()
    extending: bool = False
    leg_north: float = 0.0
    leg_east: float = 0.0
    seen_north: float = math.nan
    seen_east: float = math.nan
    seen_time: float = math.nan
    tight: bool = False

    def __post_init__(self):
        object.__setattr__(self, "statuses", tuple(int(v) for v in self.statuses))

    @classmethod
    def _of(cls, fields_: dict[str, Any]) -> SupervisorState:
        """The state of a dict holding every field with its type (`update`'s working copy):
        the instance without __init__ and __post_init__ (a fifth of their cost, measured
        1.2 vs 5.7 us; the 50 Hz loop builds one a sample)."""
        state = object.__new__(cls)
        state.__dict__.update(fields_)
        return state

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (JSON-serialisable with Python's json: NaN/inf allowed)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SupervisorState:
        """Inverse of `to_dict`; rejects unknown or missing keys."""
        names = {f.name for f in fields(cls)}
        if set(data) != names:
            raise ValueError(f"SupervisorState.from_dict: keys differ: unknown "
                             f"{sorted(set(data) - names)}, missing {sorted(names - set(data))}")
        return cls(**data)


#: Outputs of the supervisor, the named tuple of the declared outputs
#: (`supervisor.interface`, which has their units and meaning); among them course [rad],
#: the chi used, and h_ref [m], the current waypoint's altitude or the h_ref_default parameter.
SupervisorOutputs = DECLARATION.Outputs


def wrap_pi(angle: float) -> float:
    """Wrap an angle [rad] to (-pi, pi]."""
    wrapped = math.remainder(angle, 2.0 * math.pi)  # in [-pi, pi]
    return math.pi if wrapped <= -math.pi else wrapped


def guidance_geometry(north: float, east: float, chi: float, waypoint: Waypoint) -> Geometry:
    """Section III geometry of the MAV at (north, east) [m], course chi [rad] to `waypoint`.

    sigma = atan2(x_f - x, y_f - y) (eq. sigma1, from the east axis), rho = pi/2 - (chi +
    sigma) wrapped to (-pi, pi] (eq. rho1), r_a (eq. ra1), d = r_a sin(rho) (eq. Glawd).
    """
    dn = waypoint.north - north
    de = waypoint.east - east
    sigma = math.atan2(dn, de)
    rho = wrap_pi(0.5 * math.pi - (chi + sigma))
    r_a = math.hypot(dn, de)
    return Geometry(sigma, rho, r_a, r_a * math.sin(rho))  # (positional: 2x cheaper)


def leg_geometry(north: float, east: float, chi: float, leg_north: float,
                 leg_east: float, waypoint: Waypoint) -> tuple[float, float]:
    """(cross_track [m], track_angle_error [rad]) of the MAV at (north, east) [m], course
    chi [rad] on the leg from (leg_north, leg_east) to `waypoint`.

    Leg vector (ln, le), bearing chi_leg = atan2(le, ln) (clockwise from north); cross_track
    = (ln (east - leg_east) - le (north - leg_north)) / |leg|, > 0 right of the leg seen
    along it; track_angle_error = chi - chi_leg wrapped to (-pi, pi], > 0 velocity right of
    the leg. A zero-length leg takes the line of sight as the leg (cross_track 0)."""
    ln = waypoint.north - leg_north
    le = waypoint.east - leg_east
    length = math.hypot(ln, le)
    if length > 0.0:
        cross = (ln * (east - leg_east) - le * (north - leg_north)) / length
        bearing = math.atan2(le, ln)
    else:
        cross = 0.0
        bearing = math.atan2(waypoint.east - east, waypoint.north - north)
    return cross, wrap_pi(chi - bearing)


def pn_acceleration(rho: float, range_: float, airspeed: float, nav_constant: float) -> float:
    """PN lateral acceleration a_c = N Va^2 sin(rho) / r_a [m/s^2], eq. (gdlawf).

    Equal to k_1 d with k_1 = N Va^2 / r_a^2 (eq. alos6). Positive = towards the right.
    Not used by Algorithm I itself (the IGC controller realises it); provided for tests and
    analysis. range_ [m] must be > 0.
    """
    return nav_constant * airspeed**2 * math.sin(rho) / range_


def is_feasible(range_: float, rho: float, R_min: float, signed: bool = False,
                r_disc: float = 0.0) -> bool:
    """Turn-radius feasibility, eq. (rcons4): r_a > 2 R_min sin|rho| (signed: the paper's
    printed r_a > 2 R_min sin(rho), which every rho <= 0 passes).

    Equivalent to "the N = 2 PN arc, radius r_a / (2 sin|rho|), is no tighter than R_min",
    and to "the waypoint lies outside the R_min turn circle on its side" (the circle
    tangent to the velocity through the aircraft). With r_disc > 0 (feasibility_target
    "disc", r_disc = r_t) the test is on the disc of radius r_disc around the waypoint:
    infeasible only when the whole disc lies inside that circle, `feasibility_clearance`
    <= 0.
    """
    s = math.sin(rho)
    if r_disc <= 0.0:
        return range_ > 2.0 * R_min * (s if signed else abs(s))
    return feasibility_clearance(range_, rho, R_min, signed, r_disc) > 0.0


def feasibility_clearance(range_: float, rho: float, R_min: float, signed: bool = False,
                          r_disc: float = 0.0) -> float:
    """How far [m] the waypoint (r_disc = 0) or its disc of radius r_disc is from lying
    inside the R_min turn circle on the waypoint's side; > 0: feasible.

    r_disc = 0 (eq. rcons4): r_a - 2 R_min sin|rho|. r_disc > 0: |w - c| - (R_min -
    r_disc), with |w - c|^2 = r_a^2 + R_min^2 - 2 r_a R_min sin|rho| (the distance of the
    waypoint from the circle's centre c, R_min from the aircraft at right angles to the
    velocity); +inf when R_min <= r_disc (no such disc fits inside the circle). signed:
    sin(rho) for sin|rho|, as `is_feasible`.
    """
    s = math.sin(rho)
    s = s if signed else abs(s)
    if r_disc <= 0.0:
        return range_ - 2.0 * R_min * s
    if R_min <= r_disc:
        return math.inf
    gap2 = range_ * range_ + R_min * R_min - 2.0 * range_ * R_min * s
    return math.sqrt(max(gap2, 0.0)) - (R_min - r_disc)


def tight_bank(params: SupervisorParams) -> float:
    """The roll-hold bank of rollhold_tight [rad]: the bank of the R_min turn at
    `airspeed`, atan(Va^2 / (g R_min)) (the feasibility test's phi_max, 20 deg), at least
    phi_r."""
    return max(params.phi_r, math.atan(params.airspeed * params.airspeed / (G0 * params.R_min)))


#: below this ground speed [m/s] the GPS course is not used (the crab is kept)
MIN_COURSE_SPEED = 1.0


def _uses_course(u: SupervisorInputs, params: SupervisorParams) -> bool:
    return (params.chi_source == "course" and math.isfinite(u.gps_v_north)
            and math.isfinite(u.gps_v_east))


def course_estimate(state: SupervisorState, u: SupervisorInputs, params: SupervisorParams
                    ) -> float:
    """The chi used [rad]: psi + crab with chi_source "course" and GPS velocity, else psi."""
    return _chi(state.crab, u, params)


def _chi(crab: float, u: SupervisorInputs, params: SupervisorParams) -> float:
    return wrap_pi(u.psi + crab) if _uses_course(u, params) else u.psi


def _track_fix(s: dict[str, Any], u: SupervisorInputs, params: SupervisorParams) -> None:
    """A new GPS fix (any of its four numbers changed): crab = course over ground - psi."""
    if not _uses_course(u, params):
        return
    key = (u.gps_north, u.gps_east, u.gps_v_north, u.gps_v_east)
    if key == (s["fix_north"], s["fix_east"], s["fix_v_north"], s["fix_v_east"]):
        return
    s["fix_north"], s["fix_east"], s["fix_v_north"], s["fix_v_east"] = key
    if math.hypot(u.gps_v_north, u.gps_v_east) >= MIN_COURSE_SPEED:
        s["crab"] = wrap_pi(math.atan2(u.gps_v_east, u.gps_v_north) - u.psi)


def _track_position(s: dict[str, Any], u: SupervisorInputs, t: float) -> None:
    """A new GPS position (north or east changed): it and the sample time it was seen."""
    if not (u.gps_north == s["seen_north"] and u.gps_east == s["seen_east"]):
        s["seen_north"], s["seen_east"], s["seen_time"] = u.gps_north, u.gps_east, float(t)


def propagated_range(seen_time: float, t: float, u: SupervisorInputs, waypoint: Waypoint,
                     params: SupervisorParams) -> float:
    """r_a [m] of the GPS fix propagated to time t [s] with its ground velocity, p = p_fix +
    v_fix (t - t_fix) (t_fix: the sample it was first seen), once p has passed its closest
    approach to the waypoint ((w - p) . v_fix <= 0); +inf while it is still closing, and
    unless reach_position is "propagated", the velocity finite and the fix at most
    propagation_max old. So `r < r_t` is the closest approach of the propagated track
    within r_t: registered there, not at the edge of the disc, when the held fix (tested
    as well) has not come inside first."""
    age = t - seen_time
    if (params.reach_position != "propagated" or not age <= params.propagation_max
            or not (math.isfinite(u.gps_v_north) and math.isfinite(u.gps_v_east))):
        return math.inf
    dn = waypoint.north - (u.gps_north + u.gps_v_north * age)
    de = waypoint.east - (u.gps_east + u.gps_v_east * age)
    if dn * u.gps_v_north + de * u.gps_v_east > 0.0:
        return math.inf  # still closing: the closest approach is ahead
    return math.hypot(dn, de)


def _geometry(state: SupervisorState, u: SupervisorInputs, params: SupervisorParams
              ) -> Geometry:
    return guidance_geometry(u.gps_north, u.gps_east, course_estimate(state, u, params),
                             params.waypoints[state.waypoint_index])


def initial_state(params: SupervisorParams, u: SupervisorInputs | None = None
                  ) -> SupervisorState:
    """State at the start of the mission (waypoint 0, no events).

    With inputs `u`, the GPS course is taken (chi_source "course") and the initial mode
    follows STEP II (roll-hold if |rho| > rho_switch) so that outputs before the first
    update are consistent; no event is raised.
    """
    state = SupervisorState(statuses=(0,) * len(params.waypoints))
    if u is not None:
        s = dict(state.__dict__)
        s["leg_north"], s["leg_east"] = float(u.gps_north), float(u.gps_east)
        _track_fix(s, u, params)
        state = SupervisorState(**s)
        geo = _geometry(state, u, params)
        mode = Mode.ROLL_HOLD if abs(geo.rho) > params.rho_switch else Mode.IGC
        state = replace(state, mode=int(mode))
    return state


def _advance(s: dict[str, Any], params: SupervisorParams) -> None:
    """STEP IV: switch to the next waypoint, reset the per-approach tracker (in place)."""
    s.update(range_prev=math.nan, range_min=math.inf, n_increase=0, armed=False,
             range_max=-math.inf, tight=False)
    if s["waypoint_index"] + 1 >= len(params.waypoints):
        s["mission_complete"] = True
        s["mode"] = int(Mode.ROLL_HOLD)  # wings level: phi_ref = 0 after completion
    else:  # the next leg starts at the waypoint just left
        wp = params.waypoints[s["waypoint_index"]]
        s["leg_north"], s["leg_east"] = wp.north, wp.east
        s["waypoint_index"] += 1


def _event(s: dict[str, Any], event: Event, t: float) -> None:
    counter = {Event.REACHED: "n_reached", Event.INFEASIBLE: "n_infeasible",
               Event.MISSED: "n_missed"}[event]
    s[counter] += 1
    s["last_event"] = int(event)
    s["last_event_time"] = float(t)
    st = list(s["statuses"])
    i = s["waypoint_index"]
    if 0 <= i < len(st):
        st[i] = int(event)  # a reach after a miss overwrites "missed": reached (late)
    s["statuses"] = tuple(st)


def update(t: float, state: SupervisorState, u: SupervisorInputs, params: SupervisorParams
           ) -> SupervisorState:
    """One sample of Algorithm I at time t [s]; returns the next state.

    Several events can happen in one sample (e.g. reached, then the next waypoint is found
    infeasible): the loop re-evaluates STEP I-III for each new waypoint until a mode is
    settled or the mission is complete. Repeating a call with identical inputs changes
    nothing (the decision is a function of the inputs, the waypoint index and the mode).
    """
    if state.mission_complete:
        return state
    s = dict(state.__dict__)  # a shallow copy of the frozen fields (asdict deep-copies: 15 us)
    if len(s["statuses"]) != len(params.waypoints):
        s["statuses"] = (0,) * len(params.waypoints)
    _track_fix(s, u, params)
    _track_position(s, u, t)
    chi = _chi(s["crab"], u, params)
    closing = params.missed_arming == "closing"
    signed = params.feasibility_sin == "signed"
    r_disc = params.r_t if params.feasibility_target == "disc" else 0.0
    for _ in range(len(params.waypoints) + 1):
        if s["mission_complete"]:
            break
        wp = params.waypoints[s["waypoint_index"]]
        geo = guidance_geometry(u.gps_north, u.gps_east, chi, wp)
        r_a = geo.range
        # the reach test: the held fix, or (reach_position "propagated") the fix
        # propagated to t with its ground velocity
        inside = r_a < params.r_t or propagated_range(s["seen_time"], t, u, wp,
                                                      params) < params.r_t
        # Missed-waypoint tracker: r_a passed a minimum without the waypoint being
        # registered and keeps increasing (on GPS changes of r_a). Usually that minimum is
        # > r_t (a fly-by); with reach_check="igc" it can also be < r_t if the pass
        # happened in roll-hold mode.
        if r_a < s["range_min"]:
            s["range_min"] = r_a
            s["n_increase"] = 0
        elif r_a > s["range_prev"]:
            s["n_increase"] += 1
        elif r_a < s["range_prev"]:
            s["n_increase"] = 0
        s["range_prev"] = r_a
        if r_a > s["range_max"]:
            s["range_max"] = r_a
        if closing and r_a <= s["range_max"] - params.missed_margin:
            s["armed"] = True
        if (s["armed"] and s["n_increase"] >= params.missed_samples
                and r_a - s["range_min"] >= params.missed_margin):
            _event(s, Event.MISSED, t)
            s.update(range_min=r_a, n_increase=0, armed=False, range_max=r_a)
            if params.on_missed == "advance":
                _advance(s, params)
                continue
        if params.reach_check == "any" and inside:
            _event(s, Event.REACHED, t)
            _advance(s, params)
            continue
        feasible = is_feasible(r_a, geo.rho, params.R_min, signed, r_disc)
        if params.feasibility == "always" and not feasible:
            _event(s, Event.INFEASIBLE, t)
            _advance(s, params)
            continue
        # STEP II, with hysteresis: leaving IGC needs rho_switch + rho_hysteresis
        threshold = params.rho_switch + (0.0 if s["mode"] == Mode.ROLL_HOLD
                                         else params.rho_hysteresis)
        if abs(geo.rho) > threshold:
            s["mode"] = int(Mode.ROLL_HOLD)
            if params.rollhold_tight and params.R_min < params.R_rollhold:
                # inside the phi_r circle: bank at the R_min limit (latched); inside the
                # R_min circle (the feasibility test's, sin|rho|): wings level (hysteresis)
                if params.rollhold_extend:
                    clear = feasibility_clearance(r_a, geo.rho, params.R_min, False, r_disc)
                    s["extending"] = clear < (params.rollhold_margin if s["extending"]
                                              else 0.0)
                s["tight"] = not s["extending"] and (
                    s["tight"] or r_a < 2.0 * params.R_rollhold * abs(math.sin(geo.rho)))
            elif params.rollhold_extend:  # inside the turn circle: wings level (hysteresis)
                edge = 2.0 * params.R_rollhold * abs(math.sin(geo.rho))
                s["extending"] = r_a < edge + (params.rollhold_margin if s["extending"]
                                               else 0.0)
            break
        s["extending"] = False
        s["tight"] = False
        if feasible:
            s["mode"] = int(Mode.IGC)
            if not closing:
                s["armed"] = True
            # STEP III
            if inside:
                _event(s, Event.REACHED, t)
                _advance(s, params)
                continue
            break
        _event(s, Event.INFEASIBLE, t)
        _advance(s, params)
    return SupervisorState._of(s)


def output(t: float, state: SupervisorState, u: SupervisorInputs, params: SupervisorParams
           ) -> SupervisorOutputs:
    """Outputs for state `state` and inputs `u` at time t [s].

    Geometry refers to the current waypoint (the last one after completion). phi_ref is
    sgn(rho) phi_r in roll-hold mode, 0 in IGC mode and after mission completion.
    """
    chi = course_estimate(state, u, params)
    wp = params.waypoints[state.waypoint_index]
    geo = guidance_geometry(u.gps_north, u.gps_east, chi, wp)
    if state.mission_complete or state.mode == Mode.IGC or state.extending:
        phi_ref = 0.0
    else:
        phi_ref = math.copysign(tight_bank(params) if state.tight else params.phi_r, geo.rho)
    h_ref = float(wp.altitude if math.isfinite(wp.altitude) else params.h_ref_default)
    cross, track = leg_geometry(u.gps_north, u.gps_east, chi, state.leg_north,
                                state.leg_east, wp)
    return SupervisorOutputs(  # (the state's fields hold ints and bools: no casts)
        miss_distance=geo.miss_distance, rho=geo.rho, range=geo.range, mode=state.mode,
        phi_ref=phi_ref, waypoint_index=state.waypoint_index,
        mission_complete=state.mission_complete, n_reached=state.n_reached,
        n_infeasible=state.n_infeasible, n_missed=state.n_missed,
        last_event=state.last_event, course=chi, h_ref=h_ref, cross_track=cross,
        track_angle_error=track)
