"""Fixed-step integration of the plant on an integer substep grid.

Classical 4th-order Runge-Kutta with a constant substep h; time is n * h with an integer
counter n, never accumulated. Inputs are held constant over a step (zero-order hold), as
they are between two co-simulation communication points, so the commands are saturated
once per step.

`rk4` is the Python stepper: a plain loop over `plant.dynamics.rhs`. `advance` (and with
it `integrate` and `advance_sampled`) runs the C translation of the same equations with
the same RK4 (`plant.kernel`) when a library is available, about 15 x faster and
bit-identical; otherwise `rk4`.
"""

from __future__ import annotations

import math

from mavigc.components.plant.dynamics import constants, rhs, saturate_inputs
from mavigc.components.plant.kernel import kernel_for
from mavigc.components.plant.params import PlantParams
from mavigc.components.plant.state import N_STATES

__all__ = ["advance", "advance_sampled", "integrate", "python_step", "rk4", "substeps_for",
           "uses_kernel"]

_SLOTS = range(N_STATES)


def rk4(k, x, inputs, h: float, n: int) -> list[float]:
    """n classical RK4 substeps of h [s] from state x with the inputs held; a new list.

    k: the model's `Constants`; inputs: the slots of I, commands saturated. The C kernel's
    driver (`plant.kernel`) is this loop, statement for statement.
    """
    hh = 0.5 * h
    h6 = h / 6.0
    x = list(x)
    a = list(x)  # the stage state
    for _ in range(n):
        k1 = rhs(k, x, inputs)
        for i in _SLOTS:
            a[i] = x[i] + hh * k1[i]
        k2 = rhs(k, a, inputs)
        for i in _SLOTS:
            a[i] = x[i] + hh * k2[i]
        k3 = rhs(k, a, inputs)
        for i in _SLOTS:
            a[i] = x[i] + h * k3[i]
        k4 = rhs(k, a, inputs)
        for i in _SLOTS:
            x[i] = x[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return x


def advance(x, u, h: float, n: int, p: PlantParams, allow_compile: bool = True) -> list[float]:
    """n RK4 substeps of h [s] from state x (16 values) with the inputs u held; a new list.

    Compiled (`plant.kernel`) when a library is available for this platform; with
    `allow_compile` (host processes) one is built on first use if a C compiler is there.
    """
    de, dr, th = saturate_inputs(u, p)
    inputs = (de, dr, th, u[3], u[4], u[5])
    k = kernel_for(p, allow_compile)
    if k is not None:
        return k.advance(x, inputs, h, n)
    try:
        return rk4(constants(p), x, inputs, h, n)
    except (ValueError, ZeroDivisionError, OverflowError):
        # a state gone non-finite: math raises (cos(inf), x / 0) where C gives inf/NaN;
        # return NaN like the kernel so every caller reports "became non-finite" the same
        return [math.nan] * len(x)


def uses_kernel(p: PlantParams, allow_compile: bool = True) -> str | None:
    """The compiled library `advance` uses for `p` (its path), or None (Python stepper)."""
    k = kernel_for(p, allow_compile)
    return None if k is None else str(k.path)


def python_step(x, u, h: float, p: PlantParams) -> list[float]:
    """One RK4 step with the Python stepper, whatever kernel is available (reference)."""
    de, dr, th = saturate_inputs(u, p)
    return rk4(constants(p), x, (de, dr, th, u[3], u[4], u[5]), h, 1)


def substeps_for(dt: float, substep: float) -> int:
    """Number of RK4 substeps for a communication step dt [s] (at most `substep` long)."""
    return max(1, math.ceil(dt / substep - 1e-9))


def integrate(x, u, dt: float, substep: float, p: PlantParams) -> list[float]:
    """Advance x over dt [s] with ceil(dt/substep) equal RK4 substeps."""
    n = substeps_for(dt, substep)
    return advance(x, u, dt / n, n, p)


def advance_sampled(x, u, t_rel: float, dt: float, substep: float, period: float, k: int,
                    p: PlantParams, allow_compile: bool = True):
    """Advance x over [t_rel, t_rel + dt) [s] and sample it at the instants k * period.

    ceil(dt/substep) equal RK4 substeps; the sample of instant k * period (k integer,
    never accumulated) is the state at the first substep end at or after it (exact when
    the instant lies on the substep grid, as with a 0.02 s step and a 1 s GPS).
    Returns (x, k, sample): k the index of the next instant, sample the state at the last
    instant reached in this step, or None.
    """
    n = substeps_for(dt, substep)
    h = dt / n
    tol = 1e-9 * period
    sample = None
    i = 0
    while i < n:
        j = n  # the next substep end at or after an instant, else the end of the step
        if k * period <= t_rel + n * h + tol:
            j = next(j for j in range(i + 1, n + 1) if k * period <= t_rel + j * h + tol)
        x = advance(x, u, h, j - i, p, allow_compile)
        i = j
        t_end = t_rel + j * h
        if k * period <= t_end + tol:
            sample = x
            while k * period <= t_end + tol:
                k += 1
    return x, k, sample
