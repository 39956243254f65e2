"""Run a campaign: the local pool or a Dask cluster, the results file, resume, progress.

Output folder (`--out`, else the campaign's `[output] dir`, else results/campaigns/<name>):

    campaign.json    what was run: the campaign's identity (file and scenario digests,
                     seed, runs, runner), written first; --resume checks it
    runs.jsonl       one JSON row per finished run, appended as runs finish (flushed per
                     row, fsync'd at least every 2 s): an interrupted campaign keeps every
                     run that finished, --resume runs the others; a torn last line (a kill
                     mid-write) is dropped
    table.csv        one row per run, sorted by run index (mission.campaign.report)
    summary.json, summary.md, trajectories.png, success.png, cross_track_cdf.png
    timeseries/run-NNNNNN.csv   with --timeseries only

Backends: local (default) is a pool of `workers` threads, each driving its own helper
subprocess (mission.campaign.worker), so a run that crashes or hangs is contained; with a
scheduler address, the same tasks go to a Dask distributed cluster (each Dask worker
thread has a helper too). Rows depend on the run only, never on the backend, the number
of workers or the order runs finish in.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import json
import logging
import os
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any

from mavigc.fmi.errors import InputError, OutputPathError
from mavigc.mission.campaign.spec import Campaign, CampaignError, canonical
from mavigc.mission.campaign.store import read_rows, write_atomic, write_via
from mavigc.mission.campaign.worker import close_helpers, failure_row, run_isolated

__all__ = ["CampaignRun", "run_campaign", "default_out_dir", "read_rows", "FILES"]

log = logging.getLogger(__name__)

FILES = frozenset({"campaign.json", "runs.jsonl", "table.csv", "summary.json", "summary.md",
                   "trajectories.png", "success.png", "cross_track_cdf.png", "timeseries"})
_FSYNC_S = 2.0


@dataclass
class CampaignRun:
    campaign: Campaign
    out_dir: Path
    summary: dict[str, Any]
    ran: int  # runs executed by this call
    interrupted: bool
    lost: str | None = None  # the Dask scheduler was lost: why (the campaign stopped)


def default_out_dir(campaign: Campaign) -> Path:
    return campaign.out_dir or Path("results") / "campaigns" / campaign.name


def _prepare(campaign: Campaign, out_dir: Path, resume: bool) -> set[int]:
    """Check/create the folder; the run indices already done (resume)."""
    from mavigc.fmi.paths import check_dir_out

    out_dir = check_dir_out(out_dir)
    ident = campaign.identity()
    meta = out_dir / "campaign.json"
    if out_dir.exists() and any(out_dir.iterdir()):
        if not meta.is_file():
            foreign = sorted(p.name for p in out_dir.iterdir())
            raise OutputPathError(f"--out {out_dir}: the folder holds {foreign[0]!r}, which "
                                  "is not a campaign result; choose another --out or empty it")
        if not resume:
            raise OutputPathError(f"--out {out_dir}: holds a campaign already; --resume "
                                  "completes it, or choose another --out")
        try:
            old = json.loads(meta.read_text())["identity"]
        except (OSError, ValueError, KeyError, TypeError):
            raise OutputPathError(f"{meta}: unreadable; cannot resume") from None
        same = {k: v for k, v in ident.items() if k != "runs"}
        if canonical({k: old.get(k) for k in same}) != canonical(same):
            diff = sorted(k for k in same if old.get(k) != same[k])
            raise CampaignError(f"{campaign.path}: cannot resume {out_dir}: it was written "
                                f"by a different campaign ({', '.join(diff)} changed)")
        if ident["runs"] != old.get("runs"):  # a longer (or shorter) prefix of one plan
            write_atomic(meta, json.dumps({**json.loads(meta.read_text()),
                                            "identity": ident}, indent=2) + "\n")
        runs = out_dir / "runs.jsonl"
        if runs.is_file():  # drop a torn last line before appending
            data = runs.read_bytes()
            if data and not data.endswith(b"\n"):
                with open(runs, "r+b") as f:
                    f.truncate(data.rfind(b"\n") + 1)
        return {r["index"] for r in read_rows(runs) if 0 <= r["index"] < campaign.runs}
    out_dir.mkdir(parents=True, exist_ok=True)
    write_atomic(meta, json.dumps({"identity": ident, "file": str(campaign.path),
                                    "scenarios": [str(s.path) for s in campaign.scenarios],
                                    "columns": campaign.columns()}, indent=2) + "\n")
    return set()


# ---- backends: yield (row, series) as runs finish ---------------------------------------

def _local(tasks: Iterator[dict], workers: int):
    pool = cf.ThreadPoolExecutor(max_workers=workers, thread_name_prefix="campaign")
    pending: set[cf.Future] = set()
    kill = False
    try:
        for task in tasks:
            pending.add(pool.submit(run_isolated, task))
            if len(pending) >= 2 * workers:
                done, pending = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
                for f in done:
                    yield f.result()
        while pending:
            done, pending = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
            for f in done:
                yield f.result()
    except BaseException:  # interrupted (or closed early): end the runs in flight now
        kill = True
        raise
    finally:
        for f in pending:
            f.cancel()
        close_helpers(kill=kill)  # unblocks the pool's threads (their helper is gone)
        pool.shutdown(wait=True, cancel_futures=True)
        close_helpers(kill=kill)


_REFUSED_FOR = 3.0  # s a tcp:// port may refuse before the scheduler counts as absent


def _refused_at_once(address: str) -> None:
    """Raise the OSError of a tcp:// address whose port keeps refusing connections for
    `_REFUSED_FOR` (nothing listens there), where the Dask client would retry for its 20 s
    timeout; a scheduler that starts listening within that time is reached. Any other
    outcome is left to the client (a slow network, another protocol)."""
    import socket
    from urllib.parse import urlsplit

    if not address.startswith("tcp://"):
        return
    try:
        url = urlsplit(address)
        host, port = url.hostname, url.port
    except ValueError:
        return  # the client names what is wrong with the address
    if host is None or port is None:
        return
    deadline = time.monotonic() + _REFUSED_FOR
    while True:  # a scheduler still starting refuses for a moment: retry for a while
        try:
            socket.create_connection((host, port), timeout=5.0).close()
            return
        except ConnectionRefusedError:
            if time.monotonic() >= deadline:
                raise
            time.sleep(0.25)
        except OSError:
            return


def connect(address: str):
    """A Dask client for `address` (InputError when the scheduler cannot be reached)."""
    try:
        from distributed import Client
    except ImportError as exc:  # pragma: no cover - a dependency of the project
        raise InputError(f"--scheduler needs dask[distributed] ({exc})") from None
    try:
        _refused_at_once(address)
        return Client(address, timeout="20s", set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise InputError(f"--scheduler {address}: cannot reach the Dask scheduler "
                         f"({type(exc).__name__}: {exc})") from None


class SchedulerLost(Exception):
    """The Dask scheduler went away (killed, its machine gone, the network): the runs in
    flight did not finish, so they are not results; the campaign stops, resumable. The
    text is one line (distributed's messages span several)."""

    def __init__(self, why: str):
        lines = [ln.strip() for ln in str(why).splitlines() if ln.strip()]
        super().__init__(lines[0][:200] if lines else "connection lost")


_POLL_S = 1.0  # [s] how often the Dask backend checks that its client is still connected


def _client_lost(client) -> str | None:
    """Why the client can no longer run tasks (None: it can)."""
    status = getattr(client, "status", "running")
    return None if status in ("running", "newly-created") else f"client {status}"


def _dask(tasks: Iterator[dict], client, window: int, prefix: str):
    """Yield (row, series) as the cluster finishes runs; `SchedulerLost` when the scheduler
    goes away (a run in flight then is never recorded: it is "not run", and --resume
    runs it). A failed task with the client still connected (the Dask worker process died
    under it: KilledWorker) is a "crashed" row, as a crashed helper is."""
    from concurrent.futures import CancelledError

    from distributed import wait as dask_wait

    pending: dict[Any, dict] = {}

    def submit(task):
        try:
            f = client.submit(run_isolated, task, key=f"{prefix}-{task['index']}", pure=False)
        except Exception as exc:  # ClosedClientError, CommClosedError, ...
            raise SchedulerLost(f"{type(exc).__name__}: {exc}") from None
        pending[f] = task

    it = iter(tasks)
    for _, t in zip(range(window), it, strict=False):
        submit(t)
    current = client.as_current()  # distributed.wait finds the client through it
    current.__enter__()
    try:
        while pending:
            lost = _client_lost(client)
            if lost:
                raise SchedulerLost(lost)
            try:
                done, _ = dask_wait(list(pending), timeout=_POLL_S, return_when="FIRST_COMPLETED")
            except TimeoutError:
                continue
            except Exception as exc:  # the client's event loop went with the connection
                lost = _client_lost(client)
                if lost:
                    raise SchedulerLost(f"{lost}; {type(exc).__name__}") from None
                raise
            for f in sorted(done, key=lambda f: pending[f]["index"]):
                task = pending.pop(f)
                try:
                    res = f.result()
                except CancelledError:  # we cancel nothing: the connection was lost
                    raise SchedulerLost(f"{_client_lost(client) or 'client running'}; run "
                                        f"{task['index']} cancelled") from None
                except Exception as exc:
                    lost = _client_lost(client)
                    if lost:
                        raise SchedulerLost(f"{lost}; run {task['index']}: "
                                            f"{type(exc).__name__}") from None
                    res = (failure_row(task, "crashed", f"Dask task failed: "
                                       f"{type(exc).__name__}: {exc}"[:400]), None)
                f.release()
                yield res
                nxt = next(it, None)
                if nxt is not None:
                    submit(nxt)
    finally:
        for f in list(pending):
            try:
                f.cancel()
            except Exception:  # the client is closed: nothing to cancel
                pass
        current.__exit__(None, None, None)


# ---- the campaign ---------------------------------------------------------------------

def run_campaign(campaign: Campaign, out: Path | str | None = None, *, workers: int | None = None,
                 scheduler: str | None = None, resume: bool = False,
                 progress: bool | None = None, timeseries: bool = False,
                 plots: bool | None = None, console=None) -> CampaignRun:
    """Run (or complete, resume=True) a campaign and write its folder; see the module doc.

    workers: local helper processes (default: the usable cores). scheduler: a Dask
    scheduler address (default: $DASK_SCHEDULER_ADDRESS; unset: the local pool).
    console: a `mission.progress.Console` (the run count, a bar with the ETA and the
    failures on a terminal, a start and an end line in a log); None: one made from
    progress (None: a bar on a terminal; False: nothing shown; True: a bar always).
    KeyboardInterrupt stops it: what finished is kept and reported (interrupted=True).
    A lost Dask scheduler stops it the same way (`CampaignRun.lost` says why): the runs
    in flight are not recorded, --resume runs them. The folder is locked for the whole
    call (`mission.outlock`): a second writer is refused.
    """
    from mavigc.fmi.paths import check_dir_out
    from mavigc.mission.outlock import hold
    from mavigc.mission.progress import Console

    ui = console if console is not None else Console(quiet=progress is False, bars=progress)

    out_dir = Path(out) if out is not None else default_out_dir(campaign)
    scheduler = scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS") or None
    if workers is not None and workers < 1:
        raise InputError(f"--workers must be >= 1, got {workers}")
    check_dir_out(out_dir)  # its messages before the lock's
    with hold(out_dir):  # one writer: a second campaign or --resume here is refused
        client = connect(scheduler) if scheduler else None
        quiet = _QuietDask() if client is not None else contextlib.nullcontext()
        try:
            with quiet:
                return _run(campaign, out_dir, ui, client, scheduler, workers, resume,
                            timeseries, plots)
        finally:
            if client is not None:
                with quiet:
                    _close(client)


class _QuietDask:
    """distributed's own log records (its reconnect attempts and their tracebacks when the
    scheduler goes away) are not for a person: the campaign says what happened in one
    line. With -v (DEBUG) they are kept."""

    def __enter__(self):
        self.handlers = []
        if logging.getLogger().getEffectiveLevel() > logging.DEBUG:
            self.handlers = list(logging.getLogger().handlers)
            for h in self.handlers:
                h.addFilter(self.filter)
        return self

    @staticmethod
    def filter(record: logging.LogRecord) -> bool:
        return not (record.name == "distributed" or record.name.startswith("distributed."))

    def __exit__(self, *exc):
        for h in self.handlers:
            h.removeFilter(self.filter)
        return False


def _close(client) -> None:
    """Close a Dask client; one whose scheduler is gone must not hang us or print."""
    try:
        client.close(timeout=5)
    except Exception:  # already closed, the scheduler gone: nothing to release
        pass


def _run(campaign, out_dir, ui, client, scheduler, workers, resume, timeseries,
         plots) -> CampaignRun:
    done = _prepare(campaign, out_dir, resume)
    todo = [i for i in range(campaign.runs) if i not in done]
    n_workers = workers or len(os.sched_getaffinity(0))
    failures = 0
    for r in read_rows(out_dir / "runs.jsonl"):
        failures += r["status"] != "complete"
    where = (f"the Dask cluster at {scheduler}" if client is not None else
             f"{min(n_workers, max(1, len(todo)))} local worker(s)")
    ui.say(f"campaign {campaign.name}: {len(todo)} of {campaign.runs} runs to do"
           + (f" ({len(done)} done already)" if done else "")
           + f", runner {campaign.runner_label()}, on {where}; results in {out_dir}/")
    bar = ui.stage("runs", total=campaign.runs, unit="run", initial=len(done))
    bar.advance(0, failures=failures)
    tasks = (campaign.task(campaign.run(i), timeseries) for i in todo)
    if client is not None:
        window = max(4, 2 * sum(client.nthreads().values()))
        stream = _dask(tasks, client, window, f"mav-igc-{campaign.digest[:10]}")
    else:
        stream = _local(tasks, min(n_workers, max(1, len(todo))))
    ran = 0
    interrupted = False
    lost = None
    t_start = time.perf_counter()
    runs = _Rows(out_dir / "runs.jsonl")
    try:
        for row, series in stream:
            try:
                if series is not None:
                    _write_series(out_dir, row["index"], series)
                runs.append(row)
            except OSError as exc:
                raise _WriteFailed(exc) from None
            ran += 1
            failures += row["status"] != "complete"
            bar.advance(1, failures=failures)
    except KeyboardInterrupt:
        interrupted = True
        stream.close()
    except SchedulerLost as exc:
        interrupted = True
        lost = str(exc)
        stream.close()
    except _WriteFailed as exc:  # runs.jsonl or a time series could not be written
        stream.close()
        runs.close(quiet=True)
        bar.close("failed")
        raise _write_failure(exc.error, campaign, out_dir) from None
    finally:
        runs.close(quiet=sys.exc_info()[0] is not None)
        bar.finish(f"{ran} run(s) this call, {failures} not complete in all")
        bar.close("stopped" if interrupted else
                  "done" if sys.exc_info()[0] is None else "failed")
    wall = time.perf_counter() - t_start
    with_plots = campaign.plots if plots is None else plots
    if interrupted and lost is None and with_plots:  # Ctrl-C: the person waits; data first
        plots = with_plots = False
        ui.warn(f"campaign {campaign.name}: interrupted: writing the table and summary "
                "without plots (Ctrl-C again to stop now; runs.jsonl keeps every finished "
                "run, --resume completes it and draws them)")
    with ui.status(f"writing {out_dir}/ (table, summary" + (", plots)" if with_plots else ")")):
        try:
            summary = _report(campaign, out_dir, interrupted, plots, wall, ran, client,
                              n_workers, scheduler)
        except OSError as exc:
            raise _write_failure(exc, campaign, out_dir) from None
    return CampaignRun(campaign, out_dir, summary, ran, interrupted, lost)


class _WriteFailed(Exception):
    def __init__(self, error: OSError):
        super().__init__(str(error))
        self.error = error


class _Rows:
    """runs.jsonl, appended one whole line per os.write (O_APPEND): a failed write (a full
    disk) leaves at most a torn last line, which --resume drops; fsync'd at least every
    `_FSYNC_S` and at the end."""

    def __init__(self, path: Path):
        self.path = path
        self.fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_CLOEXEC, 0o644)
        self.last_sync = time.monotonic()

    def append(self, row: dict) -> None:
        data = memoryview((json.dumps(row, allow_nan=False) + "\n").encode("utf-8"))
        try:
            while data:
                data = data[os.write(self.fd, data):]
            if time.monotonic() - self.last_sync > _FSYNC_S:
                os.fsync(self.fd)
                self.last_sync = time.monotonic()
        except OSError as exc:
            raise OSError(exc.errno, exc.strerror, str(self.path)) from None

    def close(self, quiet: bool = False) -> None:
        if self.fd is None:
            return
        fd, self.fd = self.fd, None
        try:
            os.fsync(fd)
        except OSError as exc:
            if not quiet:
                raise OSError(exc.errno, exc.strerror, str(self.path)) from None
        finally:
            os.close(fd)


