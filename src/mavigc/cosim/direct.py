"""The in-process executor: runs a `System` on its components' steppers, no FMI.

Every component must carry a `mavigc.fmi.component.Stepper` (the same functions its FMU runs
through `mavigc.fmi.slave.StepperSlave`). The executor does what the FMI engine does, in the
same order, on the same integer tick grid, with the same connections, scheme, start values
and stop conditions, and returns the same `RunResult` (same columns), so the two agree to
the last bit when the FMUs are ours (tests/test_direct.py):

* initialisation: each component is configured from its parameter values (declaration
  start values, overridden by `Component.parameters`) and initialised with its start
  inputs; then one outputs -> inputs pass per component (so a chain plant -> sensors ->
  supervisor -> controller settles), every component initialised again with the inputs
  each pass delivers (what fmi2Set/Get in initialization mode and fmi2ExitInitializationMode
  do in `StepperSlave`);
* loop: for tick k, the due components in `order`; Gauss-Seidel: each gets its inputs from
  the latest outputs and steps; Jacobi: all get their inputs from the outputs at the start
  of the tick, then each steps.

Interrupts: inside `cosim.interrupt.deferred()` a SIGINT or SIGTERM ends the run before
the next tick with status "interrupted" and the rows so far (as the FMI engine does).

What it is for: many runs where the FMI boundary is not what is studied (Monte Carlo,
tuning, design acceptance, regression); about 2.7x faster than the FMU master on the
rectangle (docs/benchmarks.md). What it is *not*: a check of the FMUs themselves.
"""

from __future__ import annotations

import math
import time as _time
from operator import itemgetter
from typing import Any

import numpy as np

from mavigc.cosim.errors import SystemError_
from mavigc.cosim.interrupt import PENDING, signal_name
from mavigc.cosim.result import (
    CHUNK_ROWS,
    RowSpool,
    RunOptions,
    RunResult,
    SpooledRunResult,
    StopChecker,
    nonfinite_reason,
)
from mavigc.cosim.system import NS_PER_S, System, init_passes, resolve
from mavigc.fmi.component import check_finite_inputs
from mavigc.fmi.errors import InputError

__all__ = ["run_direct"]

_new = tuple.__new__  # a named tuple from a tuple of the right length, without _make's check


class _Part:
    """One component in process: its stepper, parameters, state, input plan."""

    def __init__(self, system: System, index: int, offsets: dict[str, int]):
        c = system.components[index]
        self.role = c.role
        self.stepper = s = c.stepper
        decl = s.declaration
        self.decl = decl
        self.period = c.step_ns // system.tick_ns
        self.h = c.step_ns / NS_PER_S
        values = decl.start_values()
        values.update(c.parameters)
        self.params = s.configure({n: values[n] for n in decl.parameters})
        self.u = [values[n] for n in decl.inputs]  # unconnected inputs keep these
        source = {con.to_var: offsets[con.from_role] + system.component(
            con.from_role).stepper.declaration.outputs.index(con.from_var)
            for con in system.connections if con.to_role == c.role}
        # where each input is read in `flat`: a connected output, or a constant slot that
        # holds the input's start value (appended after the outputs by `run_direct`)
        self.sources = [source[n] if n in source else None for n in decl.inputs]
        self.lo = offsets[c.role]
        self.hi = self.lo + len(decl.outputs)
        self.Inputs = decl.Inputs
        self.get = None  # itemgetter over flat, set by `bind`
        self.x: Any = None

    def bind(self, constants: list) -> None:
        """Give every unconnected input a constant slot (appended to `constants`, whose
        positions continue after the outputs) and build the one-call input getter."""
        idx = []
        for i, src in enumerate(self.sources):
            if src is None:
                src = len(constants)
                constants.append(self.u[i])
            idx.append(src)
        self.get = itemgetter(*idx) if len(idx) > 1 else (
            (lambda flat, _i=idx[0]: (flat[_i],)) if idx else (lambda flat: ()))

    def inputs(self, flat: list) -> tuple:
        return _new(self.Inputs, self.get(flat))

    def start(self, t0: float, u: tuple, flat: list) -> None:
        s = self.stepper
        self.x = s.initial(t0, u, self.params)
        flat[self.lo:self.hi] = s.output(t0, self.x, u, self.params)


