"""Pure model of the toy lag: exact zero-order-hold discretisation.

Reference: x(t+h) = u + (x(t) - u) * exp(-h / tau) is the exact solution of
x' = (u - x) / tau for constant u over the step (analytic identity).
"""

import math


def lag_step(x: float, u: float, tau: float, h: float) -> float:
    """State [m] after h [s] of x' = (u - x)/tau with constant input u [m], tau [s] > 0."""
    return u + (x - u) * math.exp(-h / tau)
