"""Named slots of the plant's state and input vectors.

Frames: flat-earth NED (north, east, down) inertial frame; body axes FRD (x forward,
y right wing, z down) with origin at the centre of gravity; 3-2-1 Euler angles
(psi, theta, phi) of the body relative to NED.

The first nine states are the paper's X of eq. (1), in the paper's order
[u, w, q, theta, h, v, p, r, phi]; the remaining ones complete the nonlinear model.
"""

from __future__ import annotations

from enum import IntEnum

__all__ = ["S", "I", "STATE_UNITS", "INPUT_UNITS", "PAPER_STATES", "N_STATES", "N_INPUTS"]


class S(IntEnum):
    """State slots (units in STATE_UNITS)."""

    U = 0  # body-x velocity relative to NED, expressed in body axes [m/s]
    W = 1  # body-z velocity relative to NED, expressed in body axes [m/s]
    Q = 2  # pitch rate, body relative to NED, expressed in body axes [rad/s]
    THETA = 3  # pitch angle (3-2-1 Euler) [rad]
    H = 4  # altitude = -down [m]
    V = 5  # body-y velocity relative to NED, expressed in body axes [m/s]
    P = 6  # roll rate [rad/s]
    R = 7  # yaw rate [rad/s]
    PHI = 8  # roll angle (3-2-1 Euler) [rad]
    PSI = 9  # heading/yaw angle (3-2-1 Euler), clockwise from north [rad]
    NORTH = 10  # position north of home, NED [m]
    EAST = 11  # position east of home, NED [m]
    DE = 12  # elevator servo position [rad]
    DE_DOT = 13  # elevator servo rate [rad/s]
    DR = 14  # rudder servo position [rad] (positive yaws the nose right)
    DR_DOT = 15  # rudder servo rate [rad/s]


class I(IntEnum):
    """Input slots."""

    ELEVATOR_CMD = 0  # elevator servo command [rad]
    RUDDER_CMD = 1  # rudder servo command [rad]
    THRUST_CMD = 2  # thrust command [N]
    WIND_N = 3  # steady wind velocity, relative to NED, expressed in NED [m/s]
    WIND_E = 4
    WIND_D = 5


N_STATES = len(S)
N_INPUTS = len(I)

STATE_UNITS = {
    S.U: "m/s", S.W: "m/s", S.Q: "rad/s", S.THETA: "rad", S.H: "m", S.V: "m/s",
    S.P: "rad/s", S.R: "rad/s", S.PHI: "rad", S.PSI: "rad", S.NORTH: "m", S.EAST: "m",
    S.DE: "rad", S.DE_DOT: "rad/s", S.DR: "rad", S.DR_DOT: "rad/s",
}
INPUT_UNITS = {
    I.ELEVATOR_CMD: "rad", I.RUDDER_CMD: "rad", I.THRUST_CMD: "N",
    I.WIND_N: "m/s", I.WIND_E: "m/s", I.WIND_D: "m/s",
}

#: The paper's linear state X of eq. (1), in order.
PAPER_STATES = (S.U, S.W, S.Q, S.THETA, S.H, S.V, S.P, S.R, S.PHI)
