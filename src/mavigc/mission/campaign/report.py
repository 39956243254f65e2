"""A campaign's table, summary (JSON and Markdown) and plots, from its runs.jsonl.

table.csv: one row per finished run, sorted by index; columns: index, scenario, the
dispersed values (and the wind components they give), status, reason, sim_time_s,
time_to_complete_s, the waypoint counts, per waypoint ``wp<i>_status``,
``wp<i>_closest_m``, ``wp<i>_time_s``, then the metrics (`worker.METRICS`). Numbers are
written as Python's shortest round-trip repr; no wall times: equal campaign files and
seeds give byte-equal tables, whatever ran them.

summary.json: success (complete runs / finished runs, with the 95 % Wilson score
interval), success by each categorical dispersion and scenario, percentiles of every
metric over the finished runs that have it, closest approach per waypoint, time to
complete (complete runs), the failure reasons grouped, and "timing" (the only part that
depends on the machine).
"""

from __future__ import annotations

import csv
import io
import json
import re
from collections import Counter
from pathlib import Path
from typing import Any

from mavigc.mission.campaign.spec import Campaign
from mavigc.mission.campaign.store import read_rows, write_atomic
from mavigc.mission.campaign.worker import METRICS
from mavigc.mission.stats import percentiles, wilson

__all__ = ["write_report", "table_columns"]


def _complete(r: dict) -> bool:
    return r["status"] == "complete"


def _all_reached(r: dict) -> bool:
    """Complete with no waypoint skipped as infeasible."""
    return r["status"] == "complete" and not r.get("n_infeasible")


def _rate(rows, ok=_complete) -> dict[str, Any]:
    n = len(rows)
    k = sum(1 for r in rows if ok(r))
    lo, hi = wilson(k, n)
    return {"runs": n, "complete": k, "rate": (k / n) if n else None, "ci95": [lo, hi]}


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def table_columns(campaign: Campaign, rows: list[dict]) -> list[str]:
    n_wp = max([s.n_waypoints for s in campaign.scenarios] + [len(r["waypoints"]) for r in rows])
    cols = ["index", "scenario", *campaign.columns(), "status", "reason", "sim_time_s",
            "time_to_complete_s", "n_reached", "n_missed", "n_infeasible", "n_pending"]
    for i in range(n_wp):
        cols += [f"wp{i}_status", f"wp{i}_closest_m", f"wp{i}_time_s"]
    return cols + list(METRICS)


def _flat(row: dict, n_wp: int) -> dict[str, Any]:
    out = {k: v for k, v in row.items() if k not in ("waypoints", "metrics", "track",
                                                      "wall_time_s")}
    for i in range(n_wp):
        w = row["waypoints"][i] if i < len(row["waypoints"]) else {}
        out[f"wp{i}_status"] = w.get("status")
        out[f"wp{i}_closest_m"] = w.get("closest_approach_m")
        out[f"wp{i}_time_s"] = w.get("time_s")
    out.update(row["metrics"])
    return out


def table_csv(campaign: Campaign, rows: list[dict]) -> str:
    cols = table_columns(campaign, rows)
    n_wp = sum(1 for c in cols if c.endswith("_closest_m"))
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in sorted(rows, key=lambda r: r["index"]):
        flat = _flat(r, n_wp)
        w.writerow([_fmt(flat.get(c)) for c in cols])
    return buf.getvalue()


def _reason_group(reason: str) -> str:
    r = re.sub(r"\(.*?=.*?\)", "", reason or "")
    r = re.sub(r"[-+]?\d+(\.\d+)?(e[-+]?\d+)?", "#", r)
    return re.sub(r"\s+", " ", r).strip()[:160]


