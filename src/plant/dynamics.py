"""Nonlinear 6-DOF equations of motion of the 150 mm MAV.

Frames: flat-earth NED inertial frame; body axes FRD at the CG; 3-2-1 Euler angles.
Velocities u, v, w are the body velocity relative to NED, expressed in body axes; the
air-relative velocity subtracts the steady wind (relative to NED, expressed in NED).

Forces and moments (all in body axes, about the CG):
- aerodynamics: a coefficient build-up in alpha, beta, p, q, r, elevator and rudder, with a
  sigmoid blend to flat-plate lift/drag past stall (Beard & McLain, ch. 4);
- the fin as a component: local sideslip beta_f = beta + (p z_v - r l_v)/V - sigma_swirl
  in the slipstream's dynamic pressure, so its side force also rolls (z_v) and yaws (l_v);
- propulsion: thrust T (input, N) along a thrust line z_T below the CG, yawed by
  thrust_yaw; propeller speed from C_T(J); counter-torque -sense*Q about x from C_P(J);
  gyroscopic moment of the rotor h = sense*I_p*Omega along x: (0, -r h, q h);
- prop wash: the slipstream dynamic-pressure ratio from momentum theory,
  V_s^2 / V^2 = 1 + 2 T / (rho A_p V^2), scales the tail terms (pitch stiffness of the tail,
  pitch damping, elevator power) by eta_t = 1 + wash_tail (ratio - 1), the fin and rudder by
  eta_f = 1 + wash_fin (ratio - 1) and the wing lift by eta_w = 1 + wash_wing (ratio - 1);
  the slipstream swirl
  sigma_swirl = sense * swirl_gain * Q / (rho A_p V_s^2 R_p) is a sidewash at the fin.
These propeller effects are the longitudinal/lateral coupling the paper names.

Servos: delta'' = wn^2 (sat(delta_cmd) - delta) - 2 zeta wn delta' (paper: s^2 + 72.22 s + 2367).
Commands are saturated at the actuator limits; thrust acts without lag.

`derivatives(t, x, u, params)` is pure (no FMI) and uses scalar `math` for speed.
"""

from __future__ import annotations

import math

import numpy as np

from plant.params import PlantParams
from plant.state import N_STATES, I, S

__all__ = ["derivatives", "airframe_derivatives", "air_data", "forces_moments", "outputs",
           "saturate_inputs", "Inertia", "side_force_coefficient"]

_TWO_PI = 2.0 * math.pi


class Inertia:
    """Precomputed Gamma terms of the rotational equations (Beard & McLain eq. 3.13)."""

    __slots__ = ("ixx", "iyy", "izz", "ixz", "g1", "g2", "g3", "g4", "g5", "g6", "g7", "g8")

    def __init__(self, p: PlantParams):
        ixx, iyy, izz, ixz = p.inertia
        gam = ixx * izz - ixz * ixz
        self.ixx, self.iyy, self.izz, self.ixz = ixx, iyy, izz, ixz
        self.g1 = ixz * (ixx - iyy + izz) / gam
        self.g2 = (izz * (izz - iyy) + ixz * ixz) / gam
        self.g3 = izz / gam
        self.g4 = ixz / gam
        self.g5 = (izz - ixx) / iyy
        self.g6 = ixz / iyy
        self.g7 = ((ixx - iyy) * ixx + ixz * ixz) / gam
        self.g8 = ixx / gam


def _inertia(p: PlantParams) -> Inertia:
    """The Gamma terms of `p`, computed once and kept on the (frozen) parameter object."""
    try:
        return p.__dict__["_inertia"]
    except KeyError:
        inertia = Inertia(p)
        object.__setattr__(p, "_inertia", inertia)  # a cache, not a parameter
        return inertia


