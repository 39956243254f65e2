"""Robust index of a static output-feedback gain over a set of sampled loops (host side).

The gain must hold not one linear loop but the loops that fly: several trims (speeds,
turns both ways, climb and descent), the guidance kinematics at several ranges, one and two
extra samples of command delay (Jacobi co-simulation, compute/transport delay), and at the
operating and design points the disk margins at the plant input. The index is a sum of
smooth penalties (0 = every target met) with analytic gradients with respect to F:

- poles (`PoleCase`): for each eigenvalue z of A + B F C (delay-augmented), s = ln(z)/T:
  radius above `radius_max`, real part above `sigma_max`, damping of oscillatory poles
  below `zeta_fast` (|s| > 3 rad/s) or `zeta_slow`; derivative
  dz = l^H B dF C r / (l^H r) (left and right eigenvectors);
- margins (`MarginCase`): with the open-loop plant (A, B), K = F C, L = -K (zI - A)^-1 B and
  S = (I + L)^-1 on a frequency grid, hinge penalties on |S_ii - 1/2| > 1/alpha_channel and
  sigma_max(S - I/2) > 1/alpha_all (the unstructured bound: conservative for the
  all-channel margin); dS = S dF P with P = C (zI - A)^-1 B S.

- statics (`StaticCase`): the steady state of the continuous loop with a constant
  disturbance (e.g. the state derivative of a 10 % heavier aircraft at the nominal trim)
  and a constant reference (roll-hold's phi_ref through its feed-forward):
  (A + B F C) x = -(B (u0 - F r) + f); hinge penalties on |w_k . x - target_k| above
  limit_k (altitude, airspeed, bank, steady miss distance); dx = -M^-1 B dF (C x - r).

The gain is parametrised affinely (`GainParam`): F = F(z) with the d column tied to the
rest so that a steady scaled miss distance commands PN's steady turn (see `steady_turn`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mavigc.components.plant.paper import CONTROL_PERIOD

__all__ = ["PoleCase", "MarginCase", "StaticCase", "GainParam", "pole_penalty",
           "margin_penalty", "static_penalty", "index"]

DT = CONTROL_PERIOD  # [s] the paper's control update (plant.paper)


@dataclass(frozen=True)
class _Loop:
    """A named sampled loop (A, B, C), closed by u = F C x."""

    name: str
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray


@dataclass(frozen=True)
class PoleCase(_Loop):
    """One sampled loop and its pole targets."""

    delay: int = 0
    weight: float = 1.0
    radius_max: float = 0.9995
    sigma_max: float = -0.05  # 1/s
    zeta_fast: float = 0.4
    zeta_slow: float = 0.3
    fast: float = 3.0  # rad/s: |s| above which a pole counts as fast


@dataclass(frozen=True)
class MarginCase(_Loop):
    """Disk-margin targets at the plant input of the (undelayed) loop."""

    alpha_channel: float = 0.70
    alpha_all: float = 0.36
    omega: np.ndarray = field(default_factory=lambda: np.logspace(-1.5, np.log10(155.0), 90))
    weight: float = 30.0
    _R: np.ndarray | None = None  # (zI - A)^-1 B per frequency, cached

    def resolvents(self) -> np.ndarray:
        if self._R is None:
            n = self.A.shape[0]
            eye = np.eye(n)
            R = np.array([np.linalg.solve(np.exp(1j * w * DT) * eye - self.A, self.B)
                          for w in self.omega])
            object.__setattr__(self, "_R", R)
        return self._R


@dataclass(frozen=True)
class StaticCase:
    """Steady state of the continuous loop x' = A x + B u + f, u = u0 + F (C x - r)."""

    name: str
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    f: np.ndarray  # constant disturbance (state-derivative units)
    rows: np.ndarray  # k x n: the outputs w_k . x whose steady values are limited
    targets: np.ndarray  # k
    limits: np.ndarray  # k, allowed |w_k . x - target_k|
    r: np.ndarray | None = None  # reference on Y (ny), default 0
    u0: np.ndarray | None = None  # command offset (3), default 0
    weight: float = 10.0
    labels: tuple = ()


