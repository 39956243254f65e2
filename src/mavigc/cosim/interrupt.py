"""Ctrl-C (SIGINT) and SIGTERM during a run: stop at the next step boundary, keep the rows.

pythonfmu runs an FMU's Python in the host's interpreter, so a KeyboardInterrupt raised
by Python's default SIGINT handler usually lands inside an FMU call; pythonfmu turns it
into fmi2Fatal, the run is lost as an "FMU error" and the FMU cannot even be freed.
Inside `deferred()` the first SIGINT or SIGTERM only records the signal in `PENDING`;
both executors (`cosim.engine`, `cosim.direct`) read ``PENDING[0]`` once per tick
(the cost of one list index) and end the run between two steps with status
"interrupted", their rows so far and the signal in `RunResult.interrupt_signal`; their
cleanup (terminate, free, remove the extracted FMUs) runs as on any other end. A second
signal raises `Interrupted` at once (the user insists), except inside `shielded()` (the
executors' cleanup, an extraction): there it is raised when the block ends, so no
temporary folder is left behind.

Outside `deferred()` nothing changes: SIGINT raises KeyboardInterrupt where it lands,
and `terminate_like_ctrl_c()` makes SIGTERM do the same (an exception, so every
`finally` runs), as an `Interrupted` carrying the signal number. The exit code of an
interrupted command is 128 + the signal number: 130 (SIGINT), 143 (SIGTERM).

While a command starts (`exit_at_once()`, the first thing the `mav-igc` executable does,
before it imports anything else; `end_start_up()` before the command does any work) a
signal ends the process at once with one line on stderr: imports and argument parsing
hold nothing to clean up, and an exception raised inside an import would print a
traceback. What Python does before our first line (its own start-up, a few ms) is out of
reach: a SIGTERM there ends the process with no message.
"""

from __future__ import annotations

import os
import signal
import threading

__all__ = ["PENDING", "Interrupted", "deferred", "shielded", "terminate_like_ctrl_c",
           "restore", "signal_name", "exit_code", "exit_at_once", "end_start_up"]

#: the signal received inside `deferred()` (0: none); read by the executors' tick loops
PENDING = [0]
_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_SHIELD = [0]  # depth of shielded() blocks
_FORCED = [0]  # a second signal that came inside one (raised at its end)


def signal_name(signum: int) -> str:
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


def exit_code(signum: int) -> int:
    """The shell's code for a process ended by `signum`: 130 SIGINT, 143 SIGTERM."""
    return 128 + int(signum)


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM, raised where Python was (a KeyboardInterrupt, so code that
    handles Ctrl-C handles SIGTERM the same way)."""

    def __init__(self, signum: int = signal.SIGINT):
        super().__init__(signal_name(signum))
        self.signum = int(signum)

    @property
    def exit_code(self) -> int:
        return exit_code(self.signum)


def _raise(signum, frame):
    raise Interrupted(signum)


def terminate_like_ctrl_c():
    """SIGTERM raises `Interrupted` (like Ctrl-C's KeyboardInterrupt) in this process;
    main thread only (elsewhere it does nothing). Returns the handler it replaced, for
    `restore` (None when nothing was replaced)."""
    if threading.current_thread() is not threading.main_thread():
        return None
    old = signal.signal(signal.SIGTERM, _raise)
    return signal.SIG_DFL if old is None else old


def restore(handler) -> None:
    """Put back the SIGTERM handler `terminate_like_ctrl_c` replaced."""
    if handler is not None and threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, handler)


_START_UP: dict[int, object] = {}  # signal -> the handler exit_at_once replaced


def _exit_now(signum, frame):
    os.write(2, f"mav-igc: interrupted by {signal_name(signum)} while starting; nothing "
                "was done\n".encode())
    os._exit(exit_code(signum))


def exit_at_once() -> None:
    """Until `end_start_up()`: SIGINT and SIGTERM end the process at once, one line on
    stderr, exit 130 / 143 (main thread only; a signal ignored by whoever started us,
    `nohup`, stays ignored)."""
    if threading.current_thread() is not threading.main_thread():
        return
    for s in _SIGNALS:
        old = signal.getsignal(s)
        if old is not signal.SIG_IGN and old is not _exit_now:
            _START_UP[s] = old
            signal.signal(s, _exit_now)


def end_start_up() -> None:
    """Put back what `exit_at_once` replaced (SIGINT: KeyboardInterrupt again); a no-op
    when it was not called (in-process callers such as the tests)."""
    if threading.current_thread() is not threading.main_thread():
        return
    while _START_UP:
        s, old = _START_UP.popitem()
        if signal.getsignal(s) is _exit_now:
            signal.signal(s, signal.SIG_DFL if old is None else old)


def _defer(signum, frame):
    if PENDING[0]:  # the second one: stop now (after a shielded block)
        if _SHIELD[0]:
            _FORCED[0] = int(signum)
            return
        raise Interrupted(signum)
    PENDING[0] = int(signum)


class shielded:  # noqa: N801 - a context manager
    """Within the block a second deferred signal does not raise; it is raised when the
    (outermost) block ends. For cleanup that must finish (removing temporary folders)."""

    def __enter__(self) -> shielded:
        _SHIELD[0] += 1
        return self

    def __exit__(self, *exc) -> bool:
        _SHIELD[0] -= 1
        if not _SHIELD[0] and _FORCED[0]:
            signum, _FORCED[0] = _FORCED[0], 0
            raise Interrupted(signum)
        return False


class deferred:  # noqa: N801 - a context manager, used as `with deferred() as d:`
    """Within the block, SIGINT and SIGTERM set `PENDING` instead of raising (main thread
    only; nested blocks share the outermost one). On leaving it, the previous handlers
    are back, `PENDING` is cleared and `signum` holds the signal received (0: none)."""

    _depth = 0

    def __init__(self) -> None:
        self.signum = 0
        self._old: dict[int, object] = {}
        self._active = False

    def __enter__(self) -> deferred:
        if threading.current_thread() is not threading.main_thread():
            return self
        if deferred._depth == 0:
            PENDING[0] = _FORCED[0] = 0
            # a signal ignored by whoever started us (`nohup`, a background job) stays so
            self._old = {s: signal.signal(s, _defer) for s in _SIGNALS
                         if signal.getsignal(s) is not signal.SIG_IGN}
        deferred._depth += 1
        self._active = True
        return self

    def __exit__(self, *exc) -> bool:
        if not self._active:
            return False
        deferred._depth -= 1
        self.signum = PENDING[0]
        if deferred._depth == 0:
            for s, h in self._old.items():
                signal.signal(s, signal.SIG_DFL if h is None else h)
            PENDING[0] = 0
        return False
