"""One campaign run, and the helper process that keeps runs apart.

`run_task(task)` flies one run in the current process and returns its row (plain data).
`run_isolated(task)` does the same in a helper subprocess owned by the calling thread
(`python -m mavigc.mission.campaign.worker`, started once per thread and reused): a run that
kills its process (a segfault in an FMU, os._exit, the OOM killer) or runs past the
task's timeout costs that helper only; it is recorded as "crashed" or "timeout" with the
reason and a new helper takes the next run. The local pool and every Dask worker thread
call `run_isolated`, so both backends isolate runs the same way.

Row (JSON-ready): index, scenario, the dispersed values, status ("complete", "incomplete",
"failed" from the mission; "error", "crashed", "timeout" from the run itself), reason,
sim_time_s, time_to_complete_s, waypoint counts and per-waypoint outcomes, metrics,
wall_time_s, and the decimated ground track (north, east) for the overlay plot.
"""

from __future__ import annotations

import logging
import math
import os
import pickle
import select
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
import traceback
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["run_task", "run_isolated", "Helper", "failure_row", "STATUSES", "METRICS",
           "remove_stale_helper_folders"]

log = logging.getLogger(__name__)

STATUSES = ("complete", "incomplete", "failed", "error", "crashed", "timeout")
#: per-run metrics (row["metrics"] keys), in table order
METRICS = ("cross_track_rms_m", "cross_track_max_m", "airspeed_min", "airspeed_max",
           "altitude_min", "altitude_max", "elevator_min_deg", "elevator_max_deg",
           "rudder_min_deg", "rudder_max_deg", "thrust_max_n", "roll_hold_time_s",
           "effort_elevator_rms_deg", "effort_rudder_rms_deg", "effort_thrust_rms_n",
           "effort_elevator_rad_s", "effort_rudder_rad_s", "effort_thrust_n_s",
           "saturation_elevator", "saturation_rudder", "saturation_thrust")
_HEADER = struct.Struct(">Q")
_READY = b"mav-igc-campaign-helper-ready"


# ---- one run, in this process ---------------------------------------------------------

def _base_row(task: dict) -> dict[str, Any]:
    row = {"index": task["index"], "scenario": task["scenario_label"]}
    row.update(task["values"])
    row.update(task["derived"])
    return row


def failure_row(task: dict, status: str, reason: str, wall: float = 0.0) -> dict[str, Any]:
    row = _base_row(task)
    row.update({"status": status, "reason": reason, "sim_time_s": None,
                "time_to_complete_s": None, "n_reached": None, "n_missed": None,
                "n_infeasible": None, "n_pending": None, "waypoints": [],
                "metrics": {m: None for m in METRICS}, "wall_time_s": wall, "track": []})
    return row


def _f(x) -> float | None:
    return float(x) if x is not None and math.isfinite(float(x)) else None


def _cross_track(result, waypoints) -> np.ndarray | None:
    """Distance [m] of the true position from the active leg, per row (the legs of
    mission.results: start -> waypoint 0, then waypoint i-1 -> i)."""
    if not all(result.has(n) for n in ("plant.north", "plant.east",
                                       "supervisor.waypoint_index")) or not waypoints:
        return None
    north, east = result.signal("plant.north"), result.signal("plant.east")
    wp = np.asarray(waypoints, dtype=float)
    i = np.clip(result.signal("supervisor.waypoint_index").astype(int), 0, len(wp) - 1)
    a = np.where((i > 0)[:, None], wp[np.maximum(i - 1, 0)], np.array([north[0], east[0]]))
    b = wp[i]
    p = np.column_stack([north, east])
    ab = b - a
    length = np.hypot(ab[:, 0], ab[:, 1])
    cross = np.abs(ab[:, 0] * (p[:, 1] - a[:, 1]) - ab[:, 1] * (p[:, 0] - a[:, 0]))
    return np.where(length > 1e-9, cross / np.maximum(length, 1e-9), np.hypot(*(p - b).T))


def _effort(result, name: str, trim: float, scale: float) -> float | None:
    """RMS of the command's deviation from the design trim (x scale)."""
    col = f"controller.{name}_cmd"
    if not result.has(col) or not len(result.time):
        return None
    d = result.signal(col) - trim
    return _f(math.sqrt(float(np.mean(d * d))) * scale)