def _write_failure(exc: OSError, campaign: Campaign, out_dir: Path) -> OSError:
    """One line for a write that failed (a full disk): the file, why, what is kept and
    that --resume completes it once there is room (the CLI prints it, exit 1)."""
    kept = sum(1 for _ in read_rows(out_dir / "runs.jsonl"))
    where = exc.filename or out_dir
    what = (f"the {kept} of {campaign.runs} runs finished are kept in "
            f"{out_dir / 'runs.jsonl'}" if kept < campaign.runs else
            f"every run is kept in {out_dir / 'runs.jsonl'}")
    return OSError(exc.errno, f"cannot write ({exc.strerror or exc}); {what}; make room, "
                   "then --resume completes it", str(where))


def _report(campaign, out_dir, interrupted, plots, wall, ran, client, n_workers, scheduler):
    from mavigc.mission.campaign.report import write_report

    return write_report(campaign, out_dir, interrupted=interrupted,
                           plots=campaign.plots if plots is None else plots,
                           timing={"wall_time_s": wall, "runs_this_call": ran,
                                   "backend": "dask" if client is not None else "local",
                                   "workers": (None if client is not None else n_workers),
                                   "scheduler": scheduler})


def _write_series(out_dir: Path, index: int, series: dict) -> None:
    from mavigc.mission.results import write_csv

    folder = out_dir / "timeseries"
    folder.mkdir(exist_ok=True)
    write_via(folder / f"run-{index:06d}.csv",
              lambda tmp: write_csv(tmp, SimpleNamespace(**series)))
