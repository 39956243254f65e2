"""The FMI executor: runs a `System` on fmpy's low-level FMI 2.0 and 3.0 APIs.

Lifecycle per component (in `System.components` order): extract, FMU2Slave or FMU3Slave
(by the FMU's fmiVersion), instantiate with its own logger, setupExperiment (FMI 2.0),
start values, enterInitializationMode, start values allowed there, one outputs -> inputs
pass per component (`cosim.system.init_passes`: an initial value travels the whole chain),
exitInitializationMode, read every output (row 0).

Loop, for tick k = 0 .. n-1 (t_k = k * tick from integers), over the components due at k
in `order`: Gauss-Seidel sets each one's inputs from the latest outputs, steps it and gets
its outputs; Jacobi sets every one's inputs, steps each, then gets every one's outputs;
then row k+1 is recorded and the stop conditions are evaluated. Set and get go through
ctypes views of shared numpy buffers, one call per component and type; FMI 2.0 and 3.0
components mix (cosim.system.FMI3_TYPE_NAMES).

Status: OK continues; Warning is logged and continues unless ``stop_on_warning``; Discard,
Error and Fatal stop the run with status "failed" naming the component, the time and the
FMU's last messages; the rows so far are returned. Cleanup (terminate, freeInstance, the
unzip folder) runs on every exit path (after Error only freeInstance, after Fatal
nothing). A SIGINT/SIGTERM inside `cosim.interrupt.deferred()` ends the run before the
next tick with status "interrupted". Details: src/mavigc/cosim/README.md.
"""

from __future__ import annotations

import contextlib
import ctypes
import hashlib
import logging
import math
import os
import shutil
import sys
import tempfile
import time as _time
import zipfile
from collections.abc import Mapping
from operator import itemgetter
from typing import Any

import numpy as np

from mavigc.cosim.errors import SystemError_
from mavigc.cosim.interrupt import PENDING, shielded, signal_name
from mavigc.cosim.result import (
    CHUNK_ROWS,
    FmuMessage,
    RowSpool,
    RunOptions,
    RunResult,
    SpooledRunResult,
    StopChecker,
    nonfinite_reason,
)
from mavigc.cosim.system import NS_PER_S, Interface, System, init_passes, resolve

__all__ = ["run_system", "fmu_cache"]

log = logging.getLogger(__name__)

_STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]
_LEVEL = [logging.DEBUG, logging.WARNING, logging.ERROR, logging.ERROR, logging.CRITICAL,
          logging.INFO]
