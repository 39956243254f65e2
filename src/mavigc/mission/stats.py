"""Statistics of mission outcomes: Wilson intervals, percentiles."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["Z95", "bootstrap_ci", "percentiles", "sign_test", "wilson"]

Z95 = 1.959963984540054  # two-sided 95 % normal quantile
_PCTS = (5, 50, 90, 95, 99)


def wilson(k: int, n: int, z: float = Z95) -> tuple[float | None, float | None]:
    """Wilson score interval for k successes in n trials (Wilson 1927, JASA 22:209)."""
    if n <= 0:
        return None, None
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z / den * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    lo, hi = max(0.0, centre - half), min(1.0, centre + half)
    # exact at the ends (round-off would put 1.0 just outside an all-success interval)
    return (0.0 if k == 0 else lo), (1.0 if k == n else hi)


def percentiles(values) -> dict[str, Any] | None:
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if not len(v):
        return None
    out: dict[str, Any] = {"n": int(len(v)), "mean": float(np.mean(v)), "min": float(v.min())}
    for q in _PCTS:
        out[f"p{q}"] = float(np.percentile(v, q))
    out["max"] = float(v.max())
    return out


def sign_test(diffs) -> dict[str, Any]:
    """Exact two-sided sign test of paired differences (ties dropped): the chance, if
    neither is better, of a split at least this uneven (binomial, p = 1/2)."""
    d = [x for x in diffs if x is not None and math.isfinite(x)]
    pos, neg = sum(x > 0 for x in d), sum(x < 0 for x in d)
    n = pos + neg
    if n == 0:
        return {"n": len(d), "positive": 0, "negative": 0, "p": None}
    k = min(pos, neg)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2.0**n
    return {"n": len(d), "positive": pos, "negative": neg, "p": min(1.0, 2.0 * tail)}


def bootstrap_ci(values, statistic=np.median, n: int = 2000, seed: int = 0,
                 level: float = 0.95) -> tuple[float | None, float | None]:
    """Percentile bootstrap interval of `statistic` of `values` (Efron & Tibshirani 1993,
    ch. 13): `n` resamples drawn with a fixed seed, so a report is reproducible."""
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if len(v) < 2:
        return None, None
    rng = np.random.default_rng(seed)
    stats = statistic(v[rng.integers(0, len(v), size=(n, len(v)))], axis=1)
    lo, hi = np.percentile(stats, [50 * (1 - level), 50 * (1 + level)])
    return float(lo), float(hi)