@dataclass(frozen=True)
class GainParam:
    """F = reshape(T z + c) (3 x ny); `free` lists the entries z scales, the rest are tied."""

    T: np.ndarray  # (3 ny) x nz
    c: np.ndarray  # 3 ny
    ny: int

    def F(self, z) -> np.ndarray:
        return (self.T @ z + self.c).reshape(3, self.ny)

    def z_of(self, F) -> np.ndarray:
        """Least-squares z for a given F (exact if F is in the affine set)."""
        z, *_ = np.linalg.lstsq(self.T, np.asarray(F, float).ravel() - self.c, rcond=None)
        return z

    def grad(self, GF) -> np.ndarray:
        return self.T.T @ np.asarray(GF).ravel()

    @classmethod
    def tied(cls, ny: int, d_index: int, scale: np.ndarray, tie=None, zero_cols=()):
        """Free entries F[i, j] = scale[i, j] z_k for j != d_index (and not in zero_cols);
        with tie = (k1, u_ff, y_ff): F[:, d] = k1 (u_ff - F[:, others] y_ff[others])."""
        cols = [j for j in range(ny) if j != d_index and j not in zero_cols]
        nz = 3 * len(cols)
        T = np.zeros((3 * ny, nz))
        c = np.zeros(3 * ny)
        k = 0
        for i in range(3):
            for j in cols:
                T[i * ny + j, k] = scale[i, j]
                k += 1
        if tie is not None:
            k1, u_ff, y_ff = tie
            k = 0
            for i in range(3):
                r = i * ny + d_index
                for j in cols:
                    T[r, k] = -k1 * y_ff[j] * scale[i, j]
                    k += 1
                c[r] = k1 * u_ff[i]
        return cls(T, c, ny)


def pole_penalty(case: PoleCase, F: np.ndarray, grad: bool = True):
    """(J, dJ/dF, spectral radius) of one loop's pole targets."""
    from scipy.linalg import eig

    A, B, C = case.A, case.B, case.C
    Acl = A + B @ F @ C
    if grad:
        ev, L, R = eig(Acl, left=True, right=True)
    else:
        ev = np.linalg.eigvals(Acl)
    az = np.abs(ev)
    J = 0.0
    G = np.zeros_like(F)
    s_all = np.log(np.where(az < 1e-300, 1e-300, ev).astype(complex)) / DT
    for i, z in enumerate(ev):
        a = az[i]
        s = s_all[i]
        terms = []  # (value, d value / d z as a complex factor on dz)
        if a > case.radius_max:
            terms.append((1e3 * (a - case.radius_max) ** 2,
                          "r", 2e3 * (a - case.radius_max)))
        if s.real > case.sigma_max:
            terms.append((100.0 * (s.real - case.sigma_max) ** 2,
                          "sr", 200.0 * (s.real - case.sigma_max)))
        if abs(s.imag) > 1e-6:
            w = abs(s)
            zeta = -s.real / w
            zmin = case.zeta_fast if w > case.fast else case.zeta_slow
            if zeta < zmin:
                terms.append((10.0 * (zmin - zeta) ** 2, "z", -20.0 * (zmin - zeta)))
        if not terms:
            continue
        J += case.weight * sum(t[0] for t in terms)
        if not grad:
            continue
        l, r = L[:, i], R[:, i]
        dz = np.outer(np.conj(l) @ B, C @ r) / (np.conj(l) @ r)  # dz/dF (complex)
        ds = dz / (z * DT)
        for _val, kind, coef in terms:
            if kind == "r":
                G += case.weight * coef * np.real(np.conj(z) * dz) / a
            elif kind == "sr":
                G += case.weight * coef * np.real(ds)
            else:
                w = abs(s)
                dzeta = -np.real(ds) / w + s.real * np.real(np.conj(s) * ds) / w**3
                G += case.weight * coef * dzeta
    return J, G, float(az.max())


