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

The equations are plain functions of a constants record (`Constants`, the parameters
folded once per `PlantParams`, `constants(p)`): `rhs(k, x, inputs)` and what it calls
(`loads`, `rotor`, `air_angles`); rhs reads the state and the inputs by the slot names of
`plant.state.S` and `I` and returns `d_<slot>` in slot order. They are the Python stepper
(`plant.integrate.rk4`) as written, and `plant.kernel` translates the same functions to C,
so the physics is edited here only (the translatable subset: `plant.kernel`).
`derivatives(t, x, u, params)` is the python-control-style wrapper (no FMI).
"""

from __future__ import annotations

from dataclasses import fields, make_dataclass
from math import asin, atan2, cos, exp, pi, sin, sqrt

import numpy as np

from mavigc.components.plant.params import ParamsCache, PlantParams

__all__ = ["Constants", "constants", "rotor", "air_angles", "loads", "rhs", "derivatives",
           "airframe_derivatives", "air_data", "forces_moments", "saturate_inputs",
           "at_limits", "side_force_coefficient"]

_TWO_PI = 2.0 * pi


#: the parameters the equations do not read: folded into `_DERIVED`, or the actuator
#: limits (`saturate_inputs` reads them from the PlantParams)
_NOT_READ = frozenset({"mass", "s_xx", "s_yy", "s_zz", "s_xz", "prop_ct0", "prop_ct1",
                       "prop_inertia", "thrust_yaw", "swirl_gain", "elevator_min",
                       "elevator_max", "rudder_min", "rudder_max", "thrust_min", "thrust_max"})
#: the constants folded from the parameters (`_fold`), SI units
_DERIVED = (
    "inv_mass",  # 1/m [1/kg]
    "Iyy",  # [kg m^2]
    "G1", "G2", "G3", "G4", "G5", "G6", "G7", "G8",  # Gamma terms (Beard & McLain eq. 3.13)
    "area",  # wing area S = b c [m^2]
    "prop_d5",  # D^5 [m^5]
    # propeller: T = rho D^4 (ct0 n^2 + ct1 (V/D) n) = a n^2 + b V n -> n [rev/s]
    "rotor_b",  # rho D^3 ct1 [kg]
    "rotor_2a",  # 2 rho D^4 ct0 [kg m]
    "rotor_4a",  # 4 rho D^4 ct0 [kg m]
    "rotor_momentum",  # sense I_p [kg m^2]: h = rotor_momentum * Omega
    "thrust_cos", "thrust_sin",  # cos, sin(thrust_yaw)
    # slipstream: Vs^2/V^2 = 1 + 2 T/(rho A_p V^2); swirl = sense k Q/(rho A_p Vs^2 D/2)
    "disc_area",  # A_p = pi D^2 / 4 [m^2]
    "swirl",  # sense * swirl_gain
)
Constants = make_dataclass(
    "Constants",
    [(f.name, float) for f in fields(PlantParams) if f.name not in _NOT_READ]
    + [(name, float) for name in _DERIVED],
    frozen=True, slots=True)
Constants.__module__ = __name__  # (make_dataclass's module= is Python 3.12)
Constants.__doc__ = """The constants of the equations for one parameter set (SI units), folded once.

