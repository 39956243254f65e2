"""The sampled IGC / roll-hold control law (runs inside the controller FMU).

    U_cmd(k) = sat( U_trim + F_mode (Y(k) - Y_trim - R(k)) )                      (eq. igclaw)

Y = [q, theta, h, p, r, phi, y_d] (rad/s, rad, m, rad/s, rad/s, rad, m), plus the airspeed
Va [m/s] when the gain file has eight outputs (a documented departure, README). In IGC mode
the paper's gain F_d acts on all of Y; in roll-hold mode (|rho| > 20 deg, supervisor mode 1)
the roll-hold gain acts on Y with its d column zero. sat() clips to the actuator limits
(elevator [-35, 15] deg, rudder [-25, 25] deg, thrust [0, 0.45] N).

The guidance entry y_d is the supervisor's miss distance d = r_a sin(rho) scaled by the
range (eq. gdlawf with PN's gain): y_d = d (r0 / max(r_a, r0))^2, r0 the gain file's
`reference_range`; the d column of F is tied to a steady turn a_c = k1 y_d with
k1 = N Va^2 / r0^2, so the law commands a_c = N Va^2 d / r_a^2 (pure PN) beyond r0 and
holds PN's gain at its r0 value inside r0. Without a range (NaN) y_d = d.

The reference vector R: the altitude error h - h_c on h, with h_c the shaped reference; in
roll-hold mode the roll reference through the steady banked turn y_ff (plus u_ff); during a
climb the steady climb at the reference's rate (u_c, y_c per m/s) when the gain file has it.

The law is stateful (`initial`, `step`, `output`; state slots `LawState`, input slots
`LawInput` = the controller's declared inputs): altitude reference shaping (rate-limited
h_c, |h - h_c| <= h_error_max), bumpless transfer at the first sample, every mode change,
waypoint switch and change of the roll reference (the command offset at the switch decays
linearly to zero over `transfer_time`), range-scaled miss distance, roll-hold through the
steady banked turn. With climb_rate_max = h_error_max = transfer_time = 0 (off) and
range_scaling = rollhold_feedforward = False it is the paper's memoryless law (eq.
igclaw; `command`, to the last bit).

Arithmetic: numpy loads and checks the gain files; each sample runs on Python floats (the
state a tuple), every sum in the order written, F (Y - Y_trim) column by column from zero:
about half numpy's per-sample cost for 3 x 8 numbers, and the native C's order, so the two
agree bit for bit (tests/test_native_controller.py).

Timing: step(t_k, ...) uses the inputs present at t_k; the command it returns is the output
from t_k until the next sample (zero-order hold, no direct feedthrough).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from functools import cached_property
from typing import NamedTuple

import numpy as np

from mavigc.components.igc.gains import (
    SAMPLE_PERIOD,
    GainFile,
    GainFileError,
    load_gain_file,
)
from mavigc.components.igc.interface import DECLARATION, LAW_OPTIONS, LAW_SWITCHES
from mavigc.fmi.component import ParameterError
from mavigc.fmi.errors import InputError

__all__ = ["LawInput", "LawState", "Mode", "ModeError", "LawParams", "load_law_params",
           "check_options", "check_switches", "command", "initial", "step", "output",
           "N_INPUTS", "N_STATE", "scaled_miss_distance"]


#: Slots of the law's input vector u: the controller's declared inputs in declaration order
#: (LawInput.Q = 0 ... LawInput.MODE; units in `igc.interface`). The first seven are
#: the measured Y = [q, theta, h, p, r, phi, d].
LawInput = IntEnum("LawInput", {n.upper(): i for i, n in enumerate(DECLARATION.inputs)})


N_INPUTS = len(LawInput)


class LawState(IntEnum):
    """Slots of the stateful law's state vector."""

    ELEVATOR = 0  # rad, held command
    RUDDER = 1  # rad
    THRUST = 2  # N
    OFFSET_E = 3  # rad, command offset at the last switch (bumpless transfer)
    OFFSET_R = 4  # rad
    OFFSET_T = 5  # N
    T_SWITCH = 6  # s, time of the last switch (-inf: none)
    H_CMD = 7  # m, shaped altitude reference (NaN before the first sample)
    H_RATE = 8  # m/s, its rate over the last sample
    LAST_MODE = 9  # -, mode at the last sample (NaN before the first)
    LAST_WP = 10  # -, waypoint index at the last sample (NaN: unknown)
    LAST_PHI_REF = 11  # rad, roll reference at the last sample (NaN before the first)


N_STATE = len(LawState)

