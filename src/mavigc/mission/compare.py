"""`mav-igc compare`: two or more controllers on the same missions and campaigns, paired.

Every comparison is a set of campaigns, each flown once per controller with only the
`[controller]` section changed (`campaign.spec.load_campaign(controller=...)`), so run i
of a campaign has the same dispersions, wind, turbulence and sensor-error seeds for every
controller: the rows pair by run index.

* the mission suite: the scenario files x the stepping schemes, as a campaign of its own
  (`suite.toml` written into the output folder, a grid over `system.scheme`);
* any campaign files given (wind, plant dispersion, turbulence, ...).

A packaged controller flies in process (runner "direct"), an FMU through the FMU master
(runner "fmu"): for our components both give the same flights bit for bit, so the mix is
fair. Each flight is `campaign.worker.run_task` (its row: outcome, waypoint statuses and
closest approaches, cross-track error against the leg lines, effort, saturation, airspeed).

Output folder: runs/<campaign>/<controller>/ (each a campaign folder, resumable),
table.csv (one row per campaign, run and controller), summary.json, summary.md and the
plots (`mission.compareplots`).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mavigc.mission.controllers import Choice
from mavigc.mission.stats import bootstrap_ci, sign_test, wilson

__all__ = ["METRICS", "Comparison", "paired", "run_comparison", "suite_campaign",
           "suite_waypoints", "table_rows"]

#: (column, what, unit, better): the per-run figures compared; better: "lower"/"higher"
METRICS = (
    ("time_s", "time to complete", "s", "lower"),
    ("cross_track_rms_m", "cross-track error RMS (leg lines)", "m", "lower"),
    ("cross_track_max_m", "cross-track error max", "m", "lower"),
    ("closest_worst_m", "worst closest approach of a waypoint", "m", "lower"),
    ("effort_elevator_rad_s", "elevator effort, integral of abs(u - u_trim)", "rad s",
     "lower"),
    ("effort_rudder_rad_s", "rudder effort, integral of abs(u - u_trim)", "rad s", "lower"),
    ("effort_thrust_n_s", "thrust effort, integral of abs(u - u_trim)", "N s", "lower"),
    ("saturation_s", "time with a command at its limit (sum of channels)", "s", "lower"),
    ("airspeed_min", "lowest airspeed", "m/s", "higher"),
    ("airspeed_max", "highest airspeed", "m/s", "lower"),
    ("stall_margin", "lowest airspeed above the stall speed", "m/s", "higher"),
)
_SCHEME = "system.scheme"


@dataclass(frozen=True)
class Comparison:
    """What one `mav-igc compare` flies: the controllers and the campaign files."""

    choices: tuple[Choice, ...]
    campaigns: tuple[Path, ...]  # the suite's written campaign first, if any
    out: Path
    runs: int | None = None  # the first N runs of each given campaign (not the suite)


def suite_campaign(scenarios: Sequence[Path], schemes: Sequence[str], out: Path) -> Path:
    """Write the mission suite as a campaign file (`out`/suite.toml): every scenario under
    every scheme, once (a grid); return its path."""
    names = ", ".join(json.dumps(str(Path(s).resolve())) for s in scenarios)
    text = ("# The mission suite of a comparison (mav-igc compare): every scenario x every\n"
            "# stepping scheme, one run each.\n"
            'name = "suite"\n'
            'description = "the mission suite x the stepping schemes"\n'
            f"scenarios = [{names}]\n"
            f"runs = {len(scenarios) * len(schemes)}\n"
            "seed = 0\n"
            "timeout = 900.0\n\n"
            "[dispersions]\n"
            f'"{_SCHEME}" = {{ dist = "grid", values = {json.dumps(list(schemes))} }}\n\n'
            "[output]\nplots = false\ntrack_period = 0.5\n")
    path = out / "suite.toml"
    out.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def suite_waypoints(scenarios: Sequence[Path]) -> dict[str, list]:
    """scenario name -> its waypoints (north, east) [m] (for the ground-track plots)."""
    from mavigc.mission.scenario import load_scenario

    out = {}
    for p in scenarios:
        s = load_scenario(p, check_fmus=False)
        out[s.name] = [list(w) for w in s.waypoints]
    return out


def run_comparison(cmp: Comparison, *, workers=None, scheduler=None, resume=False,
                   console=None) -> dict[str, dict[str, list[dict]]]:
    """Fly every campaign with every controller; campaign -> controller label -> rows."""
    from mavigc.mission.campaign.execute import run_campaign
    from mavigc.mission.campaign.spec import load_campaign
    from mavigc.mission.campaign.store import read_rows

    out: dict[str, dict[str, list[dict]]] = {}
    for path in cmp.campaigns:
        for choice in cmp.choices:
            camp = load_campaign(path, runner=None if choice.direct else "fmu",
                                 controller=choice.section)
            if cmp.runs is not None and camp.name != "suite" and cmp.runs != camp.runs:
                camp = camp.with_runs(cmp.runs)
            folder = cmp.out / "runs" / camp.name / choice.label
            res = run_campaign(camp, folder, workers=workers, scheduler=scheduler,
                               resume=resume, plots=False, console=console)
            if res.interrupted:
                raise KeyboardInterrupt
            out.setdefault(camp.name, {})[choice.label] = sorted(
                read_rows(folder / "runs.jsonl", keep_track=True), key=lambda r: r["index"])
    return out


# ------------------------------------------------------------------ one row, flattened
def _figures(row: dict, stall_speed: float) -> dict[str, Any]:
    m = row.get("metrics") or {}
    closest = [w.get("closest_approach_m") for w in row.get("waypoints", [])]
    closest = [c for c in closest if c is not None]
    sim = row.get("sim_time_s") or 0.0
    sat = [m.get(f"saturation_{c}") for c in ("elevator", "rudder", "thrust")]
    amin = m.get("airspeed_min")
    return {
        "time_s": row.get("time_to_complete_s"),
        "cross_track_rms_m": m.get("cross_track_rms_m"),
        "cross_track_max_m": m.get("cross_track_max_m"),
        "closest_worst_m": max(closest) if closest else None,
        "effort_elevator_rad_s": m.get("effort_elevator_rad_s"),
        "effort_rudder_rad_s": m.get("effort_rudder_rad_s"),
        "effort_thrust_n_s": m.get("effort_thrust_n_s"),
        "saturation_s": (sum(s * sim for s in sat) if all(s is not None for s in sat)
                         else None),
        "airspeed_min": amin,
        "airspeed_max": m.get("airspeed_max"),
        "stall_margin": None if amin is None else amin - stall_speed,
    }


def _outcome(row: dict) -> str:
    """complete (every waypoint reached) | complete, k skipped | the run's status."""
    if row.get("status") != "complete":
        return row.get("status", "error")
    k = row.get("n_infeasible", 0) or 0
    return "complete" if not k else f"complete, {k} skipped"


