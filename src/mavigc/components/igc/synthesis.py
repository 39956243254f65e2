"""Discrete static-output-feedback H-infinity synthesis of the IGC gain F_d (paper sec. IV-A).

Generalised plant (paper Fig. "H-infinity control architecture", eqs. cplant1-cplant5):
    exogenous  w = Y_r = [h_r, x1_r]                       (m, m)
    control    u = U_I = [elevator cmd, rudder cmd, thrust] (rad, rad, N)
    E  = Y_r - Y1,  Y1 = [h, x1]
    Z1 = W1 E (low-pass), Z2 = W2 Y1 (high-pass), Z3 = W3 U_I (constant)
    Y_d = Y_I - S_r Y_r  (the 7 measured outputs minus the references on h and x1;
          E enters the gain with the sign flipped so that F_d acts on Y_I as deployed)
Discretised with zero-order hold at T = 0.02 s. Law U = F Y_d (eq. igclaw), F 3x7.

LMI (paper eq. lmi1) extended with the discrete bounded-real lemma in the same slack form
(de Oliveira, Bernussou and Geromel 1999):
    [[P,        0,        A_cl' N',      C_cl'],
     [0,        gamma I,  B_cl' N',      D_cl'],
     [N A_cl,   N B_cl,   N + N' - P,    0    ],
     [C_cl,     D_cl,     0,             gamma I]] > 0
with A_cl = A + Bu F Cy, B_cl = Bw + Bu F Dyw, C_cl = Cz + Dzu F Cy, D_cl = Dzw + Dzu F Dyw.
It implies P > 0, rho(A_cl) < 1 and ||T_zw||_inf < gamma (drop the 2nd and 4th block rows and
columns and it is the paper's LMI).

The search (what makes the bilinear problem tractable): the GA (scipy
differential_evolution, the paper's "GA") searches F itself, through the affine map of
`GainMap` (F = reshape(T z + c): fixed columns, the d column tied), scored by the
paper's damping index (plus delay and robustness terms). Then an alternating refinement:
with F fixed, solve for (P, N) unstructured (the certificate, N is the slack N_d); with that
N fixed, solve the LMI for (P, F, gamma) -- the paper's exact step (N_d fixed, solve for
P_d, F_d) -- repeated while gamma decreases and the damping index does not worsen. (A
structured slack N Bu = Bu diag(m), which makes the problem jointly convex, was tried and
removed: infeasible on this plant, see README.)
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm

from mavigc.components.igc.gains import (
    SAMPLE_PERIOD,  # s (one definition, shared with the FMU)
)
from mavigc.components.igc.igc_model import XI, YI, IgcModel
from mavigc.components.igc.modes import mode_summary
from mavigc.components.igc.weights import Weights, weight_state_space

__all__ = [
    "SAMPLE_PERIOD",
    "GeneralisedPlant",
    "SynthesisResult",
    "generalised_plant",
    "discretize",
    "delay_augment",
    "delayed_radius",
    "delay_index",
    "modal_index",
    "closed_loop",
    "hinf_norm_discrete",
    "damping_index",
    "solve_lmi_fixed_n",
    "certificate_fixed_f",
    "ga_stabilising_gain",
    "design",
    "balance",
]

log = logging.getLogger(__name__)


def discretize(A, B, dt):
    """Zero-order-hold discretisation of (A, B) [dt in s]."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = expm(M * dt)
    return E[:n, :n], E[:n, n:]


def delay_augment(Ad, Bd, C, delay: int = 1):
    """Discrete plant with `delay` extra samples of computational delay on the command (the
    standard model: U computed from y_k is applied over [t_{k+delay}, t_{k+delay+1})):
    x_{k+1} = Ad x_k + Bd u_{k-delay}. State [x, u_{k-delay}, ..., u_{k-1}]; the static law
    u_k = F C x_k closes as Ad_a + Bd_a F C_a. Returns (Ad_a, Bd_a, C_a)."""
    if delay <= 0:
        return Ad, Bd, C
    n, m = Bd.shape
    N = n + delay * m
    Aa = np.zeros((N, N))
    Aa[:n, :n] = Ad
    Aa[:n, n:n + m] = Bd
    for i in range(delay - 1):  # shift register u_{k-delay} <- ... <- u_{k-1}
        Aa[n + i * m:n + (i + 1) * m, n + (i + 1) * m:n + (i + 2) * m] = np.eye(m)
    Ba = np.zeros((N, m))
    Ba[N - m:] = np.eye(m)
    Ca = np.hstack([C, np.zeros((C.shape[0], delay * m))])
    return Aa, Ba, Ca


