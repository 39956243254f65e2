"""Stability margins of the sampled loop at the plant input: disk margins (loop at a time
and all channels at once) and the delay margin. numpy (+ scipy.optimize for the D-scales).

Loop broken at the plant input (the three commands): x+ = A x + B u, u = K x with
K = F C (the deployed static law), so the return ratio is L(z) = -K (zI - A)^-1 B and the
input sensitivity S = (I + L)^-1 (negative-feedback convention).

Disk margin (Seiler, Packard, Gahinet, "An introduction to disk margins", IEEE CSM 40(5),
2020), balanced (skew 0): alpha = 1 / max_w mu(S - I/2); the loop stays stable for every
simultaneous gain and phase variation f in the disk with real-axis intercepts
[(1 - alpha/2)/(1 + alpha/2), (1 + alpha/2)/(1 - alpha/2)]: gain +-20 log10((1 + alpha/2) /
(1 - alpha/2)) dB, phase +-2 atan(alpha/2).
- loop at a time (one channel perturbed, the others closed): the scalar loop's sensitivity
  is S_ii, the diagonal entry of the MIMO input sensitivity, so alpha_i = 1/max|S_ii - 1/2|
  (exact);
- all channels at once (a diagonal complex perturbation): mu of a 3x3 matrix is bounded
  from above by min_D sigma_max(D M D^-1) over positive diagonal D (exact for up to three
  complex blocks, Doyle 1982), computed here per frequency by a Nelder-Mead search over
  log D (python-control's disk_margins needs slycot's ab13md for the MIMO case, which is not
  installed; its SISO path agrees with `disk_margin_siso` to round-off,
  tests/test_controller_margins.py).
Frequencies on the unit circle z = exp(j w T), 0 < w <= pi/T.

Delay margin: the common extra delay tau (all channels) that first makes an eigenvalue of
L(e^{jwT}) e^{-j w tau} equal -1, in samples (tau / T); integer delays are also checked by
the eigenvalues of the delay-augmented loop (`synthesis.delay_augment`).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["input_loop", "input_sensitivity", "alpha_to_gain_phase", "disk_margin_siso",
           "disk_margin_mimo", "delay_margin", "loop_margins", "frequency_grid"]


def frequency_grid(dt: float, n: int = 500, w_min: float = 1e-3) -> np.ndarray:
    """Log-spaced frequencies [rad/s] from w_min to just below the Nyquist pi/dt."""
    return np.logspace(np.log10(w_min), np.log10(np.pi / dt * 0.9999), n)


def input_loop(Ad: np.ndarray, Bd: np.ndarray, C: np.ndarray, F: np.ndarray, delay: int = 0):
    """(A, B, K) of the loop broken at the plant input, with `delay` extra samples of
    computational delay on the command (state augmented with the held commands)."""
    from mavigc.components.igc.synthesis import delay_augment

    A, B, Cd = delay_augment(Ad, Bd, C, delay)
    return A, B, F @ Cd


def input_sensitivity(A, B, K, omega, dt) -> np.ndarray:
    """S(e^{jwT}) = (I + L)^-1, L = -K (zI - A)^-1 B, for each frequency: (n_w, m, m)."""
    n, m = B.shape
    eye_n, eye_m = np.eye(n), np.eye(m)
    out = np.empty((len(omega), m, m), complex)
    for i, w in enumerate(omega):
        z = np.exp(1j * w * dt)
        L = -K @ np.linalg.solve(z * eye_n - A, B)
        out[i] = np.linalg.inv(eye_m + L)
    return out


def _loop(A, B, K, omega, dt) -> np.ndarray:
    n, _ = B.shape
    eye_n = np.eye(n)
    return np.array([-K @ np.linalg.solve(np.exp(1j * w * dt) * eye_n - A, B) for w in omega])


def alpha_to_gain_phase(alpha: float) -> tuple[float, float]:
    """Balanced disk margin alpha -> (symmetric gain margin [dB], phase margin [deg])."""
    if not math.isfinite(alpha) or alpha >= 2.0:
        return math.inf, 90.0 if alpha >= 2.0 else math.nan
    if alpha <= 0:
        return 0.0, 0.0
    g = (1 + alpha / 2) / (1 - alpha / 2)
    return 20 * math.log10(g), math.degrees(2 * math.atan(alpha / 2))


def disk_margin_siso(s: np.ndarray) -> tuple[float, int]:
    """alpha = 1 / max_w |s - 1/2| for a sensitivity sampled on a grid; (alpha, argmax)."""
    v = np.abs(np.asarray(s) - 0.5)
    k = int(np.argmax(v))
    return float(1.0 / v[k]), k


def _mu_upper(M: np.ndarray, d0=None):
    """min over positive diagonal D of sigma_max(D M D^-1) (D[0] = 1); returns (bound, logd)."""
    from scipy.optimize import minimize

    m = M.shape[0]
    if m == 1:
        return float(abs(M[0, 0])), np.zeros(0)

    def f(ld):
        d = np.exp(np.concatenate([[0.0], ld]))
        return np.linalg.norm((d[:, None] * M) / d[None, :], 2)

    x0 = np.zeros(m - 1) if d0 is None else d0
    best = minimize(f, x0, method="Nelder-Mead",
                    options={"xatol": 1e-4, "fatol": 1e-7, "maxiter": 400})
    val = min(float(best.fun), f(np.zeros(m - 1)))
    return val, best.x


def disk_margin_mimo(S: np.ndarray) -> tuple[float, int]:
    """All-channel balanced disk margin from S on a grid (lower bound via the D-scaled
    upper bound of mu); (alpha, argmax)."""
    m = S.shape[1]
    half = 0.5 * np.eye(m)
    # screen with the unscaled norm, then D-scale around the worst frequencies
    raw = np.array([np.linalg.norm(Sk - half, 2) for Sk in S])
    order = np.argsort(-raw)
    best, kbest, ld = 0.0, int(order[0]), None
    lower_than = np.inf
    for k in order:
        if raw[k] <= best:  # the D-scaled value cannot exceed the unscaled one
            break
        v, ld = _mu_upper(S[k] - half, ld)
        if v > best:
            best, kbest = v, int(k)
        lower_than = min(lower_than, raw[k])
    return float(1.0 / best), kbest


def delay_margin(A, B, K, dt, omega=None) -> float:
    """Common extra delay [samples] at which an eigen-locus of L(e^{jwT}) reaches -1.

    For each frequency where an eigenvalue lambda of L crosses |lambda| = 1 (interpolated on
    the grid), the delay that rotates it to -1 is (angle(lambda) + pi mod 2 pi) / (w T)
    samples. inf if no eigen-locus crosses the unit circle."""
    omega = frequency_grid(dt, 2000) if omega is None else omega
    Ls = _loop(A, B, K, omega, dt)
    ev = np.array([np.linalg.eigvals(L) for L in Ls])  # (n_w, m)
    # track the eigenvalues along the grid by nearest matching
    m = ev.shape[1]
    for k in range(1, len(omega)):
        prev = ev[k - 1]
        cur = ev[k].copy()
        perm = list(range(m))
        best = None
        import itertools

        for pm in itertools.permutations(range(m)):
            c = sum(abs(cur[pm[i]] - prev[i]) for i in range(m))
            if best is None or c < best:
                best, perm = c, pm
        ev[k] = cur[list(perm)]
    out = math.inf
    mag = np.abs(ev)
    for i in range(m):
        g = mag[:, i] - 1.0
        for k in np.nonzero(np.sign(g[:-1]) != np.sign(g[1:]))[0]:
            f = g[k] / (g[k] - g[k + 1])
            w = omega[k] + f * (omega[k + 1] - omega[k])
            lam = ev[k, i] + f * (ev[k + 1, i] - ev[k, i])
            phase = (math.atan2(lam.imag, lam.real) + math.pi) % (2 * math.pi)
            out = min(out, phase / (w * dt))
    return out


def loop_margins(Ad, Bd, C, F, dt, delay: int = 0, names=("elevator", "rudder", "thrust"),
                 omega=None) -> dict:
    """Disk margins per channel and all at once, and the delay margin, at the plant input of
    the loop (Ad, Bd, C) closed by u = F C x with `delay` extra samples. Requires the closed
    loop to be Schur stable (else the margins are 0)."""
    A, B, K = input_loop(Ad, Bd, C, F, delay)
    radius = float(np.max(np.abs(np.linalg.eigvals(A + B @ K))))
    omega = frequency_grid(dt) if omega is None else omega
    out: dict = {"spectral_radius": radius}
    if radius >= 1.0:
        for nm in names:
            out[nm] = {"alpha": 0.0, "gain_db": 0.0, "phase_deg": 0.0, "omega": None}
        out["all"] = {"alpha": 0.0, "gain_db": 0.0, "phase_deg": 0.0, "omega": None}
        out["delay_samples"] = 0.0
        return out
    S = input_sensitivity(A, B, K, omega, dt)
    for i, nm in enumerate(names):
        a, k = disk_margin_siso(S[:, i, i])
        g, p = alpha_to_gain_phase(a)
        out[nm] = {"alpha": a, "gain_db": g, "phase_deg": p, "omega": float(omega[k])}
    a, k = disk_margin_mimo(S)
    g, p = alpha_to_gain_phase(a)
    out["all"] = {"alpha": a, "gain_db": g, "phase_deg": p, "omega": float(omega[k])}
    out["delay_samples"] = delay_margin(A, B, K, dt)
    return out