def _stall_blend(alpha: float, p: PlantParams) -> float:
    """Sigmoid sigma(alpha): 0 in the linear range, 1 past stall (Beard & McLain eq. 4.10)."""
    m, a0 = p.stall_sharpness, p.alpha_stall
    a1, a2 = -m * (alpha - a0), m * (alpha + a0)
    e1 = math.exp(a1 if a1 < 50.0 else 50.0)
    e2 = math.exp(a2 if a2 < 50.0 else 50.0)
    return (1.0 + e1 + e2) / ((1.0 + e1) * (1.0 + e2))


def air_data(u: float, v: float, w: float, phi: float, theta: float, psi: float,
             wn: float, we: float, wd: float) -> tuple[float, float, float, float, float, float]:
    """Air-relative body velocity and (Va [m/s], alpha [rad], beta [rad]).

    Returns (ur, vr, wr, Va, alpha, beta).
    """
    if wn != 0.0 or we != 0.0 or wd != 0.0:
        cf, sf = math.cos(phi), math.sin(phi)
        ct, st = math.cos(theta), math.sin(theta)
        cp, sp = math.cos(psi), math.sin(psi)
        u -= ct * cp * wn + ct * sp * we - st * wd
        v -= (sf * st * cp - cf * sp) * wn + (sf * st * sp + cf * cp) * we + sf * ct * wd
        w -= (cf * st * cp + sf * sp) * wn + (cf * st * sp - sf * cp) * we + cf * ct * wd
    va = math.sqrt(u * u + v * v + w * w)
    if va < 1e-6:
        return u, v, w, va, 0.0, 0.0
    sb = v / va
    return u, v, w, va, math.atan2(w, u), math.asin(sb if -1.0 < sb < 1.0 else (sb > 0) - (sb < 0))


def propeller(thrust: float, v_axial: float, p: PlantParams) -> tuple[float, float]:
    """Propeller speed and torque for a given thrust.

    C_T(J) = ct0 + ct1 J, J = V/(n D): T = rho D^4 (ct0 n^2 + ct1 (V/D) n) is solved for n
    [rev/s]; Q = rho n^2 D^5 C_P(J) / (2 pi) [N m]. Returns (Omega [rad/s], Q [N m]).
    """
    d = p.prop_diameter
    if v_axial < 0.0:
        v_axial = 0.0
    if thrust < 0.0:
        thrust = 0.0
    a = p.rho_air * d**4 * p.prop_ct0
    b = p.rho_air * d**3 * p.prop_ct1 * v_axial
    disc = b * b + 4.0 * a * thrust
    n = (-b + math.sqrt(disc if disc > 0.0 else 0.0)) / (2.0 * a)
    if n <= 1e-9:
        return 0.0, 0.0
    j = v_axial / (n * d)
    cp = p.prop_cp0 + p.prop_cp1 * j + p.prop_cp2 * j * j
    q = p.rho_air * n * n * d**5 * cp / _TWO_PI
    return _TWO_PI * n, q


def side_force_coefficient(beta: float, p_rate: float, r_rate: float, rudder: float,
                           va: float, thrust: float, p: PlantParams) -> float:
    """Total side-force coefficient C_y (paper eq. for Y_a = Qbar S C_y), fin included."""
    return forces_moments(va, 0.0, beta, p_rate, 0.0, r_rate, 0.0, rudder, thrust, p)[1] / (
        0.5 * p.rho_air * va * va * p.area)


