"""Issue 21, the flight half: waypoint registration between the 1 Hz GPS fixes
(reach_position), feasibility on the r_t disc (feasibility_target) and the roll-hold turn
at the R_min limit (rollhold_tight), each against the paper's behaviour it replaces.

References: the guidance geometry of section III (a waypoint lies inside the turn circle
of radius R tangent to the velocity iff r_a < 2 R sin|rho|, eq. rcons4; the circle's
centre is R from the aircraft at right angles to the velocity, so by the law of cosines
|w - c|^2 = r_a^2 + R^2 - 2 r_a R sin|rho|); a straight pass at distance d from a waypoint
flown at V with fixes every T s has a fix inside r_t for certain only if
2 sqrt(r_t^2 - d^2) >= V T (d <= 9.17 m at 8 m/s, 1 Hz, r_t = 10 m); a coordinated level
turn of radius R banks atan(V^2 / (g R)).
"""

from __future__ import annotations

import math
import random
from dataclasses import replace

import numpy as np
import pytest

from mavigc.components.supervisor.algorithm import (
    Mode,
    SupervisorInputs,
    feasibility_clearance,
    initial_state,
    is_feasible,
    output,
    tight_bank,
    update,
)
from mavigc.components.supervisor.params import G0, load_params

DEG = math.pi / 180.0
FLIGHT = load_params()  # the flight configuration (the data file)
PAPER_REACH = {"reach_position": "fix"}


def flight(**kw):
    return replace(FLIGHT, waypoints=kw.pop("waypoints", "100,0"), **kw)


# ------------------------------------------------------------------ registration
def _pass(p, d: float, phase: float, speed: float = 8.0, period: float = 1.0,
          fixes_until: float = math.inf, t_end: float = 30.0):
    """A point flying north at `speed` along east = 0 past the waypoint (100, d), the GPS
    fix (position and ground velocity) taken every `period` s from t = phase and held
    (no fix after `fixes_until`), Algorithm I at 50 Hz. Returns (the time of the reach or
    None, the true distance then, the true closest approach)."""
    dt = 0.02
    s = None
    fix = None
    for k in range(int(round(t_end / dt)) + 1):
        t = k * dt
        north = speed * t
        if fix is None or (t <= fixes_until and (t - phase) / period
                           >= round((fix[2] - phase) / period) + 1 - 1e-9):
            fix = (north, 0.0, t)
        u = SupervisorInputs(fix[0], fix[1], 0.0, gps_v_north=speed, gps_v_east=0.0)
        s = initial_state(p, u) if s is None else s
        s = update(t, s, u, p)
        if s.n_reached:
            return t, math.hypot(north - 100.0, d), abs(d)
    return None, None, abs(d)


@pytest.mark.parametrize("d", [9.3, 9.6, 9.9])
def test_a_pass_inside_r_t_whose_fixes_straddle_the_disc_is_registered(d):
    """d = 9.3-9.9 m: the fixes 8 m apart at +-4 m along the track are both outside r_t
    (sqrt(d^2 + 16) > 10 m): the held fix ("fix", the paper's) misses the pass, the
    propagated fix registers it at its closest approach (within one sample of abeam)."""
    p = flight(waypoints=f"100,{d}", chi_source="heading")
    phase = 0.0  # fixes at north = 96 and 104 m: 4 m either side of abeam
    t, dist, _ = _pass(replace(p, **PAPER_REACH), d, phase)
    assert t is None
    t, dist, _ = _pass(p, d, phase)
    assert t == pytest.approx(100.0 / 8.0, abs=0.021) and dist == pytest.approx(d, abs=0.2)


