"""The baseline law (components/baseline/law.py), its stepper and its interface, piece by
piece.

References: Park, Deyst, How, "A New Nonlinear Guidance Logic for Trajectory Tracking",
AIAA 2004-4900, and ArduPilot's AP_L1_Control.cpp (a = K V^2 / L1 sin(eta), K = 4 zeta^2,
L1 = zeta T V / pi, the 45 deg capture, the 3 s past the waypoint, the indecision rule);
the paper's PN, eq. (gdlawf), as supervisor.algorithm.pn_acceleration implements it; the
3-2-1 kinematics of a level turn (plant.trim: r = psi' cos(phi) cos(theta)) with the
coordinated turn rate psi' = g tan(phi) / V (Beard and McLain eq. 9.13); the IGC's
declaration for the command outputs.
"""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from mavigc.components.baseline.interface import DECLARATION
from mavigc.components.baseline.law import (
    LawState,
    initial,
    l1_acceleration,
    make_law,
    pn_acceleration,
    step,
    yaw_damper_signal,
)
from mavigc.components.baseline.params import G0, SAMPLE_PERIOD, BaselineParamError, load_params
from mavigc.components.baseline.stepper import STEPPER, configure

P = load_params()
L1 = make_law(P, "l1", SAMPLE_PERIOD)
PN = make_law(P, "pn", SAMPLE_PERIOD)


def _l1_by_hand(e, chi_err, v, p=P):
    """ArduPilot's update_waypoint, written out again (on the leg: no past-B case)."""
    dist = max(p.l1_damping * p.l1_period * v / math.pi, p.l1_min)
    sin_nu1 = min(max(-e / dist, -math.sin(p.l1_capture)), math.sin(p.l1_capture))
    nu = math.asin(sin_nu1) - chi_err
    nu_c = min(max(nu, -math.pi / 2), math.pi / 2)
    return 4 * p.l1_damping ** 2 * v * v / dist * math.sin(nu_c), nu


@pytest.mark.parametrize("e, chi_err, v", [(0.0, 0.0, 8.0), (3.0, 0.1, 8.0), (-7.0, -0.4, 6.5),
                                           (40.0, 0.0, 8.0), (-2.0, 2.5, 11.0),
                                           (1.0, 0.05, 0.3)])
def test_l1_identity(e, chi_err, v):
    """a = K V^2 / L1 sin(eta), K = 4 zeta^2, L1 = max(zeta T V / pi, L1_min), eta = Nu1 +
    Nu2 (Nu1 = asin(-e / L1) within the 45 deg capture, Nu2 = -chi_err), eta clipped to
    +-pi/2; below ground_speed_min the speed counts as that."""
    # the waypoint 100 m ahead along the leg: rho = -chi_err (the LOS along the leg)
    a, eta = l1_acceleration(e, chi_err, -chi_err, 100.0, v, 0.0, L1)
    va = max(v, P.ground_speed_min)
    want, nu = _l1_by_hand(e, chi_err, va)
    assert a == pytest.approx(want, rel=1e-13, abs=1e-15) and eta == pytest.approx(nu)
    # the same law, Park's form: K V^2 / L1 = 4 pi zeta V / T while L1 exceeds its floor
    dist = P.l1_damping * P.l1_period * va / math.pi
    if dist > P.l1_min and abs(e) < 1e-12:
        assert a == pytest.approx(4 * math.pi * P.l1_damping * va / P.l1_period
                                  * math.sin(-chi_err), rel=1e-12)


def test_l1_small_errors_are_a_pd_on_cross_track_with_the_period_and_damping():
    """Linearised, L1 is e'' = -w^2 e - 2 zeta w V chi_err, w = 2 pi / T (Park et al.,
    section III): the ArduPilot parameters are a period and a damping."""
    v, w = 8.0, 2 * math.pi / P.l1_period
    a_e, _ = l1_acceleration(1e-4, 0.0, 0.0, 100.0, v, 0.0, L1)
    a_chi, _ = l1_acceleration(0.0, 1e-6, 0.0, 100.0, v, 0.0, L1)
    assert a_e / 1e-4 == pytest.approx(-w * w, rel=1e-6)
    assert a_chi / 1e-6 == pytest.approx(-2 * P.l1_damping * w * v, rel=1e-6)


def test_l1_past_the_waypoint_and_indecision():
    """More than l1_past_time of ground speed beyond the waypoint: eta = rho (fly to it);
    |eta| above 0.9 pi with the sign flipping keeps the last turn direction."""
    v = 8.0
    # 30 m past the waypoint along a north leg (range 30, the waypoint dead astern: rho = pi)
    a, eta = l1_acceleration(0.0, 0.0, math.pi, 30.0, v, 0.0, L1)
    assert eta == math.pi and a == pytest.approx(_l1_by_hand(0.0, -math.pi / 2, v)[0])
    a, eta = l1_acceleration(0.0, 0.0, math.pi, 20.0, v, 0.0, L1)  # 20 m < 3 s * 8 m/s
    assert eta == 0.0 and a == 0.0
    # flying away from the leg: eta near +-pi; the last eta was -0.95 pi: stay left
    chi = -0.97 * math.pi
    a, eta = l1_acceleration(0.0, chi, -chi, 100.0, v, -0.95 * math.pi, L1)
    assert eta == -0.95 * math.pi and a < 0.0
    a2, eta2 = l1_acceleration(0.0, chi, -chi, 100.0, v, 0.0, L1)
    assert eta2 == pytest.approx(0.97 * math.pi) and a2 > 0.0


