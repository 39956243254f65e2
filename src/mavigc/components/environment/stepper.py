"""The Environment as a pure discrete-time stepper (`STEPPER`), no FMI.

Samples on the grid t_k = k * sample_period (k integer, never accumulated). At sample k:

    wind(k) = W_mean + S (h - h_S) e_horizontal + R(chi_t) [u_g, v_g, w_g]_k + sum gusts(t_k)

with the turbulence state x_k of the exact discretisation (`environment.dryden`):

    x_{k0} = chol(P) z_{k0},   x_{k+1} = Phi x_k + chol(Qd) z_{k+1},

z_k the 8 standard normals of sample k (streams 0..7 of `mavigc.fmi.noise.CounterNormal`
keyed by the seed): a pure function of (seed, k), so the turbulence is the same bit for
bit whatever the master, the stepping order or scheme, the grouping of steps, a
save/restore in between or the host. Only the shear term reads an input (the altitude h).

`step(t, dt, x, u, cfg)` processes every sample instant in [t, t + dt) in order, with the
input h held (zero-order hold); the outputs are those of the last instant (with the default
0.02 s step: the instant t, so the plant, stepped after the environment in a tick, holds
the wind of t over [t, t + dt)). A step containing no instant holds state and outputs.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

from mavigc.components.environment.dryden import (
    Intensity,
    cholesky,
    discretize,
    forming_filters,
    mil_low_altitude,
    stationary_covariance,
)
from mavigc.components.environment.interface import DECLARATION
from mavigc.fmi.component import ParameterError, SampleClock, Stepper
from mavigc.fmi.noise import MAX_SEED, CounterNormal, sin_cos

__all__ = ["Config", "EnvState", "Gust", "STEPPER", "DOMAIN", "configure", "parse_gusts",
           "format_gusts", "intensity"]

DOMAIN = 0x6D61762D656E7631  # "mav-env1": the environment's noise domain
_Outputs = DECLARATION.Outputs
_N_TURB = 8  # states of the forming filters (u 1, v+r 3, w+q 3, p 1)


class Gust(NamedTuple):
    """A 1-cosine gust: (V/2)(1 - cos(2 pi (t - start) / duration)) along the peak vector
    over [start, start + duration] (MIL-F-8785C discrete gust, d_m = V duration / 2)."""

    start: float  # [s]
    duration: float  # [s]
    north: float  # peak [m/s]
    east: float
    down: float


class Config(NamedTuple):
    """What the stepper functions get as `params`."""

    clock: SampleClock
    rng: CounterNormal
    turbulent: bool
    blocks: tuple  # per block: (Phi, chol(Qd), chol(P), C rows, state offset, names)
    flat: tuple  # the same, flat for the unrolled update (`_flat`)
    axis_cos: float
    axis_sin: float
    mean: tuple  # (north, east, down) [m/s]
    shear: tuple  # (north, east) [1/s], or None
    shear_altitude: float
    gusts: tuple  # of Gust
    calculated: dict


class EnvState(NamedTuple):
    """The stepper's state: the current sample index, the turbulence state there and the
    outputs of that sample (held between samples)."""

    k: int
    x: tuple  # 8 turbulence states at sample k (empty in calm air)
    y: tuple  # DECLARATION.Outputs


def parse_gusts(text: str, source: str = "parameter 'gusts'") -> tuple[Gust, ...]:
    """'start,duration,north,east,down;...' -> Gusts (empty text: none). Raises
    ParameterError naming the entry: five finite numbers, duration > 0, start >= 0."""
    text = text.strip()
    if not text:
        return ()
    entries = text.split(";")
    if entries[-1].strip() == "":
        entries = entries[:-1]
    out = []
    for i, entry in enumerate(entries, 1):
        parts = entry.split(",")
        try:
            values = [float(p) for p in parts]
        except ValueError:
            values = []
        if len(values) != 5 or not all(math.isfinite(v) for v in values):
            raise ParameterError(f"{source} entry {i} ({entry.strip()!r}): expected five "
                                 "finite numbers start,duration,north,east,down")
        g = Gust(*values)
        if g.duration <= 0.0 or g.start < 0.0:
            raise ParameterError(f"{source} entry {i} ({entry.strip()!r}): start must be "
                                 ">= 0 s and duration > 0 s")
        out.append(g)
    return tuple(out)


def format_gusts(gusts) -> str:
    """Gusts (or 5-tuples) -> the `gusts` parameter text, repr-exact."""
    return ";".join(",".join(repr(float(v)) for v in g) for g in gusts)


def _positive(values: dict, name: str) -> float:
    v = values[name]
    if not (isinstance(v, int | float) and math.isfinite(v) and v > 0.0):
        raise ParameterError(f"parameter '{name}' must be a finite number > 0, got {v!r}")
    return float(v)


def _finite(values: dict, name: str) -> float:
    v = values[name]
    if isinstance(v, bool) or not (isinstance(v, int | float) and math.isfinite(v)):
        raise ParameterError(f"parameter '{name}' must be a finite number, got {v!r}")
    return float(v)


def intensity(values: dict) -> Intensity:
    """The intensities and scale lengths in use: explicit where >= 0 (sigma) or > 0
    (scale), else MIL-F-8785C low altitude from w20 and altitude."""
    w20 = _finite(values, "w20")
    if w20 < 0.0:
        raise ParameterError(f"parameter 'w20' must be >= 0 m/s, got {w20!r}")
    sig = {a: _finite(values, f"sigma_{a}") for a in "uvw"}
    scale = {a: _finite(values, f"scale_{a}") for a in "uvw"}
    for a in "uvw":
        if scale[a] == 0.0:
            raise ParameterError(f"parameter 'scale_{a}' must be > 0 m (or negative: "
                                 "MIL-F-8785C), got 0")
    need_sigma = any(sig[a] < 0.0 for a in "uvw") and w20 > 0.0
    need_scale = any(scale[a] < 0.0 for a in "uvw")
    mil = None
    if need_sigma or need_scale:
        h = _finite(values, "altitude")
        turbulent = w20 > 0.0 or any(sig[a] > 0.0 for a in "uvw")
        if turbulent:
            try:
                mil = mil_low_altitude(h, w20)
            except ValueError as exc:
                raise ParameterError(f"parameter 'altitude': {exc}") from None
    s = {a: (sig[a] if sig[a] >= 0.0 else (getattr(mil, f"sigma_{a}") if mil else 0.0))
         for a in "uvw"}
    L = {a: (scale[a] if scale[a] > 0.0 else (getattr(mil, f"L_{a}") if mil else 0.0))
         for a in "uvw"}
    return Intensity(s["u"], s["v"], s["w"], L["u"], L["v"], L["w"])


def configure(values: dict[str, Any]) -> Config:
    """Parameters by FMU variable name -> `Config` (ParameterError naming a bad one)."""
    seed = values["seed"]
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        raise ParameterError(f"parameter 'seed' must be an integer in [0, {MAX_SEED}], "
                             f"got {seed!r}")
    Ts = _positive(values, "sample_period")
    V = _positive(values, "airspeed")
    b = _positive(values, "wingspan")
    it = intensity(values)
    turbulent = it.sigma_u > 0.0 or it.sigma_v > 0.0 or it.sigma_w > 0.0
    blocks = []
    calc = {f"turb_sigma_{a}": getattr(it, f"sigma_{a}") for a in "uvw"}
    calc.update({f"turb_scale_{a}": getattr(it, f"L_{a}") for a in "uvw"})
    calc.update({f"turb_sigma_{a}": 0.0 for a in "pqr"})
    if turbulent:
        offset = 0
        for blk in forming_filters(it, V, b).blocks:
            Phi, Qd = discretize(blk, Ts)
            P = stationary_covariance(Phi, Qd)
            blocks.append((Phi, cholesky(Qd), cholesky(P), blk.C, offset, blk.names))
            for name, row in zip(blk.names, blk.C, strict=True):
                if name[0] in "pqr":
                    var = 0.0
                    for i, ci in enumerate(row):
                        for j, cj in enumerate(row):
                            var += ci * P[i][j] * cj
                    calc[f"turb_sigma_{name[0]}"] = math.sqrt(max(var, 0.0))
            offset += len(blk.B)
    axis = _finite(values, "turbulence_axis")
    s_ax, c_ax = sin_cos(axis)
    shear = (_finite(values, "shear_north"), _finite(values, "shear_east"))
    gusts = parse_gusts(str(values["gusts"]))
    return Config(
        clock=SampleClock(Ts), rng=CounterNormal(seed, DOMAIN), turbulent=turbulent,
        blocks=tuple(blocks), flat=_flat(blocks) if turbulent else (), axis_cos=c_ax, axis_sin=s_ax,
        mean=tuple(_finite(values, f"mean_wind_{a}") for a in ("north", "east", "down")),
        shear=None if shear == (0.0, 0.0) else shear,
        shear_altitude=_finite(values, "shear_altitude"), gusts=gusts, calculated=calc)


def _calculated(cfg: Config) -> dict:
    return dict(cfg.calculated)


# ----------------------------------------------------------------------------- dynamics
# The 8 turbulence states, in the order of `forming_filters`: [u; v1, v2, r; w1, w2, q; p],
# state j driven by noise stream j. The update is unrolled (the block structure is fixed:
# sizes 1, 3, 3, 1); every sum has one fixed order, so it is reproducible.
_STREAMS = tuple(range(_N_TURB))


def _flat(cfg_blocks) -> tuple:
    """(Phi, chol Qd, chol P, C) of the four blocks as flat tuples for the unrolled code."""
    (pu, lu, su, cu, _, _), (pv, lv, sv, cv, _, _), (pw, lw, sw, cw, _, _), \
        (pp, lp, sp, cp, _, _) = cfg_blocks

    def f3(M):
        return tuple(M[i][j] for i in range(3) for j in range(3))

    step = (pu[0][0], lu[0][0], f3(pv), f3(lv), f3(pw), f3(lw), pp[0][0], lp[0][0])
    init = (su[0][0], f3(sv), f3(sw), sp[0][0])
    out = (cv[0][0], cv[0][1], cw[0][0], cw[0][1])
    return step, init, out


def _tri(L, z0, z1, z2):
    return (L[0] * z0, L[3] * z0 + L[4] * z1, L[6] * z0 + L[7] * z1 + L[8] * z2)


def _draw_state(cfg: Config, k: int) -> tuple:
    """Stationary turbulence state at sample k: chol(P) z_k, block by block."""
    z = cfg.rng.row(_STREAMS, k)
    su, sv, sw, sp = cfg.flat[1]
    return (su * z[0], *_tri(sv, z[1], z[2], z[3]), *_tri(sw, z[4], z[5], z[6]), sp * z[7])


def _advance(cfg: Config, x: tuple, k_next: int) -> tuple:
    """x at sample k_next from x at k_next - 1: Phi x + chol(Qd) z_{k_next}."""
    z = cfg.rng.row(_STREAMS, k_next)
    au, lu, P, L, W, M, ap, lp = cfg.flat[0]
    _, x1, x2, x3, x4, x5, x6, _ = x
    return (au * x[0] + lu * z[0],
            P[0] * x1 + P[1] * x2 + P[2] * x3 + L[0] * z[1],
            P[3] * x1 + P[4] * x2 + P[5] * x3 + (L[3] * z[1] + L[4] * z[2]),
            P[6] * x1 + P[7] * x2 + P[8] * x3 + (L[6] * z[1] + L[7] * z[2] + L[8] * z[3]),
            W[0] * x4 + W[1] * x5 + W[2] * x6 + M[0] * z[4],
            W[3] * x4 + W[4] * x5 + W[5] * x6 + (M[3] * z[4] + M[4] * z[5]),
            W[6] * x4 + W[7] * x5 + W[8] * x6 + (M[6] * z[4] + M[7] * z[5] + M[8] * z[6]),
            ap * x[7] + lp * z[7])


def _outputs(cfg: Config, k: int, x: tuple, h: float) -> tuple:
    wn, we, wd = cfg.mean
    if cfg.shear is not None:
        dh = h - cfg.shear_altitude
        wn = wn + cfg.shear[0] * dh
        we = we + cfg.shear[1] * dh
    if cfg.turbulent:
        cv0, cv1, cw0, cw1 = cfg.flat[2]
        ug, rg, qg, pg = x[0], x[3], x[6], x[7]
        vg = cv0 * x[1] + cv1 * x[2]
        wg = cw0 * x[4] + cw1 * x[5]
        wn = wn + (cfg.axis_cos * ug - cfg.axis_sin * vg)
        we = we + (cfg.axis_sin * ug + cfg.axis_cos * vg)
        wd = wd + wg
    else:
        ug = vg = wg = pg = qg = rg = 0.0
    if cfg.gusts:
        t = k * cfg.clock.period
        for gust in cfg.gusts:
            s = (t - gust.start) / gust.duration
            if 0.0 <= s <= 1.0:
                f = sin_cos(math.pi * s)[0]
                f = f * f  # (1 - cos(2 pi s)) / 2
                wn = wn + f * gust.north
                we = we + f * gust.east
                wd = wd + f * gust.down
    return _Outputs(wn, we, wd, ug, vg, wg, pg, qg, rg)


def _first_index(t0: float, cfg: Config) -> int:
    if t0 < 0.0:
        raise ParameterError(f"start time must be >= 0 s (sample indices count from t = 0), "
                             f"got {t0!r}")
    return cfg.clock.ticks(t0, cfg.clock.period)[0]


def _initial(t0: float, u, cfg: Config) -> EnvState:
    k = _first_index(t0, cfg)
    x = _draw_state(cfg, k) if cfg.turbulent else ()
    return EnvState(k, x, _outputs(cfg, k, x, u.h))


def _output(t: float, s: EnvState, u, cfg: Config) -> tuple:
    return s.y


def _step(t: float, dt: float, s: EnvState, u, cfg: Config):
    ticks = cfg.clock.ahead(t, dt, s.k)
    if len(ticks) == 0:
        return s, s.y
    k_last = ticks[-1]
    x = s.x
    if cfg.turbulent:
        for k in range(s.k + 1, k_last + 1):
            x = _advance(cfg, x, k)
    y = _outputs(cfg, k_last, x, u.h)
    return EnvState(k_last, x, y), y


def _save(s: EnvState) -> dict:
    return {"k": s.k, "x": list(s.x), "y": list(s.y)}


def _restore(data: dict, cfg: Config) -> EnvState:
    x = tuple(float(v) for v in data["x"])
    if len(x) != (_N_TURB if cfg.turbulent else 0):
        raise ParameterError("saved environment state does not match the parameters "
                             f"({len(x)} turbulence states)")
    return EnvState(int(data["k"]), x, _Outputs._make(float(v) for v in data["y"]))


STEPPER = Stepper(declaration=DECLARATION, configure=configure, initial=_initial,
                  output=_output, step=_step, calculated=_calculated, save=_save,
                  restore=_restore)
