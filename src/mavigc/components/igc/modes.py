"""Name the modes of a (continuous or discrete) IGC model by eigenvector participation.

Participation factor of state i in eigenvalue k: p_ik = |l_ik r_ik| (left x right
eigenvector, scale invariant), normalised per eigenvalue. Each eigenvalue is assigned to
a mode label whose state group it participates in most (optimal assignment over all
eigenvalues, so labels are never given by sorting frequencies). Pure numpy + scipy.linalg.
"""

from __future__ import annotations

import numpy as np

from mavigc.components.igc.igc_model import XI

__all__ = ["MODE_GROUPS", "MODE_GROUPS_KINEMATIC", "participation", "label_modes",
           "label_modes_greedy", "continuous_poles", "mode_summary"]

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
#: with the kinematic guidance row (the loop that flies) the guidance chain is first order
#: (x1 only) and x2 is a decoupled placeholder slot (pole -1 1/s), not reported
MODE_GROUPS_KINEMATIC: dict[str, tuple[int, tuple]] = {
    **{k: v for k, v in MODE_GROUPS.items() if k != "guidance"},
    "guidance": (1, (XI.X1,)),
    "x2_slot": (1, (XI.X2,)),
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

    groups = MODE_GROUPS
    ev, P = participation(A)
    Pi = P[:n_states]
    own = Pi.sum(axis=0)  # share of each eigenvalue living in X_I (vs weight states)
    score = {name: Pi[list(g)].sum(axis=0) for name, (_, g) in groups.items()}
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
    out: dict[str, list[int]] = {k: [] for k in groups}
    two = [k for k, (n, _) in groups.items() if n == 2]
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
        while left and len(out[k]) < groups[k][0]:
            best = max(left, key=lambda i: score[k][i] * own[i])
            out[k].append(best)
            left.remove(best)
    return out, ev, P


#: the order in which `label_modes_greedy` fills the labels (most specific first)
GREEDY_ORDER = ("guidance", "elevator_servo", "rudder_servo", "short_period", "dutch_roll",
                "phugoid", "altitude", "roll_subsidence", "spiral")


def label_modes_greedy(A: np.ndarray, n_states: int = 15, placeholders=(XI.X2,)):
    """Labels for the loops that fly (kinematic guidance, closed loops with couplings).

    Units are the complex-conjugate pairs and the real poles; participation of a unit in a
    label = the summed participation factors of the label's state group (MODE_GROUPS_
    KINEMATIC). Slots in `placeholders` (decoupled placeholder states: x2 of the kinematic
    model, x1 too in roll-hold) are taken first and left out; the guidance label takes the
    unit x1 participates in most; every other unit goes to the label it participates in
    most (its dominant group), or, that label being full, to one with at least half that
    participation, most dominant units first. A 2-pole label takes a pair or two real poles
    (an over-damped pair); a 1-pole label may take a pair (a coupled oscillation, reported
    with wn and zeta); a label left empty is coupled into another's mode.
    Returns (dict label -> indices, eigenvalues, participation)."""
    ev, P = participation(A)
    Pi = P[:n_states]
    own = Pi.sum(axis=0)
    tol = 1e-9 * max(1.0, float(np.max(np.abs(ev))))
    units, used = [], set()
    for i in np.argsort(-own, kind="stable"):
        i = int(i)
        if i in used:
            continue
        if abs(ev[i].imag) > tol:
            taken = np.array([k == i or k in used for k in range(len(ev))])
            j = int(np.argmin(np.abs(ev - np.conj(ev[i])) + taken * 1e9))
            units.append((i, j))
            used.update((i, j))
        else:
            units.append((i,))
            used.add(i)
    free = set(range(len(units)))

    def score(u, states):
        return float(Pi[list(states)][:, units[u][0]].sum() * own[units[u][0]])

    out: dict[str, list[int]] = {name: [] for name in GREEDY_ORDER}
    for ph in placeholders:
        u = max(free, key=lambda u: score(u, (ph,)))
        free.discard(u)
        out[f"{XI(ph).name.lower()}_slot"] = list(units[u])
    groups = {name: tuple(st for st in MODE_GROUPS_KINEMATIC[name][1] if st not in placeholders)
              for name in GREEDY_ORDER}
    groups = {k: g for k, g in groups.items() if g}
    # the guidance mode is the one x1 participates in most (it may be coupled with the
    # phugoid: x1 is the only guidance state, so that mode is the guidance mode)
    if "guidance" in groups and free:
        u = max(free, key=lambda u: score(u, groups["guidance"]))
        if score(u, groups["guidance"]) > 1e-3:
            out["guidance"] = list(units[u])
            free.discard(u)
    # the rest by dominance: each unit to the label its group participates in most,
    # else (label full) to one it participates in at least half as much
    cand = []
    for u in free:
        sc = {k: score(u, g) for k, g in groups.items() if k != "guidance"}
        top = max(sc.values())
        for k, v in sc.items():
            if top > 1e-3 and v >= 0.5 * top:
                cand.append((v / top, v, u, k))
    cand.sort(key=lambda c: (-c[0], -c[1]))
    for _rel, _v, u, k in cand:
        if u not in free:
            continue
        n_poles = MODE_GROUPS_KINEMATIC[k][0]
        have = out[k]
        fits = (not have) or (n_poles == 2 and len(have) == 1 and len(units[u]) == 1)
        if fits:
            out[k] = have + list(units[u])
            free.discard(u)
    out["other"] = [i for u in sorted(free) for i in units[u]]
    return out, ev, P


def _wn_zeta(lams):
    l1, l2 = lams
    prod = (l1 * l2).real
    wn = float(np.sqrt(abs(prod)))
    zeta = float(-(l1 + l2).real / (2 * wn)) if wn > 0 else float("nan")
    return wn, zeta


def mode_summary(A: np.ndarray, dt: float | None = None, n_states: int = 15,
                 kinematic: bool = False, rollhold: bool = False) -> dict:
    """Mode table of A (continuous, or discrete with sampling dt [s]).

    Keys: short_period, phugoid, dutch_roll ({wn, zeta, lateral_share}), roll_subsidence,
    spiral ({pole, lateral_share}), altitude ({pole}), guidance, elevator_servo,
    rudder_servo ({wn, zeta}); spectral_radius (discrete only) or max_real_part.
    Frequencies in rad/s, poles in 1/s (continuous equivalents ln(z)/dt when discrete).
    kinematic: the loop that flies (`label_modes_greedy`): guidance is the x1 pole (or a
    pair it dominates: {wn, zeta}), a 1-pole label holding a coupled pair reports wn and
    zeta with "coupled": true; rollhold: x1 is a placeholder too (no guidance entry).
    """
    if kinematic:
        ph = (XI.X2, XI.X1) if rollhold else (XI.X2,)
        lab, ev, P = label_modes_greedy(A, n_states, ph)
        groups = {**MODE_GROUPS_KINEMATIC}
    else:
        lab, ev, P = label_modes(A, n_states)
        groups = MODE_GROUPS
    s = continuous_poles(ev, dt) if dt else ev
    out: dict = {}
    for name in [k for k in lab if k.endswith("_slot")]:
        lab.pop(name)
    other = lab.pop("other", [])
    for name, idx in lab.items():
        n_poles = groups[name][0]
        if len(idx) == 0 or (len(idx) < n_poles and not kinematic):
            out[name] = {"wn": float("nan"), "zeta": float("nan"), "pole": float("nan"),
                         "poles": [_c(x) for x in s[idx]], "lateral_share": float("nan")}
            continue
        lat = float(P[list(LAT)][:, idx].sum() / max(P[:n_states][:, idx].sum(), 1e-300))
        lams = s[idx]
        if len(idx) == 2:
            wn, zeta = _wn_zeta(lams)
            out[name] = {"wn": wn, "zeta": zeta, "poles": [_c(x) for x in lams]}
            if n_poles == 1:
                out[name]["coupled"] = True
                out[name]["pole"] = float(lams[0].real)
            if name in ("dutch_roll", "short_period", "phugoid", "spiral",
                        "roll_subsidence"):
                out[name]["lateral_share"] = lat
        elif len(idx) == 1 and n_poles == 2:  # one real pole of an over-damped pair
            out[name] = {"wn": float(abs(lams[0])), "zeta": float("nan"),
                         "pole": float(lams[0].real), "poles": [_c(x) for x in lams]}
        else:
            out[name] = {"pole": float(lams[0].real), "poles": [_c(x) for x in lams]}
            if name in ("spiral", "roll_subsidence"):
                out[name]["lateral_share"] = lat
    if kinematic and rollhold:
        out.pop("guidance", None)
    if kinematic:
        for v in out.values():
            if not v.get("poles"):
                v["coupled"] = True  # no pole of its own: part of another label's mode
        out["other_poles"] = [_c(x) for x in s[other]]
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