def test_the_propagated_reach_is_never_later_than_the_held_fix():
    """Random passes (d in [0, 9.9] m, random fix phase): "propagated" registers every one,
    never later than "fix" where "fix" registers, and never before the later of the first
    fix inside r_t and the closest approach of the propagated track (so the aircraft still
    flies to the waypoint: not at the edge of the disc)."""
    rng = random.Random(21)
    p = flight(waypoints="100,0", chi_source="heading")
    later = 0
    for _ in range(40):
        d, phase = rng.uniform(0.0, 9.9), rng.uniform(0.0, 1.0)
        q = replace(p, waypoints=f"100,{d!r}")
        t_fix, _, _ = _pass(replace(q, **PAPER_REACH), d, phase)
        t_prop, dist, _ = _pass(q, d, phase)
        assert t_prop is not None and dist < q.r_t
        if t_fix is not None:
            assert t_prop <= t_fix + 1e-12
            later += t_prop < t_fix
        # not before abeam unless a fix was inside: the first fix inside is the bound
        abeam = 100.0 / 8.0
        assert t_prop >= min(abeam - 0.02, t_fix if t_fix is not None else abeam) - 1e-9
    assert later > 0  # some passes register at their closest approach before the next fix


def test_no_dead_reckoning_through_a_gps_outage():
    """The last fix 20 m before a waypoint 3 m off the track, then no fix: the propagated
    position would pass abeam 2.5 s later, beyond propagation_max (2 s): not registered;
    with propagation_max 3 s it is."""
    p = flight(waypoints="100,3", chi_source="heading")
    t, _, _ = _pass(p, 3.0, 0.0, fixes_until=10.0)  # the last fix at north = 80 m
    assert t is None
    t, _, _ = _pass(replace(p, propagation_max=3.0), 3.0, 0.0, fixes_until=10.0)
    assert t == pytest.approx(12.5, abs=0.021)


# ------------------------------------------------------------------ disc feasibility
def test_clearance_on_the_point_is_eq_rcons4():
    """feasibility_clearance with r_disc = 0 is r_a - 2 R_min sin|rho| and its sign is
    is_feasible's (the paper's test, unchanged)."""
    rng = random.Random(3)
    for _ in range(2000):
        r, rho, R = rng.uniform(0.1, 80), rng.uniform(-math.pi, math.pi), rng.uniform(5, 40)
        c = feasibility_clearance(r, rho, R)
        assert c == r - 2.0 * R * abs(math.sin(rho))
        assert (c > 0.0) == is_feasible(r, rho, R)
        assert is_feasible(r, rho, R, signed=True) == (r > 2.0 * R * math.sin(rho))


def test_disc_feasibility_against_the_turn_circle_sampled():
    """feasibility_target "disc": infeasible iff every point of the r_t disc around the
    waypoint lies inside the R_min circle tangent to the velocity on the waypoint's side,
    checked by sampling the disc's boundary in the plane (independent of the formula)."""
    rng = random.Random(4)
    R, rt = 17.93, 10.0
    disagree = 0
    for _ in range(3000):
        r, rho = rng.uniform(10.0, 60.0), rng.uniform(-math.pi, math.pi)
        w = np.array([r * math.cos(rho), r * math.sin(rho)])  # velocity along +x
        c = np.array([0.0, math.copysign(R, rho)])  # the centre on the waypoint's side
        ang = np.linspace(0.0, 2 * math.pi, 721)
        edge = w[:, None] + rt * np.vstack([np.cos(ang), np.sin(ang)])
        outside = np.max(np.hypot(edge[0] - c[0], edge[1] - c[1])) > R
        margin = abs(np.hypot(*(w - c)) + rt - R)
        if margin > 1e-3:  # away from the boundary the sampled answer is exact
            assert is_feasible(r, rho, R, r_disc=rt) == outside, (r, rho)
        else:
            disagree += 1
    assert disagree < 10