def run_direct(system: System, options: RunOptions, profile: dict | None = None) -> RunResult:
    """Run `system` in process for `options.duration`; a failing component ends the run
    with status "failed" (never an exception); bad input raises an `InputError`.

    profile: a dict to accumulate wall time per role [s] (two perf_counter calls per
        component step) plus "loop" (recording, stop checks, copying).
    """
    missing = [c.role for c in system.components if c.stepper is None]
    if missing:
        raise SystemError_(f"system: component(s) {missing} have no stepper; the in-process "
                           "loop runs only components it has the model of")
    if any(c.interface is None for c in system.components):
        system = resolve(system, options.validate)
    n_ticks = system.n_ticks(options.duration)
    offsets, columns, units = {}, [], []
    for c in system.components:
        offsets[c.role] = len(columns)
        decl = c.stepper.declaration
        columns += [f"{c.role}.{n}" for n in decl.outputs]
        units += [decl.var(n).unit for n in decl.outputs]
    parts = {c.role: _Part(system, i, offsets) for i, c in enumerate(system.components)}
    constants: list = [0.0] * len(columns)  # outputs first, then the constant inputs
    for p in parts.values():
        p.bind(constants)
    flat = constants  # the latest outputs [0, n_columns) and the constant inputs after them
    for p in parts.values():  # initial outputs with the start inputs (enter init)
        p.start(0.0, p.Inputs._make(p.u), flat)
    for _ in range(init_passes(system)):  # outputs -> inputs passes in initialization mode
        passed = {r: parts[r].inputs(flat) for r in system.order}
        for p in parts.values():  # initialised again with the inputs received
            p.start(0.0, passed[p.role], flat)
    rows = _Rows(n_ticks, len(flat), len(columns), options)
    rows.buf[0] = flat
    t0 = _time.perf_counter()
    signum = 0
    try:
        status, reason, signal, last, failed = _loop(system, parts, flat, rows, columns,
                                                     options, n_ticks, profile)
    except KeyboardInterrupt as exc:  # not deferred, or a second signal
        signum = getattr(exc, "signum", 2)
        last = rows.last_written()
        status, signal, failed = "interrupted", None, None
    except BaseException:  # not a result (a full disk under the spool, a bug): no file kept
        rows.discard()
        raise
    if status == "interrupted":
        signum = signum or PENDING[0]
        t = last * system.tick_ns / NS_PER_S
        reason = (f"interrupted by {signal_name(signum)} at t={t:g} s; results up to "
                  f"t={t:g} s are partial")
    wall = _time.perf_counter() - t0
    if profile is not None:
        profile["loop"] = profile.get("loop", 0.0) + wall - sum(
            profile.get(r, 0.0) for r in parts)
    if rows.spool is not None:
        try:
            rows.spool.write(rows.buf[:last + 1 - rows.base, :len(columns)])
            rows.spool.close()
        except BaseException:
            rows.discard()
            raise
        return SpooledRunResult(rows.spool.path, last + 1, system.tick_ns, status=status,
                                reason=reason, stop_signal=signal, columns=columns,
                                units=units, wall_time_s=wall, failed_role=failed,
                                interrupt_signal=signum)
    n = last + 1 if options.record else 1
    time = (np.arange(n, dtype=np.int64) * system.tick_ns / NS_PER_S if options.record
            else np.array([last * system.tick_ns / NS_PER_S]))
    return RunResult(status=status, reason=reason, stop_signal=signal, time=time,
                     columns=columns, units=units, data=rows.buf[:n, :len(columns)].copy(),
                     wall_time_s=wall,
                     failed_role=failed, interrupt_signal=signum)


