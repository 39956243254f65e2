"""Unit tests of Algorithm I (supervisor.algorithm).

References: Harikumar et al., section III eqs. (sigma1), (rho1), (ra1), (Glawd), (losr),
(gdlawf), (rcons4) and Algorithm I (section IV-B); the PN/circle identities of
shared/notes/guidance-anchors.md sections 0 and 6. Expected values are hand-computed.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mavigc.components.supervisor.algorithm import (
    Event,
    Mode,
    SupervisorInputs,
    SupervisorState,
    guidance_geometry,
    initial_state,
    is_feasible,
    output,
    pn_acceleration,
    update,
    wrap_pi,
)
from mavigc.components.supervisor.params import SupervisorParams, Waypoint

VA = 8.0  # paper Table I cruise airspeed [m/s]
ANGLE_TOL = 1e-12  # [rad]
LENGTH_TOL = 1e-9  # [m]


def params(**kw):
    kw.setdefault("waypoints", "100,0;200,0")
    return SupervisorParams(**kw)


def at(north, east, psi):
    return SupervisorInputs(gps_north=north, gps_east=east, psi=psi)


# ------------------------------------------------------------------ geometry, eqs. (sigma1)-(Glawd)
# MAV at the origin heading north (chi = 0); waypoint at 10 m (axes) or 10 m per axis.
# sigma from the east axis towards north; rho = pi/2 - (chi + sigma) wrapped to (-pi, pi].
GEOMETRY_CASES = [
    # (north, east) of waypoint, sigma, rho, r_a, d        hand-computed
    ((10.0, 0.0), math.pi / 2, 0.0, 10.0, 0.0),                       # dead ahead
    ((0.0, 10.0), 0.0, math.pi / 2, 10.0, 10.0),                      # right abeam
    ((0.0, -10.0), math.pi, -math.pi / 2, 10.0, -10.0),               # left abeam
    ((-10.0, 0.0), -math.pi / 2, math.pi, 10.0, 0.0),                 # astern: +pi
    ((10.0, 10.0), math.pi / 4, math.pi / 4, math.sqrt(200), 10.0),   # NE quadrant
    ((-10.0, 10.0), -math.pi / 4, 3 * math.pi / 4, math.sqrt(200), 10.0),     # SE
    ((-10.0, -10.0), -3 * math.pi / 4, -3 * math.pi / 4, math.sqrt(200), -10.0),  # SW (wrap)
    ((10.0, -10.0), 3 * math.pi / 4, -math.pi / 4, math.sqrt(200), -10.0),    # NW
]


@pytest.mark.parametrize("wp, sigma, rho, r_a, d", GEOMETRY_CASES)
def test_geometry_hand_cases_all_quadrants(wp, sigma, rho, r_a, d):
    g = guidance_geometry(0.0, 0.0, 0.0, Waypoint(*wp))
    assert g.sigma == pytest.approx(sigma, abs=ANGLE_TOL)
    assert g.rho == pytest.approx(rho, abs=ANGLE_TOL)
    assert g.range == pytest.approx(r_a, abs=LENGTH_TOL)
    assert g.miss_distance == pytest.approx(d, abs=LENGTH_TOL)


def test_geometry_translation_and_heading_wrap():
    # Heading west (chi = 3 pi/2 or -pi/2): a waypoint due north is to the RIGHT, rho = +pi/2.
    for chi in (1.5 * math.pi, -0.5 * math.pi, 3.5 * math.pi):
        g = guidance_geometry(50.0, -20.0, chi, Waypoint(60.0, -20.0))
        assert g.rho == pytest.approx(math.pi / 2, abs=1e-12)
        assert g.miss_distance == pytest.approx(10.0, abs=1e-9)
    # Across the +-pi seam: chi = 170 deg, LOS bearing -170 deg -> rho = +20 deg (right).
    lam = np.deg2rad(-170.0)
    g = guidance_geometry(0.0, 0.0, np.deg2rad(170.0), Waypoint(10 * math.cos(lam),
                                                                 10 * math.sin(lam)))
    assert g.rho == pytest.approx(np.deg2rad(20.0), abs=1e-12)


def test_wrap_pi_range():
    assert wrap_pi(math.pi) == math.pi
    assert wrap_pi(-math.pi) == math.pi          # (-pi, pi]: -pi maps to +pi
    assert wrap_pi(3 * math.pi) == pytest.approx(math.pi)
    assert wrap_pi(2 * math.pi + 0.1) == pytest.approx(0.1)
    assert wrap_pi(-2 * math.pi - 0.1) == pytest.approx(-0.1)
    for a in np.linspace(-20, 20, 401):
        w = wrap_pi(a)
        assert -math.pi < w <= math.pi
        assert math.sin(w) == pytest.approx(math.sin(a), abs=1e-12)


def test_rho_positive_means_right_turn_reduces_it():
    # Sign convention: rho > 0 = waypoint right of the velocity; a right turn (chi increasing,
    # positive bank in NED) reduces rho, a left turn increases it.
    wp = Waypoint(30.0, 40.0)
    rho0 = guidance_geometry(0.0, 0.0, 0.0, wp).rho
    assert rho0 > 0
    assert guidance_geometry(0.0, 0.0, 0.1, wp).rho < rho0
    assert guidance_geometry(0.0, 0.0, -0.1, wp).rho > rho0


def test_los_rate_matches_eq_losr():
    # sigma_dot = -Va sin(rho) / r_a, eq. (losr): central difference along straight flight.
    chi, wp, h = 0.3, Waypoint(40.0, 70.0), 1e-4
    g = guidance_geometry(0.0, 0.0, chi, wp)
    s_plus = guidance_geometry(VA * h * math.cos(chi), VA * h * math.sin(chi), chi, wp).sigma
    s_minus = guidance_geometry(-VA * h * math.cos(chi), -VA * h * math.sin(chi), chi, wp).sigma
    sigma_dot = (s_plus - s_minus) / (2 * h)
    assert sigma_dot == pytest.approx(-VA * math.sin(g.rho) / g.range, rel=1e-7)


def test_pn_acceleration_equals_k1_d():
    # eq. (gdlawf): a_c = (N Va^2 / r_a^2) d = N Va^2 sin(rho) / r_a
    g = guidance_geometry(0.0, 0.0, 0.2, Waypoint(25.0, 60.0))
    for n_const in (2.0, 3.0, 4.0):
        k1 = n_const * VA**2 / g.range**2
        assert pn_acceleration(g.rho, g.range, VA, n_const) == pytest.approx(
            k1 * g.miss_distance, rel=1e-12)


# ------------------------------------------------------------------ N = 2 circle identity
def _pn_kinematics(n_const, wp):
    def rhs(_t, y):
        north, east, chi = y
        g = guidance_geometry(north, east, chi, wp)
        a_c = pn_acceleration(g.rho, max(g.range, 1e-9), VA, n_const)
        return [VA * math.cos(chi), VA * math.sin(chi), a_c / VA]

    def arrive(_t, y):
        return math.hypot(wp.north - y[0], wp.east - y[1]) - 1e-3
    arrive.terminal = True
    return rhs, arrive


def test_n2_path_is_circle_through_waypoint_tangent_to_velocity():
    # guidance-anchors section 0 item 1: with N = 2 the PN path is the circle of radius
    # r_a / (2 sin rho) through the waypoint, tangent to the initial velocity.
    wp = Waypoint(30.0, 40.0)  # r_a = 50 m, rho = atan2(40, 30) = 53.13 deg, from (0,0) north
    g0 = guidance_geometry(0.0, 0.0, 0.0, wp)
    radius = g0.range / (2 * math.sin(g0.rho))
    assert radius == pytest.approx(31.25, abs=1e-12)          # 50 / (2 * 0.8)
    centre = np.array([0.0, radius])                           # right turn: centre to the east
    assert math.hypot(wp.north - centre[0], wp.east - centre[1]) == pytest.approx(radius)
    rhs, arrive = _pn_kinematics(2.0, wp)
    sol = solve_ivp(rhs, (0.0, 60.0), [0.0, 0.0, 0.0], events=arrive, rtol=1e-10,
                    atol=1e-10, max_step=0.05, dense_output=False)
    assert sol.status == 1, "did not reach the waypoint"
    dist = np.hypot(sol.y[0] - centre[0], sol.y[1] - centre[1])
    assert np.max(np.abs(dist - radius)) < 1e-5               # stays on the circle [m]
    assert math.hypot(wp.north - sol.y[0, -1], wp.east - sol.y[1, -1]) < 2e-3
    # constant turn: a_c = Va^2 / radius along the whole arc
    arc_time = radius * 2 * g0.rho / VA
    assert sol.t[-1] == pytest.approx(arc_time, rel=1e-4)


def test_n3_reaches_waypoint():
    # PN with N = 3 > 2 reaches the waypoint (paper after eq. (gdlawf)).
    wp = Waypoint(30.0, 40.0)
    rhs, arrive = _pn_kinematics(3.0, wp)
    sol = solve_ivp(rhs, (0.0, 60.0), [0.0, 0.0, 0.0], events=arrive, rtol=1e-10, atol=1e-10,
                    max_step=0.05)
    assert sol.status == 1


# ------------------------------------------------------------------ feasibility, eq. (rcons4)
R_MIN = 17.93  # m, the default R_min = Va^2 / (g tan 20 deg) at 8 m/s (supervisor README)


def test_feasibility_boundary_is_n2_arc_radius_equals_r_min():
    r_min = R_MIN
    rng = np.random.default_rng(1)
    for _ in range(500):
        rho = rng.uniform(-math.pi, math.pi)
        arc = 2 * r_min * abs(math.sin(rho))             # boundary range
        for r_a, expected in ((arc * (1 + 1e-6), True), (arc * (1 - 1e-6), False)):
            if r_a <= 0:
                continue
            assert is_feasible(r_a, rho, r_min) is expected
            # same statement as "N = 2 arc radius r_a / (2 sin|rho|) > R_min" ...
            assert (r_a / (2 * abs(math.sin(rho))) > r_min) is expected
            # ... and as "N = 2 PN command below Va^2 / R_min", eq. (rcons1)
            a2 = abs(pn_acceleration(rho, r_a, VA, 2.0))
            assert (a2 < VA**2 / r_min) is expected


def test_general_n_saturation_boundary():
    # guidance-anchors section 6: a_c = Va^2/R_min exactly at r_a = N R_min sin rho.
    r_min, rho = 20.0, 0.3  # [m], [rad]
    for n_const in (2.0, 3.0, 5.0):
        r_a = n_const * r_min * math.sin(rho)
        assert pn_acceleration(rho, r_a, VA, n_const) == pytest.approx(VA**2 / r_min)


def test_feasibility_symmetric_for_left_turns():
    # paper writes sin(rho); we use sin|rho| so a left-hand (rho < 0) waypoint is also tested
    # r_a = 10 m, rho = -/+0.3 rad
    assert is_feasible(10.0, -0.3, R_MIN) == is_feasible(10.0, 0.3, R_MIN) is False


# ------------------------------------------------------------------ Algorithm I logic
def _one_step(p, u, state=None):
    state = initial_state(p) if state is None else state
    s1 = update(0.0, state, u, p)
    return s1, output(0.0, s1, u, p)


def _wp_at(rho_deg, r_a):
    lam = np.deg2rad(rho_deg)  # chi = 0, so the LOS bearing equals rho
    return f"{r_a * math.cos(lam)!r},{r_a * math.sin(lam)!r}"


@pytest.mark.parametrize("rho_deg, mode, phi_ref_deg", [
    (19.9, Mode.IGC, 0.0), (20.1, Mode.ROLL_HOLD, 10.0), (-19.9, Mode.IGC, 0.0),
    (-20.1, Mode.ROLL_HOLD, -10.0), (180.0, Mode.ROLL_HOLD, 10.0), (90.0, Mode.ROLL_HOLD, 10.0),
])
def test_mode_switch_at_20_deg(rho_deg, mode, phi_ref_deg):
    # Algorithm I STEP II: roll-hold with phi_ref = sgn(rho) phi_r for |rho| > 20 deg.
    p = params(waypoints=_wp_at(rho_deg, 100.0))
    s1, y = _one_step(p, at(0.0, 0.0, 0.0))
    assert s1.mode == y.mode == mode
    assert y.phi_ref == pytest.approx(np.deg2rad(phi_ref_deg), abs=1e-12)
    assert y.last_event == Event.NONE and y.waypoint_index == 0


def test_infeasible_waypoint_is_skipped():
    # r_a = 12 m, rho = 19 deg, R_min = 40 m: 12 < 2*40*sin 19 deg = 26.0 -> STEP IV.
    p = params(waypoints=_wp_at(19.0, 12.0) + ";300,0", R_min=40.0)
    s1, y = _one_step(p, at(0.0, 0.0, 0.0))
    assert (y.n_infeasible, y.last_event, y.waypoint_index) == (1, Event.INFEASIBLE, 1)
    assert y.mode == Mode.IGC and y.range == pytest.approx(300.0)   # next waypoint, same sample
    assert not y.mission_complete
    assert s1.last_event_time == 0.0


def test_reached_at_r_t_and_mission_complete():
    p = params(waypoints="9.99,0;100,0", r_t=10.0)
    s1, y = _one_step(p, at(0.0, 0.0, 0.0))
    assert (y.n_reached, y.last_event, y.waypoint_index) == (1, Event.REACHED, 1)
    p = params(waypoints="10.01,0;100,0", r_t=10.0)
    _, y = _one_step(p, at(0.0, 0.0, 0.0))
    assert (y.n_reached, y.waypoint_index) == (0, 0)
    # last waypoint reached -> mission complete, wings level, index stays at the last one
    p = params(waypoints="50,0;59,0")
    s = update(0.0, initial_state(p), at(45.0, 0.0, 0.0), p)
    s = update(1.0, s, at(55.0, 0.0, 0.0), p)
    y = output(1.0, s, at(55.0, 0.0, 0.0), p)
    assert y.mission_complete and y.n_reached == 2 and y.waypoint_index == 1
    assert y.phi_ref == 0.0 and y.mode == Mode.ROLL_HOLD
    assert update(2.0, s, at(0.0, 0.0, 3.0), p) == s   # frozen after completion


def test_reach_check_paper_vs_any():
    # Paper: r_a < r_t is tested in STEP III (IGC branch) only; at rho = 90 deg within r_t
    # the supervisor stays in roll-hold. Option reach_check="any" counts it as reached.
    wp = "0,5;100,0"
    _, y = _one_step(params(waypoints=wp), at(0.0, 0.0, 0.0))
    assert (y.mode, y.n_reached) == (Mode.ROLL_HOLD, 0)
    _, y = _one_step(params(waypoints=wp, reach_check="any"), at(0.0, 0.0, 0.0))
    assert (y.n_reached, y.waypoint_index) == (1, 1)


def test_chained_events_in_one_sample():
    # reached wp 0, wp 1 infeasible (R_min = 40 m), settle on wp 2 in the same sample
    p = params(waypoints="5,0;" + _wp_at(19.0, 12.0) + ";300,0", R_min=40.0)
    _, y = _one_step(p, at(0.0, 0.0, 0.0))
    assert (y.n_reached, y.n_infeasible, y.waypoint_index) == (1, 1, 2)
    assert y.last_event == Event.INFEASIBLE


def test_update_idempotent_for_identical_inputs():
    p = params(waypoints="5,0;" + _wp_at(30.0, 50.0))
    u = at(0.0, 0.0, 0.0)
    s1 = update(0.0, initial_state(p), u, p)
    assert update(0.02, s1, u, p) == s1


def _fly_straight(p, start, chi, duration, dt=0.02, gps_period=1.0):
    """Straight flight at VA with the GPS held at gps_period; returns states and times."""
    state, states, n_gps = initial_state(p), [], int(round(gps_period / dt))
    fix = start
    for k in range(int(round(duration / dt))):
        t = k * dt
        pos = (start[0] + VA * t * math.cos(chi), start[1] + VA * t * math.sin(chi))
        if k % n_gps == 0:
            fix = pos
        state = update(t, state, at(fix[0], fix[1], chi), p)
        states.append((t, state))
    return states


def test_missed_waypoint_detected_on_fly_by():
    # Fly-by 15 m abeam (> r_t = 10 m): IGC on the approach arms the detector; after the
    # closest approach (t = 12.5 s) r_a grows for 3 fixes -> one MISSED event, and with the
    # paper rule the supervisor keeps the waypoint.
    p = params(waypoints="0,15;200,0")
    states = _fly_straight(p, (-100.0, 0.0), 0.0, 25.0)
    t_miss = next(t for t, s in states if s.n_missed > 0)
    final = states[-1][1]
    assert 12.5 < t_miss < 12.5 + 5.0
    assert final.n_missed == 1 and final.last_event == Event.MISSED
    assert final.waypoint_index == 0 and final.n_reached == 0
    # option: advance past a missed waypoint
    states = _fly_straight(params(waypoints="0,15;200,0", on_missed="advance"),
                           (-100.0, 0.0), 0.0, 25.0)
    assert states[-1][1].waypoint_index == 1 and states[-1][1].n_missed == 1


def test_no_missed_event_on_hit_or_when_waypoint_behind():
    # pass 5 m abeam: a fix falls inside r_t (8 m between fixes) -> reached, not missed
    states = _fly_straight(params(waypoints="0,5;200,0", reach_check="any"),
                           (-100.0, 0.0), 0.0, 20.0)
    assert states[-1][1].n_reached == 1 and states[-1][1].n_missed == 0
    # The paper's rule (reach tested in IGC mode only) on the same *unsteered* pass: inside
    # r_t, |rho| = asin(5/r_a) > 20 deg, so it is roll-hold, the waypoint is not registered
    # and the pass is reported as a miss (closest fix 6.4 m < r_t): the loop-back trap of
    # guidance-anchors section 0 item 4 (in closed loop, PN drives rho -> 0 before this).
    states = _fly_straight(params(waypoints="0,5;200,0"), (-100.0, 0.0), 0.0, 20.0)
    assert states[-1][1].n_reached == 0 and states[-1][1].n_missed == 1
    # waypoint astern from the start: r_a grows but IGC never armed the detector
    states = _fly_straight(params(waypoints="-50,0"), (0.0, 0.0), 0.0, 20.0)
    assert states[-1][1].n_missed == 0 and states[-1][1].mode == Mode.ROLL_HOLD


def test_initial_state_mode_follows_step_ii_without_events():
    p = params(waypoints="0,100")
    s0 = initial_state(p, at(0.0, 0.0, 0.0))
    assert s0.mode == Mode.ROLL_HOLD and s0.last_event == Event.NONE
    assert output(0.0, s0, at(0.0, 0.0, 0.0), p).phi_ref == pytest.approx(np.deg2rad(10.0))


def test_state_dict_round_trip():
    s = SupervisorState(waypoint_index=2, n_missed=1, range_min=12.5, last_event_time=3.0)
    assert SupervisorState.from_dict(s.to_dict()) == s
    d = s.to_dict()
    d["bogus"] = 1
    with pytest.raises(ValueError, match="bogus"):
        SupervisorState.from_dict(d)