def test_in_the_igc_band_no_waypoint_is_infeasible_on_its_disc():
    """|rho| <= rho_switch + rho_hysteresis (25 deg), r_a > r_t: the point test (rcons4)
    fails for 10 < r_a < 15.2 m, yet the straight course passes within r_a sin|rho| <
    2 R_min sin^2 25 deg = 6.4 m < r_t of the waypoint; the disc test never fails there."""
    p = FLIGHT
    band = p.rho_switch + p.rho_hysteresis
    assert 2.0 * p.R_min * math.sin(band) ** 2 < p.r_t
    point_fails = 0
    for r in np.linspace(p.r_t + 1e-6, 40.0, 200):
        for rho in np.linspace(-band, band, 101):
            assert is_feasible(r, rho, p.R_min, r_disc=p.r_t)
            if not is_feasible(r, rho, p.R_min):
                point_fails += 1
                assert r * abs(math.sin(rho)) < p.r_t
    assert point_fails > 0


# ------------------------------------------------------------------ the tight roll-hold
def test_roll_hold_banks_at_the_limit_inside_the_phi_r_circle():
    """A waypoint 30 m abeam: inside the 37 m phi_r circle, but its r_t disc reaches out of
    the 17.9 m R_min circle: roll-hold banks atan(Va^2 / (g R_min)) = 20 deg at once (the
    paper's rollhold_tight = false: 10 deg; with the flight's extension and without
    rollhold_tight: wings level first, test_supervisor_extensions)."""
    u = SupervisorInputs(0.0, 0.0, 0.0)
    p = flight(waypoints="0,30", chi_source="heading")
    s = update(0.0, initial_state(p, u), u, p)
    y = output(0.0, s, u, p)
    assert s.mode == Mode.ROLL_HOLD and s.tight and not s.extending
    assert tight_bank(p) == pytest.approx(math.atan(8.0**2 / (G0 * p.R_min)))
    assert y.phi_ref == pytest.approx(20.0 * DEG, rel=1e-12)
    q = replace(p, rollhold_tight=False, rollhold_extend=False)
    assert output(0.0, update(0.0, initial_state(q, u), u, q), u, q).phi_ref == q.phi_r
    # to the left: the mirror image
    uL = SupervisorInputs(0.0, 0.0, 0.0)
    pL = replace(p, waypoints="0,-30")
    assert output(0.0, update(0.0, initial_state(pL, uL), uL, pL), uL, pL).phi_ref == \
        -tight_bank(pL)
    # far away (outside the phi_r circle): the paper's phi_r
    pf = replace(p, waypoints="-200,10")
    assert output(0.0, update(0.0, initial_state(pf, u), u, pf), u, pf).phi_ref == p.phi_r


def test_the_tight_turn_is_latched_and_ends_with_roll_hold():
    """Once tight, the bank stays at the limit while roll-hold lasts (the waypoint leaving
    the phi_r circle as the aircraft turns does not bring phi_r back: no 10/20 deg chatter),
    and the next roll-hold episode starts from the paper's phi_r again."""
    p = flight(waypoints="0,30;-300,30", chi_source="heading")
    s = update(0.0, initial_state(p, SupervisorInputs(0.0, 0.0, 0.0)), SupervisorInputs(
        0.0, 0.0, 0.0), p)
    assert s.tight
    # later: the waypoint 40 m away at rho = 30 deg, outside the phi_r circle (2 R sin 30
    # deg = 37 m), still roll-hold: the bank stays at the limit
    u = SupervisorInputs(0.0, -10.0, 60.0 * DEG)
    assert 40.0 > 2.0 * p.R_rollhold * math.sin(30.0 * DEG)
    s = update(0.02, s, u, p)
    assert s.mode == Mode.ROLL_HOLD and s.tight
    assert output(0.02, s, u, p).phi_ref == pytest.approx(tight_bank(p))
    # a fresh roll-hold episode there starts at the paper's phi_r
    f = update(0.0, initial_state(p, u), u, p)
    assert f.mode == Mode.ROLL_HOLD and not f.tight and output(0.0, f, u, p).phi_ref == p.phi_r
    # IGC (|rho| < 20 deg) ends it
    u = SupervisorInputs(0.0, -10.0, 85.0 * DEG)
    s = update(0.04, s, u, p)
    assert s.mode == Mode.IGC and not s.tight