_CT = {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Boolean": ctypes.c_int}


class _StepFailure(Exception):
    def __init__(self, role: str, what: str, status: int):
        super().__init__(what)
        self.role, self.what, self.status = role, what, status


class _Instance:
    """One running FMU: fmpy slave, its own logger, pre-resolved value references."""

    def __init__(self, role: str, interface: Interface, step_ns: int, period: int):
        self.role = role
        self.itf = interface
        self.h = step_ns / NS_PER_S
        self.period = period
        self.unzipdir: str | None = None
        self.owned = False  # the unzip folder is this run's (not the process cache's)
        self.slave_key = None  # inside fmu_cache: where its fmpy slave goes back for reuse
        self.fmu = None
        self.worst = 0  # worst status seen
        self.initialized = False
        self.instantiated = False
        self.messages: list[FmuMessage] = []
        # filled by _resolve_calls
        self.gets: list[tuple[Any, Any, Any, Any]] = []  # (fn, vr_arr, c_size_t n, val_arr)
        # (fn, vr_arr, c_size_t n, val_arr, getter, source buffer): val[:] = getter(buffer)
        self.sets: list[tuple[Any, Any, Any, Any, Any, Any]] = []
        self.comp = None  # c_void_p of the fmi2Component
        self.do_step = None
        self.h_c = None  # c_double step [s]
        # the same calls for the C loop (cosim.cloop): raw function addresses, value
        # references, kinds, buffer offsets / source slots
        self.c_gets: list[tuple[int, Any, int, int, int]] = []  # (fn, vr, n, kind, off)
        self.c_sets: list[tuple[int, Any, int, int, list[int]]] = []  # (fn, vr, n, kind, src)
        self.c_step = 0


class _Layout:
    """The recorded columns and the shared output buffers (Real; Integer and Boolean).

    Columns: each component's outputs in modelDescription order, components in
    `System.components` order; in the buffers, one component's outputs of one type are
    contiguous, so one get call fills them.
    """

    def __init__(self, system: System):
        self.columns: list[str] = []
        self.units: list[str | None] = []
        self.real_idx: dict[str, int] = {}
        self.int_idx: dict[str, int] = {}
        self.col_of: list[tuple[str, int]] = []  # per column: ("r"|"i", buffer index)
        for c in system.components:
            outs = [v for v in c.interface.variables.values()
                    if v.causality == "output" and v.type in _CT]
            for typ in ("Real", "Integer", "Boolean"):
                for v in outs:
                    if v.type == typ:
                        idx = self.real_idx if typ == "Real" else self.int_idx
                        idx[f"{c.role}.{v.name}"] = len(idx)
            for v in outs:
                key = f"{c.role}.{v.name}"
                self.columns.append(key)
                self.units.append(v.unit)
                self.col_of.append(("r", self.real_idx[key]) if v.type == "Real"
                                   else ("i", self.int_idx[key]))
        self.rbuf = np.zeros(max(1, len(self.real_idx)), dtype=np.float64)
        self.ibuf = np.zeros(max(1, len(self.int_idx)), dtype=np.int32)
        self.rbuf_c = (ctypes.c_double * len(self.rbuf)).from_buffer(self.rbuf)
        self.ibuf_c = (ctypes.c_int * len(self.ibuf)).from_buffer(self.ibuf)

    def locate(self, signal: str):
        if signal in self.real_idx:
            return self.rbuf_c, self.real_idx[signal]
        if signal in self.int_idx:
            return self.ibuf_c, self.int_idx[signal]
        return None


class _Recorder:
    """Preallocated rows (every tick, or only the latest when not recording). With a spool
    (`RunOptions.spool`) the rows are a buffer of `CHUNK_ROWS`: row k sits at k - base,
    and a full buffer is appended to the file (`spill`), so memory does not grow with the
    duration."""

    def __init__(self, layout: _Layout, n_ticks: int, tick_ns: int, record: bool,
                 spool: str | None = None):
        self.spool = RowSpool(spool, len(layout.columns)) if record and spool else None
        n = (min(CHUNK_ROWS, n_ticks + 1) if self.spool is not None else n_ticks + 1) \
            if record else 1
        self.layout = layout
        self.record = record
        self.cap = n if self.spool is not None else n + 1  # a spill never happens in memory
        self.base = 0  # the tick of buffer row 0
        self.rows_r = np.full((n, len(layout.rbuf)), np.nan)
        self.rows_i = np.zeros((n, len(layout.ibuf)), dtype=np.int32)
        self.tick_ns = tick_ns
        self.last = 0  # last tick recorded

    def take(self, k: int) -> None:
        j = k - self.base if self.record else 0
        if j == self.cap:
            self.spill()
            j = 0
        self.rows_r[j] = self.layout.rbuf
        self.rows_i[j] = self.layout.ibuf
        self.last = k

    def _block(self, n: int) -> np.ndarray:
        """The first n buffer rows as result columns."""
        lay = self.layout
        data = np.empty((n, len(lay.columns)))
        for j, (kind, i) in enumerate(lay.col_of):
            data[:, j] = self.rows_r[:n, i] if kind == "r" else self.rows_i[:n, i]
        return data

    def spill(self) -> int:
        """Append the full buffer to the spool; the new base (the tick of row 0)."""
        self.spool.write(self._block(self.cap))
        self.base += self.cap
        return self.base

    def time(self, k: int) -> float:
        return k * self.tick_ns / NS_PER_S

    def result(self, status, reason, stop_signal, wall, messages, failed_role) -> RunResult:
        lay = self.layout
        if self.spool is not None:
            self.spool.write(self._block(self.last + 1 - self.base))
            self.spool.close()
            return SpooledRunResult(self.spool.path, self.last + 1, self.tick_ns,
                                    status=status, reason=reason, stop_signal=stop_signal,
                                    columns=lay.columns, units=lay.units, wall_time_s=wall,
                                    messages=messages, failed_role=failed_role)
        n = self.last + 1 if self.record else 1
        data = self._block(n)
        time = (np.arange(n, dtype=np.int64) * self.tick_ns / NS_PER_S if self.record
                else np.array([self.time(self.last)]))
        return RunResult(status=status, reason=reason, stop_signal=stop_signal, time=time,
                         columns=list(lay.columns), units=list(lay.units), data=data,
                         wall_time_s=wall, messages=messages, failed_role=failed_role)


def run_system(system: System, options: RunOptions) -> RunResult:
    """Run `system` for `options.duration` through FMI; never raises for a failing FMU.

    Bad input (missing FMU, bad connection, bad start value, duration off the tick
    grid) raises an `InputError` subclass before anything is instantiated.
    """
    if any(c.interface is None for c in system.components):
        system = resolve(system, options.validate)
    if any(c.fmu is None for c in system.components):
        missing = [c.role for c in system.components if c.fmu is None]
        raise SystemError_(f"system: component(s) {missing} have no FMU to run through FMI")
    n_ticks = system.n_ticks(options.duration)
    layout = _Layout(system)
    rec = _Recorder(layout, n_ticks, system.tick_ns, options.record, options.spool)
    instances = {c.role: _Instance(c.role, c.interface, c.step_ns,
                                   c.step_ns // system.tick_ns) for c in system.components}
    sink: list[FmuMessage] = []
    status, reason, stop_signal, failed_role = "complete", "", None, None
    signum = 0
    t0 = _time.perf_counter()
    try:
        _load(system, instances, sink, layout, options)
        _initialize(system, instances, options)
        rec.take(0)
        status, reason, stop_signal = _loop(system, instances, layout, rec, options, n_ticks)
        signum = PENDING[0] if status == "interrupted" else 0
    except _StepFailure as exc:
        status, failed_role = "failed", exc.role
        inst = instances[exc.role]
        inst.worst = max(inst.worst, exc.status)
        reason = f"FMU error in component '{exc.role}': {exc.what}"
        msgs = _last_messages(inst)
        if msgs:
            reason += f"; FMU log: {msgs}"
        reason += f"; results up to t={rec.time(rec.last):g} s are partial"
        if PENDING[0] and any("KeyboardInterrupt" in m.message or "Interrupted(" in m.message
                              for m in inst.messages):
            signum = PENDING[0]  # a second signal raised inside the FMU's Python: Fatal
    except KeyboardInterrupt as exc:  # not deferred, or a second signal in our code
        signum = getattr(exc, "signum", 2)
    except BaseException:  # not a result (a full disk under the spool, a bug): no file kept
        if rec.spool is not None:
            rec.spool.discard()
        raise
    finally:
        with shielded():  # a second Ctrl-C waits until the FMUs are freed and removed
            _cleanup(instances.values())
    if signum:
        status, failed_role, stop_signal = "interrupted", None, None
        reason = _interrupted(signum, rec.time(rec.last))
    wall = _time.perf_counter() - t0
    if status not in ("complete", "interrupted"):
        log.warning("run %s: %s", status, reason)
    result = rec.result(status, reason, stop_signal, wall, sink, failed_role)
    result.interrupt_signal = signum
    return result


def _interrupted(signum: int, t: float) -> str:
    return (f"interrupted by {signal_name(signum)} at t={t:g} s; results up to t={t:g} s "
            "are partial")


def _load(system: System, instances, sink, layout: _Layout, options: RunOptions) -> None:
    """Extract, instantiate (logging on, own logger) and resolve the calls of each FMU."""
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    for c in system.components:
        inst = instances[c.role]
        itf = inst.itf
        with shielded():  # the folder is made, then named: keep the two together
            try:  # a failed extraction removes its folder (_extract)
                inst.unzipdir, inst.owned = _unzip(itf.path)
            except Exception as exc:  # BadZipFile (cut short), OSError, zlib.error
                raise SystemError_(f"component '{c.role}': FMU {itf.path} cannot be "
                                   f"extracted ({type(exc).__name__}: {exc}); it was read as "
                                   "an FMU a moment ago: did it change (a build writing "
                                   "it)?") from None
        fmi3 = itf.fmi_version == "3.0"
        key = (inst.unzipdir, itf.guid, itf.model_identifier, c.role, fmi3)
        slaves = _SLAVES if (not inst.owned and options.fmi_call_logger is None) else None
        inst.fmu = slaves.pop(key, None) if slaves is not None else None
        if inst.fmu is None:  # fmpy's constructor loads the library, wraps every function
            inst.fmu = (FMU3Slave if fmi3 else FMU2Slave)(  # (about 4 ms)
                guid=itf.guid, unzipDirectory=inst.unzipdir,
                modelIdentifier=itf.model_identifier, instanceName=c.role,
                fmiCallLogger=options.fmi_call_logger)
        inst.slave_key = key if slaves is not None else None
        _make_callbacks(inst, sink, instances)
        try:
            if fmi3:
                inst.fmu.instantiate(visible=False, loggingOn=True,
                                     logMessage=inst._log_message)
            else:
                inst.fmu.instantiate(visible=False, callbacks=inst._callbacks,
                                     loggingOn=True)
        except Exception as exc:
            raise _StepFailure(c.role, f"instantiate failed: {exc}", 3) from None
        inst.instantiated = True
        _resolve_calls(inst, system, layout)


def _initialize(system: System, instances, options: RunOptions) -> None:
    """Start values in their phases, `init_passes` outputs -> inputs passes in
    initialization mode (each FMU's outputs there follow the inputs set), exit
    initialization, read the initial outputs."""
    from fmpy.simulation import (
        apply_start_values,
        settable_in_initialization_mode,
        settable_in_instantiated,
    )

    ordered = [instances[r] for r in system.order]
    for c in system.components:
        inst = instances[c.role]
        fmi3 = inst.itf.fmi_version == "3.0"
        phase = "setupExperiment"
        try:
            if not fmi3:
                inst.fmu.setupExperiment(startTime=0.0, stopTime=options.duration)
            phase = "start values"
            pending = apply_start_values(inst.fmu, inst.itf.md, dict(c.parameters),
                                         settable=settable_in_instantiated)
            phase = "enterInitializationMode"
            if fmi3:
                inst.fmu.enterInitializationMode(startTime=0.0, stopTime=options.duration)
            else:
                inst.fmu.enterInitializationMode()
            phase = "start values (initialization mode)"
            rest = apply_start_values(inst.fmu, inst.itf.md, pending,
                                      settable=settable_in_initialization_mode)
        except Exception as exc:
            raise _StepFailure(c.role, f"{phase} failed at t=0 s: {exc}", 3) from None
        if rest:
            raise SystemError_(f"component '{c.role}': could not set start value(s) "
                               f"{sorted(rest)}")
    for _ in range(init_passes(system)):  # outputs -> inputs inside initialization mode
        for inst in ordered:
            _get_outputs(inst, 0.0)
        for inst in ordered:
            _set_inputs(inst, 0.0)
    for c in system.components:
        try:
            instances[c.role].fmu.exitInitializationMode()
        except Exception as exc:
            raise _StepFailure(c.role, f"exitInitializationMode failed: {exc}", 3) from None
        instances[c.role].initialized = True  # fmi2Terminate is legal from here on
    for inst in ordered:
        _get_outputs(inst, 0.0)


def _schedule(system: System, instances) -> list[list]:
    """Per tick of the hyperperiod (lcm of the periods): the due instances, in order."""
    ordered = [instances[r] for r in system.order]
    hyper = 1
    for inst in ordered:
        hyper = hyper * inst.period // math.gcd(hyper, inst.period)
    return [[inst for inst in ordered if j % inst.period == 0] for j in range(hyper)]


def _loop(system: System, instances, layout: _Layout, rec: _Recorder, options: RunOptions,
          n_ticks: int):
    """The tick loop; returns (status, reason, stop signal). In C (`cosim.cloop`) where
    the library can be had, else in Python: the same calls in the same order."""
    stops = StopChecker(options.stop, layout.locate, system.tick_ns)
    rbuf = layout.rbuf
    hit = stops.check() if stops else None
    if hit is None and options.check_finite and not math.isfinite(float(rbuf.sum())):
        hit = -1
    if hit is not None:
        return _stop(hit, stops, layout, 0.0)
    from mavigc.cosim.cloop import library

    lib = library()
    if lib is not None:
        return _CLoop(lib, system, instances, layout, rec, options, stops).run(n_ticks)
    return _pyloop(system, instances, layout, rec, options, n_ticks, stops)


def _pyloop(system: System, instances, layout: _Layout, rec: _Recorder, options: RunOptions,
            n_ticks: int, stops: StopChecker):
    """The tick loop in Python (no C compiler, or MAV_IGC_LOOP=python)."""
    finite = options.check_finite
    rbuf = layout.rbuf
    # per tick of the hyperperiod: (sets, doStep, component, step, gets) of each due FMU,
    # bound once so the loop does no attribute lookups
    schedule = [[(inst, inst.sets, inst.do_step, inst.comp, inst.h_c, inst.gets)
                 for inst in due] for due in _schedule(system, instances)]
    hyper = len(schedule)
    jacobi = system.scheme == "jacobi"
    bar, every = _progress(options, n_ticks)
    warn_stops = options.stop_on_warning
    c_double = ctypes.c_double
    tick_ns = system.tick_ns
    check = stops.check if stops else None
    rows_r, rows_i, ibuf = rec.rows_r, rec.rows_i, layout.ibuf
    record, base, cap = rec.record, rec.base, rec.cap
    pending = PENDING  # a deferred SIGINT / SIGTERM (cosim.interrupt): one check per tick
    k = 0
    try:
        while k < n_ticks:
            if pending[0]:
                return "interrupted", "", None
            t = k * tick_ns / NS_PER_S
            t_c = c_double(t)
            due = schedule[k % hyper]
            # set / doStep / get written out here on purpose: calling helpers cost 1-2 us
            # of a 60 us tick (measured A/B, best of 9: 59.2 vs 61.2 us); an input set is
            # one slice assignment from one itemgetter over the source buffer
            if jacobi:
                for inst, sets, _do, comp, _h, _gets in due:  # all inputs from the start
                    for fn, vr, n, val, pick, src in sets:   # of the tick's outputs
                        val[:] = pick(src)
                        st = fn(comp, vr, n, val)
                        if st:
                            _status_fail(inst, st, "set inputs", t, warn_stops)
                for inst, _sets, do_step, comp, h_c, _gets in due:
                    st = do_step(comp, t_c, h_c, 1)
                    if st:
                        _status_fail(inst, st, "doStep", t, warn_stops)
                for inst, _sets, _do, comp, _h, gets in due:
                    for fn, vr, n, val in gets:
                        st = fn(comp, vr, n, val)
                        if st:
                            _status_fail(inst, st, "get outputs", t, warn_stops)
            else:
                for inst, sets, do_step, comp, h_c, gets in due:
                    for fn, vr, n, val, pick, src in sets:
                        val[:] = pick(src)
                        st = fn(comp, vr, n, val)
                        if st:
                            _status_fail(inst, st, "set inputs", t, warn_stops)
                    st = do_step(comp, t_c, h_c, 1)
                    if st:
                        _status_fail(inst, st, "doStep", t, warn_stops)
                    for fn, vr, n, val in gets:
                        st = fn(comp, vr, n, val)
                        if st:
                            _status_fail(inst, st, "get outputs", t, warn_stops)
            k += 1
            j = k - base if record else 0
            if j == cap:  # a spooled run: the buffer full, appended to the file
                base, j = rec.spill(), 0
            rows_r[j] = rbuf
            rows_i[j] = ibuf
            rec.last = k
            hit = check() if check is not None else None
            # the sum is non-finite when a value is (numpy's sum of 40 floats: 1.6 us,
            # Python's sum over the ctypes view 4.6); a finite sum that overflowed is not
            if (hit is None and finite and not math.isfinite(float(rbuf.sum()))
                    and not np.isfinite(rbuf).all()):
                hit = -1
            if hit is not None:
                return _stop(hit, stops, layout, k * tick_ns / NS_PER_S)
            if bar is not None and k % every == 0:
                bar.update(every)
    finally:
        if bar is not None:
            bar.close()
    return "complete", f"duration {options.duration} s reached", None


class _CLoop:
    """The tick loop in C (c/mavloop.c through `cosim.cloop`): the instances' calls
    described once in its structures, then ticks run in chunks so that a deferred
    Ctrl-C (`PENDING`), the progress bar and Python's signal handlers run in between
    (one chunk: at most `CHUNK` ticks, a few ms)."""

    CHUNK = 512

    def __init__(self, lib, system: System, instances, layout: _Layout, rec: _Recorder,
                 options: RunOptions, stops: StopChecker):
        from mavigc.cosim import cloop as cl

        self.lib, self.cl, self.system, self.layout, self.rec = lib, cl, system, layout, rec
        self.options, self.stops = options, stops
        keep = self.keep = []  # every ctypes object the structures point into

        def arr(ctype, values):
            a = (ctype * max(1, len(values)))(*values)
            keep.append(a)
            return ctypes.addressof(a)

        roles = list(system.order)
        self.insts = [instances[r] for r in roles]
        units = (cl.MavUnit * len(roles))()
        keep.append(units)
        for u, inst in zip(units, self.insts, strict=True):
            u.comp = inst.comp.value
            u.do_step = inst.c_step
            u.h = inst.h
            u.fmi3 = inst.itf.fmi_version == "3.0"
            u.n_sets, u.n_gets = len(inst.c_sets), len(inst.c_gets)
            for j, (fn, vr, n, kind, src) in enumerate(inst.c_sets):
                c = u.sets[j]
                c.fn, c.vr, c.n, c.kind = fn, ctypes.addressof(vr), n, kind
                c.src = arr(ctypes.c_int32, src)
                vt = (ctypes.c_bool if u.fmi3 and kind == cl.KIND_BOOL else
                      ctypes.c_double if kind == cl.KIND_REAL else ctypes.c_int32)
                c.val = arr(vt, [0] * n)
            for j, (fn, vr, n, kind, off) in enumerate(inst.c_gets):
                c = u.gets[j]
                c.fn, c.vr, c.n, c.kind, c.off = fn, ctypes.addressof(vr), n, kind, off
                if u.fmi3 and kind == cl.KIND_BOOL:
                    c.val = arr(ctypes.c_bool, [0] * n)
        index = {id(inst): i for i, inst in enumerate(self.insts)}
        rows = _schedule(system, instances)
        start, idx = [0], []
        for due in rows:
            idx += [index[id(inst)] for inst in due]
            start.append(len(idx))
        L = self.L = cl.MavLoop()
        L.n_units, L.units, L.jacobi = len(roles), ctypes.addressof(units), \
            system.scheme == "jacobi"
        L.hyper, L.sched_start, L.sched_idx = len(rows), arr(ctypes.c_int32, start), \
            arr(ctypes.c_int32, idx)
        L.tick_ns = system.tick_ns
        L.rbuf, L.ibuf = ctypes.addressof(layout.rbuf_c), ctypes.addressof(layout.ibuf_c)
        L.nr, L.ni = len(layout.rbuf), len(layout.ibuf)
        for a in (rec.rows_r, rec.rows_i):
            assert a.flags.c_contiguous
        L.rows_r, L.rows_i = rec.rows_r.ctypes.data, rec.rows_i.ctypes.data
        L.record = rec.record
        L.row_base = rec.base  # a spooled run: row k is at k - base of its buffer
        checks = stops._checks if stops else []
        kinds, where, ops, values, holds = [], [], [], [], []
        op_code = {"<": 0, "<=": 1, ">": 2, ">=": 3, "true": 4}
        for s, buf, i, hold, _op, value in checks:
            kinds.append(0 if buf is layout.rbuf_c else 1)
            where.append(i)
            ops.append(op_code[s.op])
            values.append(float(value))
            holds.append(hold)
        self.held = (ctypes.c_int64 * max(1, len(checks)))(*(stops._held if stops else []))
        keep.append(self.held)
        L.n_stops = len(checks)
        L.stop_kind, L.stop_idx = arr(ctypes.c_int32, kinds), arr(ctypes.c_int32, where)
        L.stop_op, L.stop_value = arr(ctypes.c_int32, ops), arr(ctypes.c_double, values)
        L.stop_hold, L.stop_held = arr(ctypes.c_int64, holds), ctypes.addressof(self.held)
        L.check_finite = bool(options.check_finite)
        L.stop_on_warning = bool(options.stop_on_warning)
        self.units = units

    def run(self, n_ticks: int):
        cl, L, rec, layout = self.cl, self.L, self.rec, self.layout
        tick_ns = self.system.tick_ns
        bar, every = _progress(self.options, n_ticks)
        fn = self.lib.mav_loop
        ref = ctypes.byref(L)
        k_out = ctypes.c_int64(0)
        k_ref = ctypes.byref(k_out)
        pending = PENDING
        k = 0
        rc = cl.DONE
        try:
            while k < n_ticks:
                if pending[0]:
                    return "interrupted", "", None
                if rec.spool is not None and k - rec.base == rec.cap - 1:  # buffer full
                    L.row_base = rec.spill()
                k1 = min(n_ticks, k + self.CHUNK)
                if rec.spool is not None:  # the rows of ticks k+1 .. k1 stay in the buffer
                    k1 = min(k1, rec.base + rec.cap - 1)
                rc = fn(ref, k, k1, k_ref)
                done = k_out.value
                if bar is not None:
                    bar.update(done - k)
                k = done
                rec.last = k
                if rc != cl.DONE:
                    break
        finally:
            for u, inst in zip(self.units, self.insts, strict=True):
                inst.worst = max(inst.worst, u.worst)
            if self.stops:
                self.stops._held[:] = list(self.held)[:len(self.stops._held)]
            if bar is not None:
                bar.close()
        t = k * tick_ns / NS_PER_S
        if rc == cl.DONE:
            return "complete", f"duration {self.options.duration} s reached", None
        if rc == cl.STOP:
            return _stop(L.hit, self.stops, layout, t)
        if rc == cl.NONFINITE:
            return _stop(-1, self.stops, layout, t)
        inst = self.insts[L.fail_unit]
        if rc == cl.TERMINATE:
            raise _StepFailure(inst.role, "fmi3DoStep returned terminateSimulation = true "
                                          f"at t={t:g} s (the FMU ends the simulation)",
                               L.fail_status)
        _status_fail(inst, L.fail_status, cl.WHAT[L.fail_what], t, self.options.stop_on_warning)
        raise AssertionError("unreachable: a failing status")  # pragma: no cover


def _progress(options: RunOptions, n_ticks: int):
    if not options.progress:
        return None, 1
    from tqdm import tqdm

    bar = tqdm(total=n_ticks, unit="tick", desc="simulating", leave=False, file=sys.stderr,
               mininterval=0.25)
    return bar, max(1, n_ticks // 200)


def _stop(hit: int, stops: StopChecker, layout: _Layout, t: float):
    if hit < 0:
        return nonfinite_reason(((n, layout.rbuf[i]) for n, i in layout.real_idx.items()), t)
    return stops.reason(hit, t)


# ---------------------------------------------------------------------------- FMI plumbing
def _make_callbacks(inst: _Instance, sink: list[FmuMessage],
                    registry: Mapping[str, _Instance]) -> None:
    from fmpy import calloc, free
    from fmpy.fmi2 import (
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
    )

    def _record(target, status, category, message):
        text = message.decode("utf-8", "replace") if message else ""
        cat = category.decode("utf-8", "replace") if category else ""
        st = int(status)
        m = FmuMessage(target.role, st, cat, text.strip())
        target.messages.append(m)
        sink.append(m)
        flog = logging.getLogger(f"mavigc.cosim.fmu.{target.role}")
        level = _LEVEL[st] if 0 <= st < len(_LEVEL) else logging.ERROR
        flog.log(level, "[%s] %s", _STATUS[st] if 0 <= st < 6 else st, m.message)

    def _logger(env, instance_name, status, category, message):
        # Route by the instanceName the FMU passes, not by which callback was called:
        # pythonfmu FMUs share one binary (same soname) and may call another
        # instance's logger.
        name = instance_name.decode("utf-8", "replace") if instance_name else ""
        _record(registry.get(name, inst), status, category, message)

    def _log_message(env, status, category, message):
        # FMI 3.0 logMessage: one callback per instance, the message is not a format
        _record(inst, status, category, message)

    inst._log_message = _log_message  # FMU3Slave.instantiate wraps and keeps it
    if inst.itf.fmi_version == "3.0":
        return
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(_logger)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    try:
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(ctypes.byref(cb))
    except Exception:  # pragma: no cover - proxy only formats printf-style messages
        pass
    inst._callbacks = cb  # keep alive as long as the instance
    inst._logger_fn = _logger


def _last_messages(inst: _Instance, n: int = 3) -> str:
    bad = [m.message for m in inst.messages if m.status >= 1 and m.message]
    if not bad:
        bad = [m.message for m in inst.messages if m.message]
    return " | ".join(bad[-n:])


def _raw(inst: _Instance, name: str):
    """A fresh ctypes pointer to FMI function `name`, without argtypes: the loop passes
    every argument already converted (c_void_p, arrays, c_size_t, c_double), which saves
    ctypes' per-argument conversion (about 0.6 us of a 3 us call, measured)."""
    fn = inst.fmu.dll[name]  # __getitem__: not the object fmpy configured
    fn.argtypes = None
    fn.restype = ctypes.c_int
    return fn


def _fmi3_calls(inst: _Instance, raw: dict[str, Any]) -> dict[str, Any]:
    """FMI 3.0's calls in the FMI 2.0 shapes the loop uses: get/set(comp, vr, n, val) with
    nValues = n added, Booleans through a C bool array, doStep(comp, t, h, noSet) with its
    four answers (terminateSimulation = true ends the run)."""

    def values(f):
        return lambda comp, vr, n, val: f(comp, vr, n, val, n)

    def get_bool(comp, vr, n, val, _f=raw["fmi3GetBoolean"]):
        tmp = (ctypes.c_bool * n.value)()
        st = _f(comp, vr, n, tmp, n)
        for i in range(n.value):
            val[i] = tmp[i]
        return st

    flags = [ctypes.c_bool() for _ in range(3)]
    last = ctypes.c_double()
    answers = (*(ctypes.byref(f) for f in flags), ctypes.byref(last))
    yes = ctypes.c_bool(True)

    def do_step(comp, t, h, _noset, _f=raw["fmi3DoStep"], _a=answers, _term=flags[1]):
        st = _f(comp, t, h, yes, *_a)
        if _term.value and st <= 1:
            raise _StepFailure(inst.role, "fmi3DoStep returned terminateSimulation = true "
                                          f"at t={t.value:g} s (the FMU ends the simulation)",
                               st)
        return st

    return {"fmi2GetReal": values(raw["fmi3GetFloat64"]),
            "fmi2GetInteger": values(raw["fmi3GetInt32"]), "fmi2GetBoolean": get_bool,
            "fmi2SetReal": values(raw["fmi3SetFloat64"]),
            "fmi2SetInteger": values(raw["fmi3SetInt32"]),
            "fmi2SetBoolean": values(raw["fmi3SetBoolean"]), "fmi2DoStep": do_step}


_FMI2_NAMES = ("GetReal", "GetInteger", "GetBoolean", "SetReal", "SetInteger", "SetBoolean",
               "DoStep")
_FMI3_NAMES = {"GetReal": "GetFloat64", "GetInteger": "GetInt32", "GetBoolean": "GetBoolean",
               "SetReal": "SetFloat64", "SetInteger": "SetInt32", "SetBoolean": "SetBoolean",
               "DoStep": "DoStep"}
_KIND = {"Real": 0, "Integer": 1, "Boolean": 2}  # cosim.cloop KIND_*


def _picker(idx: list[int]):
    """A function of a buffer giving its values at `idx` as a tuple (one C call)."""
    if len(idx) == 1:
        i = idx[0]
        return lambda buf: (buf[i],)
    return itemgetter(*idx)


def _resolve_calls(inst: _Instance, system: System, layout: _Layout) -> None:
    """Pre-resolve value references and build ctypes arrays for gets and sets, once per
    run: one set per connected input type and one get per output type, per component;
    the same calls described for the C loop (raw function addresses)."""
    fmi3 = inst.itf.fmi_version == "3.0"
    raw = {n: _raw(inst, ("fmi3" + _FMI3_NAMES[n]) if fmi3 else "fmi2" + n)
           for n in _FMI2_NAMES}
    addr = {n: ctypes.cast(f, ctypes.c_void_p).value for n, f in raw.items()}
    fns = _fmi3_calls(inst, {"fmi3" + _FMI3_NAMES[n]: f for n, f in raw.items()}) if fmi3 \
        else {"fmi2" + n: f for n, f in raw.items()}
    inst.comp = ctypes.c_void_p(inst.fmu.component)
    inst.do_step = fns["fmi2DoStep"]
    inst.c_step = addr["DoStep"]
    inst.h_c = ctypes.c_double(inst.h)
    role, itf = inst.role, inst.itf
    bufs = {"Real": (layout.real_idx, layout.rbuf_c), "Integer": (layout.int_idx, layout.ibuf_c),
            "Boolean": (layout.int_idx, layout.ibuf_c)}
    for typ, (buf_idx, buf_c) in bufs.items():
        outs = [v for v in itf.variables.values() if v.causality == "output" and v.type == typ]
        if not outs:
            continue
        idx = [buf_idx[f"{role}.{v.name}"] for v in outs]
        # outputs of one type are contiguous in the buffer (appended in md order)
        assert idx == list(range(idx[0], idx[0] + len(idx)))
        vr = (ctypes.c_uint * len(outs))(*[v.vr for v in outs])
        val = (_CT[typ] * len(outs)).from_buffer(buf_c, idx[0] * ctypes.sizeof(_CT[typ]))
        inst.gets.append((fns[f"fmi2Get{typ}"], vr, ctypes.c_size_t(len(outs)), val))
        inst.c_gets.append((addr[f"Get{typ}"], vr, len(outs), _KIND[typ], idx[0]))
    for typ, (buf_idx, buf_c) in bufs.items():
        cons = [con for con in system.connections if con.to_role == role
                and itf.variables[con.to_var].type == typ]
        if not cons:
            continue
        vr = (ctypes.c_uint * len(cons))(*[itf.variables[c.to_var].vr for c in cons])
        val = ((ctypes.c_bool if fmi3 and typ == "Boolean" else _CT[typ]) * len(cons))()
        src = [buf_idx[f"{c.from_role}.{c.from_var}"] for c in cons]
        inst.sets.append((fns[f"fmi2Set{typ}"], vr, ctypes.c_size_t(len(cons)), val,
                          _picker(src), buf_c))
        inst.c_sets.append((addr[f"Set{typ}"], vr, len(cons), _KIND[typ], src))


def _status_fail(inst: _Instance, st: int, what: str, t: float, stop_on_warning: bool) -> None:
    inst.worst = max(inst.worst, st)
    if st == 1 and not stop_on_warning:
        return
    name = _STATUS[st] if 0 <= st < len(_STATUS) else str(st)
    raise _StepFailure(inst.role, f"{what} returned {name} at t={t:g} s", st)


def _get_outputs(inst: _Instance, t: float) -> None:
    """Every output of `inst` into the shared buffers (one call per type), during
    initialisation (a Warning never stops there); the tick loop inlines the same code."""
    for fn, vr, n, val in inst.gets:
        st = fn(inst.comp, vr, n, val)
        if st:
            _status_fail(inst, st, "get outputs", t, False)


def _set_inputs(inst: _Instance, t: float) -> None:
    """Copy the connected outputs into `inst`'s inputs (one call per type), during
    initialisation; the tick loop inlines the same code."""
    for fn, vr, n, val, pick, src in inst.sets:
        val[:] = pick(src)
        st = fn(inst.comp, vr, n, val)
        if st:
            _status_fail(inst, st, "set inputs", t, False)


# ---------------------------------------------------------------------------- extraction
#: inside `fmu_cache()`: content digest -> the folder it was extracted to (None: outside)
_CACHE: dict[str, str] | None = None
_CACHE_DEPTH = [0]
_DIGESTS: dict[tuple, str] = {}  # (path, size, mtime_ns, inode) -> sha256 of the bytes
#: inside `fmu_cache()`: fmpy slaves whose instance was freed, their library still loaded
_SLAVES: dict[tuple, Any] = {}
#: what a host needs of an FMU at run time; sources/ and documentation/ are not extracted
_SKIP = ("sources/", "documentation/")


@contextlib.contextmanager
def fmu_cache():
    """Inside the block, each FMU is extracted once (keyed by the SHA-256 of its bytes)
    and its folder reused by every run that loads it (a campaign helper, the bench);
    the folders are removed when the outermost block ends. Outside, every run extracts
    its FMUs into fresh folders and removes them at its end (as a one-run command must:
    nothing is left in TMPDIR)."""
    global _CACHE
    if _CACHE_DEPTH[0] == 0:
        _CACHE = {}
    _CACHE_DEPTH[0] += 1
    try:
        yield
    finally:
        _CACHE_DEPTH[0] -= 1
        if _CACHE_DEPTH[0] == 0:
            folders, _CACHE = list((_CACHE or {}).values()), None
            slaves = list(_SLAVES.values())
            _SLAVES.clear()
            with shielded():
                for fmu in slaves:
                    try:
                        fmu.freeLibrary()
                    except Exception as exc:  # pragma: no cover - a library that will not go
                        log.warning("freeing %s failed: %s", fmu.modelIdentifier, exc)
                for d in folders:
                    shutil.rmtree(d, ignore_errors=True)


def _digest(path) -> str:
    st = os.stat(path)
    key = (str(path), st.st_size, st.st_mtime_ns, st.st_ino)
    d = _DIGESTS.get(key)
    if d is None:
        h = hashlib.sha256()
        with open(path, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
        d = _DIGESTS[key] = h.hexdigest()
    return d


def _extract(path) -> str:
    """The FMU's binaries, resources and modelDescription.xml in a fresh folder (the
    sources and documentation are not needed to run it: fewer files to write and
    remove, 3-4 ms a folder on this machine's disk)."""
    folder = tempfile.mkdtemp(prefix="mav-igc-fmu-")
    try:
        with zipfile.ZipFile(path) as z:
            for info in z.infolist():
                if not info.filename.startswith(_SKIP):
                    z.extract(info, folder)
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise
    return folder


def _unzip(path) -> tuple[str, bool]:
    """(the folder of the extracted FMU, whether the run owns it and removes it)."""
    if _CACHE is None:
        return _extract(path), True
    d = _digest(path)
    folder = _CACHE.get(d)
    if folder is None or not os.path.isdir(folder):
        folder = _CACHE[d] = _extract(path)
    return folder, False


def _cleanup(instances) -> None:
    for inst in instances:
        fmu = inst.fmu
        try:
            if fmu is not None and inst.instantiated:
                if inst.worst < 3 and inst.initialized:
                    try:
                        fmu.terminate()
                    except Exception as exc:
                        log.warning("component '%s': terminate failed: %s", inst.role, exc)
                if inst.worst < 4:
                    if inst.slave_key is not None and _CACHE is not None:
                        # the library stays loaded for the next run in the cache
                        (fmu.fmi3FreeInstance if inst.itf.fmi_version == "3.0"
                         else fmu.fmi2FreeInstance)(fmu.component)
                        _SLAVES[inst.slave_key] = fmu
                    else:
                        fmu.freeInstance()
        except Exception as exc:
            log.warning("component '%s': cleanup failed: %s", inst.role, exc)
        finally:
            if inst.unzipdir and inst.owned:
                shutil.rmtree(inst.unzipdir, ignore_errors=True)
