"""The baseline law: separated guidance and control, one sample on Python floats.

Successive loop closure (Beard and McLain, *Small Unmanned Aircraft*, ch. 6), every loop a
SISO loop on one actuator, the outer loops' outputs the inner loops' references (README,
"Law", has the block diagram and the units):

lateral guidance -> bank command phi_c (rate limited, clipped to phi_trim +- phi_max)
    pn:  IGC mode: a = N Va0^2 d / max(r_a, r0)^2 (the IGC's PN, eq. gdlawf with its range
         scaling), phi_c = phi_trim + atan(a / g); roll-hold mode: phi_c = phi_ref;
    l1:  L1 (Park, Deyst, How 2004; ArduPilot AP_L1_Control): L1 = max(zeta T Vg / pi,
         L1_min), K = 4 zeta^2, eta = asin(clip(-e / L1, +-sin capture)) - chi_err (eta =
         rho once more than l1_past_time beyond the waypoint), a = K Vg^2 / L1 sin(eta)
         with eta clipped to +-pi/2, phi_c = phi_trim + atan(a / g);
bank through the rudder:
    rudder = rudder_trim + k_phi (phi_c - phi) + k_phi_i int(phi_c - phi)
             - k_yaw (r - (g / Va) sin(phi) cos(theta) - yaw_damper_trim);
energy (TECS-like, speed priority):
    e_h = clip(h_c - h, +-h_error_max) (h_c: h_ref rate limited), e_V = Va0 - Va,
    e_E = e_h + (Va0^2 - Va^2) / (2 g)                       (specific energy error, m)
    thrust = thrust_trim + k_energy e_E + k_energy_i int(e_E)            (throttle: altitude)
    theta_c = theta_trim - (k_speed e_V + k_speed_i int(e_V))            (pitch: airspeed)
    elevator = elevator_trim + LPF[k_theta (theta - theta_c) + k_q q
                                   + k_mix (thrust - thrust_trim)]       (+ the mix)

LPF: the first-order roll-off f_k = (1 - a) f_{k-1} + a x_k, a = 1 - exp(-w_f dt): it keeps
the pitch loop's gain off the 31 rad/s short period (README). Integrals: int_{k+1} =
int_k + dt e_k, the command at k uses int_k; an integral holds while its actuator is
saturated in the direction it would push (conditional integration). Saturation to the
command limits (the IGC's).

Arithmetic: each sample runs on Python floats in the order written (the state a tuple in
`LawState` slots, the inputs in `LawInput` slots), C-portable: no numpy.
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import NamedTuple

from mavigc.components.baseline.interface import DECLARATION
from mavigc.components.baseline.params import G0, BaselineParams
from mavigc.fmi.errors import InputError

__all__ = ["LawInput", "LawState", "N_STATE", "Law", "make_law", "initial", "step", "output",
           "pn_acceleration", "l1_acceleration", "yaw_damper_signal", "ModeError"]

#: slots of the law's inputs: the declared inputs in declaration order (units there)
LawInput = IntEnum("LawInput", {n.upper(): i for i, n in enumerate(DECLARATION.inputs)})


class LawState(IntEnum):
    """Slots of the law's state (a tuple)."""

    ELEVATOR = 0  # rad, held command
    RUDDER = 1  # rad
    THRUST = 2  # N
    INT_PHI = 3  # rad s, integral of phi_c - phi
    INT_SPEED = 4  # m, integral of Va0 - Va
    INT_ENERGY = 5  # m s, integral of the specific energy error
    ELEVATOR_LPF = 6  # rad, the rolled-off elevator deviation
    H_CMD = 7  # m, shaped altitude reference (NaN before the first sample)
    PHI_CMD = 8  # rad, bank command of the last sample (NaN before the first)
    LAST_ETA = 9  # rad, L1's eta of the last sample (0 before the first)


N_STATE = len(LawState)

_Q, _THETA, _H = int(LawInput.Q), int(LawInput.THETA), int(LawInput.H)
_R, _PHI, _VA = int(LawInput.R), int(LawInput.PHI), int(LawInput.AIRSPEED)
_VN, _VE = int(LawInput.GPS_V_NORTH), int(LawInput.GPS_V_EAST)
_D, _RHO, _RANGE = int(LawInput.MISS_DISTANCE), int(LawInput.RHO), int(LawInput.RANGE)
_MODE, _PHI_REF, _H_REF = int(LawInput.MODE), int(LawInput.PHI_REF), int(LawInput.H_REF)
_XT, _CHI_ERR = int(LawInput.CROSS_TRACK), int(LawInput.TRACK_ANGLE_ERROR)


