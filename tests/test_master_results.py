"""Result summary from the supervisor's event outputs, metrics, and atomic writing.

References: hand-built time series (straight flight east at 8 m/s, events placed by
hand), so every expected number is computed here by inspection.
"""

import json

import numpy as np
import pytest

from mavigc.cosim.result import RunResult
from mavigc.mission.plots import PlotContext
from mavigc.mission.results import summarize, write_results

WAYPOINTS = [(0.0, 40.0), (0.0, 80.0), (0.0, 120.0)]
SCHEMA_TOP = {"scenario", "status", "reason", "sim_time_s", "wall_time_s", "waypoints",
              "metrics"}
SCHEMA_WP = {"index", "north", "east", "status", "time_s", "closest_approach_m"}
SCHEMA_METRICS = {"elevator_min_deg", "elevator_max_deg", "rudder_min_deg", "rudder_max_deg",
                  "thrust_max_n", "airspeed_min", "airspeed_max", "altitude_min",
                  "altitude_max", "cross_track_rms_m", "roll_hold_time_s",
                  "saturation_fraction"}


def _result(status="complete", reason="duration 12 s reached"):
    t = np.arange(0, 601) * 0.02  # 12 s at 0.02 s
    east = 8.0 * t  # straight east at 8 m/s along north = 1 m (1 m cross-track)
    north = np.ones_like(t)
    idx = np.zeros_like(t)
    reached = np.zeros_like(t)
    infeasible = np.zeros_like(t)
    idx[t >= 5.0] = 1  # wp 0 reached at 5.0 s
    reached[t >= 5.0] = 1
    idx[t >= 7.0] = 2  # wp 1 declared infeasible at 7.0 s
    infeasible[t >= 7.0] = 1
    mode = (t < 1.4).astype(float)  # roll-hold for 1.4 s
    cols = {
        "plant.north": north, "plant.east": east, "plant.h": 20.0 + 0 * t,
        "plant.airspeed": 8.0 + 0.1 * np.sin(t), "plant.elevator": np.deg2rad(-15.0) + 0 * t,
        "plant.rudder": np.deg2rad(np.linspace(-5, 7, len(t))), "plant.thrust": 0.231 + 0 * t,
        "plant.sat_time_elevator": 0 * t, "plant.sat_time_rudder": 0 * t,
        "plant.sat_time_thrust": np.where(t > 9, t - 9, 0.0),
        "supervisor.waypoint_index": idx, "supervisor.n_reached": reached,
        "supervisor.n_infeasible": infeasible, "supervisor.n_missed": 0 * t,
        "supervisor.mode": mode,
    }
    return RunResult(status=status, reason=reason, stop_signal=None, time=t,
                     columns=list(cols), units=["m"] * len(cols),
                     data=np.column_stack(list(cols.values())), wall_time_s=0.5)


def test_summary_schema_and_waypoint_statuses_from_events():
    s = summarize(_result(), "toy", WAYPOINTS)
    assert set(s) == SCHEMA_TOP
    assert all(set(w) == SCHEMA_WP for w in s["waypoints"])
    assert set(s["metrics"]) == SCHEMA_METRICS
    assert set(s["metrics"]["saturation_fraction"]) == {"elevator", "rudder", "thrust"}
    wp = s["waypoints"]
    assert [w["status"] for w in wp] == ["reached", "infeasible", "pending"]
    assert wp[0]["time_s"] == pytest.approx(5.0) and wp[1]["time_s"] == pytest.approx(7.0)
    assert wp[2]["time_s"] is None
    # closest approach while active: wp 0 (0, 40) passed abeam at 1 m north
    assert wp[0]["closest_approach_m"] == pytest.approx(1.0)
    assert s["status"] == "incomplete" and "1 waypoint(s) pending [2]" in s["reason"]
    m = s["metrics"]
    assert m["elevator_min_deg"] == pytest.approx(-15.0)
    assert m["rudder_min_deg"] == pytest.approx(-5.0) and m["rudder_max_deg"] == pytest.approx(7)
    assert m["thrust_max_n"] == pytest.approx(0.231)
    assert m["altitude_min"] == 20.0 and m["altitude_max"] == 20.0
    # before wp 0 the segment runs from the start (1, 0) to (0, 40): distance e/sqrt(1601);
    # afterwards the segments lie on north = 0, 1 m from the path
    t = np.arange(0, 601) * 0.02
    d = np.where(t < 5.0, 8.0 * t / np.sqrt(1601.0), 1.0)
    assert m["cross_track_rms_m"] == pytest.approx(np.sqrt(np.mean(d**2)), rel=1e-9)
    assert m["roll_hold_time_s"] == pytest.approx(1.4)
    assert m["saturation_fraction"]["thrust"] == pytest.approx(3.0 / 12.0)
    json.dumps(s, allow_nan=False)


def test_all_done_is_complete_and_failures_keep_their_reason():
    r = _result()
    r.data[:, r.columns.index("supervisor.n_reached")][r.time >= 11.0] = 2
    s = summarize(r, "toy", WAYPOINTS)
    assert [w["status"] for w in s["waypoints"]] == ["reached", "infeasible", "reached"]
    assert s["status"] == "complete"
    s = summarize(_result("failed", "stall at t=3 s"), "toy", WAYPOINTS)
    assert s["status"] == "failed" and s["reason"] == "stall at t=3 s"


def test_results_are_written_atomically_over_an_old_result(tmp_path):
    out = tmp_path / "res"
    out.mkdir()
    (out / "summary.json").write_text("{}")  # an earlier result
    (out / "xy.png").write_text("old plot")
    r = _result()
    write_results(out, r, summarize(r, "toy", WAYPOINTS), plots=True,
                  context=PlotContext(waypoints=WAYPOINTS, r_t=10.0))
    names = sorted(p.name for p in out.iterdir())
    assert names == ["altitude.png", "inputs.png", "summary.json", "summary.md", "timeseries.csv",
                     "xy.png"]
    assert (out / "xy.png").read_bytes()[:4] == b"\x89PNG"  # replaced, not kept
    assert [p.name for p in tmp_path.iterdir()] == ["res"]
    header = (out / "timeseries.csv").read_text().splitlines()[0]
    assert header.startswith("time [s],plant.north [m],plant.east [m]")


def test_a_folder_with_other_files_is_never_replaced(tmp_path):
    """--out pointing at a user's folder must not delete its files (one-line error instead)."""
    from mavigc.fmi.errors import OutputPathError

    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("precious")
    r = _result()
    with pytest.raises(OutputPathError, match="thesis.tex"):
        write_results(out, r, summarize(r, "toy", WAYPOINTS), plots=False)
    assert (out / "thesis.tex").read_text() == "precious"
    f = tmp_path / "a_file"
    f.write_text("x")
    with pytest.raises(OutputPathError, match="is a file"):
        write_results(f, r, summarize(r, "toy", WAYPOINTS), plots=False)
    assert f.read_text() == "x" and sorted(p.name for p in tmp_path.iterdir()) == ["a_file",
                                                                                   "mine"]


def test_results_folder_has_the_usual_permissions(tmp_path):
    """The temp-then-rename write must not leave mkdtemp's 0700 on the result folder."""
    import os
    import stat
    old = os.umask(0o022)
    try:
        r = _result()
        out = write_results(tmp_path / "res", r, summarize(r, "toy", WAYPOINTS), plots=False)
    finally:
        os.umask(old)
    assert stat.S_IMODE(out.stat().st_mode) == 0o755
    assert stat.S_IMODE((out / "summary.json").stat().st_mode) == 0o644