def delayed_radius(model, F, dt=SAMPLE_PERIOD, delay: int = 1) -> float:
    """Spectral radius of the static-output-feedback loop with `delay` extra samples."""
    Aa, Ba, Ca = delay_augment(*discretize(model.A, model.B, dt), model.C, delay)
    return float(np.max(np.abs(np.linalg.eigvals(Aa + Ba @ F @ Ca))))


#: pole region the delayed loops must meet (GA index + refinement acceptance): Schur stable
#: with the no-delay index's margin (radius 0.9995), and every oscillatory pole faster than
#: DELAY_FAST rad/s (the modes the delay acts on; the slow ones are scored without delay)
#: damped at least DELAY_ZETA_MIN
DELAY_RADIUS_MAX = 0.9995
DELAY_ZETA_MIN = 0.15
DELAY_FAST = 3.0  # rad/s


def delay_index(Acl: np.ndarray, dt: float, radius_max: float = DELAY_RADIUS_MAX,
                zeta_min: float = DELAY_ZETA_MIN) -> float:
    """Penalty (0 = met) on the poles of a delay-augmented closed loop: radius above
    radius_max and oscillatory poles with damping (of ln(z)/dt) below zeta_min."""
    z = np.linalg.eigvals(Acl)
    az = np.abs(z)
    J = 1e5 * float(np.sum(np.maximum(0.0, az - radius_max) ** 2))
    s = np.log(np.where(az < 1e-300, 1e-300, z)) / dt
    osc = (np.abs(s.imag) > 1e-6) & (np.abs(s) > DELAY_FAST)
    if np.any(osc):
        zeta = -s.real[osc] / np.abs(s[osc])
        J += 10.0 * float(np.sum(np.maximum(0.0, zeta_min - zeta) ** 2))
    return J


class DesignError(RuntimeError):
    """The synthesis found no acceptable gain (not bad input: try another seed or design
    point)."""


@dataclass(frozen=True)
class GeneralisedPlant:
    """Discrete generalised plant x+ = A x + Bw w + Bu u, z = Cz x + Dzw w + Dzu u,
    y = Cy x + Dyw w (y = Y_d, w = Y_r, u = U_I)."""

    A: np.ndarray
    Bw: np.ndarray
    Bu: np.ndarray
    Cz: np.ndarray
    Dzw: np.ndarray
    Dzu: np.ndarray
    Cy: np.ndarray
    Dyw: np.ndarray
    dt: float
    n_plant: int = 15


def generalised_plant(model: IgcModel, weights: Weights, dt: float = SAMPLE_PERIOD,
                      tracked=(YI.H, YI.X1)) -> GeneralisedPlant:
    """Build and discretise (ZOH) the paper's weighted generalised plant."""
    Ap, Bp, Cp = model.A, model.B, model.C
    n = Ap.shape[0]
    C1 = Cp[list(tracked)]
    (a1, b1, c1, d1), (a2, b2, c2, d2) = weight_state_space(weights)
    nw1, nw2 = a1.shape[0], a2.shape[0]
    N = n + nw1 + nw2
    A = np.zeros((N, N))
    Bw = np.zeros((N, 2))
    Bu = np.zeros((N, 3))
    A[:n, :n] = Ap
    Bu[:n] = Bp
    # W1 driven by E = w - C1 x
    A[n:n + nw1, :n] = -b1 @ C1
    A[n:n + nw1, n:n + nw1] = a1
    Bw[n:n + nw1] = b1
    # W2 driven by Y1 = C1 x
    A[n + nw1:, :n] = b2 @ C1
    A[n + nw1:, n + nw1:] = a2
    k3 = np.diag(weights.w3_gain)
    Cz = np.zeros((2 + 2 + 3, N))
    Dzw = np.zeros((7, 2))
    Dzu = np.zeros((7, 3))
    Cz[0:2, n:n + nw1] = c1
    Dzw[0:2] = d1
    Cz[2:4, :n] = d2 @ C1
    Cz[2:4, n + nw1:] = c2
    Dzu[4:7] = k3
    ny = Cp.shape[0]
    Cy = np.zeros((ny, N))
    Cy[:, :n] = Cp
    Dyw = np.zeros((ny, 2))
    for j, yi in enumerate(tracked):
        Dyw[yi, j] = -1.0
    Ad, Bd = discretize(A, np.hstack([Bw, Bu]), dt)
    return GeneralisedPlant(Ad, Bd[:, :2], Bd[:, 2:], Cz, Dzw, Dzu, Cy, Dyw, dt, n)


