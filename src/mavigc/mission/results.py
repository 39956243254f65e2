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

__all__ = ["waypoint_statuses", "metrics", "mission_status", "summarize", "write_csv",
           "write_results", "check_out_dir", "summary_md", "waypoint_count",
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


def _sig(result: RunResult, name: str) -> np.ndarray | None:
    return result.signal(name) if result.has(name) and len(result.time) else None


def _num(x: float) -> float | None:
    """JSON-safe float: NaN/inf -> None."""
    return float(x) if x is not None and math.isfinite(float(x)) else None


def waypoint_statuses(result: RunResult,
                      waypoints: Sequence[tuple[float, float]]) -> list[dict[str, Any]]:
    t = result.time
    out = [{"index": i, "north": float(wn), "east": float(we), "status": "pending",
            "time_s": None, "closest_approach_m": None} for i, (wn, we) in enumerate(waypoints)]
    idx = _sig(result, "supervisor.waypoint_index")
    north, east = _sig(result, "plant.north"), _sig(result, "plant.east")
    counters = [(_sig(result, "supervisor." + c), label) for c, label in _EVENTS]
    if idx is not None and all(c is not None for c, _ in counters):
        _attribute_events(out, t, idx.astype(int), counters)
    if north is not None and east is not None:
        for i, (wn, we) in enumerate(waypoints):
            d = np.hypot(north - wn, east - we)
            mask = None
            if idx is not None:
                mask = idx.astype(int) == i
                ev = out[i]["time_s"]
                if ev is not None:
                    mask |= t == ev
            sel = d[mask] if mask is not None and mask.any() else d
            out[i]["closest_approach_m"] = _num(np.nanmin(sel)) if len(sel) else None
    return out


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


def _cross_track_rms(result: RunResult, waypoints) -> float:
    north, east = _sig(result, "plant.north"), _sig(result, "plant.east")
    idx = _sig(result, "supervisor.waypoint_index")
    if north is None or east is None or idx is None or not len(waypoints):
        return math.nan
    wp = np.asarray(waypoints, dtype=float)
    i = np.clip(idx.astype(int), 0, len(wp) - 1)
    start = np.array([north[0], east[0]])
    a = np.where((i > 0)[:, None], wp[np.maximum(i - 1, 0)], start)  # segment start
    b = wp[i]  # segment end (active waypoint)
    p = np.column_stack([north, east])
    ab = b - a
    length = np.hypot(ab[:, 0], ab[:, 1])
    cross = np.abs(ab[:, 0] * (p[:, 1] - a[:, 1]) - ab[:, 1] * (p[:, 0] - a[:, 0]))
    dist = np.where(length > 1e-9, cross / np.maximum(length, 1e-9),
                    np.hypot(*(p - b).T))
    return float(np.sqrt(np.nanmean(dist ** 2)))


def metrics(result: RunResult, waypoints) -> dict[str, Any]:
    def ext(name, fn, scale=1.0):
        s = _sig(result, name)
        return _num(fn(s) * scale) if s is not None and len(s) else None

    deg = 180.0 / math.pi
    mode = _sig(result, "supervisor.mode")
    t = result.time
    roll_hold = None
    if mode is not None and len(t) > 1:
        roll_hold = float(np.sum((mode[:-1] == 1) * np.diff(t)))
    sat = {}
    for name in ("elevator", "rudder", "thrust"):
        s = _sig(result, f"plant.sat_time_{name}")
        sat[name] = (_num(s[-1] / result.sim_time_s)
                     if s is not None and result.sim_time_s > 0 else None)
    return {
        "elevator_min_deg": ext("plant.elevator", np.nanmin, deg),
        "elevator_max_deg": ext("plant.elevator", np.nanmax, deg),
        "rudder_min_deg": ext("plant.rudder", np.nanmin, deg),
        "rudder_max_deg": ext("plant.rudder", np.nanmax, deg),
        "thrust_max_n": ext("plant.thrust", np.nanmax),
        "airspeed_min": ext("plant.airspeed", np.nanmin),
        "airspeed_max": ext("plant.airspeed", np.nanmax),
        "altitude_min": ext("plant.h", np.nanmin),
        "altitude_max": ext("plant.h", np.nanmax),
        "cross_track_rms_m": _num(_cross_track_rms(result, waypoints)),
        "roll_hold_time_s": roll_hold,
        "saturation_fraction": sat,
    }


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
    header = ["time [s]"] + [f"{c} [{u or '-'}]"
                             for c, u in zip(result.columns, result.units, strict=True)]
    data = np.column_stack([result.time, result.data]) if len(result.time) else np.zeros(
        (0, len(header)))
    with open(path, "w", newline="") as f:
        f.write(",".join(header) + "\n")
        np.savetxt(f, data, delimiter=",", fmt="%.12g")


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


def write_results(out_dir: Path, result: RunResult, summary: dict[str, Any],
                  plots: bool = True, context=None) -> Path:
    """Write the folder atomically: temp sibling folder, then rename over `out_dir`.

    `out_dir` may only be missing, empty or an earlier result (`check_out_dir`).
    context: a `mission.plots.PlotContext` (waypoints, r_t, limits, ...) for the plots.
    """
    out_dir = Path(out_dir)
    check_out_dir(out_dir)
    made = [p for p in reversed(out_dir.parents) if not p.exists()]  # removed on failure
    try:
        out_dir.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.tmp-", dir=out_dir.parent))
    except BaseException:
        _remove_empty(made)
        raise
    os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes it 0700; results are for sharing
    try:
        write_csv(tmp / "timeseries.csv", result)
        made: list[str] = []
        if plots and len(result.time):
            try:
                from mavigc.mission.plots import make_plots

                made = [p.name for p in make_plots(tmp, result, summary, context)]
            except Exception as exc:  # plots are a view; never lose the data for them
                log.warning("plots failed: %s", exc)
        (tmp / "summary.md").write_text(summary_md(summary, made), encoding="utf-8")
        # summary.json last: a folder with a summary.json has all its files
        with open(tmp / "summary.json", "w") as f:
            json.dump(summary, f, indent=2, allow_nan=False)
            f.write("\n")
        old = None
        if out_dir.exists():
            old = out_dir.with_name(f".{out_dir.name}.old-{os.getpid()}")
            os.replace(out_dir, old)
        os.replace(tmp, out_dir)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        _remove_empty(made)
        raise
    return out_dir


def _remove_empty(folders: list[Path]) -> None:
    """Remove the folders a failed write created (deepest first), if still empty."""
    for p in reversed(folders):
        try:
            p.rmdir()
        except OSError:
            pass
