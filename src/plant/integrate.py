"""Fixed-step integration of the plant on an integer substep grid.

Classical 4th-order Runge-Kutta with a constant substep h; time is n * h with an integer
counter n, never accumulated. Inputs are held constant over a step (zero-order hold), as
they are between two co-simulation communication points.
"""

from __future__ import annotations

import math

from plant.dynamics import derivatives_list
from plant.params import PlantParams

__all__ = ["rk4_step", "integrate", "substeps_for"]


def rk4_step(x: list[float], u, h: float, p: PlantParams, t: float = 0.0) -> list[float]:
    """One RK4 step of length h [s] from state x (list) with held inputs u."""
    k1 = derivatives_list(t, x, u, p)
    hh = 0.5 * h
    x2 = [xi + hh * ki for xi, ki in zip(x, k1, strict=True)]
    k2 = derivatives_list(t + hh, x2, u, p)
    x3 = [xi + hh * ki for xi, ki in zip(x, k2, strict=True)]
    k3 = derivatives_list(t + hh, x3, u, p)
    x4 = [xi + h * ki for xi, ki in zip(x, k3, strict=True)]
    k4 = derivatives_list(t + h, x4, u, p)
    h6 = h / 6.0
    return [xi + h6 * (a + 2.0 * b + 2.0 * c + d)
            for xi, a, b, c, d in zip(x, k1, k2, k3, k4, strict=True)]


def substeps_for(dt: float, substep: float) -> int:
    """Number of RK4 substeps for a communication step dt [s] (at most `substep` long)."""
    return max(1, math.ceil(dt / substep - 1e-9))


def integrate(x, u, dt: float, substep: float, p: PlantParams) -> list[float]:
    """Advance x over dt [s] with ceil(dt/substep) equal RK4 substeps."""
    n = substeps_for(dt, substep)
    h = dt / n
    x = list(x)
    for _ in range(n):
        x = rk4_step(x, u, h, p)
    return x