def closed_loop(g: GeneralisedPlant, F: np.ndarray):
    """Discrete closed loop (A_cl, B_cl, C_cl, D_cl) of the generalised plant with u = F y."""
    Acl = g.A + g.Bu @ F @ g.Cy
    Bcl = g.Bw + g.Bu @ F @ g.Dyw
    Ccl = g.Cz + g.Dzu @ F @ g.Cy
    Dcl = g.Dzw + g.Dzu @ F @ g.Dyw
    return Acl, Bcl, Ccl, Dcl


def hinf_norm_discrete(A, B, C, D, dt, n_freq=4000):
    """H-infinity norm of a discrete system by a dense sweep of the unit circle (+ refinement).

    Returns (norm, omega_peak [rad/s]). Infinite if the system is not Schur stable.
    """
    if np.max(np.abs(np.linalg.eigvals(A))) >= 1.0:
        return float("inf"), float("nan")
    wN = np.pi / dt
    w = np.concatenate([[0.0], np.logspace(-4, np.log10(wN), n_freq)])
    n = A.shape[0]
    eye = np.eye(n)

    def sv(om):
        z = np.exp(1j * om * dt)
        G = C @ np.linalg.solve(z * eye - A, B) + D
        return np.linalg.svd(G, compute_uv=False)[0]

    vals = np.array([sv(om) for om in w])
    k = int(np.argmax(vals))
    lo, hi = w[max(k - 1, 0)], w[min(k + 1, len(w) - 1)]
    fine = np.linspace(lo, hi, 200)
    fv = np.array([sv(om) for om in fine])
    j = int(np.argmax(fv))
    return float(max(fv[j], vals[k])), float(fine[j] if fv[j] >= vals[k] else w[k])


def plant_closed_loop_discrete(model: IgcModel, F: np.ndarray, dt: float = SAMPLE_PERIOD):
    """Discrete 15-state closed loop A_d + B_d F C (the deployed loop, no weights)."""
    Ad, Bd = discretize(model.A, model.B, dt)
    return Ad + Bd @ F @ model.C


def modal_index(F: np.ndarray, mats, dmats, dt: float, zeta_min: float,
                unstable: tuple[float, float, float, float], start: float = 0.0,
                extra=None) -> float:
    """The GA's index of the gain F: `start` + damping_index of each loop (A, B, C) of
    `mats` closed by u = F C x (+ extra(i, F) for loop i, if given) + delay_index of each
    delayed loop of `dmats`. A loop that is not Schur stable (spectral radius r >= 1)
    returns a + b r at once (undelayed; `unstable` = (a, b, c, d)), or c + d r (delayed)."""
    a, b, c, d = unstable
    J = start
    for i, (Ad, Bd, C) in enumerate(mats):
        Acl = Ad + Bd @ F @ C
        r = float(np.max(np.abs(np.linalg.eigvals(Acl))))
        if r >= 1.0:
            return a + b * r
        J += damping_index(mode_summary(Acl, dt=dt), zeta_min)
        if extra is not None:
            J += extra(i, F)
    for Ad, Bd, C in dmats:
        Acl = Ad + Bd @ F @ C
        r = float(np.max(np.abs(np.linalg.eigvals(Acl))))
        if r >= 1.0:
            return c + d * r
        J += delay_index(Acl, dt)
    return J


def damping_index(modes: dict, zeta_min: float = 0.4) -> float:
    """GA index (dimensionless, 0 = all targets met): short-period/Dutch-roll damping shortfall
    below zeta_min, spiral/altitude poles not left of -0.05 1/s, other modes' damping < 0.2,
    any complex pole's damping < 0.25, spectral radius above 0.9995."""
    J = 3.0 * max(0.0, 0.25 - modes.get("min_zeta", 1.0))
    for k in ("short_period", "dutch_roll"):
        z = modes[k]["zeta"]
        J += 10.0 * max(0.0, zeta_min - (z if np.isfinite(z) else -1.0))
    for k in ("spiral", "altitude"):
        p = modes[k]["pole"]
        J += 5.0 * max(0.0, (p if np.isfinite(p) else 1.0) + 0.05)
    for k in ("phugoid", "guidance", "elevator_servo", "rudder_servo"):
        z = modes[k]["zeta"]
        J += 3.0 * max(0.0, 0.2 - (z if np.isfinite(z) else -1.0))
    J += 100.0 * max(0.0, modes["spectral_radius"] - DELAY_RADIUS_MAX)
    return J