@pytest.mark.parametrize("rho, r", [(0.3, 120.0), (-0.2, 400.0), (0.1, 40.0), (0.25, 15.0)])
def test_pn_is_the_papers_pn_beyond_r0_and_holds_its_gain_inside(rho, r):
    """a = N Va^2 sin(rho) / r_a (eq. gdlawf) for r_a >= r0, N Va^2 d / r0^2 inside."""
    from mavigc.components.supervisor.algorithm import pn_acceleration as paper

    d = r * math.sin(rho)
    a = pn_acceleration(d, r, PN)
    if r >= P.reference_range:
        assert a == pytest.approx(paper(rho, r, P.pn_airspeed, P.nav_constant), rel=1e-13)
    else:
        assert a == pytest.approx(P.nav_constant * P.pn_airspeed ** 2 * d
                                  / P.reference_range ** 2, rel=1e-13)
    assert pn_acceleration(d, math.nan, PN) == pytest.approx(
        P.nav_constant * P.pn_airspeed ** 2 * d / P.reference_range ** 2, rel=1e-13)


@pytest.mark.parametrize("phi_deg, theta_deg, v", [(10.0, 12.0, 8.0), (-18.0, 5.0, 7.0),
                                                  (0.0, 13.2, 8.0)])
def test_yaw_damper_signal_vanishes_in_a_coordinated_turn(phi_deg, theta_deg, v):
    """r - (g/V) sin(phi) cos(theta): in a level coordinated turn psi' = g tan(phi) / V and
    r = psi' cos(phi) cos(theta), so the signal is its trim value's negative (the law
    subtracts the trim's value, a straight sideslipping flight); a yaw rate above the
    turn's reads positive (the damper's rudder is then negative)."""
    phi, theta = math.radians(phi_deg), math.radians(theta_deg)
    r = G0 * math.tan(phi) / v * math.cos(phi) * math.cos(theta)
    assert yaw_damper_signal(r, phi, theta, v, L1) == pytest.approx(-P.yaw_damper_trim,
                                                                    abs=1e-15)
    assert yaw_damper_signal(r + 0.1, phi, theta, v, L1) == pytest.approx(
        0.1 - P.yaw_damper_trim, abs=1e-15)
    at_trim = yaw_damper_signal(0.0, P.phi_trim, P.theta_trim, P.airspeed, L1)
    assert at_trim == pytest.approx(0.0, abs=1e-15) and P.k_yaw > 0.0
    # below airspeed_min the g / V uses airspeed_min
    assert yaw_damper_signal(r, phi, theta, 1.0, L1) == yaw_damper_signal(
        r, phi, theta, P.airspeed_min, L1)


def _trim_inputs(**kw):
    u = DECLARATION.Inputs()._asdict()  # the start values: the trim
    u.update({"h": 20.0, "h_ref": 20.0, "range": 100.0, "gps_v_north": P.airspeed, **kw})
    return DECLARATION.Inputs(**u)


def test_at_the_trim_the_law_holds_the_trim_command():
    """Trim inputs (level at 8 m/s, on the leg, at the reference altitude): the command is
    the trim, the integrals and the roll-off stay 0 (both guidance variants)."""
    for law in (L1, PN):
        x = initial(law)
        for k in range(50):
            x = step(k * SAMPLE_PERIOD, x, _trim_inputs(), law)
        assert x[LawState.ELEVATOR] == pytest.approx(P.elevator_trim, abs=1e-15)
        assert x[LawState.RUDDER] == pytest.approx(P.rudder_trim, abs=1e-15)
        assert x[LawState.THRUST] == pytest.approx(P.thrust_trim, abs=1e-15)
        assert max(abs(x[s]) for s in (LawState.INT_PHI, LawState.INT_SPEED,
                                       LawState.INT_ENERGY, LawState.ELEVATOR_LPF)) < 1e-15