The `PlantParams` fields the equations read (all but `_NOT_READ`), in their order, then
`_DERIVED` (`constants`). The field order is the order of the constant array of the C
kernel."""


def _fold(p: PlantParams) -> Constants:
    """The `Constants` of `p`: the parameters the equations read and the products folded
    from them (each in one fixed operation order: the results are the data's)."""
    ixx, iyy, izz, ixz = p.inertia
    gam = ixx * izz - ixz * ixz
    d = p.prop_diameter
    a_prop = p.rho_air * d**4 * p.prop_ct0
    direct = {name: getattr(p, name) for name in Constants.__dataclass_fields__
              if hasattr(p, name)}
    return Constants(**direct, inv_mass=1.0 / p.mass, Iyy=iyy,
                     G1=ixz * (ixx - iyy + izz) / gam,
                     G2=(izz * (izz - iyy) + ixz * ixz) / gam,
                     G3=izz / gam, G4=ixz / gam, G5=(izz - ixx) / iyy, G6=ixz / iyy,
                     G7=((ixx - iyy) * ixx + ixz * ixz) / gam, G8=ixx / gam,
                     prop_d5=d**5, rotor_b=p.rho_air * d**3 * p.prop_ct1,
                     rotor_2a=2.0 * a_prop, rotor_4a=4.0 * a_prop,
                     rotor_momentum=p.prop_sense * p.prop_inertia,
                     thrust_cos=cos(p.thrust_yaw), thrust_sin=sin(p.thrust_yaw),
                     disc_area=0.25 * pi * d**2, swirl=p.prop_sense * p.swirl_gain)


#: `constants(p)`: the `Constants` of `p`, built once per parameter object (a cache apart
#: from the frozen PlantParams, dropped with it)
constants = ParamsCache(_fold)


# ------------------------------------------------------------------ the equations
# Plain functions over the constants record `k` and scalars: the Python stepper runs them,
# plant.kernel translates them to C. Expressions keep one operation order, so results do
# not move with refactoring (the calibration sits in a flat valley, plant/README.md).

def rotor(k, thrust, vax):
    """Propeller speed n [rev/s] for thrust >= 0 [N] at axial air speed vax >= 0 [m/s]."""
    bb = k.rotor_b * vax
    dsc = bb * bb + k.rotor_4a * thrust
    return (-bb + sqrt(dsc if dsc > 0.0 else 0.0)) / k.rotor_2a


def air_angles(ur, vr, wr):
    """(Va [m/s], alpha, beta [rad]) of the air-relative body velocity (ur, vr, wr)."""
    va = sqrt(ur * ur + vr * vr + wr * wr)
    if va < 1e-6:
        return va, 0.0, 0.0
    sb = vr / va
    return va, atan2(wr, ur), asin(sb if -1.0 < sb < 1.0 else (sb > 0) - (sb < 0))


def loads(k, va, alpha, beta, p, q, r, de, dr, thrust):
    """Aerodynamic + propulsive forces [N] and moments about the CG [N m], body axes:
    (Fx, Fy, Fz, L, M, N, Omega), without gravity and the gyroscopic term; Omega the
    rotor speed [rad/s]. de, dr: surface positions [rad]; thrust [N] (saturated)."""
    qs = 0.5 * k.rho_air * va * va * k.area
    inv2v = 0.5 / va if va > 1e-6 else 0.0
    b = k.span
    ph, qh, rh = p * b * inv2v, q * k.chord * inv2v, r * b * inv2v
    ca, sa = cos(alpha), sin(alpha)
    cb, sbeta = cos(beta), sin(beta)
    # propeller speed and torque
    vax = va * ca * cb
    if vax < 0.0:
        vax = 0.0
    th = thrust if thrust > 0.0 else 0.0
    n = rotor(k, th, vax)
    rho, d = k.rho_air, k.prop_diameter
    if n <= 1e-9:
        n = q_prop = 0.0
    else:
        j = vax / (n * d)
        q_prop = (rho * n * n * k.prop_d5 * (k.prop_cp0 + k.prop_cp1 * j + k.prop_cp2 * j * j)
                  / _TWO_PI)
    # prop wash on tail, fin, wing; swirl at the fin
    if va > 1e-6:
        ratio = 1.0 + 2.0 * th / (rho * k.disc_area * va * va)
        swirl = k.swirl * q_prop / (rho * k.disc_area * ratio * va * va * 0.5 * d)
    else:
        ratio, swirl = 1.0, 0.0
    rm1 = ratio - 1.0
    eta_t = 1.0 + k.wash_tail * rm1
    eta_f = 1.0 + k.wash_fin * rm1
    eta_w = 1.0 + k.wash_wing * rm1
    # longitudinal, with the stall blend sigma (Beard & McLain eq. 4.10)
    cl_w = (k.CL0 + k.CL_alpha * alpha) * eta_w + k.CL_q * qh + k.CL_de * eta_t * de
    ms, a0 = k.stall_sharpness, k.alpha_stall
    a1, a2 = -ms * (alpha - a0), ms * (alpha + a0)
    e1 = exp(a1 if a1 < 50.0 else 50.0)
    e2 = exp(a2 if a2 < 50.0 else 50.0)
    sig = (1.0 + e1 + e2) / ((1.0 + e1) * (1.0 + e2))
    cl = (1.0 - sig) * cl_w + sig * 2.0 * (1.0 if alpha >= 0.0 else -1.0) * sa * sa * ca
    cd = ((1.0 - sig) * (k.CD0 + k.CD_k * cl_w * cl_w + k.CD_beta * beta * beta)
          + sig * (k.CD0 + 2.0 * sa * sa))
    cm = (k.Cm0 + k.Cm_alpha * alpha
          + eta_t * (k.Cm0_tail + k.Cm_alpha_tail * alpha + k.Cm_q * qh + k.Cm_de * de))
    # lateral: wing-body + the fin in the slipstream
    zv, lv = k.fin_height, k.fin_arm
    beta_f = beta + (p * zv - r * lv) * 2.0 * inv2v - swirl
    cy_fin = eta_f * (k.CY_beta_fin * beta_f + k.CY_dr * dr)
    cy = k.CY_beta * beta + cy_fin
    cl_roll = k.Cl_beta * beta + k.Cl_p * ph + k.Cl_r * rh + cy_fin * zv / b
    cn = k.Cn_beta * beta + k.Cn_p * ph + k.Cn_r * rh - cy_fin * lv / b
    tz, ty_c, ty_s = k.thrust_z, k.thrust_cos, k.thrust_sin
    return (qs * (-cd * ca * cb + cl * sa) + thrust * ty_c,
            qs * (-cd * sbeta + cy) + thrust * ty_s,
            qs * (-cd * sa * cb - cl * ca),
            qs * b * cl_roll - k.prop_sense * q_prop - tz * thrust * ty_s,
            qs * k.chord * cm + tz * thrust * ty_c,
            qs * b * cn + k.prop_x * thrust * ty_s,
            _TWO_PI * n)


def rhs(k, x, inputs):
    """The derivatives of the state x (the slots of S) for the inputs (the slots of I: the
    commands already saturated, the wind relative to NED expressed in NED [m/s])."""
    u, w, q, theta, h, v, p, r, phi, psi, north, east, de, de_dot, dr, dr_dot = x
    elevator_cmd, rudder_cmd, thrust_cmd, wind_n, wind_e, wind_d = inputs
    cf, sf = cos(phi), sin(phi)
    ct, st = cos(theta), sin(theta)
    cp, sp = cos(psi), sin(psi)
    ur, vr, wr = u, v, w
    if wind_n != 0.0 or wind_e != 0.0 or wind_d != 0.0:
        ur -= ct * cp * wind_n + ct * sp * wind_e - st * wind_d
        vr -= ((sf * st * cp - cf * sp) * wind_n + (sf * st * sp + cf * cp) * wind_e
               + sf * ct * wind_d)
        wr -= ((cf * st * cp + sf * sp) * wind_n + (cf * st * sp - sf * cp) * wind_e
               + cf * ct * wind_d)
    va, alpha, beta = air_angles(ur, vr, wr)
    fx, fy, fz, l_m, m_m, n_m, _ = loads(k, va, alpha, beta, p, q, r, de, dr, thrust_cmd)
    # rotor momentum along body x, gyroscopic moment (0, -r h, q h). Its speed is solved
    # at the axial air speed u_r (= Va cos(alpha) cos(beta) up to round-off, which loads
    # uses for the torque): the calibration sits in a flat valley that round-off moves,
    # and this keeps `python -m plant.calibrate` reproducing data/mav150.toml exactly.
    n = rotor(k, thrust_cmd if thrust_cmd > 0.0 else 0.0, ur if ur > 0.0 else 0.0)
    h_rot = k.rotor_momentum * (_TWO_PI * n) if n > 1e-9 else 0.0
    m_m -= r * h_rot
    n_m += q * h_rot
    g, inv_m = k.g, k.inv_mass
    qs_rc = q * sf + r * cf
    d_u = r * v - q * w + fx * inv_m - g * st
    d_w = q * u - p * v + fz * inv_m + g * ct * cf
    d_q = k.G5 * p * r - k.G6 * (p * p - r * r) + m_m / k.Iyy
    d_theta = q * cf - r * sf
    d_h = st * u - sf * ct * v - cf * ct * w
    d_v = p * w - r * u + fy * inv_m + g * ct * sf
    d_p = k.G1 * p * q - k.G2 * q * r + k.G3 * l_m + k.G4 * n_m
    d_r = k.G7 * p * q - k.G1 * q * r + k.G4 * l_m + k.G8 * n_m
    d_phi = p + qs_rc * st / ct
    d_psi = qs_rc / ct
    d_north = ct * cp * u + (sf * st * cp - cf * sp) * v + (cf * st * cp + sf * sp) * w
    d_east = ct * sp * u + (sf * st * sp + cf * cp) * v + (cf * st * sp - sf * cp) * w
    d_de = de_dot
    d_de_dot = k.servo_wn2 * (elevator_cmd - de) - k.servo_2zwn * de_dot
    d_dr = dr_dot
    d_dr_dot = k.servo_wn2 * (rudder_cmd - dr) - k.servo_2zwn * dr_dot
    return (d_u, d_w, d_q, d_theta, d_h, d_v, d_p, d_r, d_phi, d_psi, d_north, d_east,
            d_de, d_de_dot, d_dr, d_dr_dot)


# ------------------------------------------------------------------ public wrappers
def air_data(u: float, v: float, w: float, phi: float, theta: float, psi: float,
             wn: float, we: float, wd: float) -> tuple[float, float, float, float, float, float]:
    """Air-relative body velocity and (Va [m/s], alpha [rad], beta [rad]).

    u, v, w: body velocity relative to NED, expressed in body axes [m/s]; phi, theta, psi:
    3-2-1 Euler angles [rad]; wn, we, wd: steady wind relative to NED, expressed in NED
    [m/s]. The wind triangle of `rhs`.

    Returns (ur, vr, wr, Va, alpha, beta).
    """
    if wn != 0.0 or we != 0.0 or wd != 0.0:
        cf, sf = cos(phi), sin(phi)
        ct, st = cos(theta), sin(theta)
        cp, sp = cos(psi), sin(psi)
        u -= ct * cp * wn + ct * sp * we - st * wd
        v -= (sf * st * cp - cf * sp) * wn + (sf * st * sp + cf * cp) * we + sf * ct * wd
        w -= (cf * st * cp + sf * sp) * wn + (cf * st * sp - sf * cp) * we + cf * ct * wd
    return (u, v, w, *air_angles(u, v, w))


def body_velocity_in_wind(ur: float, vr: float, wr: float, phi: float, theta: float,
                          psi: float, wn: float, we: float, wd: float
                          ) -> tuple[float, float, float]:
    """Body velocity relative to NED [m/s] (body axes) of an aircraft whose velocity
    relative to the air is (ur, vr, wr) (body axes) in the wind (wn, we, wd) [m/s]
    (relative to NED, expressed in NED): v_ground = v_air + R_bn wind (3-2-1 Euler), the
    wind triangle of `air_data` solved the other way (exactly: its subtraction of the
    negated wind)."""
    u, v, w, *_ = air_data(ur, vr, wr, phi, theta, psi, -wn, -we, -wd)
    return u, v, w


def ground_velocity(u: float, v: float, w: float, phi: float, theta: float, psi: float
                    ) -> tuple[float, float]:
    """Ground velocity north, east [m/s] (relative to NED, expressed in NED) of the body
    velocity u, v, w (relative to NED, body axes) at the 3-2-1 Euler angles [rad]: the
    first two rows of R_nb, as `rhs` integrates north and east."""
    cf, sf = cos(phi), sin(phi)
    ct, st = cos(theta), sin(theta)
    cp, sp = cos(psi), sin(psi)
    return (ct * cp * u + (sf * st * cp - cf * sp) * v + (cf * st * cp + sf * sp) * w,
            ct * sp * u + (sf * st * sp + cf * cp) * v + (cf * st * sp - sf * cp) * w)


def forces_moments(va: float, alpha: float, beta: float, p_rate: float, q_rate: float,
                   r_rate: float, elevator: float, rudder: float, thrust: float,
                   p: PlantParams) -> tuple[float, float, float, float, float, float, float]:
    """Aerodynamic + propulsive forces [N] and moments about the CG [N m], body axes.

    Returns (Fx, Fy, Fz, L, M, N, Omega) without gravity and without the gyroscopic term
    (that one needs the body rates and is added in the equations of motion); Omega is the
    rotor speed [rad/s].
    """
    return loads(constants(p), va, alpha, beta, p_rate, q_rate, r_rate, elevator, rudder,
                 thrust)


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
    d = rhs(constants(p), (*x[0:12], elevator, 0.0, rudder, 0.0),
            (0.0, 0.0, thrust, wind[0], wind[1], wind[2]))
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
    return np.array(rhs(constants(params), x, (de_cmd, dr_cmd, thrust, u[3], u[4], u[5])))
