"""A surrogate 9-state coupled MAV model for developing the controller before the plant exists.

TEST-ONLY. Its stability derivatives are fitted so that the open-loop modes are roughly the
paper's Table "Poles of linear state space model - IGC framework": short period 35.6 rad/s
zeta 0.285, phugoid 1.15 rad/s zeta 0.219, Dutch roll 30 rad/s zeta 0.34 (paper: 43.8, brief:
20-44), roll subsidence -2.44, spiral +1.51 (unstable), altitude integrator at 0.
"""

from __future__ import annotations

import functools

import numpy as np
from scipy.optimize import least_squares

from mavigc.components.igc.igc_model import GRAVITY, TrimPoint

TARGET = {
    "short_period": (35.6, 0.285),
    "phugoid": (1.15, 0.219),
    "dutch_roll": (30.0, 0.34),
    "roll": -2.44,
    "spiral": 1.51,
}


def _pair(wn, z):
    return [complex(-z * wn, wn * np.sqrt(1 - z * z)), complex(-z * wn, -wn * np.sqrt(1 - z * z))]


def target_poles():
    t = TARGET
    return np.array(
        _pair(*t["short_period"]) + _pair(*t["phugoid"]) + _pair(*t["dutch_roll"])
        + [t["roll"], t["spiral"], 0.0]
    )


def surrogate_trim(turn_rate=0.8, climb_rate=1.0, airspeed=8.0) -> TrimPoint:
    """Paper-like trim: u, v, w from the paper's Table of initial conditions."""
    theta = 0.2304
    phi = float(np.arctan(airspeed * turn_rate / GRAVITY))
    return TrimPoint(
        airspeed=airspeed, turn_rate=turn_rate, climb_rate=climb_rate,
        u=7.78, v=-0.43, w=1.81,
        p=-turn_rate * np.sin(theta),
        q=turn_rate * np.sin(phi) * np.cos(theta),
        r=turn_rate * np.cos(phi) * np.cos(theta),
        theta=theta, phi=phi, h=20.0,
        elevator=-0.2592, rudder=0.1255, thrust=0.231,
    )


def _assemble(k, trim: TrimPoint):
    Xu, Xw, Zu, Zw, Mu, Mw, Mq, Yv, Lv, Lp, Lr, Nv, Np, Nr = k
    g = GRAVITY
    U0, W0, th = trim.u, trim.w, trim.theta
    A = np.zeros((9, 9))
    # longitudinal [u w q theta h]
    A[0, :4] = [Xu, Xw, -W0, -g * np.cos(th)]
    A[1, :4] = [Zu, Zw, U0, -g * np.sin(th)]
    A[2, :4] = [Mu, Mw, Mq, 0.0]
    A[3, 2] = 1.0
    A[4, :4] = [np.sin(th), -np.cos(th), 0.0, U0 * np.cos(th) + W0 * np.sin(th)]
    # lateral [v p r phi]
    A[5, 5:9] = [Yv, W0, -U0, g * np.cos(th)]
    A[6, 5:9] = [Lv, Lp, Lr, 0.0]
    A[7, 5:9] = [Nv, Np, Nr, 0.0]
    A[8, 6:8] = [1.0, np.tan(th)]
    # coupling (gyroscopic / propeller torque and turn kinematics), fixed small terms
    A[2, 6] += 0.8
    A[2, 7] += -0.6
    A[6, 2] += -1.5
    A[7, 2] += 2.0
    A[6, 1] += 1.2
    A[7, 0] += 0.4
    A[1, 5] += -trim.p
    A[5, 1] += trim.p
    A[0, 5] += trim.r
    A[5, 0] += -trim.r
    return A


@functools.lru_cache(maxsize=4)
def _fit(turn_rate, climb_rate, airspeed):
    trim = surrogate_trim(turn_rate, climb_rate, airspeed)
    k0 = np.array([-0.5, 0.5, -1.1, -8.0, 0.5, -146.0, -12.3, -1.0, -40.0, -10.0, 5.0, 112.0, -2.0,
                   -4.0])
    target = np.real(np.poly(target_poles()))
    scale = np.maximum(np.abs(target), 1.0)

    def res(k):
        c = np.poly(_assemble(k, trim))
        return np.concatenate([(c - target) / scale, 1e-3 * (k - k0) / np.maximum(abs(k0), 1)])

    sol = least_squares(res, k0, x_scale=np.maximum(abs(k0), 1.0), max_nfev=4000)
    return tuple(sol.x)


def surrogate_model(turn_rate=0.8, climb_rate=1.0, airspeed=8.0):
    """Return (A 9x9, B 9x3, TrimPoint) of the surrogate coupled MAV."""
    trim = surrogate_trim(turn_rate, climb_rate, airspeed)
    A = _assemble(np.array(_fit(turn_rate, climb_rate, airspeed)), trim)
    B = np.zeros((9, 3))
    B[0, 2] = 1.0 / 0.053  # thrust / mass
    B[1, 0] = -6.0  # Z_de
    B[2, 0] = -320.0  # M_de (trailing edge down pitches nose down)
    B[2, 2] = 3.0
    B[5, 1] = 2.0  # Y_dr
    B[6, 1] = 40.0  # L_dr
    B[7, 1] = 180.0  # N_dr: positive rudder yaws nose right
    return A, B, trim


def test_surrogate_has_paper_like_modes():
    """The fitted surrogate reproduces the target open-loop poles (paper Table igcopen1)."""
    A, _, _ = surrogate_model()
    ev = np.sort_complex(np.linalg.eigvals(A))
    tp = np.sort_complex(target_poles())
    assert np.allclose(ev, tp, atol=0.05 * np.abs(tp).max() / 10)