_H, _PHI, _D = int(LawInput.H), int(LawInput.PHI), int(LawInput.MISS_DISTANCE)
_MODE, _PHI_REF, _H_REF = int(LawInput.MODE), int(LawInput.PHI_REF), int(LawInput.H_REF)
_RANGE, _VA, _WP = int(LawInput.RANGE), int(LawInput.AIRSPEED), int(LawInput.WAYPOINT_INDEX)
_S_CMD, _S_OFFSET = int(LawState.ELEVATOR), int(LawState.OFFSET_E)  # 3 slots each
_S_H_CMD, _S_H_RATE, _S_T_SWITCH = int(LawState.H_CMD), int(LawState.H_RATE), \
    int(LawState.T_SWITCH)
_S_LAST_MODE, _S_LAST_WP = int(LawState.LAST_MODE), int(LawState.LAST_WP)
_S_LAST_PHI_REF = int(LawState.LAST_PHI_REF)


class ModeError(InputError):
    """The supervisor's mode input is neither IGC nor roll-hold."""


class Mode(IntEnum):
    IGC = 0
    ROLL_HOLD = 1


@dataclass(frozen=True)
class LawParams:
    """The two gains (validated gain files) and the reference-shaping options.

    climb_rate_max:  rate limit of the shaped altitude reference h_c [m/s] (0: none,
                     h_c = h_ref); while it moves at a bounded rate, the steady climb at
                     that rate is fed forward.
    h_error_max:     the altitude error h - h_c fed back is clipped to +-h_error_max [m].
    transfer_time:   bumpless transfer: the command offset at a switch (first sample, mode,
                     waypoint or roll reference change) decays linearly to zero over this
                     time [s] (0: off).
    range_scaling:   feed F the range-scaled miss distance y_d = d (r0 / max(r_a, r0))^2
                     (the gain file's r0; False: y_d = d, the paper's law).
    rollhold_feedforward: roll-hold through the steady banked turn (u_ff, y_ff of the
                     gain file; False: the roll reference enters on phi alone, R_phi =
                     phi_ref - phi_trim, the paper's form).
    """

    igc: GainFile
    rollhold: GainFile
    climb_rate_max: float = LAW_OPTIONS["climb_rate_max"]
    h_error_max: float = LAW_OPTIONS["h_error_max"]
    transfer_time: float = LAW_OPTIONS["transfer_time"]
    range_scaling: bool = LAW_SWITCHES["range_scaling"]
    rollhold_feedforward: bool = LAW_SWITCHES["rollhold_feedforward"]

    @cached_property
    def reference_range(self) -> float:
        """r0 of the range scaling [m] (NaN: the gain has no range scaling); read once, not
        at every sample."""
        return float(self.igc.doc.get("reference_range", math.nan))

    @cached_property
    def scaling_range(self) -> float:
        """r0 the law scales d with [m]: the gain's, NaN when range_scaling is off (y_d =
        d) or the gain has none."""
        return self.reference_range if self.range_scaling else math.nan

    @cached_property
    def gains(self) -> tuple:
        """(IGC, roll-hold) as float records (`_Gain`), indexed by the roll-hold flag."""
        return _gain(self.igc), _gain(self.rollhold)


def load_law_params(gain_file: str | None = None, rollhold_gain_file: str | None = None,
                    sample_period: float = SAMPLE_PERIOD, **options) -> LawParams:
    """The two gain files ("" or None: the packaged ones), checked against the law's sample
    period [s] and against each other (the same outputs). options: the LawParams fields
    climb_rate_max, h_error_max, transfer_time (numbers) and range_scaling,
    rollhold_feedforward (booleans)."""
    igc = load_gain_file(gain_file or None, "igc")
    rh = load_gain_file(rollhold_gain_file or None, "rollhold")
    for g in (igc, rh):
        if abs(g.sample_period - float(sample_period)) > 1e-12:
            raise GainFileError(f"gain file {g.path}: sample_period {g.sample_period} s does "
                                f"not match the law's {float(sample_period)} s")
    if igc.F.shape != rh.F.shape:
        raise InputError(f"gain files {igc.path} and {rh.path}: outputs differ "
                         f"({igc.F.shape[1]} vs {rh.F.shape[1]})")
    switches = {k: options.pop(k) for k in LAW_SWITCHES if k in options}
    return LawParams(igc=igc, rollhold=rh, **check_options(options),
                     **check_switches(switches))


def check_options(options: dict) -> dict:
    """The LawParams options (climb_rate_max, h_error_max, transfer_time; 0: off), each a
    finite number >= 0 (the controller FMU's parameter rule), as floats; a ParameterError
    names the first bad one."""
    out = {}
    for name, value in options.items():
        if isinstance(value, bool) or not isinstance(value, int | float) \
                or not (math.isfinite(value) and value >= 0.0):
            raise ParameterError(f"parameter '{name}' must be a finite number >= 0, "
                                 f"got {value!r}")
        out[name] = float(value)
    return out


