"""Algorithm I's documented extensions (issue 10; supervisor README): course over ground,
hysteresis, feasibility and missed detection in roll-hold, late reach, waypoint altitude.
Each is checked against the paper's behaviour it replaces (the SupervisorParams defaults)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from mavigc.components.supervisor.algorithm import (
    Event,
    Mode,
    SupervisorInputs,
    SupervisorState,
    course_estimate,
    initial_state,
    output,
    update,
)
from mavigc.components.supervisor.params import Waypoint, load_params

DEG = math.pi / 180.0


FLIGHT = load_params()  # the flight configuration (the data file)


def flight(**kw):
    return replace(FLIGHT, waypoints=kw.pop("waypoints", "100,0"), **kw)


def test_course_from_gps_velocity_propagated_with_heading():
    """chi = psi + crab, the crab (GPS course - psi) taken at each new fix; 'heading' (the
    paper) and missing GPS velocity use psi."""
    p = flight(waypoints="100,0")
    # 3 m/s wind from the west: heading north-west by 22 deg, ground track due north
    crab = math.asin(3.0 / 8.0)
    u = SupervisorInputs(0.0, 0.0, -crab, gps_v_north=8.0 * math.cos(crab), gps_v_east=0.0)
    s = update(0.0, initial_state(p, u), u, p)
    assert course_estimate(s, u, p) == pytest.approx(0.0, abs=1e-12)
    y = output(0.0, s, u, p)
    assert y.course == pytest.approx(0.0, abs=1e-12) and y.rho == pytest.approx(0.0, abs=1e-12)
    assert y.mode == Mode.IGC  # the paper's heading would see rho = 22 deg: roll-hold
    ph = replace(p, chi_source="heading")
    yh = output(0.0, update(0.0, initial_state(ph, u), u, ph), u, ph)
    assert yh.rho == pytest.approx(crab) and yh.mode == Mode.ROLL_HOLD
    # between fixes (same GPS numbers) the heading change is added to the course
    u2 = u._replace(psi=-crab + 0.1)
    assert course_estimate(update(0.02, s, u2, p), u2, p) == pytest.approx(0.1)
    # no GPS velocity (NaN: an in-process caller without it): psi
    u3 = SupervisorInputs(0.0, 0.0, 0.3, math.nan, math.nan)
    assert course_estimate(update(0.0, s, u3, p), u3, p) == 0.3


def _at_bearing(rho_deg, r=100.0):
    """Inputs with the waypoint (r, 0) seen at rho (heading -rho, still air)."""
    return SupervisorInputs(0.0, 0.0, -rho_deg * DEG)


def test_hysteresis_leaves_igc_above_switch_plus_hysteresis_only():
    """Roll-hold -> IGC at |rho| <= 20 deg (paper); IGC -> roll-hold only above 25 deg."""
    p = flight(chi_source="heading")
    s = initial_state(p, _at_bearing(30))
    assert s.mode == Mode.ROLL_HOLD
    for rho, mode in ((21, Mode.ROLL_HOLD), (19.9, Mode.IGC), (23, Mode.IGC), (24.9, Mode.IGC),
                      (25.1, Mode.ROLL_HOLD), (21, Mode.ROLL_HOLD), (19, Mode.IGC)):
        s = update(0.0, s, _at_bearing(rho), p)
        assert s.mode == mode, rho
    # the paper (no hysteresis) flips at 20 deg both ways
    q = replace(p, rho_hysteresis=0.0)
    s = initial_state(q, _at_bearing(19))
    assert update(0.0, s, _at_bearing(21), q).mode == Mode.ROLL_HOLD


def test_feasibility_also_in_roll_hold_option():
    """A waypoint 30 m abeam (inside 2 R_min sin 90 deg = 35.9 m): feasibility='always'
    with eq. (rcons4) on the point calls it infeasible at once; the paper ('igc', the
    flight default) keeps it, in roll-hold. On the r_t disc (feasibility_target "disc",
    the flight default) it is feasible: the R_min circle's centre is 30 - 17.9 = 12.1 m
    from it, so the R_min turn passes 17.9 - 12.1 = 5.9 m < r_t from it."""
    u = SupervisorInputs(0.0, 0.0, 0.0)  # heading north, waypoint (0, 30): rho = 90 deg
    p = flight(waypoints="0,30;200,0", chi_source="heading", feasibility="always",
               feasibility_target="point")
    s = update(0.0, initial_state(p, u), u, p)
    assert s.n_infeasible == 1 and s.waypoint_index == 1 and s.statuses == (2, 0)
    q = replace(p, feasibility="igc")
    s = update(0.0, initial_state(q, u), u, q)
    assert s.n_infeasible == 0 and s.mode == Mode.ROLL_HOLD
    d = replace(p, feasibility_target="disc")
    s = update(0.0, initial_state(d, u), u, d)
    assert s.n_infeasible == 0 and s.mode == Mode.ROLL_HOLD and s.tight
    # 20 m abeam: the centre 2.1 m away, the whole 10 m disc inside the circle: infeasible
    d2 = replace(d, waypoints="0,20;200,0")
    s = update(0.0, initial_state(d2, u), u, d2)
    assert s.n_infeasible == 1 and s.statuses == (2, 0)


def test_roll_hold_extends_while_the_waypoint_is_inside_the_turn_circle():
    """rollhold_extend: the waypoint 30 m abeam is inside the 37 m roll-hold circle
    (r_a < 2 R_rollhold sin|rho|): wings level (phi_ref 0) until it is outside by the
    margin, then the turn; the paper's roll-hold turns at once (and would orbit it).
    (rollhold_tight off: with it, test_roll_hold_banks_at_the_limit_inside_the_phi_r_circle.)"""
    p = flight(waypoints="0,30", chi_source="heading", rollhold_tight=False)
    assert p.rollhold_extend
    assert p.R_rollhold == pytest.approx(8.0**2 / (9.80665 * math.tan(10 * DEG)))
    s = initial_state(p, SupervisorInputs(0.0, 0.0, 0.0))
    extending = []
    for k in range(15):  # fly north, wings level, 8 m per fix
        u = SupervisorInputs(8.0 * k, 0.0, 0.0)
        s = update(float(k), s, u, p)
        extending.append((s.extending, output(float(k), s, u, p).phi_ref))
    assert extending[0] == (True, 0.0)
    first_turn = next(k for k, (e, _) in enumerate(extending) if not e)
    # outside by the margin: r_a >= 2 R sin|rho| + 5 m, with r sin(rho) = 30 m abeam
    n = 8.0 * first_turn
    r = math.hypot(n, 30.0)
    assert r >= 2 * p.R_rollhold * 30.0 / r + p.rollhold_margin - 1e-9
    assert extending[first_turn][1] == pytest.approx(p.phi_r)
    q = replace(p, rollhold_extend=False)
    u0 = SupervisorInputs(0.0, 0.0, 0.0)
    assert output(0.0, update(0.0, initial_state(q, u0), u0, q), u0, q).phi_ref == q.phi_r


def test_default_reach_order_never_infeasible_inside_r_t():
    """6.4 m from the waypoint at rho = 15 deg (2 R_min sin 15 deg = 9.3 m): reached with
    'any' (the flight default), infeasible with the paper's order and eq. (rcons4) on the
    point (issue 10: a single waypoint was called infeasible 6.4 m from it)."""
    u = SupervisorInputs(0.0, 0.0, 0.0)
    wp = f"{6.4 * math.cos(15 * DEG)},{6.4 * math.sin(15 * DEG)}"
    p = flight(waypoints=wp, chi_source="heading")
    s = update(0.0, initial_state(p, u), u, p)
    assert s.n_reached == 1 and s.n_infeasible == 0 and s.mission_complete
    q = replace(p, reach_check="igc", feasibility="igc", feasibility_target="point")
    s = update(0.0, initial_state(q, u), u, q)
    assert s.n_reached == 0 and s.n_infeasible == 1


def _fly(p, path, dt=1.0):
    """Step the supervisor along a list of (north, east, psi) fixes; the state after each."""
    s = initial_state(p, SupervisorInputs(*path[0]))
    out = []
    for k, (n, e, psi) in enumerate(path):
        s = update(k * dt, s, SupervisorInputs(n, e, psi), p)
        out.append(s)
    return out


def test_missed_detection_in_roll_hold_and_late_reach():
    """A pass 12 m abeam in roll-hold (|rho| > 25 deg near the waypoint) is detected as a
    miss with 'closing' arming (the 'igc' arming never saw it); with on_missed='continue'
    a later reach counts as reached (status 1, both events counted)."""
    p = flight(waypoints="0,0", chi_source="heading", feasibility="igc")
    # approach from the south on a line 12 m west, heading 60 deg off the waypoint
    path = [(-40.0 + 8.0 * k, -12.0, -60 * DEG) for k in range(12)]
    states = _fly(p, path)
    assert states[-1].n_missed == 1 and states[-1].statuses == (3,)
    assert all(s.mode == Mode.ROLL_HOLD for s in states)
    q = replace(p, missed_arming="igc")
    assert _fly(q, path)[-1].n_missed == 0  # the old arming: never armed in roll-hold
    # then the aircraft comes back through the waypoint: reached, after the miss
    s = states[-1]
    s = update(20.0, s, SupervisorInputs(3.0, 0.0, 0.0), p)
    assert s.n_reached == 1 and s.statuses == (1,) and s.mission_complete
    assert s.last_event == Event.REACHED


def test_turning_towards_a_waypoint_astern_is_not_a_miss():
    """r_a grows while the aircraft turns towards a waypoint astern: no approach yet, so
    the 'closing' detector is not armed."""
    p = flight(waypoints="-150,0", chi_source="heading")
    path = [(8.0 * k, 0.0, 0.0) for k in range(10)]
    assert _fly(p, path)[-1].n_missed == 0


def test_waypoint_altitude_is_the_h_ref_output():
    p = flight(waypoints=(Waypoint(100.0, 0.0, 35.0), Waypoint(200.0, 0.0)), h_ref_default=22.0)
    u = SupervisorInputs(0.0, 0.0, 0.0)
    s = initial_state(p, u)
    assert output(0.0, s, u, p).h_ref == 35.0
    s = update(1.0, s, SupervisorInputs(95.0, 0.0, 0.0), p)
    assert s.waypoint_index == 1 and output(1.0, s, u, p).h_ref == 22.0


def test_state_round_trips_with_the_new_fields():
    p = flight(waypoints="100,0;0,100")
    u = SupervisorInputs(5.0, 1.0, 0.2, 7.9, 1.1)
    s = update(0.0, initial_state(p, u), u, p)
    d = s.to_dict()
    assert SupervisorState.from_dict(d) == s
    assert isinstance(SupervisorState.from_dict({**d, "statuses": list(s.statuses)}).statuses,
                      tuple)


def test_data_file_is_the_flight_configuration():
    assert np.isclose(FLIGHT.rho_hysteresis, 5 * DEG)
    assert FLIGHT.chi_source == "course" and FLIGHT.rollhold_extend


# ------------------------------------------------------------------ leg geometry (issue 19)
def test_leg_geometry_on_lines_of_known_geometry():
    """cross_track and track_angle_error (supervisor README "Leg geometry"): the signed
    distance from the leg's line and the course relative to its bearing, by hand on a
    north leg, an east leg and a 45 deg leg (a point right of the leg is > 0, a velocity
    pointing right of it is > 0)."""
    from mavigc.components.supervisor.algorithm import leg_geometry

    north_leg = Waypoint(100.0, 0.0)
    assert leg_geometry(30.0, 4.0, 0.0, 0.0, 0.0, north_leg) == (4.0, 0.0)
    cross, track = leg_geometry(30.0, -4.0, 0.3, 0.0, 0.0, north_leg)
    assert cross == -4.0 and track == pytest.approx(0.3, abs=1e-15)
    # east leg from (10, 0): a point north of it is left of it
    cross, track = leg_geometry(15.0, 50.0, 0.0, 10.0, 0.0, Waypoint(10.0, 100.0))
    assert cross == pytest.approx(-5.0, abs=1e-12) and track == pytest.approx(-math.pi / 2)
    # 45 deg leg, the point (0, 10): 10 sin 45 deg to the right; flying due south
    cross, track = leg_geometry(0.0, 10.0, math.pi, 0.0, 0.0, Waypoint(50.0, 50.0))
    assert cross == pytest.approx(10.0 / math.sqrt(2.0), rel=1e-14)
    assert track == pytest.approx(3.0 * math.pi / 4.0, rel=1e-14)
    # a zero-length leg: the line of sight is the leg
    cross, track = leg_geometry(0.0, 0.0, 0.1, 20.0, 20.0, Waypoint(20.0, 20.0))
    assert cross == 0.0 and track == pytest.approx(0.1 - math.pi / 4.0, rel=1e-14)


def test_the_leg_starts_at_the_start_then_at_the_waypoint_just_left():
    """First leg: from the position at the start (the GPS fix given to initial_state);
    then from each waypoint left, also after a skip (infeasible)."""
    p = flight(waypoints="100,0;100,100;0,100")
    u = SupervisorInputs(-5.0, 3.0, 0.0)
    s = initial_state(p, u)
    assert (s.leg_north, s.leg_east) == (-5.0, 3.0)
    y = output(0.0, s, SupervisorInputs(40.0, 3.0, 0.0), p)
    # leg (105, -3) from (-5, 3); the point is (45, 0) from the start: (0 + 3 * 45) / |leg|
    assert y.cross_track == pytest.approx(135.0 / math.hypot(105.0, 3.0), rel=1e-12)
    s = update(1.0, s, SupervisorInputs(95.0, 0.0, 0.0), p)  # reached: leg (100,0)->(100,100)
    assert s.waypoint_index == 1 and (s.leg_north, s.leg_east) == (100.0, 0.0)
    y = output(1.0, s, SupervisorInputs(97.0, 40.0, math.pi / 2), p)
    assert y.cross_track == pytest.approx(3.0) and y.track_angle_error == pytest.approx(0.0)
    assert SupervisorState.from_dict(s.to_dict()) == s