class ModeError(InputError):
    """The supervisor's mode input is neither 0 (IGC) nor 1 (roll-hold)."""


class Law(NamedTuple):
    """The law's numbers as floats, with the derived constants (built once)."""

    p: BaselineParams
    l1: bool  # guidance: True L1, False PN
    alpha: float  # elevator roll-off coefficient 1 - exp(-w_f dt)
    k_l1: float  # 4 zeta^2
    sin_capture: float
    pn_gain: float  # N Va0^2 [m^2/s^2]
    dt: float  # sample period [s]


def make_law(p: BaselineParams, guidance: str, dt: float) -> Law:
    """The `Law` of parameters `p`, guidance "pn" or "l1", sample period dt [s]."""
    return Law(p, guidance == "l1", 1.0 - math.exp(-p.elevator_filter * dt),
               4.0 * p.l1_damping * p.l1_damping, math.sin(p.l1_capture),
               p.nav_constant * p.pn_airspeed * p.pn_airspeed, dt)


def initial(law: Law) -> tuple:
    """State before the first sample: the trim command held, integrals and roll-off 0."""
    p = law.p
    return (p.elevator_trim, p.rudder_trim, p.thrust_trim, 0.0, 0.0, 0.0, 0.0, math.nan,
            math.nan, 0.0)


def output(x: tuple) -> tuple:
    """The held command (elevator rad, rudder rad, thrust N)."""
    return x[0], x[1], x[2]


def pn_acceleration(d: float, range_: float, law: Law) -> float:
    """PN's lateral acceleration [m/s^2]: N Va0^2 d / max(r_a, r0)^2 (the IGC's: pure PN
    beyond r0, its gain held inside r0; r_a not finite: r0)."""
    r0 = law.p.reference_range
    r = range_ if (range_ == range_ and abs(range_) != math.inf) else r0
    r = r if r > r0 else r0
    return law.pn_gain * d / (r * r)


def l1_acceleration(cross_track: float, chi_err: float, rho: float, range_: float,
                    ground_speed: float, last_eta: float, law: Law) -> tuple[float, float]:
    """(a [m/s^2], eta [rad]): L1's lateral acceleration a = K Vg^2 / L1 sin(eta) and the
    eta kept for the next sample (before the +-pi/2 clip), ArduPilot's order."""
    p = law.p
    vg = ground_speed if ground_speed > p.ground_speed_min else p.ground_speed_min
    l1 = p.l1_damping * p.l1_period * vg / math.pi
    l1 = l1 if l1 > p.l1_min else p.l1_min
    to_go = range_ * math.cos(rho + chi_err)  # along the leg, to the waypoint
    if to_go < -vg * p.l1_past_time:
        eta = rho  # well past the waypoint: fly to it
    else:
        s = -cross_track / l1
        s = s if s < law.sin_capture else law.sin_capture
        s = s if s > -law.sin_capture else -law.sin_capture
        eta = math.asin(s) - chi_err
    limit = 0.9 * math.pi  # ArduPilot's _prevent_indecision: keep turning the same way
    if abs(eta) > limit and abs(last_eta) > limit and eta * last_eta < 0.0:
        eta = last_eta
    e = eta if eta < 0.5 * math.pi else 0.5 * math.pi
    e = e if e > -0.5 * math.pi else -0.5 * math.pi
    return law.k_l1 * vg * vg / l1 * math.sin(e), eta


def yaw_damper_signal(r: float, phi: float, theta: float, airspeed: float, law: Law) -> float:
    """r - (g / Va) sin(phi) cos(theta) - its trim value [rad/s]: the yaw rate not explained
    by a coordinated turn at this bank (Va at least airspeed_min)."""
    va = airspeed if airspeed > law.p.airspeed_min else law.p.airspeed_min
    return r - G0 / va * math.sin(phi) * math.cos(theta) - law.p.yaw_damper_trim


def _bank_command(u, x: tuple, law: Law) -> tuple[float, float]:
    """(phi_c [rad], eta [rad]): guidance, clip about the trim bank, rate limit."""
    p = law.p
    eta = x[LawState.LAST_ETA]
    if law.l1:
        vg = math.hypot(u[_VN], u[_VE])
        a, eta = l1_acceleration(u[_XT], u[_CHI_ERR], u[_RHO], u[_RANGE], vg, eta, law)
        phi = p.phi_trim + math.atan(a / G0)
    else:
        mode = u[_MODE]
        if mode == 1:
            phi = u[_PHI_REF]
        elif mode == 0:
            phi = p.phi_trim + math.atan(pn_acceleration(u[_D], u[_RANGE], law) / G0)
        else:
            raise ModeError(f"input 'mode' must be 0 (IGC) or 1 (roll-hold), got {mode!r}")
    lo, hi = p.phi_trim - p.phi_max, p.phi_trim + p.phi_max
    phi = lo if phi < lo else (hi if phi > hi else phi)
    last = x[LawState.PHI_CMD]
    if last != last:
        last = u[_PHI]  # the first sample: from the bank flown
    rate = p.bank_rate_max * law.dt
    if rate > 0.0:
        phi = last - rate if phi < last - rate else (last + rate if phi > last + rate else phi)
    return phi, eta


