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

The hot path is `Compiled` (scalar `math` closures, one per parameter set; `plant.kernel`
translates them to C); `derivatives(t, x, u, params)` is its pure python-control-style
wrapper (no FMI).
"""

from __future__ import annotations

import math

import numpy as np

from plant.params import PlantParams
from plant.state import N_STATES, I, S

__all__ = ["derivatives", "airframe_derivatives", "air_data",
           "forces_moments", "saturate_inputs", "at_limits", "Inertia",
           "side_force_coefficient", "compiled"]

_TWO_PI = 2.0 * math.pi


class Inertia:
    """Precomputed Gamma terms of the rotational equations (Beard & McLain eq. 3.13)."""

    __slots__ = ("iyy", "g1", "g2", "g3", "g4", "g5", "g6", "g7", "g8")

    def __init__(self, p: PlantParams):
        ixx, iyy, izz, ixz = p.inertia
        gam = ixx * izz - ixz * ixz
        self.iyy = iyy  # kg m^2
        self.g1 = ixz * (ixx - iyy + izz) / gam
        self.g2 = (izz * (izz - iyy) + ixz * ixz) / gam
        self.g3 = izz / gam
        self.g4 = ixz / gam
        self.g5 = (izz - ixx) / iyy
        self.g6 = ixz / iyy
        self.g7 = ((ixx - iyy) * ixx + ixz * ixz) / gam
        self.g8 = ixx / gam


def air_data(u: float, v: float, w: float, phi: float, theta: float, psi: float,
             wn: float, we: float, wd: float) -> tuple[float, float, float, float, float, float]:
    """Air-relative body velocity and (Va [m/s], alpha [rad], beta [rad]).

    u, v, w: body velocity relative to NED, expressed in body axes [m/s]; phi, theta, psi:
    3-2-1 Euler angles [rad]; wn, we, wd: steady wind relative to NED, expressed in NED
    [m/s]. The same arithmetic as the start of `Compiled.rhs` (which stays self-contained
    for the C translation).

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


