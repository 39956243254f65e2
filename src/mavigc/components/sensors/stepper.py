"""The Sensors as a pure discrete-time stepper (`STEPPER`), no FMI.

Samples on the grid t_k = k * sample_period (k integer). Channels c in p, q, r, phi,
theta, psi, h, airspeed, at every sample k:

    c_meas(k) = c(t) + bias_c + b_c(k) + noise_c z(w_c, k),
    b_c(k) = a_c b_c(k-1) + bias_sigma_c sqrt(1 - a_c^2) z(w_c + 1, k),  a_c = e^{-Ts / tau_c},
    b_c(k0) = bias_sigma_c z(w_c + 1, k0)   (stationary start),

w_c = 2i for the channel's position i in p .. h, 20 for the airspeed (`channel_streams`:
the stream numbers never move). GPS fix j at sample j * m (m = gps_period / sample_period):

    fix_j = [north, east](t) + b_gps(j) + gps_noise [z(14, j), z(15, j)],
    b_gps(j) = a b_gps(j-1) + gps_bias_sigma sqrt(1 - a^2) [z(16, j), z(17, j)],
               a = e^{-gps_period / gps_bias_tau},
    v_j = R_nb(phi, theta, psi) [u, v, w](t) (north, east) + gps_vel_noise [z(18, j), z(19, j)],

published (gps_* outputs) at the first sample at or after j * gps_period + gps_latency,
held until the next one; gps_course = atan2(v_east, v_north) of the published velocity.
z(stream, index) are the standard normals of `mavigc.fmi.noise.CounterNormal` for the
seed: a pure function of (seed, stream, sample), so the errors are the same bit for bit
whatever the master, the stepping order, the grouping of steps, a save/restore or the host.
A channel (or the GPS position, or velocity) whose error parameters are all zero passes its
truth through unchanged (not `truth + 0.0`, which would turn -0.0 into 0.0).

`step(t, dt, x, u, cfg)` processes every sample instant in [t, t + dt) with the truth u
held (the values at t; exact when the step is the sample period, the default); the outputs
are those of the last instant. `initial` takes the first sample (and the initial fix,
published at once) from the inputs at initialisation; the first step retakes it from its
own inputs, for a host that sets them only then. Stepped before the supervisor and the
controller in a tick (Gauss-Seidel), a zero-error sensor hands them exactly the plant
outputs of the same tick, as the direct connections do.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

from mavigc.components.plant.dynamics import ground_velocity
from mavigc.components.sensors.interface import DECLARATION
from mavigc.components.sensors.params import CHANNELS
from mavigc.fmi.component import ParameterError, SampleClock, Stepper, held_output
from mavigc.fmi.noise import MAX_SEED, CounterNormal, exp

__all__ = ["Config", "SensState", "STEPPER", "DOMAIN", "configure", "GPS_STREAMS",
           "channel_streams"]

DOMAIN = 0x6D61762D73656E31  # "mav-sen1": the sensors' noise domain
_Outputs = DECLARATION.Outputs
#: the noise streams never move, so a seed keeps its errors when channels are added: the
#: first seven channels (p .. h) draw z(2i) and z(2i+1), the GPS z(14) .. z(19) (north
#: noise, east noise, north bias, east bias, v_north noise, v_east noise), channels added
#: later (airspeed) from z(20) on
_FIRST = 7
GPS_STREAMS = tuple(range(2 * _FIRST, 2 * _FIRST + 6))


def channel_streams(i: int) -> tuple[int, int]:
    """(white noise, bias) streams of channel i of CHANNELS."""
    base = 2 * i if i < _FIRST else GPS_STREAMS[-1] + 1 + 2 * (i - _FIRST)
    return base, base + 1


_IN = {name: i for i, name in enumerate(DECLARATION.inputs)}
_CH_IN = tuple(_IN[c] for c in CHANNELS)


class Channel(NamedTuple):
    noise: float  # white sigma
    bias: float  # constant
    sigma: float  # Gauss-Markov stationary sigma
    a: float  # e^{-Ts / tau}
    q: float  # sigma sqrt(1 - a^2)
    exact: bool  # no error at all: the truth passes through


class Config(NamedTuple):
    """What the stepper functions get as `params`."""

    clock: SampleClock
    rng: CounterNormal
    channels: tuple  # of Channel, in CHANNELS order
    streams: tuple  # the channel streams drawn at every sample (active ones only)
    slots: tuple  # per channel: (position of its noise draw or -1, of its bias draw or -1)
    plan: tuple  # per channel: (input index, exact, bias, noise, noise slot, a, q, bias slot)
    m_gps: int  # samples per GPS fix
    n_lat: int  # samples of latency
    gps_noise: float
    gps_sigma: float
    gps_a: float
    gps_q: float
    gps_vel_noise: float
    calculated: dict


class SensState(NamedTuple):
    """The stepper's state."""

    k: int  # current sample index
    bias: tuple  # Gauss-Markov biases of the channels at sample k
    gps_j: int  # index of the last fix taken
    gps_bias: tuple  # (north, east) Gauss-Markov bias at fix gps_j
    pending: tuple  # fixes taken, not yet published: ((due sample, (n, e, vn, ve)), ...)
    fix: tuple  # published fix (n, e, vn, ve)
    n_fixes: int  # fixes published so far
    y: tuple  # DECLARATION.Outputs
    provisional: bool = False  # the first sample was taken at initialisation: the first
    #                            step retakes it with its own inputs (a host may set them late)


