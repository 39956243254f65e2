"""What the mission plots and summary.md show (issue 15): coincident waypoints share one
label, angles stay bounded (a crashed run spins psi through -3000 deg), the heading wraps
where it turns rather than on a leg, summary.md holds the outcome, the waypoint table with
units and links only the plots that exist."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from mavigc.cosim.result import short_reason
from mavigc.mission.plots import PlotContext, heading_cut, make_plots, waypoint_labels, wrap_deg
from mavigc.mission.results import summarize, summary_md
from test_master_results import WAYPOINTS, _result

RECTANGLE = [(80, 0), (80, 100), (80, 200), (-20, 200), (-20, 100), (-20, 0), (80, 0)]


def test_coincident_waypoints_share_one_label():
    statuses = [{"index": i, "status": "reached", "time_s": 10.0 * (i + 1)} for i in range(6)]
    statuses.append({"index": 6, "status": "pending", "time_s": None})
    labels = waypoint_labels(RECTANGLE, statuses)
    assert len(labels) == 6  # 7 waypoints, 6 positions
    first = next(lab for lab in labels if lab[:2] == (80.0, 0.0))
    assert first[2] == [0, 6] and first[3] == "0: 10.0 s\n6: pending"


def test_angles_are_wrapped_not_unbounded():
    x = np.array([-3000.0, -180.0, 0.0, 179.9, 180.0, 385.0])
    w = wrap_deg(x)
    assert np.all((w >= -180.0) & (w < 180.0))
    assert np.allclose(np.cos(np.deg2rad(w - x)), 1.0)  # the same angle
    assert np.allclose(wrap_deg([385.0, -10.0], 0.0), [25.0, 350.0])


def test_heading_cut_is_north_unless_the_heading_dwells_there():
    circuit = np.concatenate([np.full(100, 2.0), np.linspace(2, 358, 200), np.full(100, 358)])
    assert heading_cut(circuit) == 0.0  # a compass: one wrap, in the turn
    dither = 3.0 * np.sin(np.linspace(0, 40 * np.pi, 2000))  # a leg flown due north
    cut = heading_cut(dither)
    assert cut != 0.0
    assert np.sum(np.abs(np.diff(wrap_deg(dither, cut))) > 180) == 0


def test_short_reason_drops_the_signal_the_engine_appends():
    assert short_reason("all waypoints done at t=93.02 s (supervisor.mission_complete = 1)"
                        ) == "all waypoints done at t = 93.02 s"
    assert short_reason("ground contact (h <= 0 m) at t=68.4 s (plant.h = -0.0537923)"
                        ) == "ground contact (h <= 0 m) at t = 68.4 s"


def test_summary_md_outcome_table_units_and_the_plots_that_exist():
    s = summarize(_result(), "toy", WAYPOINTS)
    md = summary_md(s, ["xy.png", "altitude.png"])
    assert md.startswith("# toy: INCOMPLETE\n")
    assert "| waypoint | north [m] | east [m] | status | time [s] | closest approach [m] |" in md
    assert "| 0 | 0.0 | 40.0 | reached | 5.00 | 1.00 |" in md
    assert "| 2 | 0.0 | 120.0 | pending | - | 24.02 |" in md  # active at the end: flown to
    assert "| elevator | -15.00 .. -15.00 deg |" in md
    assert "| time at a limit: elevator / rudder / thrust |" in md and "25.0 %" in md
    assert "![ground track](xy.png)" in md and "![altitude](altitude.png)" in md
    assert "states.png" not in md and "inputs.png" in summary_md(s, ["inputs.png"])
    assert "## Plots" not in summary_md(s, [])


@pytest.mark.parametrize("status", ["complete", "failed"])
def test_plots_of_a_run_with_a_runaway_heading(tmp_path, status):
    """A crashed run's psi runs to -3000 deg: the plots are still drawn (bounded axes)."""
    r = _result(status, "ground contact (h <= 0 m) at t=12 s (plant.h = -0.01)")
    n = len(r.time)
    extra = {"plant.psi": np.deg2rad(np.linspace(0, -3000, n)),
             "plant.phi": np.deg2rad(np.linspace(0, -1500, n)), "plant.theta": 0.2 + 0 * r.time,
             "plant.p": 0 * r.time, "plant.q": 0 * r.time, "plant.r": 0 * r.time,
             "supervisor.rho": 0.1 + 0 * r.time, "supervisor.miss_distance": 0 * r.time,
             "supervisor.phi_ref": 0 * r.time}
    r = replace(r, columns=[*r.columns, *extra], units=[*r.units, *["-"] * len(extra)],
                data=np.column_stack([r.data, *extra.values()]))
    s = summarize(r, "toy", WAYPOINTS)
    made = make_plots(tmp_path, r, s, PlotContext(waypoints=WAYPOINTS, r_t=10.0, h_ref=20.0,
                                                  min_altitude=0.0))
    assert sorted(p.name for p in made) == ["altitude.png", "inputs.png", "miss_rho.png",
                                            "states.png", "xy.png"]
    assert all(p.stat().st_size > 10_000 for p in made)