def _effort_integral(result, name: str, trim: float) -> float | None:
    """Integral of |command - design trim| over the flight [rad s or N s]: each command
    held over its step (the plant's zero-order hold)."""
    col = f"controller.{name}_cmd"
    if not result.has(col) or len(result.time) < 2:
        return None
    d = np.abs(result.signal(col)[:-1] - trim)
    return _f(float(np.sum(d * np.diff(result.time))))


def _row(task: dict, scenario, result, summary: dict, trim) -> dict[str, Any]:
    row = _base_row(task)
    wps = summary["waypoints"]
    counts = {s: sum(1 for w in wps if w["status"] == s)
              for s in ("reached", "missed", "infeasible", "pending")}
    m = summary["metrics"]
    ct = _cross_track(result, scenario.waypoints)
    deg = 180.0 / math.pi
    sat = m.get("saturation_fraction") or {}
    metrics = {
        "cross_track_rms_m": m.get("cross_track_rms_m"),
        "cross_track_max_m": _f(np.nanmax(ct)) if ct is not None and len(ct) else None,
        **{k: m.get(k) for k in ("airspeed_min", "airspeed_max", "altitude_min",
                                 "altitude_max", "elevator_min_deg", "elevator_max_deg",
                                 "rudder_min_deg", "rudder_max_deg", "thrust_max_n",
                                 "roll_hold_time_s")},
        "effort_elevator_rms_deg": _effort(result, "elevator", trim[0], deg),
        "effort_rudder_rms_deg": _effort(result, "rudder", trim[1], deg),
        "effort_thrust_rms_n": _effort(result, "thrust", trim[2], 1.0),
        "effort_elevator_rad_s": _effort_integral(result, "elevator", trim[0]),
        "effort_rudder_rad_s": _effort_integral(result, "rudder", trim[1]),
        "effort_thrust_n_s": _effort_integral(result, "thrust", trim[2]),
        "saturation_elevator": sat.get("elevator"),
        "saturation_rudder": sat.get("rudder"),
        "saturation_thrust": sat.get("thrust"),
    }
    track = []
    if result.has("plant.north") and len(result.time):
        t = result.time
        keep = np.flatnonzero(np.diff(np.floor(t / task["track_period"] + 1e-9),
                                      prepend=-1.0) > 0)
        if keep[-1] != len(t) - 1:
            keep = np.append(keep, len(t) - 1)
        n, e = result.signal("plant.north")[keep], result.signal("plant.east")[keep]
        track = [[round(float(a), 2), round(float(b), 2)] for a, b in zip(n, e, strict=True)
                 if math.isfinite(a) and math.isfinite(b)]
    row.update({
        "status": summary["status"], "reason": summary["reason"],
        "sim_time_s": float(summary["sim_time_s"]),
        "time_to_complete_s": (float(summary["sim_time_s"])
                               if summary["status"] == "complete" else None),
        "n_reached": counts["reached"], "n_missed": counts["missed"],
        "n_infeasible": counts["infeasible"], "n_pending": counts["pending"],
        "waypoints": [{"status": w["status"], "time_s": w["time_s"],
                       "closest_approach_m": w["closest_approach_m"]} for w in wps],
        "metrics": metrics, "wall_time_s": 0.0, "track": track})
    return row


