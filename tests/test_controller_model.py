"""IGC model (paper sec. IV): Theorem I on the nonlinear kinematics, structure of X_I."""

from __future__ import annotations

import numpy as np
import pytest

from mavigc.components.igc.igc_model import (
    GRAVITY,
    SERVO_2ZWN,
    SERVO_WN2,
    XI,
    YI,
    SideForceModel,
    build_igc_model,
    lateral_acceleration,
)
from test_controller_surrogate import surrogate_model


def _pn_run(N=3.0, va=8.0, r0=300.0, rho0_deg=3.0, dt=1e-3, t_end=8.0):
    """Point mass at constant speed flying PPN a_c = N Va^2 d / r_a^2 (eq. gdlawf).

    Geometry of eqs. sigma1-Glawd: x north, y east, chi from north, waypoint at (r0, 0)."""
    xf, yf = r0, 0.0
    chi0 = np.deg2rad(-rho0_deg)  # rho = pi/2 - (chi + sigma), sigma = pi/2 on the x axis

    def geom(s):
        x, y, chi = s
        sigma = np.arctan2(xf - x, yf - y)
        rho = np.pi / 2 - (chi + sigma)
        ra = np.hypot(xf - x, yf - y)
        d = ra * np.sin(rho)
        return d, ra, rho, N * va**2 * d / ra**2

    def f(s):
        _, _, _, ac = geom(s)
        return np.array([va * np.cos(s[2]), va * np.sin(s[2]), ac / va])

    s = np.array([0.0, 0.0, chi0])
    out = []
    for _ in range(int(t_end / dt)):
        out.append(geom(s))
        k1 = f(s)
        k2 = f(s + 0.5 * dt * k1)
        k3 = f(s + 0.5 * dt * k2)
        k4 = f(s + dt * k3)
        s = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.array(out), dt


@pytest.mark.parametrize("N", [3.0, 4.0])
def test_theorem_1_acceleration_is_d_ddot_over_n_minus_1(N):
    """Theorem I (eq. th1): a_c = d'' / (N - 1) for small rho, on the nonlinear kinematics."""
    hist, dt = _pn_run(N=N)
    d, ra, rho, ac = hist.T
    d_dd = (d[2:] - 2 * d[1:-1] + d[:-2]) / dt**2
    sel = slice(100, len(d_dd) - 100)
    assert np.max(np.abs(rho)) < np.deg2rad(3.5)
    ratio = d_dd[sel] / ((N - 1) * ac[1:-1][sel])
    assert np.allclose(ratio, 1.0, atol=0.02)  # O(rho^2) and O(Va t / r_a) terms
    # and eq. sm10: d' = -N Va d / r_a
    d_d = (d[2:] - d[:-2]) / (2 * dt)
    assert np.allclose(d_d[sel], (-N * 8.0 * d / ra)[1:-1][sel], rtol=0.02)


def test_servo_and_guidance_structure():
    """X_I of eq. state13: servos s^2 + 72.22 s + 2367 (paper), x1' = x2, Y_I of eq. yigc1."""
    A, B, trim = surrogate_model()
    m = build_igc_model(A, B, trim, nav_constant=3.0)
    assert m.A.shape == (15, 15) and m.B.shape == (15, 3) and m.C.shape == (7, 15)
    for pos, rate in ((XI.DE, XI.DE_DOT), (XI.DR, XI.DR_DOT)):
        blk = m.A[np.ix_([pos, rate], [pos, rate])]
        assert np.allclose(np.poly(blk), [1.0, SERVO_2ZWN, SERVO_WN2])
    assert m.A[XI.X1, XI.X2] == 1.0 and np.count_nonzero(m.A[XI.X1]) == 1
    assert np.allclose(m.A[:9, XI.DE], B[:, 0]) and np.allclose(m.A[:9, XI.DR], B[:, 1])
    assert np.allclose(m.B[:9, 2], B[:, 2])
    assert [int(np.argmax(m.C[i])) for i in range(7)] == [
        XI.Q, XI.THETA, XI.H, XI.P, XI.R, XI.PHI, XI.X1]
    assert YI.X1 == 6
    # 3 integrators (h, x1, x2) plus the airframe and servo poles (paper Table igcopen1)
    ev = np.linalg.eigvals(m.A)
    assert np.sum(np.abs(ev) < 1e-6) == 3


def test_guidance_row_matches_analytic_derivatives():
    """a_c = Va (psi' + beta') (eqs. acc12, psieq, betaeq): finite-difference row vs analytic."""
    A, B, trim = surrogate_model()
    sf = SideForceModel()
    m = build_igc_model(A, B, trim, nav_constant=3.0, guidance_sign=1.0)
    row = m.A[XI.X2] / 2.0  # (N - 1) = 2
    va = np.sqrt(trim.u**2 + trim.v**2 + trim.w**2)
    th, ph = trim.theta, trim.phi
    # q enters only psi-dot: d a_c / d q = Va sin(phi) sec(theta)
    assert row[XI.Q] == pytest.approx(va * np.sin(ph) / np.cos(th), rel=1e-6)
    # r: Va cos(phi) sec(theta) - u + (Y_a/m)_r
    qbar = 0.5 * sf.air_density * va**2
    ya_r = qbar * sf.wing_area * sf.cy_r * 0.5 * sf.span / va / sf.mass
    assert row[XI.R] == pytest.approx(va * np.cos(ph) / np.cos(th) - trim.u + ya_r, rel=1e-5)
    # rudder deflection: only through the side force
    assert row[XI.DR] == pytest.approx(qbar * sf.wing_area * sf.cy_dr / sf.mass, rel=1e-5)
    # altitude does not enter a_c
    assert row[XI.H] == 0.0
    # value at the trim: a_c = Va psi-dot + v-dot (coordinated, level)
    x9 = np.zeros(9)
    x9[[0, 1, 5]] = 8.0, 0.0, 0.0
    x9[7] = 0.5
    ac = lateral_acceleration(x9, 0.0, lambda x, d: 0.0)
    assert ac == pytest.approx(8.0 * 0.5 - 0.5 * 8.0 + 0.0 * GRAVITY)


def test_guidance_sign_flips_only_the_x2_row():
    """sigma = +1 (Theorem I as printed) vs -1 (physical kinematics): x2 row negated."""
    A, B, trim = surrogate_model()
    mp = build_igc_model(A, B, trim, guidance_sign=1.0)
    mn = build_igc_model(A, B, trim, guidance_sign=-1.0)
    assert np.allclose(mp.A[XI.X2], -mn.A[XI.X2])
    other = [i for i in range(15) if i != XI.X2]
    assert np.array_equal(mp.A[other], mn.A[other])
    with pytest.raises(ValueError):
        build_igc_model(A, B, trim, guidance_sign=0.5)
