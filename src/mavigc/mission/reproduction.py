"""The paper-vs-ours reproduction table, measured from mission results.

    python -m mavigc.mission.reproduction [--results DIR] [--markdown]

Reads `results/straight/` and `results/rectangle/` (written by `mav-igc run`) and
computes, from their `timeseries.csv` and `summary.json`, the quantities the paper
reports in its section V, beside the paper's values. Nothing is typed in by hand: every
"ours" figure is measured from the run.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

import numpy as np

__all__ = ["load_run", "straight_rows", "rectangle_rows", "main"]

_DEG = 180.0 / math.pi


def load_run(folder: Path) -> tuple[dict, dict[str, np.ndarray]]:
    """summary.json and the columns of timeseries.csv keyed by 'role.var' (no unit)."""
    summary = json.loads((folder / "summary.json").read_text())
    with (folder / "timeseries.csv").open() as f:
        reader = csv.reader(f)
        header = [h.split(" [")[0] for h in next(reader)]
        data = np.array([[float(v) for v in row] for row in reader])
    return summary, {h: data[:, i] for i, h in enumerate(header)}


def _first_roll_hold(ts) -> tuple[float, float, float]:
    """End time [s] of the initial roll-hold episode, the peak |phi| [deg] during it, and
    the peak |phi| [deg] in the 2 s after it (the transition to IGC)."""
    t, mode, phi = ts["time"], ts["supervisor.mode"], ts["plant.phi"]
    if mode[0] < 0.5:
        return 0.0, float("nan"), float("nan")
    end = t[np.argmax(mode < 0.5)] if np.any(mode < 0.5) else t[-1]
    during = np.abs(phi[t <= end]) * _DEG
    after = np.abs(phi[(t > end) & (t <= end + 2.0)]) * _DEG
    return float(end), float(np.max(during)), float(np.max(after, initial=0.0))


def _settled_time(ts, rho_deg: float = 5.0, d_m: float = 2.0, hold_s: float = 5.0) -> float:
    """First time [s] from which |rho| < rho_deg and |d| < d_m hold for hold_s seconds
    (the MAV "aligned"; later waypoint switches re-excite d and rho by construction)."""
    t = ts["time"]
    ok = (np.abs(ts["supervisor.rho"]) * _DEG < rho_deg) & (
        np.abs(ts["supervisor.miss_distance"]) < d_m)
    start = None
    for k in range(len(t)):
        if not ok[k]:
            start = None
        elif start is None:
            start = k
        elif t[k] - t[start] >= hold_s:
            return float(t[start])
    return float("nan")


def straight_rows(summary, ts) -> list[tuple[str, str, str, str]]:
    m = summary["metrics"]
    end, phi_peak, phi_after = _first_roll_hold(ts)
    settle = _settled_time(ts)
    wps = summary["waypoints"]
    reached = sum(w["status"] == "reached" for w in wps)
    return [
        ("initial roll-hold ends", "about 1.4 s", f"{end:.2f} s", _verdict(abs(end - 1.4) <= 0.5)),
        ("bank in the initial roll-hold", "goes to 10 deg",
         f"peak {phi_peak:.1f} deg (then {phi_after:.1f} deg in the 2 s after)",
         _verdict(abs(phi_peak - 10.0) <= 3.0)),
        ("rho, d near zero (abs(rho) < 5 deg, abs(d) < 2 m for 5 s) from", "about 25 s",
         f"{settle:.1f} s", _verdict(settle <= 30.0)),
        ("elevator", "within -16 deg", f"{m['elevator_min_deg']:.1f} .. "
         f"{m['elevator_max_deg']:.1f} deg", _verdict(m["elevator_min_deg"] >= -16.0)),
        ("rudder", "within 8 deg", f"{m['rudder_min_deg']:.1f} .. {m['rudder_max_deg']:.1f} deg",
         _verdict(max(abs(m["rudder_min_deg"]), abs(m["rudder_max_deg"])) <= 8.0)),
        ("airspeed", "7.7 .. 8.2 m/s", f"{m['airspeed_min']:.2f} .. {m['airspeed_max']:.2f} m/s",
         _verdict(m["airspeed_min"] >= 7.7 and m["airspeed_max"] <= 8.2)),
        ("waypoints reached", "all", f"{reached} of {len(wps)}", _verdict(reached == len(wps))),
    ]


def rectangle_rows(summary, ts) -> list[tuple[str, str, str, str]]:
    m = summary["metrics"]
    wps = summary["waypoints"]
    reached = sum(w["status"] == "reached" for w in wps)
    va = ts["plant.airspeed"]
    inside = float(np.mean((va >= 7.0) & (va <= 8.5)))
    d_at_reach = []
    for w in wps:
        if w["time_s"] is not None:
            k = int(np.argmin(np.abs(ts["time"] - w["time_s"]))) - 1
            d_at_reach.append(abs(ts["supervisor.miss_distance"][max(k, 0)]))
    return [
        ("waypoints reached", "every one", f"{reached} of {len(wps)}",
         _verdict(reached == len(wps))),
        ("d, rho at each switch", "oscillate, go to zero on approach",
         f"abs(d) just before each switch: max {max(d_at_reach, default=float('nan')):.1f} m",
         "see plots"),
        ("airspeed", "mostly 7 .. 8.5 m/s", f"{m['airspeed_min']:.2f} .. {m['airspeed_max']:.2f}"
         f" m/s; {100 * inside:.0f} % of the time in 7 .. 8.5", _verdict(inside >= 0.8)),
        ("elevator / rudder", "(not given)", f"{m['elevator_min_deg']:.1f} .. "
         f"{m['elevator_max_deg']:.1f} / {m['rudder_min_deg']:.1f} .. "
         f"{m['rudder_max_deg']:.1f} deg", ""),
        ("cross-track RMS", "(not given)", f"{m['cross_track_rms_m']:.2f} m", ""),
    ]


def _verdict(ok: bool) -> str:
    return "met" if ok else "**missed**"


def _table(title: str, rows) -> str:
    out = [f"### {title}", "", "| quantity | paper | ours | |", "|---|---|---|---|"]
    out += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mavigc.mission.reproduction", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--results", type=Path, default=Path("results"))
    args = ap.parse_args(argv)
    parts = []
    for name, rows in (("straight", straight_rows), ("rectangle", rectangle_rows)):
        folder = args.results / name
        if not (folder / "summary.json").exists():
            print(f"{folder}: no results; run `mav-igc run scenarios/{name}.toml` first",
                  file=sys.stderr)
            return 2
        summary, ts = load_run(folder)
        parts.append(_table(f"{name} (status: {summary['status']}, "
                            f"{summary['sim_time_s']:.1f} s simulated)", rows(summary, ts)))
    try:
        print("\n".join(parts))
    except BrokenPipeError:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