def _number(values: dict, name: str, positive=False, nonneg=False) -> float:
    v = values[name]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ParameterError(f"parameter '{name}' must be a finite number, got {v!r}")
    if positive and v <= 0.0:
        raise ParameterError(f"parameter '{name}' must be > 0, got {v!r}")
    if nonneg and v < 0.0:
        raise ParameterError(f"parameter '{name}' must be >= 0, got {v!r}")
    return float(v)


def _gauss_markov(sigma: float, tau: float, period: float) -> tuple[float, float]:
    """(a, q) of the exact discretisation b' = a b + q z of a first-order Gauss-Markov
    process with stationary sigma and time constant tau, sampled every period."""
    if sigma == 0.0:
        return 0.0, 0.0
    a = exp(-period / tau)
    return a, sigma * math.sqrt((1.0 - a) * (1.0 + a))


def configure(values: dict[str, Any]) -> Config:
    """Parameters by FMU variable name -> `Config` (ParameterError naming a bad one)."""
    seed = values["seed"]
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        raise ParameterError(f"parameter 'seed' must be an integer in [0, {MAX_SEED}], "
                             f"got {seed!r}")
    Ts = _number(values, "sample_period", positive=True)
    clock = SampleClock(Ts)
    period = _number(values, "gps_period", positive=True)
    if not clock.is_multiple(period):
        raise ParameterError(f"parameter 'gps_period' ({period!r} s) must be a whole "
                             f"number of sample periods ({Ts!r} s)")
    latency = _number(values, "gps_latency", nonneg=True)
    channels, streams, slots = [], [], []
    for i, c in enumerate(CHANNELS):
        noise = _number(values, f"noise_{c}", nonneg=True)
        bias = _number(values, f"bias_{c}")
        sigma = _number(values, f"bias_sigma_{c}", nonneg=True)
        tau = _number(values, f"bias_tau_{c}", positive=True)
        a, q = _gauss_markov(sigma, tau, Ts)
        channels.append(Channel(noise, bias, sigma, a, q,
                                noise == 0.0 and bias == 0.0 and sigma == 0.0))
        slot = []
        white, drift = channel_streams(i)
        for stream, on in ((white, noise > 0.0), (drift, sigma > 0.0)):
            slot.append(len(streams) if on else -1)
            if on:
                streams.append(stream)
        slots.append(tuple(slot))
    gps_noise = _number(values, "gps_noise", nonneg=True)
    gps_sigma = _number(values, "gps_bias_sigma", nonneg=True)
    gps_a, gps_q = _gauss_markov(gps_sigma, _number(values, "gps_bias_tau", positive=True),
                                 period)
    n_lat = math.ceil(latency / Ts - 1e-9)
    plan = tuple((idx, ch.exact, ch.bias, ch.noise, sl[0], ch.a, ch.q, sl[1])
                 for idx, ch, sl in zip(_CH_IN, channels, slots, strict=True))
    return Config(clock=clock, rng=CounterNormal(seed, DOMAIN), channels=tuple(channels),
                  streams=tuple(streams), slots=tuple(slots), plan=plan,
                  m_gps=round(period / Ts),
                  n_lat=max(n_lat, 0), gps_noise=gps_noise, gps_sigma=gps_sigma,
                  gps_a=gps_a, gps_q=gps_q,
                  gps_vel_noise=_number(values, "gps_vel_noise", nonneg=True),
                  calculated={"gps_latency_used": max(n_lat, 0) * Ts})


def _calculated(cfg: Config) -> dict:
    return dict(cfg.calculated)


# ----------------------------------------------------------------------------- GPS
def _gps_bias_initial(cfg: Config, j: int) -> tuple:
    if cfg.gps_sigma == 0.0:
        return (0.0, 0.0)
    z = cfg.rng.z
    return (cfg.gps_sigma * z(GPS_STREAMS[2], j), cfg.gps_sigma * z(GPS_STREAMS[3], j))


def _gps_bias_next(cfg: Config, b: tuple, j: int) -> tuple:
    if cfg.gps_sigma == 0.0:
        return b
    z = cfg.rng.z
    return (cfg.gps_a * b[0] + cfg.gps_q * z(GPS_STREAMS[2], j),
            cfg.gps_a * b[1] + cfg.gps_q * z(GPS_STREAMS[3], j))