def table_rows(runs: dict[str, dict[str, list[dict]]], stall_speed: float) -> list[dict]:
    """One flat row per campaign, run index and controller (table.csv)."""
    out = []
    for camp, by in runs.items():
        for label, rows in by.items():
            for r in rows:
                out.append({"campaign": camp, "index": r["index"], "scenario": r["scenario"],
                            "scheme": r.get(_SCHEME, ""), "controller": label,
                            "status": r.get("status"), "outcome": _outcome(r),
                            "reason": r.get("reason", ""), "n_reached": r.get("n_reached"),
                            "n_skipped": r.get("n_infeasible"),
                            "n_missed": r.get("n_missed"), **_figures(r, stall_speed)})
    return out


def table_csv(rows: list[dict]) -> str:
    if not rows:
        return ""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if v is None else repr(v) if isinstance(v, float) else v)
                    for k, v in r.items()})
    return buf.getvalue()


# ------------------------------------------------------------------ statistics
def _rate(k: int, n: int) -> dict[str, Any]:
    lo, hi = wilson(k, n)
    return {"k": k, "n": n, "rate": k / n if n else None, "ci95": [lo, hi]}


def _median(v: list[float]) -> float | None:
    v = sorted(x for x in v if x is not None and math.isfinite(x))
    if not v:
        return None
    mid = len(v) // 2
    return v[mid] if len(v) % 2 else 0.5 * (v[mid - 1] + v[mid])


def controller_summary(rows: list[dict]) -> dict[str, Any]:
    """Success (complete; complete with every waypoint reached) with Wilson intervals, and
    the median of each figure over the complete runs."""
    n = len(rows)
    complete = [r for r in rows if r["status"] == "complete"]
    whole = [r for r in complete if not r["n_skipped"]]
    return {"runs": n, "complete": _rate(len(complete), n),
            "all_reached": _rate(len(whole), n),
            "median": {m: _median([r[m] for r in complete]) for m, *_ in METRICS}}


def paired(ref: list[dict], other: list[dict]) -> dict[str, Any]:
    """`other` against `ref`, run by run (same index): the discordant outcomes with their
    exact sign test (McNemar's), and for each figure over the runs both completed the
    median difference (other - ref), its bootstrap 95 % interval and the sign test."""
    by = {r["index"]: r for r in ref}
    pairs = [(by[o["index"]], o) for o in other if o["index"] in by]
    ok = [(a, b) for a, b in pairs if a["status"] == "complete" and b["status"] == "complete"]
    only_ref = sum(a["status"] == "complete" and b["status"] != "complete" for a, b in pairs)
    only_other = sum(a["status"] != "complete" and b["status"] == "complete"
                     for a, b in pairs)
    out: dict[str, Any] = {"pairs": len(pairs), "both_complete": len(ok),
                           "only_reference_complete": only_ref,
                           "only_other_complete": only_other,
                           "outcome_sign_test": sign_test([1.0] * only_other
                                                          + [-1.0] * only_ref)}
    figs = {}
    for m, *_ in METRICS:
        d = [b[m] - a[m] for a, b in ok if a[m] is not None and b[m] is not None]
        lo, hi = bootstrap_ci(d)
        figs[m] = {"n": len(d), "median_difference": _median(d), "ci95": [lo, hi],
                   "sign_test": sign_test(d)}
    out["figures"] = figs
    return out


def summarize(runs: dict[str, dict[str, list[dict]]], stall_speed: float,
              labels: Sequence[str]) -> dict[str, Any]:
    """campaign -> {"controllers": label -> controller_summary, "paired": label ->
    paired(reference = labels[0], label)}."""
    rows = table_rows(runs, stall_speed)
    out: dict[str, Any] = {}
    for camp in runs:
        by = {lab: [r for r in rows if r["campaign"] == camp and r["controller"] == lab]
              for lab in labels}
        out[camp] = {"controllers": {lab: controller_summary(v) for lab, v in by.items()},
                     "paired": {lab: paired(by[labels[0]], by[lab]) for lab in labels[1:]}}
    return out


def write_json(path: Path, doc: Any) -> None:
    from mavigc.mission.campaign.store import write_atomic

    write_atomic(path, json.dumps(doc, indent=1, default=str) + "\n")
