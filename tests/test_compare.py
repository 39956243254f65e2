"""`mav-igc compare` (issue 19): paired runs of two or more controllers, and the report.

References: the statistics against scipy (an independent solver: scipy.stats.binomtest
for the exact sign test, a percentile bootstrap by hand); the pairing by construction
(every controller flies the same campaign plan: the same dispersed values per run index).
"""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from mavigc.mission.compare import paired
from mavigc.mission.controllers import ControllerSpecError, parse_choice
from mavigc.mission.stats import bootstrap_ci, sign_test

ROOT = Path(__file__).resolve().parents[1]
MAV = [sys.executable, "-m", "mavigc.mission.cli"]


@pytest.mark.parametrize("pos, neg", [(0, 0), (3, 1), (10, 0), (7, 12), (0, 25)])
def test_sign_test_is_scipys_exact_binomial(pos, neg):
    scipy_stats = pytest.importorskip("scipy.stats")
    got = sign_test([1.0] * pos + [-1.0] * neg + [0.0, None])
    assert (got["positive"], got["negative"]) == (pos, neg)
    if pos + neg == 0:
        assert got["p"] is None
    else:
        want = scipy_stats.binomtest(min(pos, neg), pos + neg, 0.5).pvalue
        assert math.isclose(got["p"], want, rel_tol=1e-12)


def test_bootstrap_interval_is_reproducible_and_brackets_the_median():
    v = [0.3, -1.2, 2.5, 0.9, 1.1, -0.4, 0.8, 1.6, 0.2, 0.7]
    lo, hi = bootstrap_ci(v)
    assert (lo, hi) == bootstrap_ci(v)  # a fixed seed: the same report twice
    assert lo <= sorted(v)[4] <= hi and lo < hi
    assert bootstrap_ci([1.0]) == (None, None)


def test_pairs_are_by_run_index_and_outcomes_are_counted_apart():
    def row(i, status, rms):
        return {"index": i, "status": status, "time_s": 10.0, "cross_track_rms_m": rms,
                **{m: 1.0 for m in ("cross_track_max_m", "closest_worst_m",
                                    "effort_elevator_rad_s", "effort_rudder_rad_s",
                                    "effort_thrust_n_s", "saturation_s", "airspeed_min",
                                    "airspeed_max", "stall_margin")}}

    ref = [row(0, "complete", 5.0), row(1, "complete", 6.0), row(2, "failed", None)]
    other = [row(2, "complete", 1.0), row(1, "complete", 4.0), row(0, "failed", None)]
    p = paired(ref, other)
    assert (p["pairs"], p["both_complete"]) == (3, 1)
    assert (p["only_reference_complete"], p["only_other_complete"]) == (1, 1)
    assert p["figures"]["cross_track_rms_m"]["median_difference"] == -2.0  # run 1 only


@pytest.mark.parametrize("spec, want", [
    ("igc", ("igc", "igc", None, {})),
    ("baseline:guidance=l1", ("baseline-l1", "baseline", None, {"guidance": "l1"})),
    ("b=baseline:guidance=pn,k_phi=0.3", ("b", "baseline", None,
                                          {"guidance": "pn", "k_phi": 0.3})),
])
def test_controller_specs(spec, want):
    c = parse_choice(spec)
    assert (c.label, c.component, c.fmu, c.parameters) == want
    assert c.section["component"] == want[1]


@pytest.mark.parametrize("spec, what", [
    ("pid", "neither a controller component"),
    ("x=nowhere.fmu", "FMU file 'nowhere.fmu' not found"),
    ("baseline:guidance", "expected NAME=VALUE"),
])
def test_bad_controller_specs_say_why(spec, what):
    with pytest.raises(ControllerSpecError, match=what):
        parse_choice(spec)


def test_one_controller_is_no_comparison(tmp_path):
    p = subprocess.run([*MAV, "compare", str(ROOT / "scenarios" / "straight.toml"),
                        "--controller", "igc", "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == [
        "mav-igc compare: error: --controller: a comparison needs two controllers or more "
        "(got 1)"]
    assert not (tmp_path / "o").exists()


@pytest.mark.integration
def test_compare_flies_the_same_runs_and_writes_the_report(tmp_path):
    """Two controllers on one mission (both schemes) and 4 runs of the wind campaign: every
    controller flies the same dispersed values run by run; the report's tables agree."""
    out = tmp_path / "cmp"
    p = subprocess.run([*MAV, "compare", str(ROOT / "scenarios" / "straight.toml"),
                        "--controller", "igc", "--controller", "baseline:guidance=l1",
                        "--campaign", str(ROOT / "campaigns" / "wind.toml"), "--runs", "4",
                        "--workers", "2", "--out", str(out), "--no-plots"],
                       capture_output=True, text=True, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    for name in ("summary.md", "summary.json", "table.csv", "suite.toml"):
        assert (out / name).is_file(), name
    doc = json.loads((out / "summary.json").read_text())
    assert doc["controllers"] == ["igc", "baseline-l1"]
    assert set(doc["campaigns"]) == {"suite", "wind"}
    rows = list(csv.DictReader((out / "table.csv").open()))
    assert len(rows) == 2 * (2 + 4)
    winds = {}
    for lab in ("igc", "baseline-l1"):
        runs = [json.loads(x) for x in
                (out / "runs" / "wind" / lab / "runs.jsonl").read_text().splitlines()]
        winds[lab] = {r["index"]: (r["wind.speed"], r["wind.from"]) for r in runs}
    assert winds["igc"] == winds["baseline-l1"] and len(winds["igc"]) == 4
    suite = doc["campaigns"]["suite"]["controllers"]
    n_complete = sum(r["campaign"] == "suite" and r["controller"] == "igc"
                     and r["status"] == "complete" for r in rows)
    assert suite["igc"]["complete"]["k"] == n_complete
    assert doc["margins"]["igc"]["level"]["delay_samples"] > 2.0
    md = (out / "summary.md").read_text()
    assert "## Campaign `wind`" in md and "baseline-l1 - igc, run by run" in md