class Compiled:
    """The model for one parameter set, constants folded into two closures (the hot path).

    `fm(va, alpha, beta, p, q, r, elevator, rudder, thrust)` -> (Fx, Fy, Fz, L, M, N, Omega):
    aerodynamic + propulsive forces [N] and moments about the CG [N m] in body axes, without
    gravity and the gyroscopic term; Omega the rotor speed [rad/s].
    `rhs(*x16, de_cmd, dr_cmd, thrust, wn, we, wd)` -> the 16 state derivatives (commands
    already saturated, wind relative to NED expressed in NED [m/s]).
    """

    __slots__ = ("fm", "rhs")

    def __init__(self, p: PlantParams):
        k = Inertia(p)
        cos, sin, sqrt, exp, atan2, asin = (math.cos, math.sin, math.sqrt, math.exp,
                                            math.atan2, math.asin)
        # propeller: T = rho D^4 (ct0 n^2 + ct1 (V/D) n) -> n [rev/s]; Q = rho n^2 D^5 C_P/2pi
        d = p.prop_diameter
        a_prop = p.rho_air * d**4 * p.prop_ct0
        b_prop = p.rho_air * d**3 * p.prop_ct1
        two_a, four_a = 2.0 * a_prop, 4.0 * a_prop
        rho, d5 = p.rho_air, d**5
        cp0, cp1, cp2 = p.prop_cp0, p.prop_cp1, p.prop_cp2
        # slipstream: Vs^2/V^2 = 1 + 2 T/(rho A_p V^2); swirl = sense k Q/(rho A_p Vs^2 D/2)
        disc = 0.25 * math.pi * d**2
        swirl_c = p.prop_sense * p.swirl_gain
        wt, wf, ww = p.wash_tail, p.wash_fin, p.wash_wing
        area = p.area
        b, c = p.span, p.chord
        zv, lv = p.fin_height, p.fin_arm
        ms, a0 = p.stall_sharpness, p.alpha_stall
        ct_y, st_y = math.cos(p.thrust_yaw), math.sin(p.thrust_yaw)
        sense, tz, px = p.prop_sense, p.thrust_z, p.prop_x
        (CL0, CLa, CLq, CLde, CD0, CDk, CDb, Cm0, Cma, Cm0t, Cmat, Cmq, Cmde, CYb, CYbf, CYdr,
         Clb, Clp, Clr, Cnb, Cnp, Cnr) = (
            p.CL0, p.CL_alpha, p.CL_q, p.CL_de, p.CD0, p.CD_k, p.CD_beta, p.Cm0, p.Cm_alpha,
            p.Cm0_tail, p.Cm_alpha_tail, p.Cm_q, p.Cm_de, p.CY_beta, p.CY_beta_fin, p.CY_dr,
            p.Cl_beta, p.Cl_p, p.Cl_r, p.Cn_beta, p.Cn_p, p.Cn_r)

        def rotor(th, vax):
            """Propeller speed n [rev/s] for thrust th >= 0 [N] at axial speed vax >= 0."""
            bb = b_prop * vax
            dsc = bb * bb + four_a * th
            return (-bb + sqrt(dsc if dsc > 0.0 else 0.0)) / two_a

        def fm(va, alpha, beta, pr, q, r, de, dr, thrust):
            # (expressions keep one operation order, so results do not move with refactoring)
            qs = 0.5 * rho * va * va * area
            inv2v = 0.5 / va if va > 1e-6 else 0.0
            ph, qh, rh = pr * b * inv2v, q * c * inv2v, r * b * inv2v
            ca, sa = cos(alpha), sin(alpha)
            cb, sbeta = cos(beta), sin(beta)
            # propeller speed and torque
            vax = va * ca * cb
            if vax < 0.0:
                vax = 0.0
            th = thrust if thrust > 0.0 else 0.0
            n = rotor(th, vax)
            if n <= 1e-9:
                n = q_prop = 0.0
            else:
                j = vax / (n * d)
                q_prop = rho * n * n * d5 * (cp0 + cp1 * j + cp2 * j * j) / _TWO_PI
            # prop wash on tail, fin, wing; swirl at the fin
            if va > 1e-6:
                ratio = 1.0 + 2.0 * th / (rho * disc * va * va)
                swirl = swirl_c * q_prop / (rho * disc * ratio * va * va * 0.5 * d)
            else:
                ratio, swirl = 1.0, 0.0
            rm1 = ratio - 1.0
            eta_t, eta_f, eta_w = 1.0 + wt * rm1, 1.0 + wf * rm1, 1.0 + ww * rm1
            # longitudinal, with the stall blend sigma (Beard & McLain eq. 4.10)
            cl_w = (CL0 + CLa * alpha) * eta_w + CLq * qh + CLde * eta_t * de
            a1, a2 = -ms * (alpha - a0), ms * (alpha + a0)
            e1 = exp(a1 if a1 < 50.0 else 50.0)
            e2 = exp(a2 if a2 < 50.0 else 50.0)
            sig = (1.0 + e1 + e2) / ((1.0 + e1) * (1.0 + e2))
            cl = (1.0 - sig) * cl_w + sig * 2.0 * (1.0 if alpha >= 0.0 else -1.0) * sa * sa * ca
            cd = ((1.0 - sig) * (CD0 + CDk * cl_w * cl_w + CDb * beta * beta)
                  + sig * (CD0 + 2.0 * sa * sa))
            cm = Cm0 + Cma * alpha + eta_t * (Cm0t + Cmat * alpha + Cmq * qh + Cmde * de)
            # lateral: wing-body + the fin in the slipstream
            beta_f = beta + (pr * zv - r * lv) * 2.0 * inv2v - swirl
            cy_fin = eta_f * (CYbf * beta_f + CYdr * dr)
            cy = CYb * beta + cy_fin
            cl_roll = Clb * beta + Clp * ph + Clr * rh + cy_fin * zv / b
            cn = Cnb * beta + Cnp * ph + Cnr * rh - cy_fin * lv / b
            return (qs * (-cd * ca * cb + cl * sa) + thrust * ct_y,
                    qs * (-cd * sbeta + cy) + thrust * st_y,
                    qs * (-cd * sa * cb - cl * ca),
                    qs * b * cl_roll - sense * q_prop - tz * thrust * st_y,
                    qs * c * cm + tz * thrust * ct_y,
                    qs * b * cn + px * thrust * st_y,
                    _TWO_PI * n)

        g, inv_m = p.g, 1.0 / p.mass
        h_rot_c = p.prop_sense * p.prop_inertia
        g1, g2, g3, g4, g5, g6, g7, g8 = k.g1, k.g2, k.g3, k.g4, k.g5, k.g6, k.g7, k.g8
        iyy = k.iyy
        wn2, tzw = p.servo_wn2, p.servo_2zwn

        def rhs(u, w, q, theta, h, v, pr, r, phi, psi, north, east, de, de_dot, dr, dr_dot,
                de_cmd, dr_cmd, thrust, wn, we, wd):
            cf, sf = cos(phi), sin(phi)
            ct, st = cos(theta), sin(theta)
            cp, sp = cos(psi), sin(psi)
            ur, vr, wr = u, v, w
            if wn != 0.0 or we != 0.0 or wd != 0.0:
                ur -= ct * cp * wn + ct * sp * we - st * wd
                vr -= (sf * st * cp - cf * sp) * wn + (sf * st * sp + cf * cp) * we + sf * ct * wd
                wr -= (cf * st * cp + sf * sp) * wn + (cf * st * sp - sf * cp) * we + cf * ct * wd
            va = sqrt(ur * ur + vr * vr + wr * wr)
            if va < 1e-6:
                alpha = beta = 0.0
            else:
                alpha = atan2(wr, ur)
                sb = vr / va
                beta = asin(sb if -1.0 < sb < 1.0 else (sb > 0) - (sb < 0))
            fx, fy, fz, l_m, m_m, n_m, _ = fm(va, alpha, beta, pr, q, r, de, dr, thrust)
            # rotor momentum along body x, gyroscopic moment (0, -r h, q h). Its speed is
            # solved at the axial air speed u_r (= Va cos(alpha) cos(beta) up to round-off,
            # which fm uses for the torque): the calibration sits in a flat valley that
            # round-off moves, and this keeps `python -m plant.calibrate` reproducing
            # data/mav150.toml exactly (see README, Calibration).
            n = rotor(thrust if thrust > 0.0 else 0.0, ur if ur > 0.0 else 0.0)
            h_rot = h_rot_c * (_TWO_PI * n) if n > 1e-9 else 0.0
            m_m -= r * h_rot
            n_m += q * h_rot
            qs_rc = q * sf + r * cf
            return (r * v - q * w + fx * inv_m - g * st,
                    q * u - pr * v + fz * inv_m + g * ct * cf,
                    g5 * pr * r - g6 * (pr * pr - r * r) + m_m / iyy,
                    q * cf - r * sf,
                    st * u - sf * ct * v - cf * ct * w,
                    pr * w - r * u + fy * inv_m + g * ct * sf,
                    g1 * pr * q - g2 * q * r + g3 * l_m + g4 * n_m,
                    g7 * pr * q - g1 * q * r + g4 * l_m + g8 * n_m,
                    pr + qs_rc * st / ct,
                    qs_rc / ct,
                    ct * cp * u + (sf * st * cp - cf * sp) * v + (cf * st * cp + sf * sp) * w,
                    ct * sp * u + (sf * st * sp + cf * cp) * v + (cf * st * sp - sf * cp) * w,
                    de_dot, wn2 * (de_cmd - de) - tzw * de_dot,
                    dr_dot, wn2 * (dr_cmd - dr) - tzw * dr_dot)

        self.fm, self.rhs = fm, rhs