def test_limits_rate_limit_and_conditional_integration():
    """A large bank demand: phi_c moves at most bank_rate_max per second and stops at
    phi_trim + phi_max; a climb far above: the reference climbs at climb_rate_max, the
    error fed back is h_error_max; an integral holds while its command is saturated the
    way it pushes, and moves again once the error reverses."""
    from mavigc.components.baseline.law import _integrate

    u = _trim_inputs(cross_track=-200.0, h_ref=200.0, h=20.0)
    x = initial(L1)
    phis = []
    for k in range(400):
        x = step(k * SAMPLE_PERIOD, x, u, L1)
        phis.append(x[LawState.PHI_CMD])
    steps = [b - a for a, b in zip([u.phi] + phis, phis, strict=False)]
    assert max(steps) <= P.bank_rate_max * SAMPLE_PERIOD * (1 + 1e-12)
    assert phis[-1] == pytest.approx(P.phi_trim + P.phi_max, abs=1e-15)
    assert x[LawState.H_CMD] == pytest.approx(20.0 + 400 * P.climb_rate_max * SAMPLE_PERIOD,
                                              rel=1e-12)
    # e_E = h_c - h (Va = Va0): 0.02 (k + 1) m while the reference ramps, then 3 m
    ramp = round(P.h_error_max / (P.climb_rate_max * SAMPLE_PERIOD))  # 150 samples
    errors = [min((k + 1) * P.climb_rate_max * SAMPLE_PERIOD, P.h_error_max)
              for k in range(400)]
    assert ramp == 150 and x[LawState.INT_ENERGY] == pytest.approx(
        SAMPLE_PERIOD * sum(errors), rel=1e-12)
    assert _integrate(1.0, 2.0, 0.02, 0.5, 0.0, 0.45) == 1.0  # above the top, pushing up
    assert _integrate(1.0, -2.0, 0.02, 0.5, 0.0, 0.45) == pytest.approx(0.96)
    assert _integrate(1.0, -2.0, 0.02, -0.1, 0.0, 0.45) == 1.0
    assert _integrate(1.0, 2.0, 0.02, 0.2, 0.0, 0.45) == pytest.approx(1.04)


def test_roll_hold_flies_the_supervisors_bank_and_a_bad_mode_is_refused():
    from mavigc.components.baseline.law import ModeError

    u = _trim_inputs(mode=1, phi_ref=math.radians(10.0))
    x = initial(PN)
    for k in range(200):
        x = step(k * SAMPLE_PERIOD, x, u, PN)
    assert x[LawState.PHI_CMD] == pytest.approx(math.radians(10.0), abs=1e-15)
    with pytest.raises(ModeError, match="'mode'"):
        step(0.0, initial(PN), _trim_inputs(mode=2), PN)


def test_the_commands_are_the_igcs_and_every_input_is_published():
    """Names, types, units, limits of the three commands exactly as the IGC declares them;
    every input a signal the plant, the sensors or the supervisor publishes (same type and
    unit); the IGC's sample period."""
    from mavigc.components.igc.interface import DECLARATION as IGC
    from mavigc.components.plant.interface import DECLARATION as PLANT
    from mavigc.components.sensors.interface import DECLARATION as SENSORS
    from mavigc.components.supervisor.interface import DECLARATION as SUPERVISOR

    for name in ("elevator_cmd", "rudder_cmd", "thrust_cmd"):
        a, b = DECLARATION.var(name), IGC.var(name)
        assert (a.causality, a.type, a.unit, a.min, a.max) == (b.causality, b.type, b.unit,
                                                               b.min, b.max), name
    assert DECLARATION.outputs == ("elevator_cmd", "rudder_cmd", "thrust_cmd")
    assert DECLARATION.step == IGC.step == SAMPLE_PERIOD and DECLARATION.role == "controller"
    published = {}
    for d in (PLANT, SUPERVISOR, SENSORS):
        for v in d.variables:
            if v.causality == "output":
                published.setdefault(v.name.removesuffix("_meas"), (v.type, v.unit))
    for name in DECLARATION.inputs:
        v = DECLARATION.var(name)
        assert published.get(name) == (v.type, v.unit), name


def test_stepper_holds_between_samples_and_restores_its_state():
    cfg = configure({"guidance": "l1", "param_file": ""})
    u = _trim_inputs(cross_track=5.0)
    x = STEPPER.initial(0.0, u, cfg)
    x, y = STEPPER.step(0.0, 0.02, x, u, cfg)
    x_a, y_a = STEPPER.step(0.02, 0.01, x, u, cfg)  # a sample instant at 0.02
    x_b, y_b = STEPPER.step(0.03, 0.01, x_a, u, cfg)  # none in [0.03, 0.04)
    assert x_b == x_a and y_b == y_a and y_a != y
    assert STEPPER.restore(STEPPER.save(x_b), cfg) == x_b
    with pytest.raises(Exception, match="values expected"):
        STEPPER.restore([0.0] * 3, cfg)


def test_bad_parameters_name_themselves(tmp_path):
    with pytest.raises(BaselineParamError, match="'guidance'.*'L1'"):
        configure({"guidance": "L1", "param_file": ""})
    with pytest.raises(BaselineParamError, match="none.toml: baseline parameter file not found"):
        configure({"guidance": "pn", "param_file": str(tmp_path / "none.toml")})
    from mavigc.components.baseline.params import packaged_path

    bad = tmp_path / "bad.toml"
    text = packaged_path("baseline.toml").read_text()
    bad.write_text(text.replace('[k_yaw]\nvalue = ', '[k_yaw]\nvalue = "x" #'))
    with pytest.raises(BaselineParamError, match="k_yaw"):
        configure({"guidance": "pn", "param_file": str(bad)})
    with pytest.raises(BaselineParamError, match="phi_max"):
        replace(P, phi_max=0.0)