def margin_penalty(case: MarginCase, F: np.ndarray, grad: bool = True):
    """(J, dJ/dF, [alpha_1, alpha_2, alpha_3, alpha_all(unstructured)]) on the grid."""
    Rs = case.resolvents()
    K = F @ case.C
    m = case.B.shape[1]
    eye = np.eye(m)
    half = 0.5 * eye
    ti, ta = 1.0 / case.alpha_channel, 1.0 / case.alpha_all
    J = 0.0
    G = np.zeros_like(F)
    worst = np.zeros(m + 1)
    for R in Rs:
        S = np.linalg.inv(eye - K @ R)  # L = -K R
        M = S - half
        P = case.C @ R @ S if grad else None  # dS = S dF P
        for i in range(m):
            v = abs(M[i, i])
            worst[i] = max(worst[i], v)
            if v > ti:
                J += case.weight * (v - ti) ** 2
                if grad:
                    # d|M_ii| = Re(conj(M_ii) dS_ii)/|M_ii|, dS_ii = sum_ab S_ia dF_ab P_bi
                    dS = np.outer(S[i, :], P[:, i])
                    G += case.weight * 2 * (v - ti) * np.real(np.conj(M[i, i]) * dS) / v
        U, sv, Vh = np.linalg.svd(M)
        worst[m] = max(worst[m], sv[0])
        if sv[0] > ta:
            J += case.weight * (sv[0] - ta) ** 2
            if grad:
                u, v = U[:, 0], np.conj(Vh[0])
                # d sigma = Re(u^H dS v) = Re((S^H u)^H dF (P v))
                dsig = np.real(np.outer(np.conj(u) @ S, P @ v))
                G += case.weight * 2 * (sv[0] - ta) * dsig
    return J, G, [1.0 / w for w in worst]


def static_penalty(case: StaticCase, F: np.ndarray, grad: bool = True):
    """(J, dJ/dF, steady deviations w_k . x - target_k)."""
    ny = case.C.shape[0]
    r = np.zeros(ny) if case.r is None else case.r
    u0 = np.zeros(case.B.shape[1]) if case.u0 is None else case.u0
    M = case.A + case.B @ F @ case.C
    rhs = -(case.B @ (u0 - F @ r) + case.f)
    try:
        x = np.linalg.solve(M, rhs)
    except np.linalg.LinAlgError:
        return 1e3, np.zeros_like(F), [np.inf] * len(case.limits)
    dev = case.rows @ x - case.targets
    J = 0.0
    G = np.zeros_like(F)
    over = np.abs(dev) - case.limits
    if np.any(over > 0) and grad:
        Mt = np.linalg.inv(M).T
        cx = case.C @ x - r
    for k in np.nonzero(over > 0)[0]:
        rel = over[k] / case.limits[k]
        J += case.weight * rel**2
        if grad:
            w = case.rows[k] * np.sign(dev[k])
            # d(w . x)/dF = -outer(B^T M^-T w, C x - r)
            G += case.weight * 2 * rel / case.limits[k] * (-np.outer(case.B.T @ (Mt @ w), cx))
    return J, G, dev.tolist()


def index(F: np.ndarray, poles=(), margins=(), grad: bool = True, stop_unstable=False,
          statics=()):
    """Total (J, dJ/dF, info) over the pole, margin and static cases."""
    J = 0.0
    G = np.zeros_like(F)
    info = {"radius": {}, "alpha": {}}
    unstable = False
    for c in poles:
        j, g, rad = pole_penalty(c, F, grad)
        J += j
        G += g
        info["radius"][c.name] = rad
        unstable |= rad >= 1.0
    if unstable and stop_unstable:
        return J, G, info
    for c in margins:
        # evaluated whatever the loop's stability (continuous in F; the pole cases of the
        # same loop enforce stability); reported as 0 for an unstable loop
        j, g, a = margin_penalty(c, F, grad)
        J += j
        G += g
        rad = float(np.max(np.abs(np.linalg.eigvals(c.A + c.B @ F @ c.C))))
        info["alpha"][c.name] = a if rad < 1.0 else [0.0] * len(a)
    info["static"] = {}
    for c in statics:
        j, g, dev = static_penalty(c, F, grad)
        J += j
        G += g
        info["static"][c.name] = dev
    return J, G, info
