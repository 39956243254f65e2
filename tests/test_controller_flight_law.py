"""The stateful law (`igc.law.initial/step`) with the packaged robust gains: PN's
range-dependent gain, bumpless transfer, altitude reference shaping, climb feed-forward."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from mavigc.components.igc import law
from mavigc.components.igc.gains import load_gain_file
from mavigc.components.igc.law import (
    N_INPUTS,
    LawInput,
    LawState,
    command,
    initial,
    load_law_params,
    scaled_miss_distance,
)
from mavigc.fmi.errors import InputError


def step(t, x, u, params, dt=0.02) -> np.ndarray:
    """controller.law.step (state a tuple of floats) with the state as an array, for the
    arithmetic of the checks."""
    return np.array(law.step(t, tuple(float(v) for v in x), u, params, dt))


P = load_law_params()
G = P.igc
R0 = P.reference_range


def _u(mode=0, d=0.0, r=200.0, h=20.0, h_ref=20.0, wp=0, phi_ref=0.0, **kw):
    """Inputs at the operating-point trim (so only the named deviations act)."""
    u = np.zeros(N_INPUTS)
    y = G.y_trim
    u[LawInput.Q], u[LawInput.THETA], u[LawInput.P] = y[0], y[1], y[3]
    u[LawInput.R], u[LawInput.PHI] = y[4], y[5]
    u[LawInput.H], u[LawInput.H_REF] = h, h_ref
    u[LawInput.MISS_DISTANCE], u[LawInput.MODE], u[LawInput.PHI_REF] = d, mode, phi_ref
    u[LawInput.RANGE], u[LawInput.AIRSPEED], u[LawInput.WAYPOINT_INDEX] = r, y[7], wp
    for k, v in kw.items():
        u[LawInput[k.upper()]] = v
    return tuple(u.tolist())  # as the stepper passes them: Python numbers


def _settled(params, u, n=80):
    x = initial(params)
    for k in range(n):
        x = step(0.02 * k, x, u, params)
    return x, 0.02 * n


def test_range_scaling_is_pn_gain():
    """y_d = d (r0 / max(r_a, r0))^2: beyond r0 the command per metre of d falls with
    r_a^2 (PN, eq. gdlawf), inside r0 it is held at its r0 value."""
    assert scaled_miss_distance(5.0, 80.0, 40.0) == pytest.approx(5.0 / 4.0)
    assert scaled_miss_distance(5.0, 10.0, 40.0) == 5.0
    assert scaled_miss_distance(5.0, math.nan, 40.0) == 5.0
    p = dataclasses.replace(P, transfer_time=0.0)
    x0, t = _settled(p, _u(d=0.0, r=120.0))
    for r in (120.0, 20.0):
        x1 = step(t, x0, _u(d=3.0, r=r), p)
        x0b = step(t, x0, _u(d=0.0, r=r), p)
        ys = scaled_miss_distance(3.0, r, R0)
        assert np.allclose(x1[:3] - x0b[:3], G.F[:, LawInput.MISS_DISTANCE] * ys, atol=1e-12)


def test_d_column_commands_pn_steady_turn():
    """The d column is tied to the steady coordinated turn: a constant scaled miss
    distance y_d commands a_c = k1 y_d, k1 = N Va^2 / r0^2 (checked on the linear model at
    the operating point, x1 held; airspeed and altitude unchanged)."""
    from mavigc.components.igc.designer import steady_reference
    from mavigc.components.igc.igc_model import XI, kinematic_guidance, with_airspeed_output
    from mavigc.components.igc.plantmodel import design_model

    m = with_airspeed_output(kinematic_guidance(design_model(None, 8.0, 0.0, 0.0), R0, R0))
    keep = [i for i in range(15) if i not in (XI.X1, XI.X2)]
    A = m.A[np.ix_(keep, keep)]
    B = m.B[keep]
    C = m.C[:, keep]
    x = -np.linalg.solve(A + B @ G.F @ C, B @ G.F[:, LawInput.MISS_DISTANCE])
    ac = 8.0 * (m.course_x[keep] @ x)  # the steady loop has no command offset: u = F C x
    ac += 8.0 * (m.course_u @ (G.F @ C @ x + G.F[:, LawInput.MISS_DISTANCE]))
    k1 = G.doc["nav_constant"] * 8.0**2 / R0**2
    assert ac == pytest.approx(k1, rel=1e-6)
    u_ff, y_ff = steady_reference(m, "ac")
    assert y_ff[7] == pytest.approx(0.0, abs=1e-12)  # the steady turn holds the airspeed


def test_bumpless_at_mode_change_and_waypoint_switch():
    """At a switch the command is continuous; the offset decays linearly over
    transfer_time, after which the command is the new law's."""
    x, t = _settled(P, _u(mode=1, phi_ref=0.1745))
    before = x[:3].copy()
    raw = command(_u(mode=0, d=8.0, r=100.0), P)  # what IGC alone would command now
    x = step(t, x, _u(mode=0, d=8.0, r=100.0, wp=0), P)
    assert np.abs(x[:3] - before).max() < 0.02 * np.abs(raw - before).max() + 1e-9
    assert x[LawState.T_SWITCH] == t
    n = int(round(P.transfer_time / 0.02))
    seq = [x[:3].copy()]
    for k in range(1, n + 2):
        x = step(t + 0.02 * k, x, _u(mode=0, d=8.0, r=100.0, wp=0), P)
        seq.append(x[:3].copy())
    steady = step(t + 5.0, x, _u(mode=0, d=8.0, r=100.0, wp=0), P)[:3]
    assert np.allclose(seq[-1], steady, atol=1e-12)  # offset gone after transfer_time
    # waypoint switch: d jumps from 0.5 to -30 m (a new waypoint) without a kick
    x, t = _settled(P, _u(d=0.5, r=12.0, wp=1))
    kick = x.copy()
    x2 = step(t, x, _u(d=-30.0, r=100.0, wp=2), P)
    assert np.abs(x2[:3] - kick[:3]).max() < 1e-9
    x3 = step(t, x, _u(d=-30.0, r=100.0, wp=1), P)  # same jump without the switch: a step
    assert np.abs(x3[:3] - kick[:3]).max() > 1e-3