def check_switches(switches: dict) -> dict:
    """The LawParams switches (range_scaling, rollhold_feedforward), each a bool (the
    controller FMU's Boolean parameters); a ParameterError names the first bad one."""
    for name, value in switches.items():
        if not isinstance(value, bool | np.bool_):
            raise ParameterError(f"parameter '{name}' must be true or false, got {value!r}")
    return {name: bool(value) for name, value in switches.items()}


def scaled_miss_distance(d: float, r_a: float, r0: float) -> float:
    """y_d = d (r0 / max(r_a, r0))^2 [m] (PN's range-dependent gain, eq. gdlawf); d itself
    when r0 or r_a is not finite."""
    if not (math.isfinite(r0) and math.isfinite(r_a)):
        return d
    return d * (r0 / max(r_a, r0)) ** 2


class _Gain(NamedTuple):
    """A gain file's numbers as Python floats (tuples), for the per-sample arithmetic: on
    floats the law costs about half the numpy version, and every sum runs in the order
    written, the native C's order (so the two are bit-identical)."""

    F: tuple  # 3 rows of n_y
    y_trim: tuple
    u_trim: tuple
    u_min: tuple
    u_max: tuple
    ff_y: tuple
    ff_u: tuple
    climb_y: tuple | None
    climb_u: tuple | None
    ny: int


def _floats(a) -> tuple | None:
    return None if a is None else tuple(float(v) for v in np.ravel(a))


def _gain(g: GainFile) -> _Gain:
    return _Gain(tuple(_floats(row) for row in g.F), _floats(g.y_trim), _floats(g.u_trim),
                 _floats(g.u_min), _floats(g.u_max), _floats(g.ff_y), _floats(g.ff_u),
                 _floats(g.climb_y), _floats(g.climb_u), int(g.F.shape[1]))


def _raw(u, params: LawParams, h_c: float, h_rate: float, y_d: float, va: float):
    """Unsaturated command [elevator, rudder, thrust] of the law of the current mode (a
    list), and the gain used (`_Gain`).

    Roll-hold adds the reference feedforward of the gain file (the linear steady banked
    turn per radian of roll, x_ff/u_ff): U = U_trim + u_ff dphi_r + F (Y - Y_trim - y_ff
    dphi_r) with dphi_r = phi_ref - phi_trim, so phi = phi_ref is an equilibrium of the
    linear loop (the SOF alone has no integral action on phi); rollhold_feedforward
    False: R = dphi_r on phi alone (the paper's form). F (Y - ...) is summed
    column by column from zero (the native C's order)."""
    mode = u[_MODE]
    if mode == 0:
        roll = False
    elif mode == 1:
        roll = True
    else:
        raise ModeError(f"input 'mode' must be 0 (IGC) or 1 (roll-hold), got {float(mode):g}")
    g = params.gains[roll]
    yt = g.y_trim
    dy = [u[0] - yt[0], u[1] - yt[1], u[2] - yt[2], u[3] - yt[3], u[4] - yt[4],
          u[5] - yt[5], y_d - yt[6]]
    if g.ny == 8:
        if not math.isfinite(va):
            raise InputError("the gain has eight outputs (airspeed) but the input "
                             "'airspeed' is not finite")
        dy.append(va - yt[7])
    cmd = g.u_trim
    if roll:
        dphi = u[_PHI_REF] - yt[_PHI]
        if params.rollhold_feedforward:
            dy = [a - b * dphi for a, b in zip(dy, g.ff_y, strict=True)]
            cmd = [a + b * dphi for a, b in zip(cmd, g.ff_u, strict=True)]
        else:  # the paper's form: the roll reference on phi alone
            dy[_PHI] = dy[_PHI] - dphi
        dy[_D] = 0.0
    if h_rate != 0.0 and g.climb_u is not None:
        dy = [a - b * h_rate for a, b in zip(dy, g.climb_y, strict=True)]
        cmd = [a + b * h_rate for a, b in zip(cmd, g.climb_u, strict=True)]
    dy[_H] = u[_H] - h_c  # (feed-forward h entries are round-off, not zero: keep it exact)
    raw = []
    for c, row in zip(cmd, g.F, strict=True):
        acc = 0.0
        for f, e in zip(row, dy, strict=True):
            acc += f * e
        raw.append(c + acc)
    return raw, g


