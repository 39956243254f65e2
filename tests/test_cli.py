"""The `mav-igc` command line: JSON schemas of `trim` / `modes`, exit codes, lazy imports."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from mavigc.mission.cli import main


def test_trim_json_keys_and_units(capsys):
    assert main(["trim", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    for k in ("airspeed", "alpha", "beta", "theta", "phi", "elevator", "rudder", "thrust",
              "u", "v", "w"):
        assert isinstance(d[k], float), k
    assert d["airspeed"] == pytest.approx(8.0)  # SI: m/s, not km/h or knots
    assert abs(d["alpha"]) < 1.0  # radians, not degrees


def test_trim_json_carries_the_papers_values_where_the_paper_gives_them(capsys):
    """README: `trim --json` is "straight level trim vs the paper" - the paper's values
    (its table of initial conditions, plant.paper) are in the JSON at 8 m/s level flight,
    and null at a condition the paper gives no trim for."""
    from mavigc.components.plant.paper import PAPER_TRIM

    assert main(["trim", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["paper"] == {k: PAPER_TRIM[k] for k in d["paper"]} and len(d["paper"]) == 11
    assert "Initial conditions" in d["paper_source"]
    assert abs(d["alpha"] - d["paper"]["alpha"]) < 1e-3  # the calibrated trim matches
    assert main(["trim", "--json", "--airspeed", "9"]) == 0
    assert json.loads(capsys.readouterr().out)["paper"] is None


def test_modes_says_its_point_is_the_papers_design_point(capsys):
    """The default point (8 m/s, 0.8 rad/s turn, 1 m/s climb) is the paper's IGC design
    point, a climbing turn: the text says so; elsewhere there is no paper column."""
    assert main(["modes"]) == 0
    out = capsys.readouterr().out
    assert "the paper's design point" in out and "not level flight" in out
    assert "+1.510 1/s" in out  # the paper's spiral pole (plant.paper)
    assert main(["modes", "--airspeed", "9"]) == 0
    out = capsys.readouterr().out
    assert "Not the paper's design point" in out and "+1.510 1/s" not in out
    assert main(["modes", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["design_point"] is True and d["paper"]["spiral"] == {"pole": 1.51}


def test_modes_json_schema(capsys):
    assert main(["modes", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    for k in ("short_period", "phugoid", "dutch_roll"):
        assert set(d[k]) == {"wn", "zeta", "lateral_share"}, k
    for k in ("roll_subsidence", "spiral"):
        assert set(d[k]) == {"pole", "lateral_share"}, k
    assert set(d["decoupled_spiral"]) == {"pole"}


@pytest.mark.parametrize("argv, fragment", [
    (["trim", "--airspeed", "fast"], "--airspeed must be a number"),
    (["trim", "--airspeed", "nan"], "--airspeed must be finite"),
    (["trim", "--params", "/no/such/file.toml"], "plant data file not found"),
    (["trim", "--airspeed", "-3"], "airspeed must be a positive number"),
])
def test_bad_input_is_one_line_exit_2(argv, fragment):
    p = subprocess.run([sys.executable, "-m", "mavigc.mission.cli", *argv], capture_output=True,
                       text=True)
    assert p.returncode == 2, p.stderr
    assert fragment in p.stderr and "Traceback" not in p.stderr, p.stderr
    assert p.stdout == ""


def test_mission_commands_do_not_import_the_synthesis_stack():
    """A run imports what it needs to fly, not cvxpy (memory target of the benchmarks)."""
    code = ("import sys; from mavigc.mission.cli import _parser; _parser(); "
            "import mavigc.mission.run; "
            "print('cvxpy' in sys.modules, 'scipy.optimize' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out[0] == "False", "building the CLI or importing the runner imported cvxpy"


def test_closed_loop_robustness_table(capsys):
    """Controller issue: the same gain's closed loop over airspeed 7-9 m/s x turn rate
    0-0.8 rad/s is stable (discrete spectral radius < 1), also with one sample of delay."""
    assert main(["modes", "--closed-loop", "--robustness", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["robustness"]
    assert {(r["airspeed"], r["turn_rate"]) for r in rows} == {
        (v, t) for v in (7.0, 8.0, 9.0) for t in (0.0, 0.4, 0.8)}
    for r in rows:
        assert r["spectral_radius"] < 1.0 and r["spectral_radius_delayed"] < 1.0, r
        assert r["spectral_radius_delayed_2"] < 1.0, r


def test_closed_loop_margins_json_shape_and_targets(capsys):
    """`mav-igc modes --closed-loop --margins --json` (issue 10, item 8): disk margins at the
    plant input per channel and all at once, and the delay margin, at the design point and
    in level flight; the packaged gain meets the targets."""
    assert main(["modes", "--closed-loop", "--margins", "--json"]) == 0
    mg = json.loads(capsys.readouterr().out)["margins"]
    assert set(mg) == {"level", "design"}
    for point in mg.values():
        assert {"elevator", "rudder", "thrust", "all", "delay_samples"} <= set(point)
        for ch in ("elevator", "rudder", "thrust"):
            assert point[ch]["gain_db"] >= 6.0 and point[ch]["phase_deg"] >= 35.0
        assert point["all"]["gain_db"] >= 3.0 and point["all"]["phase_deg"] >= 18.0
        assert point["delay_samples"] >= 2.0
        # the symmetric gain margin and phase of one balanced disk alpha
        a = point["all"]["alpha"]
        assert point["all"]["gain_db"] == pytest.approx(20 * math.log10((1 + a / 2) / (1 - a / 2)))


def test_margins_need_closed_loop():
    p = subprocess.run([sys.executable, "-m", "mavigc.mission.cli", "modes", "--margins"],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "--margins needs --closed-loop" in p.stderr


def test_robustness_needs_closed_loop():
    p = subprocess.run([sys.executable, "-m", "mavigc.mission.cli", "modes", "--robustness"],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "--robustness needs --closed-loop" in p.stderr


@pytest.mark.parametrize("argv", [
    ["export-ssp", "scenarios/straight.toml", "--out", "README.md/x.ssp"],
    ["build", "--out", "README.md/x"],
    ["design", "--quick", "--out", "README.md/g.json"],
    ["design", "--seed", "-1"],
    ["design", "--airspeed", "-3", "--out", "/tmp/never-written/g.json"],
])
def test_bad_output_or_design_input_is_one_line_exit_2(argv):
    """Checked before any work: no traceback, nothing written (the design would take minutes)."""
    root = __import__("pathlib").Path(__file__).resolve().parents[1]
    p = subprocess.run([sys.executable, "-m", "mavigc.mission.cli", *argv], capture_output=True,
                       text=True, cwd=root, timeout=900)
    assert p.returncode == 2, p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr, p.stderr


def test_design_that_finds_no_gain_is_one_line_exit_1_and_writes_nothing(
        tmp_path, capsys, monkeypatch):
    """A synthesis failure ('no IGC gain meets the robust targets') is not a traceback:
    one line, exit 1, no gain file."""
    from mavigc.components.igc import designer
    from mavigc.components.igc.synthesis import DesignError

    def fail(*a, **k):
        raise DesignError("no IGC gain meets the robust targets (best index 3.2)")

    monkeypatch.setattr(designer, "design_igc_robust", fail)
    out = tmp_path / "g" / "igc_gain.json"
    assert main(["design", "--seed", "9", "--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "seed 9" in err[0] and "robust targets" in err[0], err
    # without --quiet the progress lines come first; the verdict is still the last line
    assert main(["design", "--seed", "9", "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0].startswith("design: per candidate: ") and "robust targets" in err[-1], err
    assert "measured 41 s on this project's 2-core VM at load" in err[0] and "here now: load " \
        in err[0]
    assert not out.exists() and not (out.parent.exists() and any(out.parent.iterdir()))


def _packaged_pair():
    from mavigc.components.igc.gains import default_gain_path

    return (json.loads(default_gain_path("igc").read_text()),
            json.loads(default_gain_path("rollhold").read_text()))


def test_a_gain_that_fails_its_screen_is_never_written(tmp_path, capsys, monkeypatch):
    """Candidates that fail the acceptance (here: the gain-file check, an open-loop F;
    then the mission screen) are rejected one line each and nothing is written; the next
    candidate is tried, up to --attempts."""
    import numpy as np

    from mavigc.components.igc import designer
    from mavigc.mission import robustness

    igc, rh = _packaged_pair()
    calls = []

    def igc_design(*a, candidate=0, **k):
        calls.append(candidate)
        d = json.loads(json.dumps(igc))
        if candidate == 0:
            d["F"] = np.zeros_like(np.array(d["F"])).tolist()  # open loop: the spiral
        return d, None

    monkeypatch.setattr(designer, "design_igc_robust", igc_design)
    monkeypatch.setattr(designer, "design_rollhold_robust",
                        lambda *a, **k: (json.loads(json.dumps(rh)), None))
    monkeypatch.setattr(robustness, "screen", lambda *a, **k: {
        "passed": False, "flights": 1, "failures": ["straight gs nominal failed (stub)"]})
    out = tmp_path / "g" / "igc_gain.json"
    assert main(["design", "--out", str(out), "--attempts", "2"]) == 1
    err = capsys.readouterr().err
    assert "candidate 0 rejected" in err and "spectral radius" in err
    assert "candidate 1 rejected" in err and "straight gs nominal failed (stub)" in err
    assert calls == [0, 1]
    assert not out.exists() and not (out.parent.exists() and any(out.parent.iterdir()))
    # with a passing screen the same candidate 1 is written, with its acceptance record
    monkeypatch.setattr(robustness, "screen", lambda *a, **k: {
        "passed": True, "flights": 98, "failures": []})
    capsys.readouterr()
    assert main(["design", "--out", str(out), "--attempts", "2"]) == 0
    printed = capsys.readouterr().out
    # how to fly them (issue 22): the two lines a scenario needs
    assert f'gain_file = "{out.resolve()}"' in printed
    assert f'rollhold_gain_file = "{(out.parent / "rollhold_gain.json").resolve()}"' in printed
    assert "zeta nan" not in printed
    doc = json.loads(out.read_text())
    assert doc["acceptance"]["attempt"] == 1 and doc["acceptance"]["missions"]["flights"] == 98
    assert (out.parent / "rollhold_gain.json").exists()