def _solve(prob, solver, getF, gam):
    """Solve with `solver`; fall back to SCS (bounded iterations) only if it fails."""
    cp = __import__("cvxpy")
    order = [solver] + (["SCS"] if solver != "SCS" else [])
    import warnings

    for s in order:
        opts = {"max_iters": 20000} if s == "SCS" else {}
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)  # "may be inaccurate": verified
                prob.solve(solver=s, verbose=False, **opts)
        except (cp.error.SolverError, ArithmeticError, ValueError) as exc:
            log.debug("solver %s failed after %.2f s: %s", s, time.perf_counter() - t0, exc)
            continue
        log.debug("solver %s: %s in %.2f s", s, prob.status, time.perf_counter() - t0)
        if prob.status in ("optimal", "optimal_inaccurate") and gam.value is not None:
            F = getF()
            if F is not None and np.all(np.isfinite(F)):
                return F, float(gam.value), s, prob.status
    return None, float("inf"), order[-1], prob.status


def solve_lmi_fixed_n(g: GeneralisedPlant, N: np.ndarray, solver="CLARABEL", eps=1e-7,
                      gmap: GainMap | None = None):
    """The paper's step: N_d fixed, solve the (now linear) LMI for P, F, gamma.
    gmap: F restricted to the affine set F = reshape(T z + c) (fixed columns, d column)."""
    import cvxpy as cp

    n = g.A.shape[0]
    nw, nz = g.Bw.shape[1], g.Cz.shape[0]
    nu, ny = g.Bu.shape[1], g.Cy.shape[0]
    P = cp.Variable((n, n), symmetric=True)
    if gmap is None:
        F = cp.Variable((nu, ny))
    else:
        z = cp.Variable(gmap.T.shape[1])
        F = cp.reshape(gmap.T @ z + gmap.c, (nu, ny), order="C")
    gam = cp.Variable(nonneg=True)
    NA = N @ g.A + (N @ g.Bu) @ F @ g.Cy
    NB = N @ g.Bw + (N @ g.Bu) @ F @ g.Dyw
    Ccl = g.Cz + g.Dzu @ F @ g.Cy
    Dcl = g.Dzw + g.Dzu @ F @ g.Dyw
    Z = np.zeros
    lmi = cp.bmat([
        [P, Z((n, nw)), NA.T, Ccl.T],
        [Z((nw, n)), gam * np.eye(nw), NB.T, Dcl.T],
        [NA, NB, N + N.T - P, Z((n, nz))],
        [Ccl, Dcl, Z((nz, n)), gam * np.eye(nz)],
    ])
    cons = [0.5 * (lmi + lmi.T) >> eps * np.eye(2 * n + nw + nz)]
    prob = cp.Problem(cp.Minimize(gam), cons)
    return _solve(prob, solver, lambda: F.value, gam)


def certificate_fixed_f(g: GeneralisedPlant, F: np.ndarray, solver="CLARABEL", eps=1e-7):
    """F fixed: solve for (P, N) unstructured and gamma. Returns (N, gamma) or (None, inf)."""
    import cvxpy as cp

    n = g.A.shape[0]
    nw, nz = g.Bw.shape[1], g.Cz.shape[0]
    Acl, Bcl, Ccl, Dcl = closed_loop(g, F)
    P = cp.Variable((n, n), symmetric=True)
    N = cp.Variable((n, n))
    gam = cp.Variable(nonneg=True)
    Z = np.zeros
    NA, NB = N @ Acl, N @ Bcl
    lmi = cp.bmat([
        [P, Z((n, nw)), NA.T, Ccl.T],
        [Z((nw, n)), gam * np.eye(nw), NB.T, Dcl.T],
        [NA, NB, N + N.T - P, Z((n, nz))],
        [Ccl, Dcl, Z((nz, n)), gam * np.eye(nz)],
    ])
    prob = cp.Problem(cp.Minimize(gam), [0.5 * (lmi + lmi.T) >> eps * np.eye(2 * n + nw + nz)])
    Nv, gv, _, _ = _solve(prob, solver, lambda: N.value, gam)
    return Nv, gv


