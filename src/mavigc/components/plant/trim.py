"""Trim of the MAV: straight level flight and the steady climbing turn.

Given airspeed Va [m/s], turn rate psi_dot [rad/s] and climb rate h_dot [m/s] (still air),
solve for z = [alpha, beta, phi, theta, elevator, rudder, thrust] such that the six body
accelerations vanish and h_dot matches. The body rates follow from the steady turn:
p = -psi_dot sin(theta), q = psi_dot sin(phi) cos(theta), r = psi_dot cos(phi) cos(theta).

Without ailerons the roll balance needs sideslip (the paper's straight trim has
beta = -0.0532 rad, phi = -0.0361 rad): the trim is a coupled 7x7 problem, solved by
bounded least squares. With `enforce_limits=True` the controls stay inside their limits;
the result says when one sits on a limit and whether the residual vanished.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from mavigc.components.plant.dynamics import air_data, airframe_derivatives
from mavigc.components.plant.paper import INITIAL_ALTITUDE, PAPER_TRIM
from mavigc.components.plant.params import PlantParams
from mavigc.components.plant.state import N_STATES, S
from mavigc.fmi.errors import InputError

__all__ = ["TrimResult", "trim", "trim_state", "TrimError"]


class TrimError(InputError):
    """The trim problem is not posed right (e.g. airspeed <= 0, climb faster than flight)."""


@dataclass(frozen=True)
class TrimResult:
    """A trimmed flight condition (SI units, radians)."""

    airspeed: float
    turn_rate: float
    climb_rate: float
    alpha: float
    beta: float
    theta: float
    phi: float
    elevator: float
    rudder: float
    thrust: float
    u: float
    v: float
    w: float
    p: float
    q: float
    r: float
    x: np.ndarray = field(repr=False)
    residual: float = 0.0
    feasible: bool = True
    on_limits: tuple[str, ...] = ()
    limits_enforced: bool = True

    def as_dict(self) -> dict:
        keys = ("airspeed", "turn_rate", "climb_rate", "alpha", "beta", "theta", "phi",
                "elevator", "rudder", "thrust", "u", "v", "w", "p", "q", "r")
        d = {k: float(getattr(self, k)) for k in keys}
        d.update(residual=float(self.residual), feasible=bool(self.feasible),
                 on_limits=list(self.on_limits), limits_enforced=self.limits_enforced)
        return d

    @property
    def inputs(self) -> np.ndarray:
        """Trim commands [elevator rad, rudder rad, thrust N] (servos at rest)."""
        return np.array([self.elevator, self.rudder, self.thrust])


def trim_state(z, airspeed: float, turn_rate: float, h: float = INITIAL_ALTITUDE) -> list[float]:
    """Full 16-state vector for trim unknowns z (psi = 0, at the origin, altitude h)."""
    alpha, beta, phi, theta, de, dr, _t = z
    x = [0.0] * N_STATES
    x[S.U] = airspeed * math.cos(alpha) * math.cos(beta)
    x[S.V] = airspeed * math.sin(beta)
    x[S.W] = airspeed * math.sin(alpha) * math.cos(beta)
    x[S.P] = -turn_rate * math.sin(theta)
    x[S.Q] = turn_rate * math.sin(phi) * math.cos(theta)
    x[S.R] = turn_rate * math.cos(phi) * math.cos(theta)
    x[S.PHI], x[S.THETA], x[S.H] = phi, theta, h
    x[S.DE], x[S.DR] = de, dr
    return x


#: residual scales: u', v', w' [m/s2], p', q', r' [rad/s2], h' - climb [m/s]. Angular
#: accelerations run about 10x the linear ones for the same trim error here (M_alpha ~
#: 1200 1/s2 vs Z_alpha ~ 24 m/s2 per rad), so they are divided by 10 to weigh alike.
_SCALE = np.array([1.0, 1.0, 1.0, 10.0, 10.0, 10.0, 1.0])


def _residual(z, p: PlantParams, va: float, turn: float, climb: float) -> np.ndarray:
    x = trim_state(z, va, turn)
    d = airframe_derivatives(x, z[4], z[5], z[6], (0.0, 0.0, 0.0), p)
    return np.array([d[S.U], d[S.V], d[S.W], d[S.P], d[S.Q], d[S.R], d[S.H] - climb]) / _SCALE


def trim(params: PlantParams, airspeed: float = PAPER_TRIM["airspeed"], turn_rate: float = 0.0,
         climb_rate: float = 0.0, enforce_limits: bool = True,
         guess=None, tol: float = 1e-9) -> TrimResult:
    """Trim for airspeed [m/s], turn rate [rad/s] (positive right) and climb rate [m/s]."""
    if not (math.isfinite(airspeed) and airspeed > 0):
        raise TrimError(f"airspeed must be a positive number of m/s, got {airspeed}")
    if abs(climb_rate) >= airspeed:
        raise TrimError(f"climb rate {climb_rate} m/s must be below the airspeed {airspeed} m/s")
    p = params
    # search box of z = [alpha, beta, phi, theta, elevator, rudder, thrust] [rad x6, N]:
    # alpha past stall both ways, |beta| < 34 deg, |phi|, |theta| < 83 deg (Euler
    # kinematics singular at 90), +-57 deg of surface and 2 N of thrust without limits
    lo = [-0.5, -0.6, -1.45, -1.45, -1.0, -1.0, 0.0]
    hi = [0.9, 0.6, 1.45, 1.45, 1.0, 1.0, 2.0]
    if enforce_limits:
        lo[4:7] = [p.elevator_min, p.rudder_min, p.thrust_min]
        hi[4:7] = [p.elevator_max, p.rudder_max, p.thrust_max]
    gamma = math.asin(climb_rate / airspeed)
    bank = math.atan2(airspeed * turn_rate, p.g)
    starts = [guess] if guess is not None else []
    starts += [[0.2, 0.0, bank, 0.2 + gamma, -0.2, 0.1, 0.25],
               [0.3, -0.05, bank, 0.3 + gamma, -0.4, 0.3, 0.35],
               [0.1, 0.05, 0.5 * bank, 0.1 + gamma, 0.0, -0.1, 0.15]]
    best = None
    for z0 in starts:
        z0 = np.clip(np.asarray(z0, dtype=float), np.array(lo) + 1e-9, np.array(hi) - 1e-9)
        sol = least_squares(_residual, z0, bounds=(lo, hi), args=(p, airspeed, turn_rate,
                            climb_rate), xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=400)
        if best is None or sol.cost < best.cost:
            best = sol
        if math.sqrt(2 * best.cost) < tol:
            break
    z = best.x
    res = float(math.sqrt(2 * best.cost))
    names = ("elevator", "rudder", "thrust")
    on = tuple(n for n, v, a, b in zip(names, z[4:7], lo[4:7], hi[4:7], strict=True)
               if enforce_limits and (abs(v - a) < 1e-7 or abs(v - b) < 1e-7))
    x = np.array(trim_state(z, airspeed, turn_rate))
    _, _, _, va, alpha, beta = air_data(x[S.U], x[S.V], x[S.W], 0, 0, 0, 0, 0, 0)
    return TrimResult(
        airspeed=va, turn_rate=turn_rate, climb_rate=climb_rate, alpha=alpha, beta=beta,
        theta=float(z[3]), phi=float(z[2]), elevator=float(z[4]), rudder=float(z[5]),
        thrust=float(z[6]), u=float(x[S.U]), v=float(x[S.V]), w=float(x[S.W]),
        p=float(x[S.P]), q=float(x[S.Q]), r=float(x[S.R]), x=x, residual=res,
        feasible=res < 1e-6, on_limits=on, limits_enforced=enforce_limits)
