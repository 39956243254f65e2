"""Modes of a linear model named by eigenvector participation, never by sorting frequencies.

Participation factors p_ki = |w_ik v_ki| (left eigenvector row w_i, right eigenvector v_i),
normalised per mode, are invariant to the scaling of the states, so the "lateral share" of
a mode (the summed participation of v, p, r, phi) does not depend on units.

Rules (for the 9-state airframe, optionally extended by other named states):
- a mode whose participation is dominated by a named special group (e.g. h, servo states,
  guidance states) takes that group's name;
- the remaining modes are longitudinal when their longitudinal share exceeds the lateral one;
- longitudinal oscillations: the one with the largest q + w participation is the short
  period, the one with the largest u + theta participation among the rest is the phugoid;
- lateral: the oscillation with the largest v + r participation is the Dutch roll; of the
  real lateral poles, the one with the largest p participation is roll subsidence and the
  one with the largest phi participation among the rest is the spiral.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Mode", "participation", "name_modes", "LON", "LAT"]

LON = ("u", "w", "q", "theta")
LAT = ("v", "p", "r", "phi")


@dataclass(frozen=True)
class Mode:
    """One eigenvalue (or complex pair, reported once with Im >= 0)."""

    eig: complex
    participation: dict[str, float]

    @property
    def wn(self) -> float:
        return float(abs(self.eig))

    @property
    def zeta(self) -> float:
        return float(-self.eig.real / abs(self.eig)) if abs(self.eig) > 0 else 1.0

    @property
    def is_oscillatory(self) -> bool:
        return abs(self.eig.imag) > 1e-9

    def share(self, names) -> float:
        return float(sum(self.participation.get(n, 0.0) for n in names))

    @property
    def lateral_share(self) -> float:
        lon, lat = self.share(LON), self.share(LAT)
        return float(lat / (lon + lat)) if lon + lat > 0 else 0.0

    def as_oscillation(self) -> dict:
        return {"wn": self.wn, "zeta": self.zeta, "lateral_share": self.lateral_share,
                "eig": [self.eig.real, self.eig.imag]}

    def as_real(self) -> dict:
        return {"pole": float(self.eig.real), "lateral_share": self.lateral_share,
                "eig": [self.eig.real, self.eig.imag]}


def participation(A: np.ndarray, names) -> list[Mode]:
    """Eigenvalues of A with their normalised participation factors (pairs once)."""
    lam, V = np.linalg.eig(A)
    W = np.linalg.inv(V)
    P = np.abs(W.T * V)  # P[k, i] = |W[i, k] V[k, i]|
    modes = []
    for i, l in enumerate(lam):
        if l.imag < -1e-9:
            continue
        col = P[:, i] / P[:, i].sum()
        modes.append(Mode(eig=complex(l), participation=dict(zip(names, col.tolist(),
                                                                 strict=True))))
    return modes


def name_modes(A: np.ndarray, names, special: dict[str, tuple[str, ...]] | None = None,
               special_threshold: float = 0.5) -> dict[str, Mode | list[Mode]]:
    """Name the modes of A (states `names`). Returns name -> Mode, plus 'other' -> list."""
    modes = participation(A, names)
    named: dict[str, Mode | list[Mode]] = {}
    rest = []
    special = special or {}
    for m in modes:
        best = max(special.items(), key=lambda kv: m.share(kv[1]), default=None)
        if best is not None and m.share(best[1]) >= special_threshold and best[0] not in named:
            named[best[0]] = m
        else:
            rest.append(m)
    # leftover special-dominated modes (e.g. two modes in the guidance group)
    lon = [m for m in rest if m.share(LON) >= m.share(LAT)]
    lat = [m for m in rest if m.share(LON) < m.share(LAT)]
    other: list[Mode] = []

    def take(pool, key, pred, name):
        cands = [m for m in pool if pred(m)]
        if not cands:
            return
        m = max(cands, key=key)
        named[name] = m
        pool.remove(m)

    take(lon, lambda m: m.share(("q", "w")), lambda m: m.is_oscillatory, "short_period")
    take(lon, lambda m: m.share(("u", "theta")), lambda m: m.is_oscillatory, "phugoid")
    take(lat, lambda m: m.share(("v", "r")), lambda m: m.is_oscillatory, "dutch_roll")
    take(lat, lambda m: m.share(("p",)), lambda m: not m.is_oscillatory, "roll_subsidence")
    take(lat, lambda m: m.share(("phi",)), lambda m: not m.is_oscillatory, "spiral")
    if "spiral" not in named:  # strongly coupled: the spiral may carry a large lon share
        take(lon, lambda m: m.share(("phi",)), lambda m: not m.is_oscillatory, "spiral")
    other.extend(lon + lat)
    named["other"] = other
    return named