def _gps_fix(cfg: Config, j: int, bias: tuple, u) -> tuple:
    """Fix j from the truth u: (north, east, v_north, v_east)."""
    z = cfg.rng.z
    n, e = u.north, u.east
    if cfg.gps_noise != 0.0 or cfg.gps_sigma != 0.0:
        n = n + (bias[0] + cfg.gps_noise * z(GPS_STREAMS[0], j))
        e = e + (bias[1] + cfg.gps_noise * z(GPS_STREAMS[1], j))
    vn, ve = ground_velocity(u.u, u.v, u.w, u.phi, u.theta, u.psi)  # (the plant's R_nb rows)
    if cfg.gps_vel_noise != 0.0:
        vn = vn + cfg.gps_vel_noise * z(GPS_STREAMS[4], j)
        ve = ve + cfg.gps_vel_noise * z(GPS_STREAMS[5], j)
    return (n, e, vn, ve)


# ----------------------------------------------------------------------------- channels
def _bias_initial(cfg: Config, k: int) -> tuple:
    zs = cfg.rng.row(cfg.streams, k) if cfg.streams else ()
    return tuple(ch.sigma * zs[slot[1]] if slot[1] >= 0 else 0.0
                 for ch, slot in zip(cfg.channels, cfg.slots, strict=True))


def _bias_next(cfg: Config, b: tuple, zs: list) -> tuple:
    return tuple([a * bi + q * zs[bs] if bs >= 0 else bi
                  for (_i, _x, _b, _n, _ns, a, q, bs), bi in zip(cfg.plan, b, strict=True)])


def _outputs(cfg: Config, s: SensState, u, zs) -> tuple:
    meas = [u[idx] if exact else
            u[idx] + ((bias + b) + noise * zs[ns] if ns >= 0 else bias + b)
            for (idx, exact, bias, noise, ns, _a, _q, _bs), b in zip(cfg.plan, s.bias, strict=True)]
    n, e, vn, ve = s.fix
    return _Outputs(n, e, vn, ve, math.atan2(ve, vn), s.n_fixes, *meas)


# ----------------------------------------------------------------------------- stepper
def _initial(t0: float, u, cfg: Config) -> SensState:
    k = cfg.clock.first(t0)
    j = k // cfg.m_gps
    gb = _gps_bias_initial(cfg, j)
    fix = _gps_fix(cfg, j, gb, u)
    s = SensState(k, _bias_initial(cfg, k), j, gb, (), fix, 1, (), True)
    zs = cfg.rng.row(cfg.streams, k) if cfg.streams else ()
    return s._replace(y=_outputs(cfg, s, u, zs))


def _step(t: float, dt: float, s: SensState, u, cfg: Config):
    ticks = cfg.clock.ahead(t, dt, s.k)
    if len(ticks) == 0:
        return s, s.y
    k_last = ticks[-1]
    rng, m = cfg.rng, cfg.m_gps
    bias, gps_j, gps_bias = s.bias, s.gps_j, s.gps_bias
    pending, fix, n_fixes = s.pending, s.fix, s.n_fixes
    if s.provisional and ticks[0] == s.k:
        fix = _gps_fix(cfg, gps_j, gps_bias, u)  # the initial fix, from this step's truth
    zs = ()
    for k in range(s.k + 1, k_last + 1):
        if cfg.streams:
            zs = rng.row(cfg.streams, k)
            bias = _bias_next(cfg, bias, zs)
        if k % m == 0:
            gps_j = k // m
            gps_bias = _gps_bias_next(cfg, gps_bias, gps_j)
            pending = pending + ((k + cfg.n_lat, _gps_fix(cfg, gps_j, gps_bias, u)),)
        while pending and pending[0][0] <= k:
            fix = pending[0][1]
            pending = pending[1:]
            n_fixes += 1
    if k_last == s.k and cfg.streams:
        zs = rng.row(cfg.streams, k_last)
    y = _outputs(cfg, SensState(k_last, bias, gps_j, gps_bias, pending, fix, n_fixes, ()), u,
                 zs)
    return SensState(k_last, bias, gps_j, gps_bias, pending, fix, n_fixes, y), y


def _save(s: SensState) -> dict:
    return {"k": s.k, "bias": list(s.bias), "gps_j": s.gps_j, "gps_bias": list(s.gps_bias),
            "pending": [[due, list(f)] for due, f in s.pending], "fix": list(s.fix),
            "n_fixes": s.n_fixes, "y": list(s.y), "provisional": s.provisional}


def _restore(data: dict, cfg: Config) -> SensState:
    y = list(data["y"])
    y = [int(v) if name == "gps_fixes" else float(v)
         for name, v in zip(DECLARATION.outputs, y, strict=True)]
    return SensState(int(data["k"]), tuple(float(v) for v in data["bias"]), int(data["gps_j"]),
                     tuple(float(v) for v in data["gps_bias"]),
                     tuple((int(due), tuple(float(v) for v in f)) for due, f in data["pending"]),
                     tuple(float(v) for v in data["fix"]), int(data["n_fixes"]),
                     _Outputs._make(y), bool(data["provisional"]))


STEPPER = Stepper(declaration=DECLARATION, configure=configure, initial=_initial,
                  output=held_output, step=_step, calculated=_calculated, save=_save,
                  restore=_restore)
