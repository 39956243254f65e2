"""SimpleController as a pure discrete-time stepper (`STEPPER`): one law sample per step
(50 Hz), python-control's (t, x, u, params) order, no FMI.

    a_c = 3 Va^2 sin(rho) / max(range, 40 m);  phi_c = clip(atan(a_c / g), +-phi_max)
    rudder   = trim + k_phi (phi_c - phi) - 0.02 p - 0.05 (r - g/Va sin(phi) cos(theta))
    elevator = trim + 0.5 (theta - theta_c) + 0.02 q,  theta_c = theta_trim + 0.05 (Va - 8)
    thrust   = trim + 0.02 clip(h_ref - h, +-5) + 0.002 integral(h_ref - h)
"""

from __future__ import annotations

import math
from typing import NamedTuple

from mavigc.fmi.component import ParameterError, Stepper

from mavigc.components.simple.interface import DECLARATION, TRIM

G = 9.80665  # [m/s^2]


class Config(NamedTuple):
    k_phi: float
    phi_max: float


def configure(values: dict) -> Config:
    if not (math.isfinite(values["phi_max"]) and 0.0 < values["phi_max"] < 1.2):
        raise ParameterError(f"parameter 'phi_max' must be in (0, 1.2) rad, got "
                             f"{values['phi_max']!r}")
    return Config(float(values["k_phi"]), float(values["phi_max"]))


def _initial(t0, u, cfg):
    return (0.0, DECLARATION.Outputs(TRIM["elevator"], TRIM["rudder"], TRIM["thrust"]))


def _output(t, x, u, cfg):
    return x[1]


def _step(t, dt, x, u, cfg):
    va = max(u.airspeed, 1.0)
    a_c = 3.0 * va * va * math.sin(u.rho) / max(u.range, 40.0)
    phi_c = max(-cfg.phi_max, min(cfg.phi_max, math.atan(a_c / G)))
    r_err = u.r - G / va * math.sin(u.phi) * math.cos(u.theta)
    rudder = TRIM["rudder"] + cfg.k_phi * (phi_c - u.phi) - 0.02 * u.p - 0.05 * r_err
    theta_c = TRIM["theta"] + 0.05 * (u.airspeed - 8.0)
    elevator = TRIM["elevator"] + 0.5 * (u.theta - theta_c) + 0.02 * u.q
    dh = max(-5.0, min(5.0, u.h_ref - u.h))
    integral = x[0] + dh * dt
    thrust = TRIM["thrust"] + 0.02 * dh + 0.002 * integral
    y = DECLARATION.Outputs(elevator, rudder, thrust)
    return (integral, y), y


STEPPER = Stepper(declaration=DECLARATION, configure=configure, initial=_initial,
                  output=_output, step=_step,
                  save=lambda x: [x[0], list(x[1])],
                  restore=lambda d, cfg: (float(d[0]), DECLARATION.Outputs(*d[1])))