def summarize_rows(campaign: Campaign, rows: list[dict]) -> dict[str, Any]:
    rows = sorted(rows, key=lambda r: r["index"])
    counts = Counter(r["status"] for r in rows)
    by: dict[str, list] = {}
    cats = [d.column for d in campaign.dispersions
            if d.dist.kind in ("grid", "choice") or (d.dist.kind == "constant" and
                                                     isinstance(d.dist.args["value"], str))]
    if len(campaign.scenarios) > 1:
        cats = ["scenario", *cats]
    for col in cats:
        values = list(dict.fromkeys(r.get(col) for r in rows))
        by[col] = [{"value": v, **_rate([r for r in rows if r.get(col) == v])}
                   for v in values]
    metrics = {m: percentiles(r["metrics"].get(m) for r in rows) for m in METRICS}
    wps: dict[str, list] = {}
    for s in campaign.scenarios:
        mine = [r for r in rows if r["scenario"] == s.label]
        wps[s.label] = [{"index": i,
                         "reached": sum(1 for r in mine if len(r["waypoints"]) > i
                                        and r["waypoints"][i]["status"] == "reached"),
                         "runs": len(mine),
                         "closest_approach_m": percentiles(
                             r["waypoints"][i]["closest_approach_m"] for r in mine
                             if len(r["waypoints"]) > i)}
                        for i in range(s.n_waypoints)]
    bad = [r for r in rows if r["status"] != "complete"]
    groups = Counter((r["status"], _reason_group(r["reason"])) for r in bad)
    return {
        "campaign": campaign.name, "description": campaign.description,
        "file": str(campaign.path), "seed": campaign.seed, "runner": campaign.runner,
        "runs": campaign.runs, "finished": len(rows),
        "scenarios": [s.label for s in campaign.scenarios],
        "dispersions": {d.column: d.dist.describe() for d in campaign.dispersions},
        "status_counts": {s: counts.get(s, 0) for s in
                          ("complete", "incomplete", "failed", "error", "crashed", "timeout")},
        "success": {**_rate(rows), "method": "Wilson score interval, 95 %"},
        "all_reached": {**_rate(rows, _all_reached),
                        "what": "complete with every waypoint reached (none skipped)"},
        "success_by": by,
        "metrics": metrics,
        "time_to_complete_s": percentiles(r["time_to_complete_s"] for r in rows),
        "waypoints": wps,
        "failures": {
            "by_reason": [{"status": s, "reason": g, "count": c}
                          for (s, g), c in groups.most_common(20)],
            "first": [{"index": r["index"], "status": r["status"], "reason": r["reason"]}
                      for r in bad[:10]]},
    }


#: what each metric of summary.md is, with its unit (the JSON keys stay as they are)
METRIC_LABELS = {
    "cross_track_rms_m": "cross-track error, RMS [m]",
    "cross_track_max_m": "cross-track error, maximum [m]",
    "airspeed_min": "airspeed, least [m/s]", "airspeed_max": "airspeed, greatest [m/s]",
    "altitude_min": "altitude, least [m]", "altitude_max": "altitude, greatest [m]",
    "elevator_min_deg": "elevator, least [deg]", "elevator_max_deg": "elevator, greatest [deg]",
    "rudder_min_deg": "rudder, least [deg]", "rudder_max_deg": "rudder, greatest [deg]",
    "thrust_max_n": "thrust, greatest [N]", "roll_hold_time_s": "time in roll-hold mode [s]",
    "effort_elevator_rms_deg": "elevator effort, RMS from trim [deg]",
    "effort_rudder_rms_deg": "rudder effort, RMS from trim [deg]",
    "effort_thrust_rms_n": "thrust effort, RMS from trim [N]",
    "saturation_elevator": "elevator at a limit [share of the flight, 0-1]",
    "saturation_rudder": "rudder at a limit [share of the flight, 0-1]",
    "saturation_thrust": "thrust at a limit [share of the flight, 0-1]",
    "time_to_complete_s": "time to complete [s] (complete runs)",
}


def _pct(v: float | None, scale: float = 1.0, digits: int = 2) -> str:
    return "-" if v is None else f"{v * scale:.{digits}f}"


