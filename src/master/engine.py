"""The co-simulation engine: executes a `System` on fmpy's low-level FMI 2.0 API.

Lifecycle (per component, in `System.components` order)::

    read_model_description -> extract -> FMU2Slave -> instantiate (own logger)
    -> setupExperiment(0, duration) -> start values allowed when instantiated
    -> enterInitializationMode -> start values allowed in initialization mode
    -> one pass outputs -> inputs (all connections)
    -> exitInitializationMode -> read every output (the initial outputs, row 0)

One propagation pass suffices because our FMUs have no direct feedthrough: their
outputs at t=0 do not depend on their inputs at t=0. A system with feedthrough
would need a fixed-point iteration here; this engine does not do one.

Loop, for tick k = 0 .. n-1 (t_k = k * tick from integers)::

    for role in system.order:            # Gauss-Seidel
        if k % period(role) == 0:
            set its inputs from the latest outputs (ctypes arrays, one call per type)
            doStep(t_k, step(role))
            get its outputs (one call per type) into the shared buffers
    record row k+1 (time t_{k+1}); evaluate the stop conditions

Each component reads the *latest* outputs: a component later in the order sees the
outputs of an earlier one already advanced over [t_k, t_k + h).

Status handling: OK continues; Warning is logged and continues (FMI 2.0: "the
computation can continue") unless ``stop_on_warning``; Discard, Error and Fatal stop
the run with status "failed", the component, the time and the FMU's last logged
messages in the reason. The rows computed so far are returned. Cleanup (terminate,
freeInstance, remove the unzip folder) runs on every exit path; after Error only
freeInstance is called, after Fatal nothing (FMI 2.0, 2.1.3).
"""

from __future__ import annotations

import ctypes
import logging
import math
import operator
import shutil
import sys
import time as _time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from master.errors import ConnectionCheckError, SystemError_
from master.system import NS_PER_S, Interface, System, check_connections, read_interface

__all__ = ["Threshold", "RunOptions", "RunResult", "run_system", "prepare"]

log = logging.getLogger(__name__)

_STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]
_LEVEL = [logging.DEBUG, logging.WARNING, logging.ERROR, logging.ERROR, logging.CRITICAL,
          logging.INFO]


@dataclass(frozen=True)
class Threshold:
    """A stop condition on one recorded signal ("role.variable").

    op: "<", "<=", ">", ">=" compare against `value`; "true" means the signal is
        non-zero (a Boolean output set).
    hold_s: the condition must hold for longer than this [s] (0: the first tick).
    outcome: "complete" (the run ended as intended) or "failed".
    reason: text for the summary; the time and value are appended.
    """

    signal: str
    op: str
    value: float = 0.0
    hold_s: float = 0.0
    outcome: str = "failed"
    reason: str = ""

    def __post_init__(self) -> None:
        if self.op not in ("<", "<=", ">", ">=", "true"):
            raise SystemError_(f"stop condition on {self.signal}: unknown operator {self.op!r}")
        if self.outcome not in ("complete", "failed"):
            raise SystemError_(f"stop condition on {self.signal}: outcome must be "
                               f"'complete' or 'failed', got {self.outcome!r}")


@dataclass(frozen=True)
class RunOptions:
    """How to run a system.

    duration: simulated time [s]; a multiple of the system tick.
    stop: stop conditions, checked after initialization and after every tick.
    check_finite: stop ("failed") when any Real output becomes NaN or infinite.
    validate: run fmpy's modelDescription validation on every FMU.
    progress: show a tqdm bar (the caller decides TTY / --quiet).
    fmi_call_logger: optional callable(str) getting one line per FMI call (slow).
    """

    duration: float
    stop: tuple[Threshold, ...] = ()
    check_finite: bool = True
    validate: bool = True
    stop_on_warning: bool = False
    progress: bool = False
    fmi_call_logger: Any = None


@dataclass
class FmuMessage:
    role: str
    status: int
    category: str
    message: str


