"""Name the modes of a (continuous or discrete) IGC model by eigenvector participation.

Participation factor of state i in eigenvalue k: p_ik = |l_ik r_ik| (left x right
eigenvector, scale invariant), normalised per eigenvalue. Each eigenvalue is assigned to
a mode label whose state group it participates in most (optimal assignment over all
eigenvalues, so labels are never given by sorting frequencies). Pure numpy + scipy.linalg.
"""

from __future__ import annotations

import numpy as np

from controller.igc_model import XI

__all__ = ["MODE_GROUPS", "participation", "label_modes", "continuous_poles", "mode_summary"]

# label -> (number of poles, states of its group)
MODE_GROUPS: dict[str, tuple[int, tuple]] = {
    "short_period": (2, (XI.W, XI.Q)),
    "phugoid": (2, (XI.U, XI.THETA)),
    "altitude": (1, (XI.H,)),
    "dutch_roll": (2, (XI.V, XI.R)),
    "roll_subsidence": (1, (XI.P,)),
    "spiral": (1, (XI.PHI,)),
    "guidance": (2, (XI.X1, XI.X2)),
    "elevator_servo": (2, (XI.DE, XI.DE_DOT)),
    "rudder_servo": (2, (XI.DR, XI.DR_DOT)),
}
LAT = (XI.V, XI.P, XI.R, XI.PHI)


def continuous_poles(z: np.ndarray, dt: float) -> np.ndarray:
    """Continuous equivalents s = ln(z)/dt [1/s] of discrete poles z."""
    z = np.asarray(z, complex)
    return np.log(np.where(np.abs(z) < 1e-300, 1e-300, z)) / dt


def participation(A: np.ndarray):
    """Eigenvalues and participation factors p_ik = |l_ik r_ik| (normalised per eigenvalue).

    Left and right eigenvectors from scipy.linalg.eig; no inverse of the eigenvector matrix
    is needed, so repeated/defective eigenvalues (open-loop integrators) do not break it, and
    the product is invariant to state scaling.
    """
    from scipy.linalg import eig

    ev, L, R = eig(A, left=True, right=True)
    P = np.abs(np.conj(L) * R)
    P = P / np.maximum(P.sum(axis=0, keepdims=True), 1e-300)
    return ev, P


def label_modes(A: np.ndarray, n_states: int = 15):
    """Assign the eigenvalues of A (first n_states = X_I; extra weight states ignored) to labels.

    Complex-conjugate pairs go as one unit to a 2-pole label (optimal assignment on the
    summed participation of the label's state group); then the real poles fill the
    remaining slots (2-pole labels may take two real poles: an over-damped pair).
    Returns (dict label -> list of eigenvalue indices, eigenvalues, participation).
    """
    from scipy.optimize import linear_sum_assignment  # host-side only

    ev, P = participation(A)
    Pi = P[:n_states]
    own = Pi.sum(axis=0)  # share of each eigenvalue living in X_I (vs weight states)
    score = {name: Pi[list(g)].sum(axis=0) for name, (_, g) in MODE_GROUPS.items()}
    tol = 1e-9 * max(1.0, float(np.max(np.abs(ev))))
    pairs, reals, used = [], [], set()
    for i in np.argsort(-own, kind="stable"):
        if i in used:
            continue
        if abs(ev[i].imag) > tol:
            taken = np.array([k == i or k in used for k in range(len(ev))])
            j = int(np.argmin(np.abs(ev - np.conj(ev[i])) + taken * 1e9))
            pairs.append((int(i), j))
            used.update((int(i), j))
        else:
            reals.append(int(i))
            used.add(int(i))
    out: dict[str, list[int]] = {k: [] for k in MODE_GROUPS}
    two = [k for k, (n, _) in MODE_GROUPS.items() if n == 2]
    if pairs:
        S = np.array([[score[k][i] * own[i] for k in two] for i, _ in pairs])
        rows, cs = linear_sum_assignment(-S)
        for r, c in zip(rows, cs, strict=True):
            out[two[c]] = list(pairs[r])
        # a pair left over (e.g. roll and spiral coalesced into a lateral oscillation) fills
        # the real-pole labels it participates in most, one pole each
        rest = [pairs[r] for r in range(len(pairs)) if r not in set(rows)]
        ones = ["altitude", "roll_subsidence", "spiral"]
        for pr in rest:
            free = [k for k in ones if not out[k]]
            free.sort(key=lambda k: -score[k][pr[0]])
            for k, i in zip(free[:2], pr, strict=False):
                out[k].append(i)
    # real poles: most specific groups first (greedy), like plant.modes: roll subsidence is
    # the real pole with the largest p share, the spiral the one with the largest phi share
    # among the rest.
    order = ["altitude", "guidance", "elevator_servo", "rudder_servo", "roll_subsidence",
             "spiral", "short_period", "phugoid", "dutch_roll"]
    left = list(reals)
    for k in order:
        while left and len(out[k]) < MODE_GROUPS[k][0]:
            best = max(left, key=lambda i: score[k][i] * own[i])
            out[k].append(best)
            left.remove(best)
    return out, ev, P


def _wn_zeta(lams):
    l1, l2 = lams
    prod = (l1 * l2).real
    wn = float(np.sqrt(abs(prod)))
    zeta = float(-(l1 + l2).real / (2 * wn)) if wn > 0 else float("nan")
    return wn, zeta


def mode_summary(A: np.ndarray, dt: float | None = None, n_states: int = 15) -> dict:
    """Mode table of A (continuous, or discrete with sampling dt [s]).

    Keys: short_period, phugoid, dutch_roll ({wn, zeta, lateral_share}), roll_subsidence,
    spiral ({pole, lateral_share}), altitude ({pole}), guidance, elevator_servo,
    rudder_servo ({wn, zeta}); spectral_radius (discrete only) or max_real_part.
    Frequencies in rad/s, poles in 1/s (continuous equivalents ln(z)/dt when discrete).
    """
    lab, ev, P = label_modes(A, n_states)
    s = continuous_poles(ev, dt) if dt else ev
    out: dict = {}
    for name, idx in lab.items():
        if len(idx) < MODE_GROUPS[name][0]:
            out[name] = {"wn": float("nan"), "zeta": float("nan"), "pole": float("nan"),
                         "poles": [_c(x) for x in s[idx]], "lateral_share": float("nan")}
            continue
        lat = float(P[list(LAT)][:, idx].sum() / max(P[:n_states][:, idx].sum(), 1e-300))
        lams = s[idx]
        if MODE_GROUPS[name][0] == 2:
            wn, zeta = _wn_zeta(lams)
            out[name] = {"wn": wn, "zeta": zeta, "poles": [_c(x) for x in lams]}
            if name in ("dutch_roll", "short_period", "phugoid"):
                out[name]["lateral_share"] = lat
        else:
            out[name] = {"pole": float(lams[0].real), "poles": [_c(x) for x in lams]}
            if name in ("spiral", "roll_subsidence"):
                out[name]["lateral_share"] = lat
    cs = s[np.abs(s.imag) > 1e-9]
    out["min_zeta"] = float(np.min(-cs.real / np.abs(cs))) if cs.size else 1.0
    if dt:
        out["spectral_radius"] = float(np.max(np.abs(ev)))
    else:
        out["max_real_part"] = float(np.max(ev.real))
    return out


def _c(x):
    x = complex(x)
    return [float(x.real), float(x.imag)]