def run_task(task: dict) -> tuple[dict[str, Any], dict | None]:
    """Fly one run here; (row, time series or None). Never raises for a run's own fault."""
    from mavigc.cosim.engine import run_system
    from mavigc.fmi.errors import InputError
    from mavigc.mission.campaign.plantscale import (
        controller_trim,
        dump_doc,
        scaled_doc,
        scaled_stepper,
    )
    from mavigc.mission.campaign.spec import set_key
    from mavigc.mission.results import summarize
    from mavigc.mission.roles import ROLES
    from mavigc.mission.run import run_direct
    from mavigc.mission.scenario import build_system, load_scenario

    t0 = time.perf_counter()
    tmp = None
    try:
        doc = task["doc"]
        factors = task["plant_factors"]
        direct = task["runner"] == "direct"
        native = None
        if task["runner"] == "native":  # the native FMUs where they fly the run, else direct
            native, direct = _native_plan(task)
        gain_file = str(doc.get("controller", {}).get("gain_file", ""))
        if factors and not direct:  # the FMU reads a file: the run's own, full precision
            tmp = tempfile.mkdtemp(prefix="mav-igc-run-")
            pf = str(doc.get("plant", {}).get("parameters", {}).get("param_file", ""))
            target = Path(tmp) / "plant.toml"
            target.write_text(dump_doc(scaled_doc(pf, factors)), encoding="utf-8")
            set_key(doc, "plant.parameters.param_file", str(target))
        scenario = load_scenario(task["scenario_path"],
                                 check_fmus=not direct and native is None, data=doc)
        gain_file = str(scenario.component("controller").parameters.get("gain_file",
                                                                          gain_file))
        if direct:
            steppers = None
            if factors:
                steppers = {"plant": scaled_stepper(ROLES["plant"].stepper(), factors,
                                                    gain_file)}
            run = run_direct(scenario, steppers=steppers)
            result, summary = run.result, run.summary
        else:
            if native is not None:
                from mavigc.mission.native import native_scenario

                scenario = native_scenario(scenario, native)
            system, options = build_system(scenario)
            result = run_system(system, options)
            summary = summarize(result, scenario.name, scenario.waypoints)
        try:
            trim = controller_trim(gain_file)
        except InputError:
            trim = (math.nan, math.nan, math.nan)
        row = _row(task, scenario, result, summary, trim)
        series = None
        if task.get("timeseries"):
            series = {"columns": list(result.columns), "units": list(result.units),
                      "time": result.time, "data": result.data}
    except InputError as exc:
        row, series = failure_row(task, "error", str(exc)), None
    except Exception as exc:  # a bug or an unexpected fault of this run: record it
        last = traceback.extract_tb(exc.__traceback__)[-1:]
        where = f" ({Path(last[0].filename).name}:{last[0].lineno})" if last else ""
        row, series = failure_row(task, "error", f"{type(exc).__name__}: {exc}{where}"), None
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    row["wall_time_s"] = time.perf_counter() - t0
    return row, series


def _native_plan(task: dict) -> tuple[dict | None, bool]:
    """(role -> native FMU, or None; whether the run flies in process) for a native run:
    in process when a role has no native build (`mission.native.plan`) or a scaling
    needs the in-process plant (control effectiveness); the rows are the same."""
    from mavigc.mission.campaign.plantscale import EFFECTIVENESS
    from mavigc.mission.native import plan
    from mavigc.mission.scenario import load_scenario

    if set(task["plant_factors"]) & set(EFFECTIVENESS):
        return None, True
    p = plan(load_scenario(task["scenario_path"], check_fmus=False, data=task["doc"]))
    return p.fmus, p.fmus is None


# ---- the helper subprocess ------------------------------------------------------------

def _send(fd: int, obj: Any) -> None:
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    view = memoryview(_HEADER.pack(len(data)) + data)
    while view:
        n = os.write(fd, view)
        view = view[n:]


def _read_exact(fd: int, n: int, deadline: float | None) -> bytes | None:
    """n bytes from fd, None at EOF; TimeoutError past the deadline."""
    chunks, got = [], 0
    while got < n:
        if deadline is not None:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([fd], [], [], left)[0]:
                raise TimeoutError
        b = os.read(fd, min(n - got, 1 << 20))
        if not b:
            return None
        chunks.append(b)
        got += len(b)
    return b"".join(chunks)


def _recv(fd: int, deadline: float | None = None) -> Any:
    head = _read_exact(fd, _HEADER.size, deadline)
    if head is None:
        raise EOFError
    body = _read_exact(fd, _HEADER.unpack(head)[0], deadline)
    if body is None:
        raise EOFError
    return pickle.loads(body)


_HELPER_PREFIX = "mav-igc-helper-"


def _helper_tmp(parent: int) -> str:
    """A new TMPDIR for a helper of process `parent`: mav-igc-helper-<parent pid>-XXXX."""
    return tempfile.mkdtemp(prefix=f"{_HELPER_PREFIX}{parent}-")


