"""Reproducible Gaussian draws keyed by (seed, stream, sample index), and host-exact maths.

Why this module exists: the environment and the sensors must give the same turbulence and
the same sensor errors *bit for bit* whatever the master (FMI engine or in-process loop),
the stepping order, the grouping of steps (one 0.04 s step or two 0.02 s steps), a
save/restore of the FMU state, or the host. So a draw must be a pure function of where it
is used, never of how many draws came before:

    z(seed, domain, stream, k) ~ N(0, 1)      (k = sample index, stream = which signal)

* **Counter-based bits**: numpy's Philox4x64-10 (Salmon et al., "Parallel random numbers:
  as easy as 1, 2, 3", SC11) with key = (seed, domain) and counter = (0, block, stream, 0);
  one call gives the `BLOCK` samples k = block * BLOCK ... (block + 1) * BLOCK - 1 of one
  stream. The raw 64-bit words are integer arithmetic: identical on every platform.
* **Uniforms** u = (2 m + 1) 2^-53 with m the top 52 bits of a word: exact doubles in
  (0, 1), symmetric (1 - u is exact too), never 0 or 1.
* **Normals** by the inverse normal CDF, Wichura's AS 241 (PPND16, Applied Statistics 37,
  1988, relative accuracy about 1e-16), evaluated with + - * / and sqrt only (IEEE 754
  correctly rounded, hence identical on every conforming host) and a logarithm written
  here with the same operations (`log_array`). numpy's and libm's log/exp/sin may differ in
  the last bit between hosts (SIMD or FMA code paths); nothing here uses them.

`exp`, `log`, `pow_`, `sin_cos` are scalar versions of the same idea for the few
transcendental values the components compute from their parameters (filter coefficients,
Gauss-Markov factors, the turbulence axis); they agree with `math` to a few ulp and are
identical on every host.

The draws are cached per stream, one block at a time (sequential access computes each
block once); the cache is derived data, never state: a restored FMU recomputes it.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["BLOCK", "MAX_SEED", "CounterNormal", "exp", "log", "log_array", "pow_",
           "sin_cos", "normals", "uniforms", "ppnd16", "standard_errors"]

BLOCK = 1024
"""Samples per Philox call [1] (256 Philox blocks of 4 words). Part of the definition of
the sequences: changing it changes every draw."""

MAX_SEED = 2**31 - 1
"""Largest seed [1]: an FMI 2.0 Integer is 32-bit signed."""

_LN2_HI = 6.93147180369123816490e-01  # fdlibm's split of ln 2: hi has 32 significant bits
_LN2_LO = 1.90821492927058770002e-10
_INV_LN2 = 1.44269504088896338700e00
_TWO_PI_HI = 6.28318530717958623200e00  # 2 pi = hi + lo (hi = float(2 pi))
_TWO_PI_LO = 2.44929359829470635445e-16
_SQRT_HALF = 0.70710678118654752440


# ----------------------------------------------------------------------------- maths
def log_array(x: np.ndarray) -> np.ndarray:
    """Natural logarithm of positive finite doubles, with IEEE basic operations only.

    x = m 2^e (frexp, exact) with m in [sqrt(1/2), sqrt(2)); log m = 2 atanh(s),
    s = (m - 1) / (m + 1), |s| <= 0.1716, by its series to s^25 (remainder < 1e-20);
    log x = e ln2_hi + (e ln2_lo + log m).
    """
    m, e = np.frexp(np.asarray(x, dtype=np.float64))
    small = m < _SQRT_HALF
    m = np.where(small, m * 2.0, m)
    e = np.where(small, e - 1, e).astype(np.float64)
    f = m - 1.0
    s = f / (2.0 + f)
    z = s * s
    acc = np.full_like(z, 1.0 / 25.0)
    for n in range(23, 0, -2):  # 1/23, 1/21, ..., 1/1
        acc = acc * z + 1.0 / n
    return e * _LN2_HI + (e * _LN2_LO + 2.0 * s * acc)


def log(x: float) -> float:
    """Natural logarithm of a positive finite float (host-exact; see `log_array`)."""
    if not (x > 0.0 and math.isfinite(x)):
        raise ValueError(f"log of {x!r}")
    return float(log_array(np.array([x]))[0])


def exp(x: float) -> float:
    """e^x for finite x with |x| < 700 (host-exact): x = k ln2 + r, |r| <= ln2 / 2, Taylor
    series of e^r to r^20 (remainder < 1e-24), then the exact scaling by 2^k."""
    if not (math.isfinite(x) and abs(x) < 700.0):
        raise ValueError(f"exp of {x!r}")
    k = round(x * _INV_LN2)
    r = (x - k * _LN2_HI) - k * _LN2_LO
    acc = 1.0
    for n in range(20, 0, -1):
        acc = 1.0 + acc * r / n
    return math.ldexp(acc, k)


def pow_(x: float, a: float) -> float:
    """x^a for x > 0 (host-exact): exp(a log x)."""
    return exp(a * log(x))


def sin_cos(x: float) -> tuple[float, float]:
    """(sin x, cos x) for finite x (host-exact): x reduced to [-pi, pi] by a two-part
    2 pi, then the Taylor series to x^35 / x^34 (remainder < 1e-20)."""
    if not math.isfinite(x):
        raise ValueError(f"sin_cos of {x!r}")
    k = round(x / _TWO_PI_HI)
    r = (x - k * _TWO_PI_HI) - k * _TWO_PI_LO
    z = r * r
    s = 1.0
    c = 1.0
    for n in range(34, 0, -2):  # sin: 1 - z/(2*3) (1 - z/(4*5) ...); cos: 1 - z/(1*2) (...)
        s = 1.0 - s * z / (n * (n + 1))
        c = 1.0 - c * z / ((n - 1) * n)
    return r * s, c


# ----------------------------------------------------------------------------- AS 241
_A = (3.387132872796366608, 133.14166789178437745, 1971.5909503065514427,
      13731.693765509461125, 45921.953931549871457, 67265.770927008700853,
      33430.575583588128105, 2509.0809287301226727)
_B = (1.0, 42.313330701600911252, 687.1870074920579083, 5394.1960214247511077,
      21213.794301586595867, 39307.89580009271061, 28729.085735721942674,
      5226.495278852545925)
_C = (1.42343711074968357734, 4.6303378461565452959, 5.7694972214606914055,
      3.64784832476320460504, 1.27045825245236838258, 0.24178072517745061177,
      0.0227238449892691845833, 7.7454501427834140764e-4)
_D = (1.0, 2.05319162663775882187, 1.6763848301838038494, 0.68976733498510000455,
      0.14810397642748007459, 0.0151986665636164571966, 5.475938084995344946e-4,
      1.05075007164441684324e-9)
_E = (6.6579046435011037772, 5.4637849111641143699, 1.7848265399172913358,
      0.29656057182850489123, 0.026532189526576123093, 0.0012426609473880784386,
      2.71155556874348757815e-5, 2.01033439929228813265e-7)
_F = (1.0, 0.59983220655588793769, 0.13692988092273580531, 0.0148753612908506148525,
      7.868691311456132591e-4, 1.8463183175100546818e-5, 1.4215117583164458887e-7,
      2.04426310338993978564e-15)


def _horner(coef: tuple, r: np.ndarray) -> np.ndarray:
    acc = np.full_like(r, coef[-1])
    for c in coef[-2::-1]:
        acc = acc * r + c
    return acc


def ppnd16(p: np.ndarray) -> np.ndarray:
    """Inverse of the standard normal CDF for p in (0, 1): Wichura's AS 241 (PPND16)."""
    p = np.asarray(p, dtype=np.float64)
    q = p - 0.5
    central = np.abs(q) <= 0.425
    r = 0.180625 - q * q
    z_central = q * _horner(_A, r) / _horner(_B, r)
    tail = np.where(q < 0.0, p, 1.0 - p)  # exact for our uniforms
    tail = np.where(central, 0.25, tail)  # any positive value where unused
    rt = np.sqrt(-log_array(tail))
    near = rt <= 5.0
    r1 = rt - 1.6
    r2 = rt - 5.0
    z_tail = np.where(near, _horner(_C, r1) / _horner(_D, r1), _horner(_E, r2) / _horner(_F, r2))
    z_tail = np.where(q < 0.0, -z_tail, z_tail)
    return np.where(central, z_central, z_tail)


