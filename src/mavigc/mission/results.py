"""Results of a mission run: summary (waypoint statuses, metrics), CSV, atomic writing.

Output folder (written into a temporary sibling folder and renamed at the end, so a
folder named like the target is always a finished write)::

    timeseries.csv   time [s] and every recorded output, header "role.var [unit]"
    summary.json     the schema below; status "complete" | "failed" | "incomplete" |
                     "interrupted" (SIGINT / SIGTERM; the rows up to the last step)
    summary.md       the same for a person: outcome, waypoint table, metrics with units,
                     the plots (`summary_md`)
    *.png            plots (mission.plots), titles marked when the run did not complete

A run that failed still gets its folder, with the rows computed so far, status
"failed" or "incomplete" and the reason, never a summary that reads as complete.

summary.json::

    {"scenario", "status", "reason", "sim_time_s", "wall_time_s" (the master's run: FMU
     loading, initialisation and the steps; not the whole command),
     "waypoints": [{"index", "north", "east", "status", "time_s", "closest_approach_m"}],
     "metrics": {"elevator_min_deg", "elevator_max_deg", "rudder_min_deg",
                 "rudder_max_deg", "thrust_max_n", "airspeed_min", "airspeed_max",
                 "altitude_min", "altitude_max", "cross_track_rms_m", "roll_hold_time_s",
                 "saturation_fraction": {"elevator", "rudder", "thrust"}}}

Waypoint statuses come from the supervisor's event outputs: every increment of
n_reached / n_infeasible / n_missed is one event for the waypoint that was active
(waypoint_index) on the row before it; the event time is the row's time.
closest_approach_m is the minimum true-position distance (plant north/east) while
the waypoint was active (the whole run for a waypoint never activated).
"""

from __future__ import annotations

import json
import logging
import math
import os
import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mavigc.cosim.result import RunResult, short_reason
from mavigc.mission.outlock import remove_empty

__all__ = ["waypoint_statuses", "metrics", "mission_status", "summarize", "write_csv",
           "write_results", "ResultWriter", "check_out_dir", "summary_md", "waypoint_count",
           "never_active", "RESULT_FILES"]

#: what a result folder holds; only a folder of these (or an empty one) is ever replaced
RESULT_FILES = frozenset({"summary.json", "summary.md", "timeseries.csv", "xy.png",
                          "miss_rho.png", "states.png", "inputs.png", "altitude.png"})

#: what each plot shows, for summary.md
PLOT_TITLES = {"xy.png": "ground track", "miss_rho.png": "miss distance and line-of-sight "
               "angle", "states.png": "attitude and body rates",
               "inputs.png": "control inputs and airspeed", "altitude.png": "altitude"}

log = logging.getLogger(__name__)

_EVENTS = (("n_reached", "reached"), ("n_infeasible", "infeasible"), ("n_missed", "missed"))


def _num(x: float) -> float | None:
    """JSON-safe float: NaN/inf -> None."""
    return float(x) if x is not None and math.isfinite(float(x)) else None


# Every figure here is computed in one or two streaming passes over the rows
# (`RunResult.chunks`, blocks of CHUNK_ROWS): a run of any length needs one block in
# memory, and a result on disk (`SpooledRunResult`) gives the same figures, bit for bit,
# as the same rows in memory. A block starts with the last row of the one before (the
# "carry"), so differences between rows (events, time in a mode) cross blocks exactly.

def _present(result: RunResult, names) -> bool:
    return all(result.has(n) for n in names)


def _with_carry(carry, t, block):
    if carry is None:
        return t, block
    return np.concatenate([carry[0], t]), np.vstack([carry[1], block])


_IDX = "supervisor.waypoint_index"
_COUNTERS = tuple("supervisor." + c for c, _label in _EVENTS)