def compiled(p: PlantParams) -> Compiled:
    """The compiled model of `p`, built once and kept on the (frozen) parameter object."""
    return p.derived("_compiled", Compiled)


def forces_moments(va: float, alpha: float, beta: float, p_rate: float, q_rate: float,
                   r_rate: float, elevator: float, rudder: float, thrust: float,
                   p: PlantParams) -> tuple[float, float, float, float, float, float, float]:
    """Aerodynamic + propulsive forces [N] and moments about the CG [N m], body axes.

    Returns (Fx, Fy, Fz, L, M, N, Omega) without gravity and without the gyroscopic term
    (that one needs the body rates and is added in the equations of motion); Omega is the
    rotor speed [rad/s].
    """
    return compiled(p).fm(va, alpha, beta, p_rate, q_rate, r_rate, elevator, rudder, thrust)


def side_force_coefficient(beta: float, p_rate: float, r_rate: float, rudder: float,
                           va: float, thrust: float, p: PlantParams) -> float:
    """Total side-force coefficient C_y (paper eq. for Y_a = Qbar S C_y), fin included; the
    side component of a yawed thrust line counts in (it enters beta-dot the same way)."""
    fy = forces_moments(va, 0.0, beta, p_rate, 0.0, r_rate, 0.0, rudder, thrust, p)[1]
    return fy / (0.5 * p.rho_air * va * va * p.area)


def airframe_derivatives(x, elevator: float, rudder: float, thrust: float,
                         wind: tuple[float, float, float], p: PlantParams) -> list[float]:
    """Time derivatives of the 12 rigid-body states for given surface positions and thrust.

    Returns the derivatives of [u, w, q, theta, h, v, p, r, phi, psi, north, east] (the
    first 12 slots of S), so the linearisation can use servo outputs as inputs (paper eq. 1).
    """
    d = compiled(p).rhs(*x[0:12], elevator, 0.0, rudder, 0.0, 0.0, 0.0, thrust,
                        wind[0], wind[1], wind[2])
    return list(d[0:12])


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


def at_limits(u, p: PlantParams) -> tuple[bool, bool, bool]:
    """Whether the elevator, rudder and thrust commands are at or beyond their limits (a
    controller that clips its own command sits exactly on the limit while saturated)."""
    return (not p.elevator_min < u[0] < p.elevator_max,
            not p.rudder_min < u[1] < p.rudder_max,
            not p.thrust_min < u[2] < p.thrust_max)


def derivatives(t: float, x, u, params: PlantParams) -> np.ndarray:
    """xdot = f(t, x, u, params) for the 16-state plant (states S, inputs I).

    No direct feedthrough; commands are saturated at the actuator limits.
    """
    de_cmd, dr_cmd, thrust = saturate_inputs(u, params)
    return np.array(compiled(params).rhs(*x, de_cmd, dr_cmd, thrust, u[3], u[4], u[5]))


assert N_STATES == 16 and (S.U, S.PSI, S.DE, S.DR_DOT) == (0, 9, 12, 15)
assert (I.ELEVATOR_CMD, I.THRUST_CMD, I.WIND_N, I.WIND_D) == (0, 2, 3, 5)