def summary_md(s: dict[str, Any], plots: list[str]) -> str:
    ok = s["success"]
    lo, hi = ok["ci95"]
    lines = [f"# Campaign {s['campaign']}", "", *([s["description"], ""] if s["description"]
                                                   else []),
             f"{s['finished']} of {s['runs']} runs finished (seed {s['seed']}, runner "
             f"{s['runner']}; scenarios {', '.join(s['scenarios'])})."
             + (" **Interrupted**: `--resume` completes it." if s.get("interrupted") else ""),
             "",
             f"**Success (complete): {ok['complete']} / {ok['runs']} = "
             f"{_pct(ok['rate'], 100, 1)} %** (95 % Wilson interval {_pct(lo, 100, 1)}-"
             f"{_pct(hi, 100, 1)} %); **complete with every waypoint reached: "
             f"{s['all_reached']['complete']} / {s['all_reached']['runs']}** (the others "
             "skipped a waypoint as infeasible, Algorithm I's rule).", "",
             "| status | runs |", "|---|---|"]
    lines += [f"| {k} | {v} |" for k, v in s["status_counts"].items() if v]
    lines += ["", "Dispersions: " + "; ".join(f"`{k}` {v}" for k, v in
                                               s["dispersions"].items()), ""]
    for col, rows in s["success_by"].items():
        lines += [f"Success by `{col}`:", "", "| value | runs | complete | rate | 95 % CI |",
                  "|---|---|---|---|---|"]
        for r in rows:
            a, b = r["ci95"]
            lines.append(f"| {r['value']} | {r['runs']} | {r['complete']} | "
                         f"{_pct(r['rate'], 100, 1)} % | {_pct(a, 100, 1)}-{_pct(b, 100, 1)} % |")
        lines.append("")
    lines += ["| metric (over finished runs) | n | p50 | p95 | max |", "|---|---|---|---|---|"]
    show = ["cross_track_rms_m", "cross_track_max_m", "airspeed_min", "altitude_min",
            "effort_elevator_rms_deg", "effort_rudder_rms_deg", "effort_thrust_rms_n",
            "saturation_elevator", "saturation_rudder", "saturation_thrust"]
    for m in show:
        p = s["metrics"].get(m)
        if p:
            lines.append(f"| {METRIC_LABELS.get(m, m)} (`{m}`) | {p['n']} | {p['p50']:.3g} | "
                         f"{p['p95']:.3g} | {p['max']:.3g} |")
    t = s["time_to_complete_s"]
    if t:
        lines.append(f"| {METRIC_LABELS['time_to_complete_s']} (`time_to_complete_s`) | "
                     f"{t['n']} | {t['p50']:.3g} | {t['p95']:.3g} | {t['max']:.3g} |")
    lines.append("")
    for label, wps in s["waypoints"].items():
        lines += [f"Waypoints of `{label}` (closest approach [m]):", "",
                  "| waypoint | reached | p50 | p95 | max |", "|---|---|---|---|---|"]
        for w in wps:
            c = w["closest_approach_m"] or {}
            lines.append(f"| {w['index']} | {w['reached']} / {w['runs']} | "
                         f"{_pct(c.get('p50'))} | {_pct(c.get('p95'))} | {_pct(c.get('max'))} |")
        lines.append("")
    if s["failures"]["by_reason"]:
        lines += ["Failures by reason (numbers replaced by #):", "",
                  "| status | reason | runs |", "|---|---|---|"]
        lines += [f"| {f['status']} | {f['reason']} | {f['count']} |"
                  for f in s["failures"]["by_reason"][:10]]
        lines.append("")
    lines += [f"![{p}]({p})" for p in plots]
    return "\n".join(lines) + "\n"


def write_report(campaign: Campaign, out_dir: Path, interrupted: bool = False,
                 plots: bool = True, timing: dict | None = None) -> dict[str, Any]:
    """table.csv, summary.json, summary.md and the plots from out_dir/runs.jsonl."""
    rows = list(read_rows(out_dir / "runs.jsonl"))
    write_atomic(out_dir / "table.csv", table_csv(campaign, rows))
    summary = summarize_rows(campaign, rows)
    summary["interrupted"] = bool(interrupted) or len(rows) < campaign.runs
    walls = [r.get("wall_time_s") for r in rows if r.get("wall_time_s") is not None]
    summary["timing"] = {**(timing or {}), "run_wall_time_s": percentiles(walls)}
    made: list[str] = []
    if plots and rows:
        import logging

        from mavigc.mission.campaign.plots import make_plots

        try:
            made = make_plots(campaign, out_dir, rows)
        except OSError:
            raise  # a full disk: named by the caller, never a summary linking missing plots
        except ImportError as exc:  # matplotlib is an extra
            logging.getLogger(__name__).warning(
                "campaign plots skipped: %s; the plots need the plots extra (pip install "
                "'mav-igc[plots]'), --no-plots skips them", exc)
        except Exception as exc:  # plots are a view; never lose the data for them
            logging.getLogger(__name__).warning("campaign plots failed: %s", exc)
    write_atomic(out_dir / "summary.json", json.dumps(summary, indent=2, allow_nan=False)
                  + "\n")
    write_atomic(out_dir / "summary.md", summary_md(summary, made))
    return summary
