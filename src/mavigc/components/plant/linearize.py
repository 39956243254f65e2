"""Numerical linearisation about a trim: the coupled model of the paper's eq. (1).

X = [u, w, q, theta, h, v, p, r, phi] (deviations from trim), U = [elevator servo output,
rudder servo output, thrust]; A_c = dX'/dX, B_c = dX'/dU by central differences of the
nonlinear equations of motion. A_c = [[A11, A12], [A21, A22]] with A11 the longitudinal
block (u, w, q, theta, h) and A22 the lateral block (v, p, r, phi).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mavigc.components.plant.dynamics import airframe_derivatives
from mavigc.components.plant.params import PlantParams
from mavigc.components.plant.state import PAPER_STATES
from mavigc.components.plant.trim import TrimResult

__all__ = ["LinearModel", "linearize", "open_loop_modes", "open_loop_report", "STATE_NAMES",
           "INPUT_NAMES", "N_LON"]

STATE_NAMES = ("u", "w", "q", "theta", "h", "v", "p", "r", "phi")
INPUT_NAMES = ("elevator", "rudder", "thrust")
N_LON = 5


@dataclass(frozen=True)
class LinearModel:
    """x' = A x + B u about `trim` (units: m/s, rad/s, rad, m; inputs rad, rad, N)."""

    A: np.ndarray
    B: np.ndarray
    trim: TrimResult
    states: tuple[str, ...] = STATE_NAMES
    inputs: tuple[str, ...] = INPUT_NAMES

    @property
    def A11(self) -> np.ndarray:
        return self.A[:N_LON, :N_LON]

    @property
    def A12(self) -> np.ndarray:
        return self.A[:N_LON, N_LON:]

    @property
    def A21(self) -> np.ndarray:
        return self.A[N_LON:, :N_LON]

    @property
    def A22(self) -> np.ndarray:
        return self.A[N_LON:, N_LON:]


def _f(params: PlantParams, x0: np.ndarray, dx: np.ndarray, du: np.ndarray,
       u0: np.ndarray) -> np.ndarray:
    x = x0.copy()
    for k, s in enumerate(PAPER_STATES):
        x[s] += dx[k]
    de, dr, th = u0 + du
    d = airframe_derivatives(x, de, dr, th, (0.0, 0.0, 0.0), params)
    return np.array([d[s] for s in PAPER_STATES])


def linearize(params: PlantParams, trim: TrimResult, step: float = 1e-6) -> LinearModel:
    """Central-difference Jacobians of the 9-state airframe about `trim`."""
    x0 = np.asarray(trim.x, dtype=float)
    u0 = np.array([trim.elevator, trim.rudder, trim.thrust])
    n, m = len(PAPER_STATES), 3
    A = np.zeros((n, n))
    B = np.zeros((n, m))
    zu = np.zeros(m)
    zx = np.zeros(n)
    for j in range(n):
        e = np.zeros(n)
        e[j] = step
        A[:, j] = (_f(params, x0, e, zu, u0) - _f(params, x0, -e, zu, u0)) / (2 * step)
    for j in range(m):
        e = np.zeros(m)
        e[j] = step
        B[:, j] = (_f(params, x0, zx, e, u0) - _f(params, x0, zx, -e, u0)) / (2 * step)
    return LinearModel(A=A, B=B, trim=trim)


def open_loop_modes(params: PlantParams, t):
    """Linearise at trim `t` and name the modes: (LinearModel, modes of the coupled A_c
    with the altitude pole named, modes of the decoupled lateral A22)."""
    from mavigc.components.plant.modes import LAT, name_modes

    lm = linearize(params, t)
    return lm, name_modes(lm.A, lm.states, {"altitude": ("h",)}), name_modes(lm.A22, LAT)


def open_loop_report(params, t) -> dict:
    """The modes of the coupled A_c and the decoupled A22 spiral, keyed as `modes --json`."""
    _lm, named, dec = open_loop_modes(params, t)
    out: dict = {}
    for k in ("short_period", "phugoid", "dutch_roll"):
        m = named.get(k)
        out[k] = None if m is None else {kk: m.as_oscillation()[kk]
                                         for kk in ("wn", "zeta", "lateral_share")}
    for k in ("roll_subsidence", "spiral"):
        m = named.get(k)
        out[k] = None if m is None else {kk: m.as_real()[kk] for kk in ("pole", "lateral_share")}
    ds = dec.get("spiral")
    out["decoupled_spiral"] = None if ds is None else {"pole": float(ds.eig.real)}
    out["altitude"] = ({"pole": float(named["altitude"].eig.real)}
                       if "altitude" in named else None)
    out["trim"] = {"airspeed": t.airspeed, "turn_rate": t.turn_rate, "climb_rate": t.climb_rate,
                   "feasible": t.feasible, "on_limits": list(t.on_limits)}
    return out