@dataclass
class SynthesisResult:
    """Outcome of `design`."""

    F: np.ndarray  # 3x7 gain on Y_d = Y_I - references (the paper's F_d)
    gamma: float  # H-infinity bound claimed by the last accepted LMI solve
    gamma_sweep: float  # measured by the unit-circle frequency sweep (<= gamma)
    N: np.ndarray  # slack N_d of the last accepted LMI solve (balanced coordinates)
    weights: Weights
    modes: dict
    index: float
    solver: str
    status: str
    seed: int
    n_evaluations: int
    elapsed_s: float
    history: list = field(default_factory=list)


def balance(g: GeneralisedPlant) -> GeneralisedPlant:
    """Diagonal state scaling x = T xb (scipy matrix_balance) for LMI conditioning; F unchanged."""
    from scipy.linalg import matrix_balance

    _, (sc, _) = matrix_balance(g.A, permute=False, separate=True)
    T, Ti = np.diag(sc), np.diag(1.0 / sc)
    return GeneralisedPlant(Ti @ g.A @ T, Ti @ g.Bw, Ti @ g.Bu, g.Cz @ T, g.Dzw, g.Dzu, g.Cy @ T,
                            g.Dyw, g.dt, g.n_plant)


def _verified(g: GeneralisedPlant, F: np.ndarray, gamma: float, rtol: float = 1e-3) -> bool:
    """Solver-independent check: Schur stable and swept H-infinity norm <= claimed gamma."""
    Acl, Bcl, Ccl, Dcl = closed_loop(g, F)
    if not np.isfinite(gamma) or np.max(np.abs(np.linalg.eigvals(Acl))) >= 1.0:
        return False
    gs, _ = hinf_norm_discrete(Acl, Bcl, Ccl, Dcl, g.dt, n_freq=1500)
    return gs <= gamma * (1 + rtol) + 1e-9


def steady_state(model: IgcModel, target: str = "ac"):
    """Linear steady state per unit of a_c [m/s^2] ("ac") or of phi [rad] ("phi") of the
    airframe + servos (x1, x2 excluded), with h' = 0 and h = 0: the least-norm solution of
    A x + B u = 0, a_c(x) = 1 (or phi = 1), h = 0. Returns (x 15, u 3, y 7 with y[x1] = 0)."""
    keep = [i for i in range(15) if i not in (XI.X1, XI.X2)]
    n = len(keep)
    A = model.A[np.ix_(keep, keep)]
    B = model.B[keep]
    row = np.zeros(n + 3)
    if target == "ac":
        row[:9] = model.ac_row[:9]
        row[keep.index(XI.DR)] += model.ac_row[9]
    else:
        row[keep.index(XI.PHI)] = 1.0
    hrow = np.zeros(n + 3)
    hrow[keep.index(XI.H)] = 1.0
    M = np.vstack([np.hstack([A, B]), row, hrow])
    rhs = np.zeros(n + 2)
    rhs[n] = 1.0
    z, *_ = np.linalg.lstsq(M, rhs, rcond=None)
    if np.linalg.norm(M @ z - rhs) > 1e-8:
        raise ValueError(f"no linear steady state with unit {target}")
    x = np.zeros(15)
    x[keep] = z[:n]
    u = z[n:]
    y = model.C @ x
    y[YI.X1] = 0.0
    return x, u, y


@dataclass(frozen=True)
class GainMap:
    """Affine parametrisation F = reshape(T z + c) of the 3x7 gain by GA variables z (21)."""

    T: np.ndarray  # 21x21
    c: np.ndarray  # 21

    def F(self, z: np.ndarray) -> np.ndarray:
        return (self.T @ z + self.c).reshape(3, 7)

    def grad(self, gF: np.ndarray) -> np.ndarray:
        return self.T.T @ gF.ravel()


def gain_map(column_scale=None, d_column=None) -> GainMap:
    """The GA's box scaling; with d_column = (k, u_ff, y_ff) the x1 column is not free but
    F[:, x1] = k (u_ff - F[:, :6] y_ff[:6]), which makes the steady state under a constant
    miss distance d exactly the linear steady turn with a_c = k d and h = h_ref."""
    S = np.outer(GA_ROW_SCALE, GA_COLUMN_SCALE if column_scale is None else column_scale)
    T = np.diag(S.ravel())
    c = np.zeros(21)
    if d_column is not None:
        k, u_ff, y_ff = d_column
        for i in range(3):
            r = i * 7 + YI.X1
            T[r, :] = 0.0
            for j in range(6):
                T[r, i * 7 + j] = -k * y_ff[j] * S[i, j]
            c[r] = k * u_ff[i]
    return GainMap(T, c)


