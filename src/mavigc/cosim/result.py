"""What both executors share: run options, stop conditions and the run result.

`cosim.engine.run_system` (FMI) and `cosim.direct.run_direct` (steppers in process) take
the same `RunOptions` and return the same `RunResult`, with the same columns
("role.variable", each component's outputs in declaration / modelDescription order), so a
summary, a plot or a comparison never needs to know which one ran.
"""

from __future__ import annotations

import math
import operator
import os
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mavigc.cosim.errors import ConnectionCheckError, SystemError_
from mavigc.cosim.system import MAX_SECONDS, NS_PER_S

__all__ = ["Threshold", "RunOptions", "RunResult", "SpooledRunResult", "RowSpool", "FmuMessage",
           "StopChecker", "short_reason", "CHUNK_ROWS"]

#: rows per block of a spooled recording (`RunOptions.spool`) and of every streaming pass
#: over a result (`RunResult.chunks`): 16384 rows of 41 outputs are 5.4 MB
CHUNK_ROWS = 16384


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
        if self.op not in _OPS:
            raise SystemError_(f"stop condition on {self.signal}: unknown operator {self.op!r}")
        if not (isinstance(self.hold_s, (int, float)) and 0.0 <= self.hold_s < math.inf):
            raise SystemError_(f"stop condition on {self.signal}: hold_s must be a finite "
                               f"number of seconds >= 0, got {self.hold_s!r}")
        if self.outcome not in ("complete", "failed"):
            raise SystemError_(f"stop condition on {self.signal}: outcome must be "
                               f"'complete' or 'failed', got {self.outcome!r}")


@dataclass(frozen=True)
class RunOptions:
    """How to run a system.

    duration: simulated time [s]; a multiple of the system tick.
    stop: stop conditions, checked after initialization and after every tick.
    check_finite: stop ("failed") when any Real output becomes NaN or infinite.
    validate: run fmpy's modelDescription validation on FMUs whose interface is not
        resolved yet.
    stop_on_warning: an fmi2Warning stops the run (else it is logged).
    progress: show a tqdm bar (the caller decides TTY / --quiet).
    fmi_call_logger: optional callable(str) getting one line per FMI call (slow).
    record: keep every row (else only the last one: the cheapest Monte Carlo setting).
    spool: with record, a file path: the rows go there in blocks of `CHUNK_ROWS` as the
        run goes, so its memory does not grow with the duration; the result is then a
        `SpooledRunResult` reading that file (the caller removes it).
    """

    duration: float
    stop: tuple[Threshold, ...] = ()
    check_finite: bool = True
    validate: bool = True
    stop_on_warning: bool = False
    progress: bool = False
    fmi_call_logger: Any = None
    record: bool = True
    spool: str | None = None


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
        "interrupted" (SIGINT or SIGTERM, `cosim.interrupt`; the signal number in
        `interrupt_signal`). `reason` says why in one line.
    time: [s], one row per tick from t=0 to the last completed tick (only the last tick
        when the run did not record every row).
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
    interrupt_signal: int = 0  # SIGINT (2) or SIGTERM (15) when status is "interrupted"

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

    @property
    def n_rows(self) -> int:
        return len(self.time)

    def _index(self, names: Sequence[str] | None) -> list[int] | None:
        if names is None:
            return None
        try:
            return [self.columns.index(n) for n in names]
        except ValueError as exc:
            raise KeyError(str(exc)) from None

    def chunks(self, names: Sequence[str] | None = None,
               size: int = CHUNK_ROWS) -> Iterator[tuple[int, np.ndarray, np.ndarray]]:
        """(first row, time [s], data) blocks of at most `size` rows, in order; data holds
        the columns `names` (None: every column). A streaming pass over any result."""
        idx = self._index(names)
        for a in range(0, self.n_rows, size):
            block = self.data[a:a + size]
            yield a, self.time[a:a + size], block if idx is None else block[:, idx]


