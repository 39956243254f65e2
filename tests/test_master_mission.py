"""`mav-igc run` end to end on contract-shaped stand-in FMUs (tests/master_toys/standin_*):
exit codes, summary.json, timeseries.csv and plots, without the real FMUs.

References: kinematics by hand. The stand-in plant flies north at 8 m/s (the paper's
trim airspeed) and its GPS equals its position each step, so waypoint (100, 0) with
r_t = 10 m is entered when north > 90 m, i.e. after 90 / (8 * 0.02) = 562.5 -> 563 plant
steps (t = 11.26 s); the supervisor, stepped first in each tick, registers it one tick
later (t = 11.28 s).
"""

import json

import pytest

from mavigc.mission.cli import main

pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def standins(toy_fmu):
    return {n: toy_fmu(f"standin_{n}") for n in ("plant", "igc", "supervisor")}


def _scenario(tmp_path, standins, duration=40.0):
    text = f"""\
name = "standin"
duration = {duration}   # [s]
[plant]
fmu = "{standins['plant']}"
[plant.parameters]
init_h = 20.0     # [m]
[controller]
fmu = "{standins['igc']}"
[supervisor]
fmu = "{standins['supervisor']}"
waypoints = [[100.0, 0.0], [200.0, 0.0]]   # [m]
r_t = 10.0        # [m]
[system]
validate = false  # plain pythonfmu stand-ins have no InitialUnknowns
"""
    path = tmp_path / "standin.toml"
    path.write_text(text)
    return path


def test_mission_complete_exit_0(tmp_path, standins, capsys):
    out = tmp_path / "res"
    code = main(["run", str(_scenario(tmp_path, standins)), "--out", str(out)])
    printed = capsys.readouterr().out
    assert code == 0, printed
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "complete" and "mission_complete" in s["reason"]
    assert [w["status"] for w in s["waypoints"]] == ["reached", "reached"]
    assert s["waypoints"][0]["time_s"] == pytest.approx(11.28, abs=1e-9)
    # closest while active: at the event, 100 - 8 * 11.28 = 9.76 m short (inside r_t)
    assert s["waypoints"][0]["closest_approach_m"] == pytest.approx(9.76, abs=1e-9)
    assert s["sim_time_s"] == pytest.approx(s["waypoints"][1]["time_s"])  # stopped at once
    assert s["metrics"]["altitude_min"] == 20.0
    assert s["metrics"]["thrust_max_n"] == pytest.approx(0.231)
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "time [s]" and "plant.north [m]" in header
    assert "supervisor.mission_complete [-]" in header and "controller.rudder_cmd [rad]" in header
    for png in ("xy.png", "miss_rho.png", "states.png", "inputs.png", "altitude.png"):
        assert (out / png).stat().st_size > 0
    assert "reached" in printed and "COMPLETE" in printed


def test_timeout_with_pending_waypoints_exit_1(tmp_path, standins, capsys):
    out = tmp_path / "res"
    code = main(["run", str(_scenario(tmp_path, standins, duration=5.0)), "--out", str(out),
                 "--quiet", "--no-plots"])
    assert code == 1
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "incomplete" and "2 waypoint(s) pending" in s["reason"]
    assert s["sim_time_s"] == 5.0
    assert "pending" in capsys.readouterr().err


def test_ground_contact_is_a_failed_mission_with_results(tmp_path, standins):
    out = tmp_path / "res"
    path = _scenario(tmp_path, standins)
    path.write_text(path.read_text().replace("init_h = 20.0", "init_h = 0.0"))
    assert main(["run", str(path), "--out", str(out), "--quiet", "--no-plots"]) == 1
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "failed" and "ground contact" in s["reason"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res", "standin.toml"]


def test_wrong_parameter_type_is_input_error(tmp_path, standins, capsys):
    path = _scenario(tmp_path, standins)
    path.write_text(path.read_text().replace("init_h = 20.0", 'init_h = "high"'))
    assert main(["run", str(path), "--out", str(tmp_path / "res")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'plant.parameters.init_h'" in err[0] and "Real" in err[0]
    assert not (tmp_path / "res").exists()


def test_a_failed_run_says_its_reason_once_without_logger_prefixes(tmp_path, standins):
    """Issue 15: the engine's own 'run failed: ...' warning is not repeated beside the
    summary, and nothing a person reads carries an `INFO logger:` / `WARNING logger:`
    prefix (a subprocess: the real logging set-up, not pytest's capture)."""
    import subprocess
    import sys

    path = _scenario(tmp_path, standins)
    path.write_text(path.read_text().replace("init_h = 20.0", "init_h = 0.0"))
    p = subprocess.run([sys.executable, "-m", "mavigc.mission.cli", "run", str(path), "--out",
                        str(tmp_path / "res"), "--no-plots"], capture_output=True, text=True,
                       timeout=900)
    assert p.returncode == 1, p.stderr
    both = p.stdout + p.stderr
    assert both.count("ground contact") == 1, both
    assert p.stdout.startswith("standin: FAILED - ground contact (h <= 0 m) at t = 0 s")
    assert "INFO " not in both and "WARNING " not in both and "mavigc.cosim.engine" not in both