#: static guidance targets (see static_guidance): a_c per metre of steady miss distance at
#: least PPN's N Va^2 / r_a^2 at r_a = 80 m (3 * 64 / 6400 = 0.03 1/s^2), and at most
#: 0.02 m of altitude deviation per metre of miss distance
STATIC_AC_MIN = 0.03  # 1/s^2
STATIC_H_MAX = 0.02  # m/m


def static_guidance(model: IgcModel, F: np.ndarray):
    """Steady response of the closed airframe loop to a constant miss distance d (the real d
    is not an integrator of the Theorem-I chain: d' = -r_a a_c / Va): returns
    (a_c / d [1/s^2], h / d [m/m]) with x1 held as an input and x2 removed."""
    keep = [i for i in range(15) if i not in (XI.X1, XI.X2)]
    A = model.A[np.ix_(keep, keep)]
    B = model.B[keep]
    C = model.C[:, keep]
    try:
        xss = -np.linalg.solve(A + B @ F @ C, B @ F[:, YI.X1])
    except np.linalg.LinAlgError:
        return 0.0, float("inf")
    ac = float(model.ac_row[:9] @ xss[:9] + model.ac_row[9] * xss[keep.index(XI.DR)])
    return ac, float(xss[XI.H])


def static_index(model: IgcModel, F: np.ndarray) -> float:
    """Penalty (0 = met) for the static guidance targets STATIC_AC_MIN, STATIC_H_MAX."""
    ac, hd = static_guidance(model, F)
    return (10.0 * max(0.0, 1.0 - ac / STATIC_AC_MIN)
            + 5.0 * max(0.0, abs(hd) - STATIC_H_MAX) / STATIC_H_MAX)


def _evaluate(model, g, F, zeta_min=0.4, static=False):
    Acl = plant_closed_loop_discrete(model, F, g.dt)
    modes = mode_summary(Acl, dt=g.dt)
    J = damping_index(modes, zeta_min)
    if static:
        J += static_index(model, F)
    return modes, J


def pole_region_penalty(Ad, Bd, C, F, dt, S=None, zeta_min=0.45, sigma_max=-0.05,
                        radius_max=0.998):
    """Smooth penalty (and gradient wrt F, times S elementwise) keeping every closed-loop pole
    of Ad + Bd F C inside |z| < radius_max, with continuous equivalent s = ln(z)/dt to the
    left of sigma_max [1/s] and, if oscillatory, damping >= zeta_min. Analytic eigenvalue
    derivatives d lambda = l^H Bd dF C r / (l^H r)."""
    from scipy.linalg import eig

    Acl = Ad + Bd @ F @ C
    ev, L, R = eig(Acl, left=True, right=True)
    Ss = np.ones_like(F) if S is None else np.where(S == 0, 1.0, S)
    J = 1e-4 * float(np.sum((F / Ss) ** 2))
    G = 2e-4 * F / Ss**2
    for i, z in enumerate(ev):
        l, r = L[:, i], R[:, i]
        g = np.outer(np.conj(l) @ Bd, C @ r) / (np.conj(l) @ r)  # d z / d F
        az = abs(z)
        if az > radius_max:
            J += 1e3 * (az - radius_max) ** 2
            G += 2e3 * (az - radius_max) * np.real(np.conj(z) * g) / az
        sp = np.log(z) / dt
        ds = g / (z * dt)
        if sp.real > sigma_max:
            J += (sp.real - sigma_max) ** 2
            G += 2 * (sp.real - sigma_max) * np.real(ds)
        if abs(sp.imag) > 1e-6:
            w = abs(sp)
            zeta = -sp.real / w
            if zeta < zeta_min:
                # d zeta = -(Re ds)/w + Re(s) Re(conj(s) ds)/w^3
                dz = -np.real(ds) / w + sp.real * np.real(np.conj(sp) * ds) / w**3
                J += 10 * (zeta_min - zeta) ** 2
                G += -20 * (zeta_min - zeta) * dz
    if S is not None:
        G = G * S
    return J, G.ravel()


# Column scales of the GA's search box for F (rad or N of command per unit of Y_I):
# q [rad/s], theta [rad], h [m], p [rad/s], r [rad/s], phi [rad], x1 [m]
GA_COLUMN_SCALE = np.array([0.5, 1.0, 0.2, 0.5, 0.5, 1.0, 0.1])
GA_ROW_SCALE = np.array([1.0, 1.0, 0.5])  # elevator [rad], rudder [rad], thrust [N]


