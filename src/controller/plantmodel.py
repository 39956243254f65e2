"""Bridge to the plant package: trim + linearisation -> the 15-state IGC design model.

Host-side only (imports scipy through plant.trim). The side force of the guidance row is the
plant's own coefficient `plant.dynamics.side_force_coefficient(beta, p, r, rudder, va, thrust)`
(paper eqs. sforce1-2), thrust held at its trim value.
"""

from __future__ import annotations

import math

import numpy as np

from controller.igc_model import X9, IgcModel, TrimPoint, build_igc_model, trim_point_from

__all__ = ["plant_side_accel", "design_model", "trim_and_model"]


def plant_side_accel(params, thrust: float):
    """Y_a/m [m/s^2] as a function of (x9, rudder [rad]) using the plant's C_y."""
    from plant.dynamics import side_force_coefficient

    def f(x9, rudder):
        u, v, w = x9[X9.U], x9[X9.V], x9[X9.W]
        va = math.sqrt(u * u + v * v + w * w)
        beta = math.asin(max(-1.0, min(1.0, v / va)))
        cy = side_force_coefficient(beta, x9[X9.P], x9[X9.R], rudder, va, thrust, params)
        return 0.5 * params.rho_air * va * va * params.area * cy / params.mass

    return f


def trim_and_model(params=None, airspeed: float = 8.0, turn_rate: float = 0.8,
                   climb_rate: float = 1.0, nav_constant: float = 3.0,
                   guidance_sign: float = -1.0):
    """Trim the plant, linearise it and build the IGC model. Returns (IgcModel, TrimResult)."""
    from plant.linearize import linearize
    from plant.params import load_params
    from plant.trim import trim

    params = params if params is not None else load_params()
    t = trim(params, airspeed, turn_rate, climb_rate)
    lm = linearize(params, t)
    tp: TrimPoint = trim_point_from(t)
    model: IgcModel = build_igc_model(
        np.asarray(lm.A), np.asarray(lm.B), tp, nav_constant,
        side_accel=plant_side_accel(params, t.thrust),
        servo_wn2=params.servo_wn2, servo_2zwn=params.servo_2zwn, guidance_sign=guidance_sign,
    )
    return model, t


def design_model(params=None, airspeed: float = 8.0, turn_rate: float = 0.8,
                 climb_rate: float = 1.0, nav_constant: float = 3.0,
                 guidance_sign: float = -1.0) -> IgcModel:
    """The IGC model at a trim of the real plant."""
    return trim_and_model(params, airspeed, turn_rate, climb_rate, nav_constant,
                          guidance_sign)[0]