def forces_moments(va: float, alpha: float, beta: float, p_rate: float, q_rate: float,
                   r_rate: float, elevator: float, rudder: float, thrust: float,
                   p: PlantParams) -> tuple[float, float, float, float, float, float]:
    """Aerodynamic + propulsive forces [N] and moments about the CG [N m], body axes.

    Returns (Fx, Fy, Fz, L, M, N, Omega) without gravity and without the gyroscopic term
    (that one needs the body rates and is added in the equations of motion); Omega is the
    rotor speed [rad/s].
    """
    b, c = p.span, p.chord
    qbar_s = 0.5 * p.rho_air * va * va * p.area
    inv2v = 0.5 / va if va > 1e-6 else 0.0
    ph, qh, rh = p_rate * b * inv2v, q_rate * c * inv2v, r_rate * b * inv2v

    # propeller and slipstream (momentum theory)
    ca, sa = math.cos(alpha), math.sin(alpha)
    cb, sb = math.cos(beta), math.sin(beta)
    omega, q_prop = propeller(thrust, va * ca * cb, p)
    disc = 0.25 * math.pi * p.prop_diameter**2
    if va > 1e-6:
        ratio = 1.0 + 2.0 * (thrust if thrust > 0.0 else 0.0) / (p.rho_air * disc * va * va)
    else:
        ratio = 1.0
    eta_t = 1.0 + p.wash_tail * (ratio - 1.0)
    eta_f = 1.0 + p.wash_fin * (ratio - 1.0)
    eta_w = 1.0 + p.wash_wing * (ratio - 1.0)
    swirl = (p.prop_sense * p.swirl_gain * q_prop
             / (p.rho_air * disc * ratio * va * va * 0.5 * p.prop_diameter)) if va > 1e-6 else 0.0

    # longitudinal
    cl_w = (p.CL0 + p.CL_alpha * alpha) * eta_w + p.CL_q * qh + p.CL_de * eta_t * elevator
    sig = _stall_blend(alpha, p)
    sgn = 1.0 if alpha >= 0.0 else -1.0
    cl = (1.0 - sig) * cl_w + sig * 2.0 * sgn * sa * sa * ca
    cd_lin = p.CD0 + p.CD_k * cl_w * cl_w + p.CD_beta * beta * beta
    cd = (1.0 - sig) * cd_lin + sig * (p.CD0 + 2.0 * sa * sa)
    cm = (p.Cm0 + p.Cm_alpha * alpha
          + eta_t * (p.Cm0_tail + p.Cm_alpha_tail * alpha + p.Cm_q * qh + p.Cm_de * elevator))

    # lateral: wing-body + fin in the slipstream
    beta_f = beta + (p_rate * p.fin_height - r_rate * p.fin_arm) * 2.0 * inv2v - swirl
    cy_fin = eta_f * (p.CY_beta_fin * beta_f + p.CY_dr * rudder)
    cy = p.CY_beta * beta + cy_fin
    cl_roll = p.Cl_beta * beta + p.Cl_p * ph + p.Cl_r * rh + cy_fin * p.fin_height / b
    cn = p.Cn_beta * beta + p.Cn_p * ph + p.Cn_r * rh - cy_fin * p.fin_arm / b

    ct_y, st_y = math.cos(p.thrust_yaw), math.sin(p.thrust_yaw)
    fx = qbar_s * (-cd * ca * cb + cl * sa) + thrust * ct_y
    fy = qbar_s * (-cd * sb + cy) + thrust * st_y
    fz = qbar_s * (-cd * sa * cb - cl * ca)
    l_mom = qbar_s * b * cl_roll - p.prop_sense * q_prop
    m_mom = qbar_s * c * cm + p.thrust_z * thrust * ct_y
    n_mom = qbar_s * b * cn + p.prop_x * thrust * st_y
    return fx, fy, fz, l_mom, m_mom, n_mom, omega