def ga_stabilising_gain(model: IgcModel, seed: int = 1, quick: bool = False,
                        zeta_min: float = 0.4, dt: float = SAMPLE_PERIOD,
                        maxiter: int | None = None, popsize: int | None = None,
                        column_scale: np.ndarray | None = None, extra_models=(),
                        static: bool = False, gmap: GainMap | None = None,
                        delayed_models=(), delay: int = 1):
    """Stage A (the paper's GA): differential evolution over the 21 entries of F (scaled box)
    minimising damping_index of the labelled closed-loop modes (+ 1e-3 |F|^2 to keep the
    gain small), summed over the design model and `extra_models` (other trims the same gain
    must hold); static: add static_index (the guidance targets) per model; delayed_models:
    models whose loop closed with `delay` extra samples of computational delay (see
    delay_augment) must be Schur stable too, scored by delay_index.
    Returns (F, index, n_evaluations)."""
    from scipy.optimize import differential_evolution

    models = (model, *extra_models)
    mats = [(*discretize(m.A, m.B, dt), m.C) for m in models]
    dmats = [delay_augment(*discretize(m.A, m.B, dt), m.C, delay) for m in delayed_models]
    gmap = gmap or gain_map(column_scale)

    def cost(x):
        F = gmap.F(x)
        extra = (lambda i, F: static_index(models[i], F)) if static else None
        # delayed loops: unstable ranks below any stable gain
        return modal_index(F, mats, dmats, dt, zeta_min, (100.0, 100.0, 50.0, 40.0),
                           start=1e-3 * float(x @ x), extra=extra)

    # warm start (deterministic): L-BFGS on a smooth pole-region penalty with analytic
    # eigenvalue derivatives, from zero and from seeded points; the DE then starts from it.
    from scipy.optimize import minimize

    rng = np.random.default_rng(seed)

    def static_smooth(x):
        J = 0.0
        for m in models:
            ac, hd = static_guidance(m, gmap.F(x))
            J += (max(0.0, 1.0 - ac / STATIC_AC_MIN) ** 2
                  + (max(0.0, abs(hd) - STATIC_H_MAX) / STATIC_H_MAX) ** 2)
        return J

    def smooth(x):
        J, G = 0.0, np.zeros(21)
        F = gmap.F(x)
        for Ad, Bd, C in mats:
            j, g = pole_region_penalty(Ad, Bd, C, F, dt)
            J, G = J + j, G + gmap.grad(g.reshape(3, 7))
        for Ad, Bd, C in dmats:
            j, g = pole_region_penalty(Ad, Bd, C, F, dt, zeta_min=DELAY_ZETA_MIN,
                                       sigma_max=-0.01, radius_max=DELAY_RADIUS_MAX)
            J, G = J + j, G + gmap.grad(g.reshape(3, 7))
        if static:  # cheap: 13-state solves, central differences
            J += static_smooth(x)
            for i in range(21):
                e = np.zeros(21)
                e[i] = 1e-6
                G[i] += (static_smooth(x + e) - static_smooth(x - e)) / 2e-6
        return J, G

    x0, f0, nfev = np.zeros(21), cost(np.zeros(21)), 1
    for k in range(24 if quick else 48):
        start = rng.uniform(-0.02, 0.02, 21) if k == 0 else rng.uniform(-0.3, 0.3, 21)
        r = minimize(smooth, start, jac=True, method="L-BFGS-B", bounds=[(-1.0, 1.0)] * 21,
                     options={"maxiter": 600})
        nfev += r.nfev
        fc = cost(r.x)
        if fc < f0:
            x0, f0 = r.x, fc
        if quick and f0 < 0.05:
            break
    de = differential_evolution(
        cost, [(-1.0, 1.0)] * 21, seed=seed, x0=x0,
        maxiter=maxiter if maxiter is not None else (15 if quick else 150),
        popsize=popsize if popsize is not None else (5 if quick else 10),
        tol=1e-8, polish=False, init="sobol",
    )
    nfev += de.nfev
    if f0 < de.fun:
        return gmap.F(x0), f0, nfev
    return gmap.F(de.x), float(de.fun), int(nfev)