def test_inside_the_r_min_circle_roll_hold_flies_wings_level_first():
    """The waypoint 20 m abeam: its whole r_t disc inside the R_min circle: wings level
    (extension) until the disc reaches out of it by the margin, then the tight turn."""
    p = flight(waypoints="0,20", chi_source="heading", feasibility="igc")
    s = initial_state(p, SupervisorInputs(0.0, 0.0, 0.0))
    seen = []
    for k in range(12):
        u = SupervisorInputs(8.0 * k, 0.0, 0.0)
        s = update(float(k), s, u, p)
        seen.append((s.extending, s.tight, output(float(k), s, u, p).phi_ref))
    assert seen[0] == (True, False, 0.0)
    k = next(k for k, (e, _, _) in enumerate(seen) if not e)
    r = math.hypot(8.0 * k, 20.0)
    assert feasibility_clearance(r, math.atan2(20.0, -8.0 * k), p.R_min, r_disc=p.r_t) \
        >= p.rollhold_margin
    assert seen[k][1] and seen[k][2] == pytest.approx(tight_bank(p))


# ------------------------------------------------------------------ in flight
def _infeasible_calls(run):
    """(t, waypoint, true range) of every infeasible event of a run."""
    r = run.result
    n, e = r.signal("plant.north"), r.signal("plant.east")
    idx = r.signal("supervisor.waypoint_index").astype(int)
    ninf = r.signal("supervisor.n_infeasible")
    wps = run.scenario.waypoints
    return [(float(r.time[k + 1]), int(idx[k]),
             math.hypot(n[k + 1] - wps[idx[k]][0], e[k + 1] - wps[idx[k]][1]))
            for k in np.flatnonzero(np.diff(ninf) > 0)]


def _fly_matrix_case(mission, scheme, perturbation, supervisor=None):
    import copy

    from mavigc.mission import robustness as rb
    from mavigc.mission.run import run_direct
    from mavigc.mission.scenario import load_scenario

    path = f"scenarios/{mission}.toml"
    from pathlib import Path
    repo = Path(__file__).resolve().parents[1]
    path = str(repo / path)
    doc = copy.deepcopy(rb._read(path))
    if supervisor:
        doc.setdefault("supervisor", {}).setdefault("parameters", {}).update(supervisor)
    pert = {p.name: p for p in rb.PERTURBATIONS}[perturbation]
    sc = load_scenario(path, check_fmus=False, data=doc)
    case = rb.Case(mission, scheme, pert, path, doc=doc, runner="direct")
    steppers = rb._steppers(case, sc.component("controller").component)
    return run_direct(sc, steppers=steppers or None, scheme=scheme, record=True)


def test_no_infeasible_call_while_the_true_position_is_inside_r_t():
    """The rectangle under Jacobi (the supervisor reads the plant one tick late) with mass
    x0.9: with the paper's registration and eq. (rcons4) on the point the last waypoint was
    called infeasible at 99.02 s with the true position 9.87 m from it (the fix, taken one
    tick earlier, 10.03 m); with the flight defaults no infeasible call at all, every
    waypoint reached."""
    paper = {"reach_position": "fix", "feasibility_target": "point", "rollhold_tight": False}
    before = _infeasible_calls(_fly_matrix_case("rectangle", "jacobi", "mass x0.9", paper))
    assert any(r < 10.0 for _t, _i, r in before), before  # what the fix removes
    run = _fly_matrix_case("rectangle", "jacobi", "mass x0.9")
    assert _infeasible_calls(run) == []
    assert run.summary["status"] == "complete"
    assert [w["status"] for w in run.summary["waypoints"]] == ["reached"] * 7