def airframe_derivatives(x, elevator: float, rudder: float, thrust: float,
                         wind: tuple[float, float, float], p: PlantParams) -> list[float]:
    """Time derivatives of the 12 rigid-body states for given surface positions and thrust.

    Returns the derivatives of [u, w, q, theta, h, v, p, r, phi, psi, north, east] (the
    first 12 slots of S), so the linearisation can use servo outputs as inputs (paper eq. 1).
    """
    # slots 0..9 are S.U, W, Q, THETA, H, V, P, R, PHI, PSI (plain unpacking: hot path)
    u, w, q, theta, _h, v, pr, r, phi, psi = x[0:10]
    _, _, _, va, alpha, beta = air_data(u, v, w, phi, theta, psi, wind[0], wind[1], wind[2])
    fx, fy, fz, l_mom, m_mom, n_mom, omega = forces_moments(va, alpha, beta, pr, q, r,
                                                            elevator, rudder, thrust, p)
    h_rotor = p.prop_sense * p.prop_inertia * omega
    m_mom -= r * h_rotor
    n_mom += q * h_rotor

    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    g, inv_m = p.g, 1.0 / p.mass
    du = r * v - q * w + fx * inv_m - g * st
    dv = pr * w - r * u + fy * inv_m + g * ct * sf
    dw = q * u - pr * v + fz * inv_m + g * ct * cf
    k = _inertia(p)
    dp = k.g1 * pr * q - k.g2 * q * r + k.g3 * l_mom + k.g4 * n_mom
    dq = k.g5 * pr * r - k.g6 * (pr * pr - r * r) + m_mom / k.iyy
    dr = k.g7 * pr * q - k.g1 * q * r + k.g4 * l_mom + k.g8 * n_mom
    qs_rc = q * sf + r * cf
    dphi = pr + qs_rc * st / ct
    dtheta = q * cf - r * sf
    dpsi = qs_rc / ct
    dn = ct * cp * u + (sf * st * cp - cf * sp) * v + (cf * st * cp + sf * sp) * w
    de = ct * sp * u + (sf * st * sp + cf * cp) * v + (cf * st * sp - sf * cp) * w
    dh = st * u - sf * ct * v - cf * ct * w
    return [du, dw, dq, dtheta, dh, dv, dp, dr, dphi, dpsi, dn, de]


def saturate_inputs(u, p: PlantParams) -> tuple[float, float, float]:
    """Commands clipped to the actuator limits: (elevator, rudder, thrust).

    u[0:3] are I.ELEVATOR_CMD, I.RUDDER_CMD, I.THRUST_CMD.
    """
    de, dr, th = u[0], u[1], u[2]
    lo, hi = p.elevator_min, p.elevator_max
    de = lo if de < lo else hi if de > hi else de
    lo, hi = p.rudder_min, p.rudder_max
    dr = lo if dr < lo else hi if dr > hi else dr
    lo, hi = p.thrust_min, p.thrust_max
    th = lo if th < lo else hi if th > hi else th
    return de, dr, th


def derivatives(t: float, x, u, params: PlantParams) -> np.ndarray:
    """xdot = f(t, x, u, params) for the 16-state plant (states S, inputs I).

    No direct feedthrough; commands are saturated at the actuator limits.
    """
    return np.array(derivatives_list(t, x, u, params))


def derivatives_list(t: float, x, u, p: PlantParams) -> list[float]:
    """As `derivatives`, returning a Python list (the integrator's fast path)."""
    de_cmd, dr_cmd, thrust = saturate_inputs(u, p)
    de, de_dot, dr, dr_dot = x[12:16]  # S.DE, S.DE_DOT, S.DR, S.DR_DOT
    out = airframe_derivatives(x, de, dr, thrust, u[3:6], p)  # I.WIND_N..I.WIND_D
    wn2, tzw = p.servo_wn2, p.servo_2zwn
    out += (de_dot, wn2 * (de_cmd - de) - tzw * de_dot, dr_dot, wn2 * (dr_cmd - dr) - tzw * dr_dot)
    return out


def outputs(x, u, params: PlantParams) -> dict[str, float]:
    """Air data and applied controls: airspeed [m/s], alpha, beta [rad], thrust [N]."""
    _, _, _, va, alpha, beta = air_data(x[S.U], x[S.V], x[S.W], x[S.PHI], x[S.THETA],
                                        x[S.PSI], u[I.WIND_N], u[I.WIND_E], u[I.WIND_D])
    _, _, thrust = saturate_inputs(u, params)
    return {"airspeed": va, "alpha": alpha, "beta": beta, "thrust": thrust}


assert N_STATES == 16 and (S.U, S.PSI, S.DE, S.DR_DOT) == (0, 9, 12, 15)
assert (I.ELEVATOR_CMD, I.THRUST_CMD, I.WIND_N, I.WIND_D) == (0, 2, 3, 5)