def waypoint_statuses(result: RunResult,
                      waypoints: Sequence[tuple[float, float]]) -> list[dict[str, Any]]:
    out = [{"index": i, "north": float(wn), "east": float(we), "status": "pending",
            "time_s": None, "closest_approach_m": None} for i, (wn, we) in enumerate(waypoints)]
    if not result.n_rows:
        return out
    has_idx = result.has(_IDX)
    active: set[int] = set()
    if has_idx and _present(result, _COUNTERS):
        carry = None
        labels = [label for _c, label in _EVENTS]
        for _a, t, block in result.chunks([_IDX, *_COUNTERS]):
            active.update(int(v) for v in np.unique(block[:, 0]) if math.isfinite(v))
            tt, bb = _with_carry(carry, t, block)
            _attribute_events(out, tt, bb[:, 0].astype(int),
                              [(bb[:, 1 + j], labels[j]) for j in range(len(labels))])
            carry = (t[-1:], block[-1:])
    elif has_idx:
        for _a, _t, block in result.chunks([_IDX]):
            active.update(int(v) for v in np.unique(block[:, 0]) if math.isfinite(v))
    if _present(result, ("plant.north", "plant.east")) and len(waypoints):
        _closest(result, waypoints, out, has_idx, active)
    return out


def _closest(result, waypoints, out, has_idx: bool, active: set[int]) -> None:
    """closest_approach_m: the least distance while the waypoint was active (its index,
    and the row of its event), else over the whole run; NaN rows ignored (np.nanmin)."""
    wp = np.asarray(waypoints, dtype=float)
    n = len(wp)
    best = np.full(n, np.nan)
    events = {i: out[i]["time_s"] for i in range(n) if out[i]["time_s"] is not None}
    masked = [i for i in range(n) if has_idx and (i in active or i in events)]
    whole = np.array([i for i in range(n) if i not in set(masked)], dtype=int)
    names = ["plant.north", "plant.east"] + ([_IDX] if has_idx else [])
    sub = max(1, (1 << 20) // max(1, len(whole)))  # rows x waypoints per distance block
    for _a, t, block in result.chunks(names):
        north, east = block[:, 0], block[:, 1]
        if has_idx:
            idx = block[:, 2]
            for i in masked:
                sel = idx == i
                ev = events.get(i)
                if ev is not None:
                    sel |= t == ev
                if sel.any():
                    d = np.hypot(north[sel] - wp[i, 0], east[sel] - wp[i, 1])
                    best[i] = np.fmin(best[i], np.fmin.reduce(d))
        for s in range(0, len(t), sub) if len(whole) else ():
            d = np.hypot(north[s:s + sub, None] - wp[whole, 0],
                         east[s:s + sub, None] - wp[whole, 1])
            best[whole] = np.fmin(best[whole], np.fmin.reduce(d, axis=0))
    for i in range(n):
        out[i]["closest_approach_m"] = _num(best[i])


def _attribute_events(out: list[dict], t, idx, counters) -> None:
    """Each counter increment of a tick to its waypoint: reached and infeasible close the
    current one (the index moves on); a miss marks it and moves on only with on_missed =
    "advance" (the index moved more than the closing events explain). A waypoint missed
    and reached later is "reached" with "late": true (Algorithm I keeps trying)."""
    n = len(out)
    # only the ticks where a counter moved do anything (the others leave `out` as it is)
    moved = np.zeros(max(0, len(t) - 1), dtype=bool)
    for c, _ in counters:
        moved |= np.diff(c) != 0
    for k in (np.flatnonzero(moved) + 1).tolist():
        nxt = int(idx[k - 1])
        d = {label: int(c[k] - c[k - 1]) for c, label in counters}
        extra = int(idx[k]) - nxt - d["reached"] - d["infeasible"]
        for _ in range(d["missed"]):
            if 0 <= nxt < n and out[nxt]["status"] == "pending":
                out[nxt].update(status="missed", time_s=float(t[k]))
            if extra > 0:
                nxt, extra = nxt + 1, extra - 1
        for label in ("reached", "infeasible"):
            for _ in range(d[label]):
                if 0 <= nxt < n and out[nxt]["status"] in ("pending", "missed"):
                    if out[nxt]["status"] == "missed":
                        out[nxt]["late"] = True
                    out[nxt].update(status=label, time_s=float(t[k]))
                nxt += 1


def _cross_track_sums(north, east, idx, wp, start) -> tuple[float, int]:
    """(sum of squared distances from the active leg, rows with one) of one block."""
    i = np.clip(idx.astype(int), 0, len(wp) - 1)
    a = np.where((i > 0)[:, None], wp[np.maximum(i - 1, 0)], start)  # segment start
    b = wp[i]  # segment end (active waypoint)
    p = np.column_stack([north, east])
    ab = b - a
    length = np.hypot(ab[:, 0], ab[:, 1])
    cross = np.abs(ab[:, 0] * (p[:, 1] - a[:, 1]) - ab[:, 1] * (p[:, 0] - a[:, 0]))
    dist = np.where(length > 1e-9, cross / np.maximum(length, 1e-9),
                    np.hypot(*(p - b).T))
    d2 = dist ** 2
    bad = np.isnan(d2)
    return float(np.sum(np.where(bad, 0.0, d2))), int(np.sum(~bad))


_EXTREMES = (("elevator_min_deg", "plant.elevator", np.fmin, True),
             ("elevator_max_deg", "plant.elevator", np.fmax, True),
             ("rudder_min_deg", "plant.rudder", np.fmin, True),
             ("rudder_max_deg", "plant.rudder", np.fmax, True),
             ("thrust_max_n", "plant.thrust", np.fmax, False),
             ("airspeed_min", "plant.airspeed", np.fmin, False),
             ("airspeed_max", "plant.airspeed", np.fmax, False),
             ("altitude_min", "plant.h", np.fmin, False),
             ("altitude_max", "plant.h", np.fmax, False))


def metrics(result: RunResult, waypoints) -> dict[str, Any]:
    deg = 180.0 / math.pi
    names = sorted({sig for _k, sig, _f, _d in _EXTREMES if result.has(sig)}
                   | {n for n in ("supervisor.mode", "plant.north", "plant.east", _IDX,
                                  "plant.sat_time_elevator", "plant.sat_time_rudder",
                                  "plant.sat_time_thrust") if result.has(n)})
    col = {n: j for j, n in enumerate(names)}
    ext = {k: np.nan for k, *_ in _EXTREMES}
    has_mode = "supervisor.mode" in col
    track = all(n in col for n in ("plant.north", "plant.east", _IDX)) and len(waypoints)
    wp = np.asarray(waypoints, dtype=float) if track else None
    start = None
    roll_hold, sq, cnt = 0.0, 0.0, 0
    carry, last = None, None
    for _a, t, block in result.chunks(names):
        for key, sig, fn, _d in _EXTREMES:
            if sig in col:
                ext[key] = fn(ext[key], fn.reduce(block[:, col[sig]]))
        if has_mode:
            tt, bb = _with_carry(carry, t, block[:, [col["supervisor.mode"]]])
            roll_hold += float(np.sum((bb[:-1, 0] == 1) * np.diff(tt)))
            carry = (t[-1:], block[-1:, [col["supervisor.mode"]]])
        if track:
            north, east = block[:, col["plant.north"]], block[:, col["plant.east"]]
            if start is None:
                start = np.array([north[0], east[0]])
            s2, c2 = _cross_track_sums(north, east, block[:, col[_IDX]], wp, start)
            sq, cnt = sq + s2, cnt + c2
        last = block[-1]
    n = result.n_rows
    sat = {}
    for name in ("elevator", "rudder", "thrust"):
        key = f"plant.sat_time_{name}"
        sat[name] = (_num(last[col[key]] / result.sim_time_s)
                     if key in col and last is not None and result.sim_time_s > 0 else None)
    out = {k: (_num(ext[k] * deg) if d else _num(ext[k])) if n else None
           for k, _s, _f, d in _EXTREMES}
    out.update({
        "cross_track_rms_m": _num(math.sqrt(sq / cnt)) if track and cnt else None,
        "roll_hold_time_s": roll_hold if has_mode and n > 1 else None,
        "saturation_fraction": sat,
    })
    return out


def mission_status(result: RunResult, wps: list[dict]) -> tuple[str, str]:
    """Mission-level status and reason from the run and the waypoint statuses."""
    if result.status != "complete":
        return result.status, result.reason
    missed = [w["index"] for w in wps if w["status"] == "missed"]
    pending = [w["index"] for w in wps if w["status"] == "pending"]
    if missed:
        return "failed", (f"waypoint(s) {missed} missed; {result.reason}")
    if pending:
        return "incomplete", (f"{result.reason} with {len(pending)} waypoint(s) pending "
                              f"{pending}")
    return "complete", result.reason


def summarize(result: RunResult, scenario_name: str,
              waypoints: Sequence[tuple[float, float]]) -> dict[str, Any]:
    wps = waypoint_statuses(result, waypoints)
    status, reason = mission_status(result, wps)
    return {
        "scenario": scenario_name,
        "status": status,
        "reason": reason,
        "sim_time_s": float(result.sim_time_s),
        "wall_time_s": float(result.wall_time_s),
        "waypoints": wps,
        "metrics": metrics(result, waypoints),
    }


def waypoint_count(wps: list[dict]) -> str:
    """"7 of 7 waypoints reached", "5 reached, 1 declared infeasible, of 7 waypoints"."""
    n = {k: sum(w["status"] == k for w in wps) for k in ("reached", "infeasible", "missed")}
    parts = [f"{n['reached']}" + (" of " + str(len(wps)) + " waypoints" if not
                                   (n["infeasible"] or n["missed"]) else "") + " reached"]
    if n["infeasible"]:
        parts.append(f"{n['infeasible']} declared infeasible")
    if n["missed"]:
        parts.append(f"{n['missed']} missed")
    if len(parts) > 1:
        parts.append(f"of {len(wps)} waypoints")
    return ", ".join(parts)


def never_active(wps: list[dict]) -> set[int]:
    """Waypoints the run never flew to: the pending ones after the first pending (active
    when the run ended); their closest approach is over the whole run, not a miss."""
    pending = [w["index"] for w in wps if w["status"] == "pending"]
    return set(pending[1:])


def _f(x, fmt: str = "{:.2f}") -> str:
    return "-" if x is None else fmt.format(x)


def summary_md(summary: dict[str, Any], plots: Sequence[str] = ()) -> str:
    """summary.md: what a person reads first in a result folder (Markdown)."""
    wps = summary["waypoints"]
    m = summary["metrics"]
    sat = m["saturation_fraction"]
    sim = summary["sim_time_s"]
    hold = m["roll_hold_time_s"]

    def pct(x):
        return "-" if x is None else f"{100 * x:.1f} %"

    lines = [f"# {summary['scenario']}: {summary['status'].upper()}", "",
             f"**{short_reason(summary['reason'])}**; {waypoint_count(wps)}.", "",
             f"Simulated {sim:.2f} s in {summary['wall_time_s']:.2f} s of wall time (the "
             "co-simulation: FMU loading, initialisation and the steps). Every signal is in "
             "`timeseries.csv` (header `role.variable [unit]`), these figures in "
             "`summary.json`.", "",
             "| waypoint | north [m] | east [m] | status | time [s] | closest approach [m] |",
             "|---|---|---|---|---|---|"]
    skip = never_active(wps)
    for w in wps:
        closest = ("not flown to" if w["index"] in skip
                   else _f(w["closest_approach_m"]))
        lines.append(f"| {w['index']} | {w['north']:.1f} | {w['east']:.1f} | {w['status']} | "
                     f"{_f(w['time_s'])} | {closest} |")
    lines += ["", "Closest approach: the least distance from the true position while the "
              "waypoint was active.", "",
              "| metric | value |", "|---|---|",
              f"| elevator | {_f(m['elevator_min_deg'])} .. {_f(m['elevator_max_deg'])} deg |",
              f"| rudder | {_f(m['rudder_min_deg'])} .. {_f(m['rudder_max_deg'])} deg |",
              f"| thrust, maximum | {_f(m['thrust_max_n'], '{:.3f}')} N |",
              f"| airspeed | {_f(m['airspeed_min'])} .. {_f(m['airspeed_max'])} m/s |",
              f"| altitude | {_f(m['altitude_min'])} .. {_f(m['altitude_max'])} m |",
              f"| cross-track error, RMS (distance from the active leg) | "
              f"{_f(m['cross_track_rms_m'])} m |",
              f"| time in roll-hold mode | {_f(hold)} s of {sim:.2f} s"
              + (f" ({100 * hold / sim:.0f} %)" if hold is not None and sim > 0 else "") + " |",
              f"| time at a limit: elevator / rudder / thrust | {pct(sat.get('elevator'))} / "
              f"{pct(sat.get('rudder'))} / {pct(sat.get('thrust'))} of the flight |", ""]
    if plots:
        lines += ["## Plots", ""]
        for p in plots:
            lines += [f"![{PLOT_TITLES.get(p, p)}]({p})", ""]
    return "\n".join(lines).rstrip() + "\n"


def write_csv(path: Path, result: RunResult) -> None:
    """timeseries.csv, written block by block (`RunResult.chunks`: a run of any length
    needs one block in memory); the bytes are those of one np.savetxt of every row."""
    header = ["time [s]"] + [f"{c} [{u or '-'}]"
                             for c, u in zip(result.columns, result.units, strict=True)]
    with open(path, "w", newline="") as f:
        f.write(",".join(header) + "\n")
        if hasattr(result, "chunks"):
            for _a, t, block in result.chunks():
                np.savetxt(f, np.column_stack([t, block]), delimiter=",", fmt="%.12g")
        elif len(result.time):  # plain columns (a campaign's time series)
            np.savetxt(f, np.column_stack([result.time, result.data]), delimiter=",",
                       fmt="%.12g")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_SIBLING = 14  # characters write_results adds to the folder's name for its temporaries


def check_out_dir(out_dir: Path) -> None:
    """Refuse an output path that is a file or a folder holding anything but a result.

    A run replaces its output folder as a whole; that must never delete a user's files.
    """
    from mavigc.fmi.errors import OutputPathError
    from mavigc.fmi.paths import check_dir_out

    # not a file, no file in the way above it, a name that fits with the temporary
    # siblings write_results makes (".<name>.tmp-XXXXXXXX", ".<name>.old-<pid>"), and a
    # parent we can write in
    out_dir = check_dir_out(out_dir, reserve=_SIBLING, replace=True)
    if not out_dir.exists():
        return
    foreign = sorted(p.name for p in out_dir.iterdir() if p.name not in RESULT_FILES)
    if foreign:
        raise OutputPathError(
            f"--out {out_dir}: the folder holds {foreign[0]!r}"
            + (f" and {len(foreign) - 1} more" if len(foreign) > 1 else "")
            + ", which is not a mav-igc result; choose another --out or empty it")


class ResultWriter:
    """A result folder being written (module doc): a temporary sibling
    ``.<name>.tmp-XXXXXXXX`` made now (with the parent folders it needs), filled by
    `finish`, then renamed over `out_dir`; `abort` removes it and those parents.

    `spool`: a file in the temporary folder for the run's rows (`RunOptions.spool`), so a
    run of any length streams its rows to the disk it is written to.
    An OSError while writing (a full disk) names the result file it was writing.
    """

    def __init__(self, out_dir: Path | str):
        self.out_dir = Path(out_dir)
        check_out_dir(self.out_dir)
        self._made = [p for p in reversed(self.out_dir.parents) if not p.exists()]
        try:
            self.out_dir.parent.mkdir(parents=True, exist_ok=True)
            self.tmp = Path(tempfile.mkdtemp(prefix=f".{self.out_dir.name}.tmp-",
                                             dir=self.out_dir.parent))
        except BaseException:
            remove_empty(self._made)
            raise
        os.chmod(self.tmp, 0o777 & ~_umask())  # mkdtemp makes it 0700; results are shared
        self.spool = str(self.tmp / ".rows.f64")
        self.plots_stopped = False  # stop_plots ended the plots early

    def _named(self, name: str):
        return _Writing(self.out_dir / name)

    def finish(self, result: RunResult, summary: dict[str, Any], plots: bool = True,
               context=None, console=None, stop_plots=None) -> list[str]:
        """Write every file, rename the folder into place; the plots written.

        console: a `mission.progress.Console` (what is being written, the plots as a
        stage). stop_plots: a callable, True when the plots should stop (an interrupt):
        those written are kept, the others skipped, and summary.md lists what is there.
        """
        tmp = self.tmp
        with self._named("timeseries.csv"):
            write_csv(tmp / "timeseries.csv", result)
        made: list[str] = []
        if plots and result.n_rows:
            made = self._plots(result, summary, context, console, stop_plots)
        with self._named("summary.md"):
            (tmp / "summary.md").write_text(summary_md(summary, made), encoding="utf-8")
        # summary.json last: a folder with a summary.json has all its files
        with self._named("summary.json"), open(tmp / "summary.json", "w") as f:
            json.dump(summary, f, indent=2, allow_nan=False)
            f.write("\n")
        Path(self.spool).unlink(missing_ok=True)
        old = None
        with self._named(""):
            if self.out_dir.exists():
                old = self.out_dir.with_name(f".{self.out_dir.name}.old-{os.getpid()}")
                os.replace(self.out_dir, old)
            os.replace(tmp, self.out_dir)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        return made

    def _plots(self, result, summary, context, console, stop_plots) -> list[str]:
        try:
            import matplotlib  # noqa: F401

            from mavigc.mission.plots import PLOT_FILES, make_plots
        except ImportError as exc:  # matplotlib is an extra
            log.warning("plots skipped: %s; the plots need the plots extra (pip install "
                        "'mav-igc[plots]'), --no-plots skips them", exc)
            return []
        n = len(PLOT_FILES)
        stage = console.stage("plots", total=n, unit="plot") if console is not None else None
        made: list[str] = []

        def after(path: Path) -> bool:
            made.append(path.name)
            if stage is not None:
                stage.advance(1)
            if stop_plots is not None and stop_plots() and len(made) < n:
                self.plots_stopped = True
                return False
            return True

        try:
            make_plots(self.tmp, result, summary, context, after_each=after)
        except OSError as exc:  # a full disk: the result is not written, never a summary
            name = Path(exc.filename).name if exc.filename else "plots"  # that lies
            raise _NamedWriteError(exc.errno, exc.strerror or str(exc),
                                   str(self.out_dir / name)) from None
        except Exception as exc:  # a bug in a view: keep the data, say so
            log.warning("plots failed: %s", exc)
        finally:
            if stage is not None:
                stage.finish(f"{len(made)} of {n} written" if len(made) < n else "")
                stage.close("done" if len(made) == n else "stopped")
        # only what is there, whole (a plot that raised half-way is not listed)
        return [m for m in made if (self.tmp / m).is_file()]

    def abort(self) -> None:
        shutil.rmtree(self.tmp, ignore_errors=True)
        remove_empty(self._made)


class _Writing:
    """Name the result file an OSError came from (the final name, not the temporary)."""

    def __init__(self, path: Path):
        self.path = path

    def __enter__(self):
        return self

    def __exit__(self, kind, exc, tb):
        if kind is not None and issubclass(kind, OSError) and not isinstance(
                exc, _NamedWriteError):
            raise _NamedWriteError(exc.errno, exc.strerror or str(exc), str(self.path))
        return False


class _NamedWriteError(OSError):
    """An OSError of writing a result, naming the result file (`ResultWriter`)."""


def write_results(out_dir: Path, result: RunResult, summary: dict[str, Any],
                  plots: bool = True, context=None) -> Path:
    """Write the folder atomically: temp sibling folder, then rename over `out_dir`.

    `out_dir` may only be missing, empty or an earlier result (`check_out_dir`).
    context: a `mission.plots.PlotContext` (waypoints, r_t, limits, ...) for the plots.
    """
    writer = ResultWriter(out_dir)
    try:
        writer.finish(result, summary, plots, context)
    except BaseException:
        writer.abort()
        raise
    return writer.out_dir