@dataclass
class RunResult:
    """What a run produced; complete or not.

    status: "complete" (duration reached or a "complete" stop condition),
        "failed" (a failing stop condition, a non-finite value or an FMU error) or
        "incomplete" (interrupted). `reason` says why in one line.
    time: [s], one row per tick from t=0 to the last completed tick.
    columns / units: "role.variable" and its unit (None when unitless).
    data: (rows, columns) float64; Integer and Boolean outputs as floats.
    """

    status: str
    reason: str
    stop_signal: str | None
    time: np.ndarray
    columns: list[str]
    units: list[str | None]
    data: np.ndarray
    wall_time_s: float
    messages: list[FmuMessage] = field(default_factory=list)
    failed_role: str | None = None

    @property
    def sim_time_s(self) -> float:
        return float(self.time[-1]) if len(self.time) else 0.0

    def has(self, name: str) -> bool:
        return name in self.columns

    def signal(self, name: str) -> np.ndarray:
        """One column by "role.variable" (KeyError when not recorded)."""
        try:
            return self.data[:, self.columns.index(name)]
        except ValueError:
            raise KeyError(name) from None


class _StepFailure(Exception):
    def __init__(self, role: str, what: str, status: int):
        super().__init__(what)
        self.role, self.what, self.status = role, what, status


def prepare(system: System, validate: bool = True,
            interfaces: Mapping[str, Interface] | None = None) -> dict[str, Interface]:
    """Read every FMU's interface (unless given), check the connections and the start
    values (raises an InputError subclass naming the component and variable)."""
    if interfaces is None:
        interfaces = {c.role: read_interface(c.fmu, validate=validate)
                      for c in system.components}
    interfaces = dict(interfaces)
    check_connections(system, interfaces)
    for c in system.components:
        itf = interfaces[c.role]
        connected = {con.to_var for con in system.connections if con.to_role == c.role}
        for name in c.parameters:
            var = itf.variables.get(name)
            if var is None:
                raise ConnectionCheckError(
                    f"component '{c.role}': {itf.path.name} has no variable '{name}' "
                    f"(start value {c.parameters[name]!r})"
                )
            if name in connected:
                raise ConnectionCheckError(
                    f"component '{c.role}': '{name}' is a connected input; it cannot also "
                    f"get a start value ({c.parameters[name]!r})"
                )
            settable = var.causality in ("parameter", "input") or (
                var.variability != "constant" and var.initial in ("exact", "approx")
            )
            if not settable:
                raise ConnectionCheckError(
                    f"component '{c.role}': '{name}' ({var.causality}, {var.variability}) "
                    f"cannot be given a start value"
                )
    return interfaces