def _sat(cmd, g: _Gain) -> list:
    """The command clipped to the gain file's actuator limits, as np.minimum(np.maximum(cmd,
    u_min), u_max): a NaN passes through (the plant's finiteness check names it)."""
    out = []
    for c, lo, hi in zip(cmd, g.u_min, g.u_max, strict=True):
        c = c if (c > lo or c != c) else lo
        out.append(c if (c < hi or c != c) else hi)
    return out


def command(u, params: LawParams) -> np.ndarray:
    """The paper's memoryless law (eq. igclaw) on the inputs u: U = sat(U_trim + F (Y -
    Y_trim - R)) with R = h_ref on h and the miss distance unscaled (no range scaling, no
    shaping, no transfer): the reference the stateful law's extensions are measured from."""
    u = [float(v) for v in u]
    raw, g = _raw(u, params, u[_H_REF], 0.0, u[_D], u[_VA])
    return np.array(_sat(raw, g))


def initial(params: LawParams) -> tuple:
    """State before the first sample (a tuple in `LawState` slots): the held command is the
    IGC operating-point trim, nothing shaped or switched yet."""
    x = [math.nan] * N_STATE
    x[_S_CMD:_S_CMD + 3] = params.gains[0].u_trim
    x[_S_OFFSET:_S_OFFSET + 3] = (0.0, 0.0, 0.0)
    x[_S_T_SWITCH], x[_S_H_RATE] = -math.inf, 0.0
    return tuple(x)


def _shaped_altitude(h_c: float, h: float, h_ref: float, params: LawParams, dt: float):
    """(h_c, its rate, the reference the law feeds back) from the last h_c (NaN before the
    first sample, when h_c starts at h): h_c moves towards h_ref at most climb_rate_max;
    the error fed back is clipped to +-h_error_max (h_c itself never follows the
    aircraft)."""
    first = not math.isfinite(h_c)
    if first:
        h_c = h
    rmax = params.climb_rate_max
    move = h_ref - h_c
    limited = 0.0 < rmax < math.inf
    if limited:
        move = min(max(move, -rmax * dt), rmax * dt)
    h_new = h_c + move
    e = params.h_error_max
    h_law = min(max(h_new, h - e), h + e) if 0.0 < e < math.inf else h_new
    # the steady climb is fed forward only at a bounded rate: unshaped, a step of h_ref
    # is no climb rate (it would be a 50 m/s spike per metre)
    return h_new, (move / dt if limited and not first else 0.0), h_law


def step(t: float, x, u, params: LawParams, dt: float = SAMPLE_PERIOD) -> tuple:
    """One sample of the law at time t [s]: the next state (a tuple in `LawState` slots;
    the first three are the command held from t). u: the `N_INPUTS` values in `LawInput`
    order."""
    h_new, h_rate, h_law = _shaped_altitude(x[_S_H_CMD], u[_H], u[_H_REF], params, dt)
    y_d = scaled_miss_distance(u[_D], u[_RANGE], params.scaling_range)
    raw, g = _raw(u, params, h_law, h_rate, y_d, u[_VA])
    mode, phi_ref, wp = float(u[_MODE]), float(u[_PHI_REF]), float(u[_WP])
    # a switch: the first sample (from the initial trim command), a mode change, a new
    # waypoint, a new roll reference (roll-hold turns the other way)
    last_mode = x[_S_LAST_MODE]
    switched = (not math.isfinite(last_mode) or mode != last_mode
                or phi_ref != x[_S_LAST_PHI_REF] or wp != x[_S_LAST_WP])
    T = params.transfer_time
    out = list(x)
    if switched and T > 0.0:  # bumpless at the switch
        out[_S_OFFSET:_S_OFFSET + 3] = [a - b for a, b in
                                        zip(x[_S_CMD:_S_CMD + 3], raw, strict=True)]
        out[_S_T_SWITCH] = t
    w = max(0.0, 1.0 - (t - out[_S_T_SWITCH]) / T) if T > 0.0 else 0.0
    out[_S_CMD:_S_CMD + 3] = _sat([a + w * b for a, b in
                                   zip(raw, out[_S_OFFSET:_S_OFFSET + 3], strict=True)], g)
    out[_S_H_CMD], out[_S_H_RATE] = h_new, h_rate
    out[_S_LAST_MODE], out[_S_LAST_WP], out[_S_LAST_PHI_REF] = mode, wp, phi_ref
    return tuple(out)


def output(t: float, x, u, params: LawParams) -> tuple:
    """Output: the held command [elevator rad, rudder rad, thrust N] (no direct
    feedthrough between samples)."""
    return tuple(x[_S_CMD:_S_CMD + 3])