def design(model: IgcModel, weights: Weights | None = None, seed: int = 1, quick: bool = False,
           solver: str = "CLARABEL", zeta_min: float = 0.4, refine_steps: int | None = None,
           index_tolerance: float = 1e-3, maxiter: int | None = None,
           popsize: int | None = None, tracked=(YI.H, YI.X1),
           column_scale: np.ndarray | None = None, extra_models=(),
           static: bool = False, d_column=None, delayed_models=(),
           delay: int = 1) -> SynthesisResult:
    """Full design: GA (stage A) -> LMI certificate (P, N_d | F) -> paper LMI (P, F, gamma | N_d),
    alternating while gamma decreases and the damping index stays within index_tolerance of
    its best. Deterministic for a given seed. quick: small GA and one refinement (< 30 s).
    extra_models: further IGC models (other trims) the gain must also stabilise; they enter
    the GA index and the acceptance of every refinement step (gamma is the design model's).
    static: add the static guidance index. d_column: (k, u_ff, y_ff) ties the x1 column to
    the rest (see gain_map) so a steady miss distance d commands the steady turn a_c = k d.
    delayed_models: models whose loop with `delay` extra samples of computational delay must
    also be Schur stable (GA index and acceptance of every refinement step; the LMI
    certificate and gamma remain those of the no-delay design loop)."""
    t0 = time.perf_counter()
    weights = weights or Weights()
    refine_steps = refine_steps if refine_steps is not None else (1 if quick else 6)
    gp = generalised_plant(model, weights, tracked=tracked)
    gb = balance(gp)
    gmap = gain_map(column_scale, d_column)
    F, J0, nfev = ga_stabilising_gain(model, seed, quick, zeta_min, gp.dt, maxiter, popsize,
                                      column_scale, extra_models, static, gmap,
                                      delayed_models, delay)
    dmats = [delay_augment(*discretize(m.A, m.B, gp.dt), m.C, delay) for m in delayed_models]

    def evaluate(F):
        modes, J = _evaluate(model, gp, F, zeta_min, static)
        for m in extra_models:
            J += _evaluate(m, gp, F, zeta_min, static)[1]
        for Ad, Bd, C in dmats:
            Acl = Ad + Bd @ F @ C
            if np.max(np.abs(np.linalg.eigvals(Acl))) >= 1.0:
                J += 1e3
            J += delay_index(Acl, gp.dt)
        return modes, J

    modes, J = evaluate(F)
    history = [{"stage": "ga", "index": J, "evaluations": nfev}]
    Nfix, gam = certificate_fixed_f(gb, F, solver)
    s_used, st_used = solver, "certificate"
    certified = Nfix is not None and _verified(gp, F, gam)
    if not certified:
        # numerical failure of the SDP (seen with Clarabel on slow, nearly uncontrollable
        # closed-loop modes): keep the GA gain, report the swept norm, no refinement
        if np.max(np.abs(np.linalg.eigvals(closed_loop(gp, F)[0]))) >= 1.0:
            raise DesignError("the GA found no stabilising gain")
        log.warning("LMI certificate failed for the GA gain; gamma from the frequency sweep")
        gam = hinf_norm_discrete(*closed_loop(gp, F), gp.dt)[0]
        s_used, st_used, Nfix = "none", "lmi_certificate_failed_gamma_from_sweep", None
        refine_steps = 0
    history.append({"stage": "certificate", "gamma": gam, "index": J, "certified": certified})
    best = (F, gam, Nfix, modes, J)
    for _ in range(refine_steps):
        F2, g2, s2, st2 = solve_lmi_fixed_n(gb, Nfix, solver, gmap=gmap)
        if F2 is None:
            break
        m2, J2 = evaluate(F2)
        # keep damping: step back toward the previous gain until the index is acceptable
        lam = 1.0
        while J2 > best[4] + index_tolerance and lam > 1e-3:
            lam *= 0.5
            F2 = best[0] + lam * (F2 - best[0])
            m2, J2 = evaluate(F2)
        N2, g2c = certificate_fixed_f(gb, F2, solver)
        history.append({"stage": "refine", "gamma": g2c, "index": J2, "step": lam})
        if (N2 is None or g2c >= best[1] - 1e-6 * max(1.0, best[1])
                or not _verified(gp, F2, g2c)):
            break
        best = (F2, g2c, N2, m2, J2)
        Nfix, s_used, st_used = N2, s2, st2
    F, gam, Nfix, modes, J = best
    Acl, Bcl, Ccl, Dcl = closed_loop(gp, F)
    gsw, _ = hinf_norm_discrete(Acl, Bcl, Ccl, Dcl, gp.dt)
    return SynthesisResult(
        F=F, gamma=gam, gamma_sweep=gsw, N=Nfix, weights=weights, modes=modes, index=J,
        solver=s_used, status=st_used, seed=seed, n_evaluations=nfev,
        elapsed_s=time.perf_counter() - t0, history=history,
    )