_CT = {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Boolean": ctypes.c_int}
_NP = {"Real": np.float64, "Integer": np.int32, "Boolean": np.int32}


class _Instance:
    """One running FMU: fmpy slave, its own logger, pre-resolved value references."""

    def __init__(self, role: str, interface: Interface, step_ns: int, period: int):
        self.role = role
        self.itf = interface
        self.h = step_ns / NS_PER_S
        self.period = period
        self.unzipdir: str | None = None
        self.fmu = None
        self.worst = 0  # worst status seen
        self.initialized = False
        self.instantiated = False
        self.messages: list[FmuMessage] = []
        # filled by the engine
        self.gets: list[tuple[Any, Any, Any, Any]] = []  # (fn, vr_arr, c_size_t n, val_arr)
        self.sets: list[tuple[Any, Any, Any, Any, list[tuple[int, Any, int]]]] = []
        self.comp = None  # c_void_p of the fmi2Component
        self.do_step = None
        self.h_c = None  # c_double step [s]


def _make_callbacks(inst: _Instance, sink: list[FmuMessage],
                    registry: Mapping[str, _Instance]):
    from fmpy import calloc, free
    from fmpy.fmi2 import (
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
    )

    def _logger(env, instance_name, status, category, message):
        # Route by the instanceName the FMU passes, not by which callback was called:
        # pythonfmu FMUs share one binary (same soname) and may call another
        # instance's logger.
        name = instance_name.decode("utf-8", "replace") if instance_name else ""
        target = registry.get(name, inst)
        text = message.decode("utf-8", "replace") if message else ""
        cat = category.decode("utf-8", "replace") if category else ""
        st = int(status)
        m = FmuMessage(target.role, st, cat, text.strip())
        target.messages.append(m)
        sink.append(m)
        flog = logging.getLogger(f"master.fmu.{target.role}")
        level = _LEVEL[st] if 0 <= st < len(_LEVEL) else logging.ERROR
        flog.log(level, "[%s] %s", _STATUS[st] if 0 <= st < 6 else st, m.message)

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


def run_system(system: System, options: RunOptions,
               interfaces: Mapping[str, Interface] | None = None) -> RunResult:
    """Run `system` for `options.duration`; never raises for a failing FMU.

    Bad input (missing FMU, bad connection, bad start value, duration off the tick
    grid) raises an `InputError` subclass before anything is instantiated.
    """
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave
    from fmpy.simulation import (
        apply_start_values,
        settable_in_initialization_mode,
        settable_in_instantiated,
    )

    if interfaces is None:
        interfaces = prepare(system, validate=options.validate)
    n_ticks = system.n_ticks(options.duration)
    tick_ns = system.tick_ns
    instances = {
        c.role: _Instance(c.role, interfaces[c.role], c.step_ns, c.step_ns // tick_ns)
        for c in system.components
    }
    ordered = [instances[r] for r in system.order]
    sink: list[FmuMessage] = []

    # ---- shared output buffers: Real outputs in one float64 array, Integer and
    # Boolean outputs in one int32 array; each instance's ctypes arrays are views.
    columns: list[str] = []
    units: list[str | None] = []
    real_idx: dict[str, int] = {}
    int_idx: dict[str, int] = {}
    col_of: list[tuple[str, int]] = []  # per column: ("r"|"i", index in its buffer)
    # buffer slots grouped per component and type (one get call each), columns in
    # modelDescription order
    for c in system.components:
        outs = [v for v in interfaces[c.role].variables.values()
                if v.causality == "output" and v.type in _CT]
        for typ in ("Real", "Integer", "Boolean"):
            for v in outs:
                if v.type == typ:
                    idx = real_idx if typ == "Real" else int_idx
                    idx[f"{c.role}.{v.name}"] = len(idx)
        for v in outs:
            key = f"{c.role}.{v.name}"
            columns.append(key)
            units.append(v.unit)
            col_of.append(("r", real_idx[key]) if v.type == "Real" else ("i", int_idx[key]))
    rbuf = np.zeros(max(1, len(real_idx)), dtype=np.float64)
    ibuf = np.zeros(max(1, len(int_idx)), dtype=np.int32)
    rbuf_c = (ctypes.c_double * len(rbuf)).from_buffer(rbuf)
    ibuf_c = (ctypes.c_int * len(ibuf)).from_buffer(ibuf)

    rows_r = np.full((n_ticks + 1, len(rbuf)), np.nan)
    rows_i = np.zeros((n_ticks + 1, len(ibuf)), dtype=np.int32)
    times = np.arange(n_ticks + 1, dtype=np.int64) * tick_ns / NS_PER_S

    status, reason, stop_signal, failed_role = "complete", "", None, None
    last_row = 0
    t0 = _time.perf_counter()
    bar = None
    try:
        # ---- load and instantiate
        for c in system.components:
            inst = instances[c.role]
            itf = inst.itf
            inst.unzipdir = extract(str(itf.path))
            inst.fmu = FMU2Slave(
                guid=itf.guid,
                unzipDirectory=inst.unzipdir,
                modelIdentifier=itf.model_identifier,
                instanceName=c.role,
                fmiCallLogger=options.fmi_call_logger,
            )
            _make_callbacks(inst, sink, instances)
            try:
                inst.fmu.instantiate(visible=False, callbacks=inst._callbacks, loggingOn=True)
            except Exception as exc:
                raise _StepFailure(c.role, f"instantiate failed: {exc}", 3) from None
            inst.instantiated = True
            _resolve(inst, system, interfaces, real_idx, int_idx, rbuf_c, ibuf_c)

        phase = "setupExperiment"
        pending: dict[str, dict] = {}
        for c in system.components:
            inst = instances[c.role]
            try:
                phase = "setupExperiment"
                inst.fmu.setupExperiment(startTime=0.0, stopTime=options.duration)
                phase = "start values"
                pending[c.role] = apply_start_values(
                    inst.fmu, inst.itf.md, dict(c.parameters),
                    settable=settable_in_instantiated)
                phase = "enterInitializationMode"
                inst.fmu.enterInitializationMode()
                inst.initialized = True
                phase = "start values (initialization mode)"
                rest = apply_start_values(inst.fmu, inst.itf.md, pending[c.role],
                                          settable=settable_in_initialization_mode)
                if rest:
                    raise SystemError_(f"component '{c.role}': could not set start "
                                       f"value(s) {sorted(rest)}")
            except _StepFailure:
                raise
            except SystemError_:
                raise
            except Exception as exc:
                raise _StepFailure(c.role, f"{phase} failed at t=0 s: {exc}", 3) from None
        # one pass outputs -> inputs inside initialization mode (no feedthrough)
        for inst in ordered:
            _get_outputs(inst, 0.0)
        for inst in ordered:
            _set_inputs(inst, 0.0)
        for c in system.components:
            inst = instances[c.role]
            try:
                inst.fmu.exitInitializationMode()
            except Exception as exc:
                raise _StepFailure(c.role, f"exitInitializationMode failed: {exc}", 3) from None
        for inst in ordered:
            _get_outputs(inst, 0.0)
        rows_r[0] = rbuf
        rows_i[0] = ibuf

        # ---- stop conditions compiled to (threshold, buffer, index, hold_ticks, op, value)
        checks = _compile_stops(options.stop, real_idx, int_idx, rbuf_c, ibuf_c, tick_ns)
        held = [0] * len(checks)
        hit = _check_stops(checks, held)
        if hit is None and options.check_finite and not math.isfinite(float(rbuf.sum())):
            hit = ("nonfinite", None)
        if hit is not None:
            status, reason, stop_signal = _stop_reason(hit, checks, rbuf, real_idx, 0.0)

        # ---- schedule: which instances are due at tick k (periodic in the lcm)
        hyper = 1
        for inst in ordered:
            hyper = hyper * inst.period // math.gcd(hyper, inst.period)
        schedule = [[(inst, inst.do_step, inst.comp, inst.h_c)
                     for inst in ordered if j % inst.period == 0] for j in range(hyper)]

        if options.progress and hit is None:
            from tqdm import tqdm

            bar = tqdm(total=n_ticks, unit="tick", desc="simulating", leave=False,
                       file=sys.stderr, mininterval=0.25)
        every = max(1, n_ticks // 200)
        finite = options.check_finite
        stop_on_warning = options.stop_on_warning
        c_double = ctypes.c_double
        k = 0
        while hit is None and k < n_ticks:
            t = k * tick_ns / NS_PER_S
            t_c = c_double(t)
            for inst, do_step, comp, h_c in schedule[k % hyper]:
                # _set_inputs / _get_outputs inlined on purpose: the two calls per component
                # cost 1-2 us of a 60 us tick (measured A/B, best of 9: 59.2 vs 61.2 us)
                for fn, vr, n, val, plan in inst.sets:
                    for d, src, s in plan:
                        val[d] = src[s]
                    st = fn(comp, vr, n, val)
                    if st:
                        _status_fail(inst, st, "set inputs", t, stop_on_warning)
                st = do_step(comp, t_c, h_c, 1)
                if st:
                    _status_fail(inst, st, "doStep", t, stop_on_warning)
                for fn, vr, n, val in inst.gets:
                    st = fn(comp, vr, n, val)
                    if st:
                        _status_fail(inst, st, "get outputs", t, stop_on_warning)
            k += 1
            rows_r[k] = rbuf
            rows_i[k] = ibuf
            last_row = k
            if checks:
                hit = _check_stops(checks, held)
            if hit is None and finite and not math.isfinite(float(rbuf.sum())):
                hit = ("nonfinite", None)
            if bar is not None and k % every == 0:
                bar.update(every)
        if hit is not None and k > 0:
            status, reason, stop_signal = _stop_reason(
                hit, checks, rbuf, real_idx, k * tick_ns / NS_PER_S)
        elif hit is None:
            reason = f"duration {options.duration} s reached"
    except _StepFailure as exc:
        status, failed_role = "failed", exc.role
        inst = instances.get(exc.role)
        msgs = _last_messages(inst) if inst is not None else ""
        reason = f"FMU error in component '{exc.role}': {exc.what}"
        if msgs:
            reason += f"; FMU log: {msgs}"
        reason += f"; results up to t={times[last_row]:g} s are partial"
        if inst is not None:
            inst.worst = max(inst.worst, exc.status)
    except KeyboardInterrupt:
        status = "incomplete"
        reason = f"interrupted by the user at t={times[last_row]:g} s"
    finally:
        if bar is not None:
            bar.close()
        _cleanup(instances.values())
    wall = _time.perf_counter() - t0

    n = last_row + 1
    data = np.empty((n, len(columns)))
    for j, (kind, i) in enumerate(col_of):
        data[:, j] = rows_r[:n, i] if kind == "r" else rows_i[:n, i]
    if status != "complete":
        log.warning("run %s: %s", status, reason)
    return RunResult(status=status, reason=reason, stop_signal=stop_signal,
                     time=times[:n].copy(), columns=columns, units=units, data=data,
                     wall_time_s=wall, messages=sink, failed_role=failed_role)


def _raw(inst: _Instance, name: str):
    """A fresh ctypes pointer to FMI function `name`, without argtypes: the loop passes
    every argument already converted (c_void_p, arrays, c_size_t, c_double), which saves
    ctypes' per-argument conversion (about 0.6 us of a 3 us call, measured)."""
    fn = inst.fmu.dll[name]  # __getitem__: not the object fmpy configured
    fn.argtypes = None
    fn.restype = ctypes.c_int
    return fn


def _resolve(inst, system, interfaces, real_idx, int_idx, rbuf_c, ibuf_c) -> None:
    """Pre-resolve value references and build ctypes arrays for gets and sets."""
    fns = {name: _raw(inst, name) for name in (
        "fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2SetReal", "fmi2SetInteger",
        "fmi2SetBoolean", "fmi2DoStep")}
    inst.comp = ctypes.c_void_p(inst.fmu.component)
    inst.do_step = fns["fmi2DoStep"]
    inst.h_c = ctypes.c_double(inst.h)
    role = inst.role
    itf = inst.itf
    for typ, buf_idx, buf_c, fname in (("Real", real_idx, rbuf_c, "fmi2GetReal"),
                                       ("Integer", int_idx, ibuf_c, "fmi2GetInteger"),
                                       ("Boolean", int_idx, ibuf_c, "fmi2GetBoolean")):
        outs = [v for v in itf.variables.values() if v.causality == "output" and v.type == typ]
        if not outs:
            continue
        idx = [buf_idx[f"{role}.{v.name}"] for v in outs]
        # outputs of one type are contiguous in the buffer (appended in md order)
        assert idx == list(range(idx[0], idx[0] + len(idx)))
        vr = (ctypes.c_uint * len(outs))(*[v.vr for v in outs])
        val = (_CT[typ] * len(outs)).from_buffer(buf_c, idx[0] * ctypes.sizeof(_CT[typ]))
        inst.gets.append((fns[fname], vr, ctypes.c_size_t(len(outs)), val))
    for typ, buf_idx, buf_c, fname in (("Real", real_idx, rbuf_c, "fmi2SetReal"),
                                       ("Integer", int_idx, ibuf_c, "fmi2SetInteger"),
                                       ("Boolean", int_idx, ibuf_c, "fmi2SetBoolean")):
        cons = [con for con in system.connections if con.to_role == role
                and itf.variables[con.to_var].type == typ]
        if not cons:
            continue
        vr = (ctypes.c_uint * len(cons))(*[itf.variables[c.to_var].vr for c in cons])
        val = (_CT[typ] * len(cons))()
        plan = [(d, buf_c, buf_idx[f"{c.from_role}.{c.from_var}"]) for d, c in enumerate(cons)]
        inst.sets.append((fns[fname], vr, ctypes.c_size_t(len(cons)), val, plan))


def _status_fail(inst: _Instance, st: int, what: str, t: float, stop_on_warning: bool) -> None:
    inst.worst = max(inst.worst, st)
    if st == 1 and not stop_on_warning:
        return
    name = _STATUS[st] if 0 <= st < len(_STATUS) else str(st)
    raise _StepFailure(inst.role, f"{what} returned {name} at t={t:g} s", st)


def _get_outputs(inst: _Instance, t: float) -> None:
    """Every output of `inst` into the shared buffers (one call per type), during
    initialisation (a Warning never stops there); the tick loop inlines the same code."""
    comp = inst.comp
    for fn, vr, n, val in inst.gets:
        st = fn(comp, vr, n, val)
        if st:
            _status_fail(inst, st, "get outputs", t, False)


def _set_inputs(inst: _Instance, t: float) -> None:
    """Copy the connected outputs into `inst`'s inputs (one call per type), during
    initialisation; the tick loop inlines the same code."""
    comp = inst.comp
    for fn, vr, n, val, plan in inst.sets:
        for d, src, s in plan:
            val[d] = src[s]
        st = fn(comp, vr, n, val)
        if st:
            _status_fail(inst, st, "set inputs", t, False)


_OPS = {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge,
        "true": operator.ne}  # "true": the signal is non-zero (compared with 0)


def _compile_stops(stops, real_idx, int_idx, rbuf_c, ibuf_c, tick_ns):
    checks = []
    for s in stops:
        if s.signal in real_idx:
            buf, i = rbuf_c, real_idx[s.signal]
        elif s.signal in int_idx:
            buf, i = ibuf_c, int_idx[s.signal]
        else:
            raise ConnectionCheckError(
                f"stop condition: signal '{s.signal}' is not an output of any component")
        hold_ticks = int(round(s.hold_s * NS_PER_S)) // tick_ns  # trigger when held > hold
        value = 0 if s.op == "true" else s.value
        checks.append((s, buf, i, hold_ticks, _OPS[s.op], value))
    return checks


def _check_stops(checks, held):
    for j, (_s, buf, i, hold, op, value) in enumerate(checks):
        if op(buf[i], value):
            held[j] += 1
            if held[j] > hold:
                return ("stop", j)
        else:
            held[j] = 0
    return None


def _stop_reason(hit, checks, rbuf, real_idx, t):
    if hit[0] == "nonfinite":
        names = [n for n, i in real_idx.items() if not math.isfinite(rbuf[i])]
        return ("failed", f"non-finite value in {', '.join(names[:5])} at t={t:g} s",
                names[0] if names else None)
    s, buf, i = checks[hit[1]][:3]
    what = s.reason or f"{s.signal} {s.op} {s.value}"
    return (s.outcome, f"{what} at t={t:g} s ({s.signal} = {buf[i]:g})", s.signal)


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
                    fmu.freeInstance()
        except Exception as exc:
            log.warning("component '%s': cleanup failed: %s", inst.role, exc)
        finally:
            if inst.unzipdir:
                shutil.rmtree(inst.unzipdir, ignore_errors=True)