def test_altitude_reference_rate_limited_and_error_clipped():
    """h_ref 20 m above: the shaped reference climbs at climb_rate_max, the climb
    feed-forward acts while it moves, the error fed back stays within h_error_max."""
    x = initial(P)
    hs = []
    for k in range(200):
        x = step(0.02 * k, x, _u(h=20.0, h_ref=40.0), P)
        hs.append(x[LawState.H_CMD])
    rates = np.diff(hs) / 0.02
    assert np.allclose(rates, P.climb_rate_max)
    assert x[LawState.H_RATE] == pytest.approx(P.climb_rate_max)
    # the command equals the law with h - h_c clipped to -h_error_max and the feed-forward
    g = P.igc
    expect = g.u_trim + g.climb_u * P.climb_rate_max + g.F @ (
        -g.climb_y * P.climb_rate_max + np.r_[0, 0, -P.h_error_max, 0, 0, 0, 0, 0])
    assert np.allclose(x[:3], np.clip(expect, g.u_min, g.u_max), atol=1e-12)
    # settled at the reference: no feed-forward, the plain law
    x, _ = _settled(P, _u(h=40.0, h_ref=40.0), n=100)
    assert x[LawState.H_RATE] == 0.0
    assert np.allclose(x[:3], np.clip(g.u_trim, g.u_min, g.u_max), atol=1e-12)


def test_climb_feedforward_is_the_linear_steady_climb():
    """climb_feedforward (u, y per m/s): a steady climb at constant airspeed, no turn,
    from the operating-point model; more thrust and a higher pitch attitude to climb."""
    g = load_gain_file(None, "igc")
    assert g.climb_u[2] > 0 and g.climb_y[1] > 0
    assert g.climb_y[2] == pytest.approx(0.0, abs=1e-9) and g.climb_y[7] == pytest.approx(
        0.0, abs=1e-9)


def test_airspeed_required_for_eight_outputs():
    """An eight-output gain needs a finite airspeed input (the FMU guard rejects NaN
    before the law sees it; the law names the input when called directly)."""
    u = _u(airspeed=math.nan)
    with pytest.raises(InputError, match="airspeed"):
        step(0.0, initial(P), u, P)
    assert np.all(np.isfinite(step(0.0, initial(P), _u(), P)[:3]))
