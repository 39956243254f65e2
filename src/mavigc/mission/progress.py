"""What a person sees of long work: stage lines, progress bars with an ETA, a verdict.

One `Console` per command. Where it writes:

- progress (stage lines, bars) on **stderr**, the command's result (summary, verdict) on
  **stdout**, so `mav-igc ... > result.txt` keeps the result and a pipe never sees a bar;
- bars only when both stdout and stderr are terminals (`bars=None`) and TERM is not
  "dumb": in a log, a pipe or CI there is no bar and no carriage return, only one line
  when a stage starts, one when it ends and, in a stage longer than a minute, one a
  minute (also while the caller reports nothing: a heartbeat thread; on a terminal it
  keeps the bar's clock moving);
- `quiet=True`: no stage lines and no bars; warnings, and the verdict of a failure, still
  reach stderr.

Typical use (the API `mav-igc run`, `campaign` and `make bench` use; `design` the same)::

    ui = Console(quiet=args.quiet)
    ui.begin("design", stages=4, expected_s=90)   # "design: 4 stages, about 1.5 min"
    with ui.stage("GA search", total=40, unit="generation") as st:
        for gen in range(40):
            ...
            st.advance(best=f"gamma {g:.3f} (individual {i})")
        st.finish(f"best gamma {g:.3f}")             # text of the end line
    ui.verdict(True, "gains written to results/design/igc_gain.json",
               details=["closed loop stable: spectral radius 0.987 (< 1)"],
               next_steps=["fly them: mav-igc run scenarios/rectangle.toml"])

A terminal then shows ``[3/4] GA search  45%|####     | 18/40 generation [00:20<00:25,
best=gamma 1.23 (individual 7)]`` while it runs and ``[3/4] GA search: done in 53 s; best
gamma 1.230`` after; a log shows ``[3/4] GA search (40 generation)...`` and the same end
line. `stage` also works as a plain callback target: pass `st.advance` (or `st.update`
for an absolute count) to code that must not import this module.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
import time
from collections.abc import Iterable, Iterator, Sequence
from typing import IO, Any

__all__ = ["Console", "Stage", "about", "bars_wanted", "duration", "process_elapsed",
           "load_now"]


def duration(seconds: float) -> str:
    """A wall time for a person: "0.4 s", "12 s", "2 min 05 s", "1 h 03 min"."""
    s = max(0.0, float(seconds))
    if s < 10:
        return f"{s:.1f} s"
    if s < 60:
        return f"{s:.0f} s"
    if s < 3600:
        m, r = divmod(int(round(s)), 60)
        return f"{m} min {r:02d} s"
    h, r = divmod(int(round(s)), 3600)
    return f"{h} h {r // 60:02d} min"


def about(seconds: float) -> str:
    """An expected time, rounded as an estimate: "about 15 s", "about 3 min"."""
    s = max(0.0, float(seconds))
    if s < 60:
        return f"about {max(1, round(s / 5) * 5 if s >= 10 else round(s))} s"
    m = s / 60
    return f"about {m:.1f} min" if m < 3 else f"about {round(m)} min"


def load_now() -> str:
    """'load 3.2 on 2 cores': this machine's 1-minute load average and its usable cores,
    the condition a measured duration must be read against."""
    try:
        load = os.getloadavg()[0]
    except OSError:
        return "load unknown"
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    return f"load {load:.1f} on {cores} core{'s' if cores != 1 else ''}"


def _plural(unit: str, n: float) -> str:
    return unit if n == 1 or unit.endswith("s") or not unit else unit + "s"


def bars_wanted(out: IO | None = None, err: IO | None = None) -> bool:
    """True when a progress bar is welcome: stdout and stderr are terminals, TERM not dumb."""
    out = sys.stdout if out is None else out
    err = sys.stderr if err is None else err
    if os.environ.get("TERM") == "dumb":
        return False
    try:
        return bool(out.isatty() and err.isatty())
    except (AttributeError, ValueError):  # a closed or fake stream
        return False


def process_elapsed() -> float | None:
    """Wall time since this process started [s] (Linux /proc), else None."""
    try:
        with open("/proc/self/stat", "rb") as f:
            start_ticks = int(f.read().rsplit(b")", 1)[1].split()[19])
        with open("/proc/uptime", "rb") as f:
            uptime = float(f.read().split()[0])
        return max(0.0, uptime - start_ticks / os.sysconf("SC_CLK_TCK"))
    except (OSError, ValueError, IndexError, AttributeError):
        return None


class Stage:
    """One stage of a `Console`: a bar on a terminal, a start and an end line in a log.

    total: the number of steps when known (then the bar has an ETA), else None (a counter).
    Use it as a context manager (`Console.stage`); on leaving it prints the end line
    ("done in 12 s", or "stopped after" / "failed after" on an exception).
    """

    def __init__(self, console: Console, label: str, total: float | None, unit: str,
                 initial: float = 0, expected_s: float | None = None):
        self._closed = False
        self.console = console
        self.label = label
        self.total = total
        self.unit = unit
        self.n = initial
        self.status: dict[str, Any] = {}
        self._end_text: str | None = None
        self._t0 = self._last_line = time.perf_counter()
        self._bar = None
        if console.quiet:
            return
        if console.bars:
            from tqdm import tqdm

            fmt = None
            if total is not None:  # always "N unit/s", never tqdm's "s/ unit"
                fmt = ("{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} "
                       "[{elapsed}<{remaining}, {rate_noinv_fmt}{postfix}]")
            self._bar = tqdm(total=total, initial=initial, unit=f" {unit}", desc=label,
                             file=console.err, leave=False, dynamic_ncols=True,
                             mininterval=0.25, smoothing=0.1, bar_format=fmt)
        else:
            what = []
            if total is not None:
                what.append(f"{total:g} {_plural(unit, total)}"
                            + ("" if not initial else f", {initial:g} done already"))
            if expected_s is not None:
                what.append(about(expected_s))
            console.say(f"{label}" + (f" ({', '.join(what)})" if what else "") + "...")
        self._stop = threading.Event()
        if self._bar is not None or console.log_every_s is not None:
            threading.Thread(target=self._beat, daemon=True, name="progress").start()

    @property
    def elapsed(self) -> float:
        """Wall time since the stage began [s]."""
        return time.perf_counter() - self._t0

    def advance(self, n: float = 1, **status: Any) -> None:
        """n more steps done; `status` (e.g. best="gamma 1.23") is shown beside the bar."""
        self.n += n
        if status:
            self.status.update(status)
        if self._bar is not None:
            if status:
                self._bar.set_postfix_str(self.status_text(), refresh=False)
            self._bar.update(n)
        elif not self.console.quiet and self.console.log_every_s is not None:
            if time.perf_counter() - self._last_line >= self.console.log_every_s:
                self._alive()

    def _alive(self) -> None:
        """A log's heartbeat: where the stage is, so a long one is never silent."""
        self._last_line = time.perf_counter()
        done = f"{self.n:g}" + ("" if self.total is None else f"/{self.total:g}")
        tail = f", {self.status_text()}" if self.status else ""
        self.console.say(f"{self.label}: {done} {_plural(self.unit, 2)}{tail} "
                         f"({duration(self.elapsed)} so far)")

    def _beat(self) -> None:
        """Thread: between the caller's updates, move the bar's clock (terminal) or print
        the heartbeat line (log), so work that reports rarely does not look stuck."""
        every = 1.0 if self._bar is not None else self.console.log_every_s
        while not self._stop.wait(every):
            if self._bar is not None:
                self._bar.refresh()
            elif time.perf_counter() - self._last_line >= self.console.log_every_s:
                self._alive()

    def status_text(self) -> str:
        """The status shown beside the bar: "best gamma 1.23, failures 3"."""
        return ", ".join(f"{k} {v}" for k, v in self.status.items())

    def update(self, n: float, **status: Any) -> None:
        """Set the count of steps done to n (absolute)."""
        self.advance(n - self.n, **status)

    def set_total(self, total: float) -> None:
        self.total = total
        if self._bar is not None:
            self._bar.total = total
            self._bar.refresh()

    def note(self, text: str) -> None:
        """A line printed now, above the bar on a terminal (not when quiet)."""
        if self.console.quiet:
            return
        if self._bar is not None:
            self._bar.write(text, file=self.console.err)
        else:
            self.console.say(text)

    def finish(self, text: str) -> None:
        """What the end line says after "done in N s; " (the stage's outcome)."""
        self._end_text = text

    def close(self, outcome: str = "done") -> None:
        """End the stage: the bar goes, the end line is printed (once)."""
        if self._closed:
            return
        self._closed = True
        if hasattr(self, "_stop"):
            self._stop.set()
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        if self.console.quiet or outcome is None:
            return
        verb = {"done": "done in", "stopped": "stopped after", "failed": "failed after"}[outcome]
        tail = f"; {self._end_text}" if self._end_text else ""
        self.console.say(f"{self.label}: {verb} {duration(self.elapsed)}{tail}")

    def __enter__(self) -> Stage:
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is None:
            self.close("done")
        elif issubclass(exc_type, KeyboardInterrupt):
            self.close("stopped")
        else:
            self.close("failed")
        return False