# ----------------------------------------------------------------------------- draws
def uniforms(seed: int, domain: int, stream: int, block: int) -> np.ndarray:
    """The `BLOCK` uniforms of one stream and block: (2 m + 1) 2^-53, m the top 52 bits of
    Philox4x64-10's words for key (seed, domain) and counter (0, block, stream, 0)."""
    bits = np.random.Philox(key=[seed, domain], counter=[0, block, stream, 0]).random_raw(BLOCK)
    m = (bits >> np.uint64(12)).astype(np.float64)  # < 2^52: exact
    return (2.0 * m + 1.0) * 2.0**-53


def normals(seed: int, domain: int, stream: int, block: int) -> list[float]:
    """The `BLOCK` standard normal draws of one stream and block (Python floats)."""
    return ppnd16(uniforms(seed, domain, stream, block)).tolist()


def _check_index(name: str, value: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not (
            0 <= value <= hi):
        raise ValueError(f"{name} must be an integer in [0, {hi}], got {value!r}")
    return int(value)


class CounterNormal:
    """z(stream, k): the standard normal draw of sample k >= 0 of `stream`, for one
    (seed, domain). A pure function of its arguments; the block cache only saves work.

    seed: 0 .. MAX_SEED (the component's FMU parameter). domain: a 64-bit constant naming
    the component ("which noise"), so equal seeds of two components are independent.
    """

    __slots__ = ("seed", "domain", "_cache", "_rows")

    def __init__(self, seed: int, domain: int):
        self.seed = _check_index("seed", seed, MAX_SEED)
        self.domain = _check_index("domain", domain, 2**64 - 1)
        self._cache: dict[int, tuple[int, list[float]]] = {}
        self._rows: dict[tuple, tuple[int, list]] = {}

    def z(self, stream: int, k: int) -> float:
        """Draw of sample k (>= 0) of stream `stream` (0 .. 2^32 - 1)."""
        block, i = divmod(k, BLOCK)
        hit = self._cache.get(stream)
        if hit is None or hit[0] != block:
            if k < 0 or not 0 <= stream < 2**32:
                raise ValueError(f"sample index {k} / stream {stream} out of range")
            hit = (block, normals(self.seed, self.domain, stream, block))
            self._cache[stream] = hit
        return hit[1][i]

    def row(self, streams: tuple[int, ...], k: int) -> list[float]:
        """[z(s, k) for s in streams] (one cached block of rows per `streams` tuple)."""
        block, i = divmod(k, BLOCK)
        hit = self._rows.get(streams)
        if hit is None or hit[0] != block:
            if k < 0 or not all(0 <= s < 2**32 for s in streams):
                raise ValueError(f"sample index {k} / streams {streams} out of range")
            cols = [normals(self.seed, self.domain, s, block) for s in streams]
            hit = (block, [list(r) for r in zip(*cols, strict=True)] if cols else [[]] * BLOCK)
            self._rows[streams] = hit
        return hit[1][i]

    def many(self, stream: int, k0: int, n: int) -> np.ndarray:
        """Draws k0 .. k0 + n - 1 of one stream as an array (for tests and analysis)."""
        first, last = k0 // BLOCK, (k0 + n - 1) // BLOCK
        out = np.concatenate([np.asarray(normals(self.seed, self.domain, stream, b))
                              for b in range(first, last + 1)])
        return out[k0 - first * BLOCK:k0 - first * BLOCK + n]


def standard_errors(rho: np.ndarray, lag: int, n: int) -> tuple[float, float]:
    """Bartlett's large-sample 1-sigma errors from n samples of a Gaussian process with
    autocorrelation rho(0..M): (relative error of the variance, absolute error of the
    autocorrelation at `lag`). var(s^2)/sigma^4 = (2/n) sum_m rho(m)^2;
    var(r(L)) = (1/n) sum_m [rho(m)^2 + rho(m+L) rho(m-L) - 4 rho(L) rho(m) rho(m-L)
    + 2 rho(L)^2 rho(m)^2] (m over -M..M)."""
    M = len(rho) - 1
    full = np.concatenate([rho[:0:-1], rho])  # m = -M .. M
    m = np.arange(-M, M + 1)

    def r(k):
        k = np.abs(k)
        return np.where(k <= M, full[np.minimum(k, M) + M], 0.0)

    var_rel = math.sqrt(2.0 * float(np.sum(full ** 2)) / n)
    rl = float(r(np.array([lag]))[0])
    b = r(m) ** 2 + r(m + lag) * r(m - lag) - 4 * rl * r(m) * r(m - lag) + 2 * rl**2 * r(m) ** 2
    return var_rel, math.sqrt(max(float(np.sum(b)), 0.0) / n)
