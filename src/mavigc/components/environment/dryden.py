"""Dryden turbulence after MIL-F-8785C (low altitude): intensities, scale lengths, forming
filters and their exact discretisation. Pure Python arithmetic (host-exact, see
`mavigc.fmi.noise`), no FMI.

Spectra (MIL-F-8785C 3.7.2, Dryden form; V the airspeed of the frozen-field hypothesis,
omega in rad/s, one-sided, so that the variance is the integral of Phi over [0, inf)):

    H_u = sigma_u sqrt(2 L_u / (pi V))                  / (1 + T_u s),        T_u = L_u / V
    H_v = sigma_v sqrt(L_v / (pi V)) (1 + sqrt3 T_v s)  / (1 + T_v s)^2,      T_v = L_v / V
    H_w = sigma_w sqrt(L_w / (pi V)) (1 + sqrt3 T_w s)  / (1 + T_w s)^2,      T_w = L_w / V
    H_p = sigma_w sqrt(0.8 / V) (pi / (4 b))^(1/6) / L_w^(1/3) / (1 + T_p s), T_p = 4 b / (pi V)
    H_q = (-s / V) / (1 + T_q s) H_w,  T_q = 4 b / (pi V)   (same noise as w)
    H_r = (+s / V) / (1 + T_r s) H_v,  T_r = 3 b / (pi V)   (same noise as v)

driven by independent white noises of two-sided intensity pi (E[n(t) n(t')] = pi
delta(t - t')): then var = integral_0^inf |H(j omega)|^2 d omega = sigma^2 for u, v, w.

Low altitude (10 ft < h < 1000 ft; h in ft inside the brackets, the ratios are
dimensionless): L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2,
sigma_w = 0.1 W20, sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4.

Discretisation over a sample period Ts, exact for the sampled continuous process (Van
Loan, "Computing integrals involving the matrix exponential", IEEE TAC 23(3), 1978):

    x_{k+1} = Phi x_k + w_k,   Phi = e^{A Ts},   w_k ~ N(0, Qd),
    Qd = integral_0^Ts e^{A t} (pi B B^T) e^{A^T t} dt,

so the stationary covariance P (P = Phi P Phi^T + Qd) equals the continuous one for every
Ts: the variance does not depend on the step. (A zero-order hold of the noise with variance
1/Ts gives, for a first-order pole a, the variance sigma^2 tanh(a Ts / 2) / (a Ts / 2):
-5.4 % for the roll-rate filter, T_p = 24 ms, at Ts = 20 ms; hence not used.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mavigc.fmi.datafile import FOOT
from mavigc.fmi.noise import pow_

__all__ = ["FOOT", "LOW_ALTITUDE_RANGE", "Intensity", "Block", "Filters", "mil_low_altitude",
           "forming_filters", "discretize", "stationary_cholesky", "expm", "cholesky",
           "OUTPUTS"]

LOW_ALTITUDE_RANGE = (10.0 * FOOT, 1000.0 * FOOT)  # [m] MIL-F-8785C low-altitude model
SQRT3 = math.sqrt(3.0)

#: turbulence outputs, in this order, and (block, row) of each
OUTPUTS = ("u_g", "v_g", "w_g", "p_g", "q_g", "r_g")


@dataclass(frozen=True)
class Intensity:
    """Turbulence intensities [m/s] and scale lengths [m]."""

    sigma_u: float
    sigma_v: float
    sigma_w: float
    L_u: float
    L_v: float
    L_w: float


def mil_low_altitude(h: float, w20: float) -> Intensity:
    """MIL-F-8785C low-altitude intensities and scale lengths at altitude h [m] for the
    wind speed W20 [m/s] at 20 ft (6.1 m). h must lie in [10 ft, 1000 ft] (ValueError)."""
    lo, hi = LOW_ALTITUDE_RANGE
    if not (lo <= h <= hi):
        raise ValueError(f"altitude {h!r} m is outside the MIL-F-8785C low-altitude range "
                         f"[{lo:.3f}, {hi:.1f}] m (10 to 1000 ft)")
    base = 0.177 + 0.000823 * (h / FOOT)
    sigma_w = 0.1 * w20
    sigma_uv = sigma_w / pow_(base, 0.4)
    L_uv = h / pow_(base, 1.2)
    return Intensity(sigma_uv, sigma_uv, sigma_w, L_uv, L_uv, h)


@dataclass(frozen=True)
class Block:
    """One single-input block of the forming filters: x' = A x + B n, outputs rows of C.

    names: output names of the block; C: one row per name (over the block's states).
    """

    A: tuple[tuple[float, ...], ...]
    B: tuple[float, ...]
    names: tuple[str, ...]
    C: tuple[tuple[float, ...], ...]


@dataclass(frozen=True)
class Filters:
    """The forming filters: four blocks (u; v and r; w and q; p), 8 states in all."""

    blocks: tuple[Block, ...]

    @property
    def n(self) -> int:
        return sum(len(b.B) for b in self.blocks)


def _second_order(sigma: float, L: float, V: float, T_rate: float, sign: float,
                  name: str, rate: str) -> Block:
    """H = K (1 + sqrt3 T s) / (1 + T s)^2 (states x1, x2: controllable form) and the rate
    filter (sign s / V) / (1 + T_rate s) of its output (state x3)."""
    T = L / V
    K = sigma * math.sqrt(T / math.pi)
    g = K / (T * T)
    # y = g (x1 + sqrt3 T x2);  y' = g (-sqrt3/T x1 + (1 - 2 sqrt3) x2 + sqrt3 T n)
    k3 = sign / (V * T_rate)
    A = ((0.0, 1.0, 0.0),
         (-1.0 / (T * T), -2.0 / T, 0.0),
         (k3 * g * (-SQRT3 / T), k3 * g * (1.0 - 2.0 * SQRT3), -1.0 / T_rate))
    B = (0.0, 1.0, k3 * g * SQRT3 * T)
    C = ((g, g * SQRT3 * T, 0.0), (0.0, 0.0, 1.0))
    return Block(A, B, (name, rate), C)


def forming_filters(it: Intensity, V: float, b: float) -> Filters:
    """State-space forming filters for intensities `it`, airspeed V [m/s], span b [m]."""
    T_u = it.L_u / V
    T_p = 4.0 * b / (math.pi * V)
    T_q = 4.0 * b / (math.pi * V)
    T_r = 3.0 * b / (math.pi * V)
    K_u = it.sigma_u * math.sqrt(2.0 * T_u / math.pi)
    K_p = it.sigma_w * math.sqrt(0.8 / V) * pow_(math.pi / (4.0 * b), 1.0 / 6.0) / pow_(
        it.L_w, 1.0 / 3.0)
    u = Block(((-1.0 / T_u,),), (K_u / T_u,), ("u_g",), ((1.0,),))
    v = _second_order(it.sigma_v, it.L_v, V, T_r, +1.0, "v_g", "r_g")
    w = _second_order(it.sigma_w, it.L_w, V, T_q, -1.0, "w_g", "q_g")
    p = Block(((-1.0 / T_p,),), (K_p / T_p,), ("p_g",), ((1.0,),))
    return Filters((u, v, w, p))


# ----------------------------------------------------------------------------- matrices
# Small dense matrices as tuples of rows; every sum is accumulated left to right in a loop
# (not sum(): Python 3.12 made it compensated, so results would depend on the version).
def _mul(A, B):
    n, m, p = len(A), len(B), len(B[0])
    out = []
    for i in range(n):
        row = []
        for j in range(p):
            acc = 0.0
            for k in range(m):
                acc += A[i][k] * B[k][j]
            row.append(acc)
        out.append(tuple(row))
    return tuple(out)


def _add(A, B):
    return tuple(tuple(a + b for a, b in zip(ra, rb, strict=True))
                 for ra, rb in zip(A, B, strict=True))


def _scale(A, c):
    return tuple(tuple(a * c for a in row) for row in A)


def _eye(n):
    return tuple(tuple(1.0 if i == j else 0.0 for j in range(n)) for i in range(n))


def _transpose(A):
    return tuple(zip(*A, strict=True))


def expm(M) -> tuple:
    """Matrix exponential: scaling by 2^-s to a norm <= 1/2 (exact), Taylor series to the
    18th power (remainder < 1e-22), then s squarings."""
    n = len(M)
    norm = 0.0
    for row in M:
        acc = 0.0
        for a in row:
            acc += abs(a)
        norm = max(norm, acc)
    s = 0
    if norm > 0.5:
        s = math.frexp(norm)[1] + 1  # norm < 2^e, so norm 2^-(e+1) < 1/2
    X = tuple(tuple(math.ldexp(a, -s) for a in row) for row in M)
    E = _eye(n)
    term = _eye(n)
    for k in range(1, 19):
        term = _scale(_mul(term, X), 1.0 / k)
        E = _add(E, term)
    for _ in range(s):
        E = _mul(E, E)
    return E


def cholesky(S) -> tuple:
    """Lower-triangular L with L L^T = S for a symmetric positive semi-definite S; a pivot
    that rounding makes <= 1e-15 of the largest diagonal gives a zero column."""
    n = len(S)
    tiny = 1e-15 * max((S[i][i] for i in range(n)), default=0.0)
    L = [[0.0] * n for _ in range(n)]
    for j in range(n):
        d = S[j][j]
        for k in range(j):
            d -= L[j][k] * L[j][k]
        if d <= tiny:
            continue
        L[j][j] = math.sqrt(d)
        for i in range(j + 1, n):
            acc = S[i][j]
            for k in range(j):
                acc -= L[i][k] * L[j][k]
            L[i][j] = acc / L[j][j]
    return tuple(tuple(row) for row in L)


def discretize(block: Block, Ts: float) -> tuple[tuple, tuple]:
    """(Phi, Qd) of one block over Ts [s], Van Loan: expm([[-A, pi B B^T], [0, A^T]] Ts)
    = [[., E12], [0, E22]], Phi = E22^T, Qd = Phi E12 (symmetrised)."""
    A, B = block.A, block.B
    n = len(B)
    Q = tuple(tuple(math.pi * B[i] * B[j] for j in range(n)) for i in range(n))
    At = _transpose(A)
    M = tuple(tuple(-A[i][j] * Ts for j in range(n)) + tuple(Q[i][j] * Ts for j in range(n))
              for i in range(n)) + tuple(
        tuple(0.0 for _ in range(n)) + tuple(At[i][j] * Ts for j in range(n))
        for i in range(n))
    E = expm(M)
    E12 = tuple(row[n:] for row in E[:n])
    Phi = _transpose(tuple(row[n:] for row in E[n:]))
    Qd = _mul(Phi, E12)
    Qd = tuple(tuple(0.5 * (Qd[i][j] + Qd[j][i]) for j in range(n)) for i in range(n))
    return Phi, Qd


def stationary_covariance(Phi, Qd) -> tuple:
    """P = sum_k Phi^k Qd Phi^kT by doubling (P <- P + F P F^T, F <- F^2) until F < 1e-18."""
    P, F = Qd, Phi
    for _ in range(80):
        P = _add(P, _mul(_mul(F, P), _transpose(F)))
        F = _mul(F, F)
        if max(abs(a) for row in F for a in row) < 1e-18:
            break
    else:  # pragma: no cover - every block is stable
        raise ValueError("forming filter is not stable")
    return tuple(tuple(0.5 * (P[i][j] + P[j][i]) for j in range(len(P))) for i in range(len(P)))


def stationary_cholesky(Phi, Qd) -> tuple:
    """Cholesky factor of the stationary covariance (initial state of a stationary run)."""
    return cholesky(stationary_covariance(Phi, Qd))