class Console:
    """Progress and results of one command for a person (module doc).

    quiet: no stage lines and no bars (warnings and a failed verdict still print).
    bars: draw tqdm bars; None: only when stdout and stderr are terminals (`bars_wanted`).
    out / err: the result stream and the progress stream (default sys.stdout / stderr).
    log_every_s: without bars, a long stage prints a progress line at most this often
        (a log shows it is alive: "GA search: 18/40 generations, best ... (1 min 02 s so
        far)"); None: only its start and end lines.
    """

    def __init__(self, quiet: bool = False, bars: bool | None = None,
                 out: IO | None = None, err: IO | None = None,
                 log_every_s: float | None = 60.0):
        self.log_every_s = log_every_s
        self._lock = threading.Lock()
        self.out = sys.stdout if out is None else out
        self.err = sys.stderr if err is None else err
        self.quiet = bool(quiet)
        self.bars = (bars_wanted(self.out, self.err) if bars is None else bool(bars)) \
            and not self.quiet
        self._stages: int | None = None
        self._k = 0
        since = process_elapsed()
        self._t0 = time.perf_counter() - (since or 0.0)

    @property
    def elapsed(self) -> float:
        """Wall time of the command so far [s]: since the process started (Linux), else
        since the Console was made."""
        return time.perf_counter() - self._t0

    # ---- lines -------------------------------------------------------------------------
    def say(self, text: str) -> None:
        """A progress line on stderr (not when quiet)."""
        if not self.quiet:
            with self._lock:
                print(text, file=self.err, flush=True)

    def warn(self, text: str) -> None:
        """A warning on stderr, also when quiet."""
        print(text, file=self.err, flush=True)

    def result(self, text: str) -> None:
        """The command's result on stdout (not when quiet)."""
        if not self.quiet:
            print(text, file=self.out, flush=True)

    @contextlib.contextmanager
    def status(self, text: str) -> Iterator[None]:
        """A short step shown only on a terminal, as one line erased when it ends
        ("writing results/rectangle/ and its plots..."); nothing in a log."""
        if not self.bars:
            yield
            return
        self.err.write(text + "...")
        self.err.flush()
        try:
            yield
        finally:
            self.err.write("\r\033[K")
            self.err.flush()

    # ---- stages ------------------------------------------------------------------------
    def begin(self, what: str, stages: int | None = None, expected_s: float | None = None,
              note: str | None = None) -> None:
        """Announce the work: how many stages and how long it is expected to take."""
        self._stages, self._k = stages, 0
        parts = []
        if stages:
            parts.append(f"{stages} stages")
        if expected_s is not None:
            parts.append(about(expected_s))
        if note:
            parts.append(note)
        self.say(what + (": " + ", ".join(parts) if parts else ""))

    def stage(self, label: str, total: float | None = None, unit: str = "step",
              initial: float = 0, expected_s: float | None = None) -> Stage:
        """A stage (context manager); numbered "[k/n]" after `begin(stages=n)`."""
        self._k += 1
        if self._stages:
            label = f"[{self._k}/{self._stages}] {label}"
        return Stage(self, label, total, unit, initial, expected_s)

    # ---- the end -----------------------------------------------------------------------
    def verdict(self, ok: bool, headline: str, details: Iterable[str] = (),
                next_steps: Sequence[str] = ()) -> int:
        """The outcome a person can act on; returns the exit code (0 ok, 1 not).

        ok: on stdout, "OK: headline", the details and "next:" lines (not when quiet);
        not ok: on stderr, always, "FAILED: headline" and the details and next steps.
        """
        lines = [("OK: " if ok else "FAILED: ") + headline]
        lines += [f"  {d}" for d in details]
        lines += [f"  next: {s}" for s in next_steps]
        text = "\n".join(lines)
        if ok:
            self.result(text)
        else:
            print(text, file=self.err, flush=True)
        return 0 if ok else 1