class SpooledRunResult(RunResult):
    """A `RunResult` whose rows are in a file (`RunOptions.spool`: float64, row-major, one
    value per column), read in blocks: `chunks` and `signal` hold one block (or one
    column) at a time; `time` and `data` load everything, for code that needs it whole."""

    def __init__(self, path: str, n_rows: int, tick_ns: int, *, status, reason, stop_signal,
                 columns, units, wall_time_s, messages=None, failed_role=None,
                 interrupt_signal=0):
        self.path = str(path)
        self._n = int(n_rows)
        self.tick_ns = int(tick_ns)
        self.status, self.reason, self.stop_signal = status, reason, stop_signal
        self.columns, self.units = list(columns), list(units)
        self.wall_time_s = wall_time_s
        self.messages = list(messages or [])
        self.failed_role = failed_role
        self.interrupt_signal = interrupt_signal

    @property
    def n_rows(self) -> int:
        return self._n

    @property
    def sim_time_s(self) -> float:
        return (self._n - 1) * self.tick_ns / NS_PER_S if self._n else 0.0

    @property
    def time(self) -> np.ndarray:
        return np.arange(self._n, dtype=np.int64) * self.tick_ns / NS_PER_S

    @property
    def data(self) -> np.ndarray:
        return np.fromfile(self.path, dtype=np.float64,
                           count=self._n * len(self.columns)).reshape(self._n, len(self.columns))

    def chunks(self, names: Sequence[str] | None = None,
               size: int = CHUNK_ROWS) -> Iterator[tuple[int, np.ndarray, np.ndarray]]:
        idx = self._index(names)
        width = len(self.columns)
        with open(self.path, "rb") as f:
            for a in range(0, self._n, size):
                rows = min(size, self._n - a)
                block = np.fromfile(f, dtype=np.float64, count=rows * width)
                if block.size != rows * width:
                    raise OSError(f"{self.path}: the recording is cut short at row "
                                  f"{a + block.size // max(width, 1)} of {self._n}")
                block = block.reshape(rows, width)
                t = np.arange(a, a + rows, dtype=np.int64) * self.tick_ns / NS_PER_S
                yield a, t, block if idx is None else block[:, idx]

    def signal(self, name: str) -> np.ndarray:
        out = np.empty(self._n)
        for a, _t, block in self.chunks([name]):
            out[a:a + len(block)] = block[:, 0]
        return out

    def in_memory(self) -> RunResult:
        """The same result with its rows read into memory (the file may then go)."""
        return RunResult(status=self.status, reason=self.reason, stop_signal=self.stop_signal,
                         time=self.time, columns=list(self.columns), units=list(self.units),
                         data=self.data, wall_time_s=self.wall_time_s,
                         messages=list(self.messages), failed_role=self.failed_role,
                         interrupt_signal=self.interrupt_signal)


class RowSpool:
    """The writing side of a spool: blocks of rows appended to `path` (module doc of
    `RunOptions.spool`); an OSError (a full disk) names the file."""

    def __init__(self, path: str, n_cols: int):
        self.path = str(path)
        self.n_cols = int(n_cols)
        self.rows = 0
        try:
            self._f = open(self.path, "wb")
        except OSError as exc:
            raise OSError(exc.errno, exc.strerror, self.path) from None

    def write(self, block: np.ndarray) -> None:
        block = np.ascontiguousarray(block, dtype=np.float64)
        try:
            self._f.write(block.data)
        except OSError as exc:
            raise OSError(exc.errno, exc.strerror, self.path) from None
        self.rows += len(block)

    def close(self) -> None:
        if self._f is not None:
            f, self._f = self._f, None
            try:
                f.close()
            except OSError as exc:
                raise OSError(exc.errno, exc.strerror, self.path) from None

    def discard(self) -> None:
        """Close and remove the file (a run that failed to record)."""
        try:
            self.close()
        except OSError:
            pass
        try:
            os.unlink(self.path)
        except OSError:
            pass


_OPS = {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge,
        "true": operator.ne}  # "true": the signal is non-zero (compared with 0)


class StopChecker:
    """The stop conditions compiled against an executor's output buffers.

    locate(signal) -> (buffer, index): where the executor keeps the latest value of
    "role.variable" (a ctypes array, a list: anything indexable), or None when the signal
    is not an output of any component.
    """

    def __init__(self, stops, locate, tick_ns: int):
        self._checks = []
        for s in stops:
            where = locate(s.signal)
            if where is None:
                raise ConnectionCheckError(
                    f"stop condition: signal '{s.signal}' is not an output of any component")
            # trigger when held > hold; a hold longer than any run (1e300 s) never fires
            hold = int(round(min(s.hold_s, MAX_SECONDS) * NS_PER_S)) // tick_ns
            self._checks.append((s, where[0], where[1], hold, _OPS[s.op],
                                 0 if s.op == "true" else s.value))
        self._held = [0] * len(self._checks)

    def __bool__(self) -> bool:
        return bool(self._checks)

    def check(self) -> int | None:
        """Index of the condition that fires now (after its hold), else None."""
        held = self._held
        for j, (_s, buf, i, hold, op, value) in enumerate(self._checks):
            if op(buf[i], value):
                held[j] += 1
                if held[j] > hold:
                    return j
            else:
                held[j] = 0
        return None

    def reason(self, j: int, t: float) -> tuple[str, str, str]:
        """(outcome, reason text, signal) of condition j firing at t [s]."""
        s, buf, i = self._checks[j][:3]
        what = s.reason or f"{s.signal} {s.op} {s.value}"
        return s.outcome, f"{what} at t={t:g} s ({s.signal} = {buf[i]:g})", s.signal


def nonfinite_reason(names_values, t: float) -> tuple[str, str, str | None]:
    """(outcome, reason, signal) for non-finite outputs; names_values: (name, value)."""
    names = [n for n, v in names_values if not math.isfinite(v)]
    return ("failed", f"non-finite value in {', '.join(names[:5])} at t={t:g} s",
            names[0] if names else None)


_SIGNAL_TAIL = re.compile(r"\s*\([\w.\[\]]+ = [^()]*\)\s*$")


def short_reason(reason: str) -> str:
    """The stop reason for a person: without the "(signal = value)" the engine appends."""
    return _SIGNAL_TAIL.sub("", reason or "").replace("t=", "t = ")