def remove_stale_helper_folders(tmpdir: str | None = None) -> list[str]:
    """Remove the helper TMPDIRs (`_helper_tmp`) of processes that are gone (a campaign
    killed with SIGKILL cannot remove its own), ours only; returns what it removed."""
    tmpdir = tmpdir or tempfile.gettempdir()
    removed = []
    try:
        entries = list(os.scandir(tmpdir))
    except OSError:
        return removed
    for e in entries:
        if not e.name.startswith(_HELPER_PREFIX):
            continue
        pid = e.name[len(_HELPER_PREFIX):].split("-", 1)[0]
        if not pid.isdigit():
            continue  # an older version's name: whose it is cannot be told
        try:
            if not e.is_dir(follow_symlinks=False) or e.stat().st_uid != os.getuid():
                continue
            os.kill(int(pid), 0)
            continue  # its campaign still runs
        except ProcessLookupError:
            pass
        except OSError:  # PermissionError: another user's live process; gone: skip
            continue
        shutil.rmtree(e.path, ignore_errors=True)
        removed.append(e.path)
    return removed


def _watch_parent(parent: int, tmp: str | None) -> None:
    """Thread of the helper: when the process that started it is gone (SIGKILL: it could
    not say so), remove this helper's TMPDIR and end at once; nobody reads the result."""
    while True:
        time.sleep(1.0)
        if os.getppid() != parent:
            if tmp:
                shutil.rmtree(tmp, ignore_errors=True)
            os._exit(0)


def _serve() -> int:
    """The helper's loop: tasks in on stdin, (row, series) out on the original stdout. Its
    own TMPDIR goes when it ends, however it ends (its parent gone: a broken pipe, the
    watch thread), but a SIGKILL (`remove_stale_helper_folders`)."""
    parent = int(os.environ.get("MAV_IGC_HELPER_PARENT", os.getppid()))
    tmp = os.environ.get("TMPDIR") if os.environ.get("MAV_IGC_HELPER_OWNS_TMPDIR") else None
    threading.Thread(target=_watch_parent, args=(parent, tmp), daemon=True,
                     name="parent-watch").start()
    try:
        return _serve_loop()
    finally:
        if tmp:
            shutil.rmtree(tmp, ignore_errors=True)


def _serve_loop() -> int:
    out = os.dup(1)
    os.dup2(2, 1)  # anything printed by a component goes to our stderr, not the protocol
    sys.stdout = sys.stderr
    inp = sys.stdin.buffer.fileno()
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    # warm up: the imports and the plant kernel (compiled on first use into the cache)
    from mavigc.components.plant.integrate import uses_kernel
    from mavigc.components.plant.params import load_params
    from mavigc.cosim.engine import fmu_cache
    from mavigc.mission.run import run_direct  # noqa: F401

    uses_kernel(load_params())
    os.write(out, _HEADER.pack(len(_READY)) + _READY)
    with fmu_cache():  # each FMU extracted once per helper (its TMPDIR goes with it)
        while True:
            try:
                task = _recv(inp)
            except EOFError:
                break
            _send(out, run_task(task))
    return 0


