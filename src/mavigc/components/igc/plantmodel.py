"""Bridge to the plant package: trim + linearisation -> the 15-state IGC design model.

Host-side only (imports scipy through plant.trim). The side force of the guidance row is the
plant's own coefficient `plant.dynamics.side_force_coefficient(beta, p, r, rudder, va, thrust)`
(paper eqs. sforce1-2), thrust held at its trim value.
"""

from __future__ import annotations

import math

import numpy as np

from mavigc.components.igc.igc_model import (
    X9,
    IgcModel,
    TrimPoint,
    build_igc_model,
    trim_point_from,
)

__all__ = ["plant_side_accel", "design_model", "trim_and_model", "model_at_trim",
           "trim_disturbance", "perturbed_params"]


def plant_side_accel(params, thrust: float, elevator: float = 0.0):
    """Y_a/m [m/s^2] as a function of (x9, rudder [rad]): the plant's body side force at the
    state's alpha = atan2(w, u) and q, the trim's elevator and thrust (the drag along the
    air velocity has a side component, -D v/Va: evaluated at alpha = q = elevator = 0 the
    drag was 0.127 instead of 0.245 and Y_v -0.38 instead of -0.72 1/s at level trim)."""
    from mavigc.components.plant.dynamics import forces_moments

    def f(x9, rudder):
        u, v, w = x9[X9.U], x9[X9.V], x9[X9.W]
        va = math.sqrt(u * u + v * v + w * w)
        beta = math.asin(max(-1.0, min(1.0, v / va)))
        alpha = math.atan2(w, u)
        fy = forces_moments(va, alpha, beta, x9[X9.P], x9[X9.Q], x9[X9.R], elevator, rudder,
                            thrust, params)[1]
        return fy / params.mass

    return f


def trim_and_model(params=None, airspeed: float = 8.0, turn_rate: float = 0.8,
                   climb_rate: float = 1.0, nav_constant: float = 3.0,
                   guidance_sign: float = -1.0):
    """Trim the plant, linearise it and build the IGC model. Returns (IgcModel, TrimResult)."""
    from mavigc.components.plant.linearize import linearize
    from mavigc.components.plant.params import load_params
    from mavigc.components.plant.trim import trim

    params = params if params is not None else load_params()
    t = trim(params, airspeed, turn_rate, climb_rate)
    lm = linearize(params, t)
    tp: TrimPoint = trim_point_from(t)
    model: IgcModel = build_igc_model(
        np.asarray(lm.A), np.asarray(lm.B), tp, nav_constant,
        side_accel=plant_side_accel(params, t.thrust, t.elevator),
        servo_wn2=params.servo_wn2, servo_2zwn=params.servo_2zwn, guidance_sign=guidance_sign,
    )
    return model, t


def design_model(params=None, airspeed: float = 8.0, turn_rate: float = 0.8,
                 climb_rate: float = 1.0, nav_constant: float = 3.0,
                 guidance_sign: float = -1.0) -> IgcModel:
    """The IGC model at a trim of the real plant."""
    return trim_and_model(params, airspeed, turn_rate, climb_rate, nav_constant,
                          guidance_sign)[0]


def model_at_trim(params, t, nav_constant: float = 3.0, guidance_sign: float = -1.0
                  ) -> IgcModel:
    """The IGC model of plant `params` linearised about a given trim `t` (a
    `plant.trim.TrimResult`, possibly of another parameter set: a perturbed plant about the
    nominal operating point)."""
    from mavigc.components.plant.linearize import linearize

    lm = linearize(params, t)
    return build_igc_model(
        np.asarray(lm.A), np.asarray(lm.B), trim_point_from(t), nav_constant,
        side_accel=plant_side_accel(params, t.thrust, t.elevator),
        servo_wn2=params.servo_wn2, servo_2zwn=params.servo_2zwn, guidance_sign=guidance_sign)


def trim_disturbance(params, t) -> np.ndarray:
    """The 15-state derivative of plant `params` at trim `t` with the trim's commands held
    (zero when `t` is a trim of `params`): the constant disturbance a perturbed plant (a
    heavier aircraft, ...) sees at the nominal operating point [X_I units per s]."""
    from mavigc.components.plant.dynamics import airframe_derivatives
    from mavigc.components.plant.state import PAPER_STATES

    d = airframe_derivatives(list(t.x), t.elevator, t.rudder, t.thrust, (0.0, 0.0, 0.0),
                             params)
    f = np.zeros(15)
    f[:9] = [d[s] for s in PAPER_STATES]
    return f


def perturbed_params(params, mass: float = 1.0, inertia=(1.0, 1.0, 1.0)):
    """Plant parameters with the mass scaled by `mass` and (Ixx, Iyy, Izz) by `inertia`
    (the second moments of mass solved from the scaled moments; Ixz scaled with the mean
    of the three)."""
    if mass == 1.0 and tuple(inertia) == (1.0, 1.0, 1.0):
        return params
    ixx, iyy, izz, ixz = params.inertia
    kx, ky, kz = inertia
    ixx, iyy, izz = ixx * kx, iyy * ky, izz * kz
    return params.with_values(mass=params.mass * mass, s_xx=0.5 * (iyy + izz - ixx),
                              s_yy=0.5 * (ixx + izz - iyy), s_zz=0.5 * (ixx + iyy - izz),
                              s_xz=ixz * (kx + ky + kz) / 3.0)