class _Rows:
    """The recorded rows: every tick in memory, the last one only (record=False), or with
    a spool (`RunOptions.spool`) a buffer of `CHUNK_ROWS` appended to the file when full
    (row k at k - base), so memory does not grow with the duration."""

    def __init__(self, n_ticks: int, width: int, n_out: int, options: RunOptions):
        self.spool = (RowSpool(options.spool, n_out) if options.record and options.spool
                      else None)
        n = ((min(CHUNK_ROWS, n_ticks + 1) if self.spool is not None else n_ticks + 1)
             if options.record else 1)
        self.record = options.record
        self.n_out = n_out
        self.buf = np.full((n, width), np.nan)
        self.cap = n if self.spool is not None else n + 1  # in memory: never full
        self.base = 0

    def spill(self) -> int:
        """Append the full buffer to the spool, mark it unwritten; the new base."""
        self.spool.write(self.buf[:, :self.n_out])
        self.buf.fill(np.nan)
        self.base += self.cap
        return self.base

    def last_written(self) -> int:
        """The last tick written (a KeyboardInterrupt left the loop without saying): rows
        not reached are still NaN in every column."""
        if not self.record:
            return 0
        done = ~np.isnan(self.buf).all(axis=1)
        if done.any():
            return self.base + int(np.flatnonzero(done)[-1])
        return max(self.base - 1, 0)  # the buffer spilled just before

    def discard(self) -> None:
        if self.spool is not None:
            self.spool.discard()


def _loop(system, parts, flat, rows, columns, options, n_ticks, profile):
    """The tick loop; returns (status, reason, signal, last tick, failed role)."""
    stops = StopChecker(options.stop, lambda s: (flat, columns.index(s)) if s in columns
                        else None, system.tick_ns)
    finite, record = options.check_finite, options.record
    buf, base, cap = rows.buf, rows.base, rows.cap
    ordered = [parts[r] for r in system.order]
    hyper = 1
    for p in ordered:
        hyper = hyper * p.period // math.gcd(hyper, p.period)
    schedule = [[p for p in ordered if j % p.period == 0] for j in range(hyper)]
    jacobi = system.scheme == "jacobi"
    perf = _time.perf_counter
    tick_ns = system.tick_ns

    n_out = len(columns)
    check = stops.check if stops else (lambda: None)

    def verdict(k: int):
        hit = check()
        if hit is not None:
            return stops.reason(hit, k * tick_ns / NS_PER_S)
        if finite and not math.isfinite(sum(flat[:n_out])):
            return nonfinite_reason(zip(columns, flat, strict=False), k * tick_ns / NS_PER_S)
        return None

    end = verdict(0)
    k = 0
    timing = profile is not None
    pending = PENDING  # a deferred SIGINT / SIGTERM (cosim.interrupt): one check per tick
    while end is None and k < n_ticks:
        if pending[0]:
            return "interrupted", "", None, k, None
        t = k * tick_ns / NS_PER_S
        due = schedule[k % hyper]
        inputs = [p.inputs(flat) for p in due] if jacobi else None
        for j, p in enumerate(due):
            u = inputs[j] if jacobi else _new(p.Inputs, p.get(flat))
            t_start = perf() if timing else 0.0
            try:
                if not finite:  # else a non-finite output already ended the run (an input
                    check_finite_inputs(p.decl, u, t)  # is an output or a checked start)
                p.x, y = p.stepper.step(t, p.h, p.x, u, p.params)
            except (InputError, ArithmeticError, ValueError) as exc:
                return ("failed", f"component '{p.role}' failed at t={t:g} s: {exc}; results "
                        f"up to t={t:g} s are partial", None, k, p.role)
            flat[p.lo:p.hi] = y
            if timing:
                profile[p.role] = profile.get(p.role, 0.0) + perf() - t_start
        k += 1
        j = k - base if record else 0
        if j == cap:  # a spooled run: the buffer full, appended to the file
            base, j = rows.spill(), 0
        buf[j] = flat
        hit = check()
        if hit is not None or (finite and not math.isfinite(sum(flat[:n_out]))):
            end = verdict(k) if hit is None else stops.reason(hit, k * tick_ns / NS_PER_S)
    if end is None:
        return "complete", f"duration {options.duration} s reached", None, k, None
    return (*end, k, None)