class Helper:
    """A helper subprocess and the runs sent to it, one at a time."""

    START_TIMEOUT = 300.0  # [s] imports and a first kernel compile on a loaded machine

    def __init__(self) -> None:
        self.proc: subprocess.Popen | None = None
        self.err = None
        self.tmp: str | None = None  # the helper's TMPDIR, removed when it ends

    def _start(self) -> None:
        self.err = tempfile.TemporaryFile()
        env = dict(os.environ)
        env.setdefault("PYTHONUNBUFFERED", "1")
        # its own TMPDIR: what a helper killed mid-run leaves there (the FMUs fmpy
        # extracted, a run's scaled plant file) goes with the folder
        self._drop_tmp()
        _clean_stale_once()
        self.tmp = _helper_tmp(os.getpid())
        env["TMPDIR"] = self.tmp
        env["MAV_IGC_HELPER_PARENT"] = str(os.getpid())
        env["MAV_IGC_HELPER_OWNS_TMPDIR"] = "1"
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "mavigc.mission.campaign.worker"], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, stderr=self.err, env=env, start_new_session=True)
        try:
            ready = _read_exact(self.proc.stdout.fileno(), _HEADER.size + len(_READY),
                                time.monotonic() + self.START_TIMEOUT)
        except TimeoutError:
            ready = None
        if ready != _HEADER.pack(len(_READY)) + _READY:
            why = self._died("did not start")
            raise RuntimeError(f"campaign helper process {why}")

    def _last_err(self) -> str:
        try:
            self.err.seek(0, os.SEEK_END)
            size = self.err.tell()
            self.err.seek(max(0, size - 4000))
            lines = [ln.strip() for ln in self.err.read().decode("utf-8", "replace")
                     .splitlines() if ln.strip()]
            return lines[-1][:300] if lines else ""
        except (OSError, ValueError):
            return ""

    def _died(self, what: str) -> str:
        self.kill()
        rc = self.proc.returncode if self.proc is not None else None
        if rc is not None and rc < 0:
            try:
                how = f"killed by {signal.Signals(-rc).name}"
            except ValueError:
                how = f"killed by signal {-rc}"
        else:
            how = f"exit code {rc}"
        last = self._last_err()
        self.proc = None
        return f"{what} ({how})" + (f": {last}" if last else "")

    def run(self, task: dict) -> tuple[dict, dict | None]:
        if self.proc is None or self.proc.poll() is not None:
            self._start()
        t0 = time.perf_counter()
        try:
            data = pickle.dumps(task, protocol=pickle.HIGHEST_PROTOCOL)
            self.proc.stdin.write(_HEADER.pack(len(data)) + data)
            self.proc.stdin.flush()
            row, series = _recv(self.proc.stdout.fileno(),
                                time.monotonic() + float(task["timeout"]))
        except TimeoutError:
            self._died("timed out")
            return failure_row(task, "timeout", f"no result within the per-run timeout of "
                               f"{task['timeout']:g} s (wall time); helper killed",
                               time.perf_counter() - t0), None
        except (EOFError, BrokenPipeError, OSError):
            why = self._died("worker process died")
            return failure_row(task, "crashed", why, time.perf_counter() - t0), None
        row["wall_time_s"] = time.perf_counter() - t0
        return row, series

    def _drop_tmp(self) -> None:
        if self.tmp is not None:
            shutil.rmtree(self.tmp, ignore_errors=True)
            self.tmp = None

    def kill(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                self.proc.kill()
            self.proc.wait()
        self._drop_tmp()

    def close(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            try:
                self.proc.stdin.close()
                self.proc.wait(timeout=10)
            except (OSError, subprocess.TimeoutExpired):
                self.kill()
        self.proc = None
        self._drop_tmp()


_LOCAL = threading.local()
_ALL: list[Helper] = []
_ALL_LOCK = threading.Lock()
_CLEANED: list[bool] = []


def _clean_stale_once() -> None:
    """`remove_stale_helper_folders` once per process (before its first helper)."""
    with _ALL_LOCK:
        if _CLEANED:
            return
        _CLEANED.append(True)
    removed = remove_stale_helper_folders()
    if removed:
        log.debug("removed %d stale helper folder(s): %s", len(removed), removed)


def run_isolated(task: dict) -> tuple[dict, dict | None]:
    """`run_task` in this thread's helper subprocess (started on first use)."""
    helper = getattr(_LOCAL, "helper", None)
    if helper is None:
        helper = _LOCAL.helper = Helper()
        with _ALL_LOCK:
            _ALL.append(helper)
    return helper.run(task)


def close_helpers(kill: bool = False) -> None:
    """End every helper this process started (kill=True: at once)."""
    with _ALL_LOCK:
        helpers = list(_ALL)
        _ALL.clear()
    for h in helpers:
        h.kill() if kill else h.close()
    _LOCAL.__dict__.pop("helper", None)


if __name__ == "__main__":  # serve from the imported module: one copy of its globals
    from mavigc.mission.campaign.worker import _serve as serve

    code = serve()
    sys.stderr.flush()
    # no interpreter teardown: after an FMU run, pythonfmu 0.7.0's exit-time finalizer can
    # abort the process (mission.cli.console_main, docs/interop.md)
    os._exit(code)