def _shaped_altitude(h_c: float, h: float, h_ref: float, law: Law) -> tuple[float, float]:
    """(h_c, the clipped altitude error): h_c moves towards h_ref at most climb_rate_max
    (starting at h), the error h_c - h is clipped to +-h_error_max."""
    p = law.p
    if h_c != h_c:
        h_c = h
    move = h_ref - h_c
    if p.climb_rate_max > 0.0:
        m = p.climb_rate_max * law.dt
        move = -m if move < -m else (m if move > m else move)
    h_c = h_c + move
    e = h_c - h
    if p.h_error_max > 0.0:
        e = -p.h_error_max if e < -p.h_error_max else (p.h_error_max if e > p.h_error_max
                                                        else e)
    return h_c, e


def _clip(v: float, lo: float, hi: float) -> float:
    """v clipped to [lo, hi]; a NaN passes through (the plant's finiteness check names it)."""
    v = v if (v > lo or v != v) else lo
    return v if (v < hi or v != v) else hi


def _integrate(z: float, e: float, dt: float, raw: float, lo: float, hi: float) -> float:
    """z + dt e, unless the command `raw` it raises is already above `hi` and e > 0, or below
    `lo` and e < 0 (conditional integration; every integral raises its command)."""
    if (raw >= hi and e > 0.0) or (raw <= lo and e < 0.0):
        return z
    return z + dt * e


def step(t: float, x: tuple, u, law: Law) -> tuple:
    """One sample at t [s] with the inputs u (`LawInput` slots): the next state, whose first
    three slots are the command held from t."""
    p, dt = law.p, law.dt
    va = u[_VA]
    # energy: throttle holds the altitude (total energy), pitch the airspeed
    h_c, e_h = _shaped_altitude(x[LawState.H_CMD], u[_H], u[_H_REF], law)
    e_v = p.airspeed - va
    e_e = e_h + (p.airspeed * p.airspeed - va * va) / (2.0 * G0)
    thrust_raw = p.thrust_trim + p.k_energy * e_e + p.k_energy_i * x[LawState.INT_ENERGY]
    thrust = _clip(thrust_raw, p.thrust_min, p.thrust_max)
    theta_dev = -(p.k_speed * e_v + p.k_speed_i * x[LawState.INT_SPEED])
    theta_dev = _clip(theta_dev, -p.theta_c_max, p.theta_c_max)
    theta_c = p.theta_trim + theta_dev
    elev_dev = (p.k_theta * (u[_THETA] - theta_c) + p.k_q * u[_Q]
                + p.k_mix * (thrust - p.thrust_trim))
    lpf = (1.0 - law.alpha) * x[LawState.ELEVATOR_LPF] + law.alpha * elev_dev
    elev_raw = p.elevator_trim + lpf
    # lateral: guidance -> bank command -> rudder, with the yaw damper
    phi_c, eta = _bank_command(u, x, law)
    e_phi = phi_c - u[_PHI]
    yd = yaw_damper_signal(u[_R], u[_PHI], u[_THETA], va, law)
    rud_raw = (p.rudder_trim + p.k_phi * e_phi + p.k_phi_i * x[LawState.INT_PHI]
               - p.k_yaw * yd)
    # integrals (conditional): the speed integral lowers theta_c, i.e. raises the elevator
    held = theta_dev <= -p.theta_c_max or theta_dev >= p.theta_c_max
    int_v = x[LawState.INT_SPEED] if held else _integrate(
        x[LawState.INT_SPEED], e_v, dt, elev_raw, p.elevator_min, p.elevator_max)
    return (_clip(elev_raw, p.elevator_min, p.elevator_max),
            _clip(rud_raw, p.rudder_min, p.rudder_max), thrust,
            _integrate(x[LawState.INT_PHI], e_phi, dt, rud_raw, p.rudder_min, p.rudder_max),
            int_v,
            _integrate(x[LawState.INT_ENERGY], e_e, dt, thrust_raw, p.thrust_min,
                       p.thrust_max),
            lpf, h_c, phi_c, eta)
