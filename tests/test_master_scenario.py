"""Scenario files: the shipped missions match the paper; every bad input is one line,
exit code 2, names the file and key, and leaves no output folder.

References: paper section V, table "Initial conditions used for the non-linear
simulation" (Va 8 m/s, u, v, w = 7.78, -0.43, 1.81 m/s, ...), the 100 m x 200 m
rectangle from (0, 0) with its first waypoint at (80, 0), h = 20 m.
"""

import math
import textwrap
from pathlib import Path

import pytest

from mavigc.components.supervisor.scenario import waypoints_to_string
from mavigc.mission.cli import main
from mavigc.mission.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"

GOOD = """\
name = "t"
duration = 10.0
[plant.parameters]
init_h = 20.0
[supervisor]
waypoints = [[100.0, 0.0], [200.0, 0.0]]
r_t = 10.0
"""


@pytest.mark.parametrize("name", ["straight", "rectangle"])
def test_shipped_scenarios_carry_the_paper_initial_conditions(name):
    s = load_scenario(SCENARIOS / f"{name}.toml", check_fmus=False)
    p = s.component("plant").parameters
    paper = {"init_u": 7.78, "init_v": -0.43, "init_w": 1.81, "init_p": 0.0, "init_q": 0.0,
             "init_r": 0.0, "init_phi": -0.0361, "init_theta": 0.2304, "init_psi": 0.0,
             "init_north": 0.0, "init_east": 0.0, "init_h": 20.0,
             "init_elevator": -0.2592, "init_rudder": 0.1255}
    assert dict(p) == paper
    assert math.isclose(math.sqrt(7.78**2 + 0.43**2 + 1.81**2), 8.0, abs_tol=0.01)  # Va
    assert s.h_ref == 20.0 and s.stop.stall_speed == 6.0
    assert s.component("supervisor").parameters["h_ref_default"] == 20.0


def test_straight_starts_off_the_line_of_sight():
    s = load_scenario(SCENARIOS / "straight.toml", check_fmus=False)
    n, e = s.waypoints[0]
    assert math.degrees(math.atan2(e, n)) > 20.0  # roll-hold first (|rho| > 20 deg)
    # one straight line: every waypoint collinear with the first two (cross product ~ 0)
    (n0, e0), (n1, e1) = s.waypoints[0], s.waypoints[1]
    for n2, e2 in s.waypoints[2:]:
        assert abs((n1 - n0) * (e2 - e0) - (e1 - e0) * (n2 - n0)) < 1e-9


def test_rectangle_is_100_by_200_from_the_origin():
    s = load_scenario(SCENARIOS / "rectangle.toml", check_fmus=False)
    assert s.waypoints[0] == (80.0, 0.0)
    north = [w[0] for w in s.waypoints]
    east = [w[1] for w in s.waypoints]
    assert max(north) - min(north) == 100.0 and max(east) - min(east) == 200.0
    assert min(east) == 0.0


def test_waypoints_become_the_supervisor_string():
    assert waypoints_to_string([(80, 0), (-20.5, 1e-3)]) == "80.0,0.0;-20.5,0.001"


def _with(text, old, new):
    assert old in text
    return text.replace(old, new)


BAD = {
    "unknown_top": ("durration = 3.0\n" + GOOD, "key 'durration': unknown key"),
    "missing_duration": (_with(GOOD, "duration = 10.0\n", ""), "'duration': missing"),
    "wrong_type": (_with(GOOD, "duration = 10.0", 'duration = "10"'), "'duration'"),
    "not_finite": (_with(GOOD, "duration = 10.0", "duration = inf"), "'duration'"),
    "nan_parameter": (_with(GOOD, "init_h = 20.0", "init_h = nan"),
                      "'plant.parameters.init_h'"),
    "no_waypoints": (_with(GOOD, "[[100.0, 0.0], [200.0, 0.0]]", "[]"),
                     "'supervisor.waypoints': expected at least one"),
    "bad_waypoint": (_with(GOOD, "[200.0, 0.0]]", "[200.0, 0.0], [1.0, 'a']]"),
                     "'supervisor.waypoints[2]': expected [north, east] or [north, east, "
                     "altitude] numbers, got 'a'"),
    "duplicate_waypoint": (_with(GOOD, "[200.0, 0.0]]", "[100.0, 0.0]]"),
                           "'supervisor.waypoints[1]': duplicate"),
    "missing_waypoints": (_with(GOOD, "waypoints = [[100.0, 0.0], [200.0, 0.0]]\n", ""),
                          "'supervisor.waypoints': missing"),
    "unknown_stop_key": (GOOD + "[stop]\nstall_sped = 6.0\n", "'stop.stall_sped'"),
    "negative_r_t": (_with(GOOD, "r_t = 10.0", "r_t = -1.0"), "'supervisor.r_t'"),
    "bad_connection": (GOOD + "[system]\nconnections = [['plant.h']]\n",
                       "'system.connections[0]'"),
    "bad_order": (GOOD + "[system]\norder = ['plant']\n", "'system.order'"),
    "missing_fmu": (GOOD, "'plant.fmu': FMU file 'fmus/MavPlant.fmu' not found"),
    "not_toml": ("name = \n", "not valid TOML"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_scenario_is_one_line_exit_2_no_output(case, tmp_path, capsys, monkeypatch):
    text, expected = BAD[case]
    monkeypatch.chdir(tmp_path)  # no fmus/ here, so only 'missing_fmu' reaches the files
    import mavigc.mission.scenario

    # nor from the checkout mav-igc runs from (fmus/ may be built there)
    monkeypatch.setattr(mavigc.mission.scenario, "install_root", lambda: None)
    path = tmp_path / "x.toml"
    path.write_text(textwrap.dedent(text))
    out = tmp_path / "out"
    code = main(["run", str(path), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1, err
    assert str(path) in err[0] and expected in err[0], err[0]
    assert "Traceback" not in err[0]
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["x.toml"]


@pytest.mark.integration
def test_fmu_that_does_not_fit_its_role_is_refused_with_a_diff(tmp_path, capsys, monkeypatch,
                                                              toy_fmu):
    import shutil

    fmu = Path(shutil.copy(toy_fmu("toycounter"), tmp_path))  # beside the toml: named by file
    path = tmp_path / "swap.toml"
    text = (f"name = 'swap'\nduration = 1.0\n[plant]\nfmu = '{fmu.name}'\n"
            f"[controller]\nfmu = '{fmu.name}'\n[supervisor]\nfmu = '{fmu.name}'\n"
            "waypoints = [[100.0, 0.0]]\n[system]\nvalidate = false\n")
    path.write_text(text)
    monkeypatch.chdir(tmp_path)
    code = main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert "key 'plant.fmu'" in err[0] and "does not fit role 'plant' (2 difference(s))" in err[0]
    assert [ln.strip() for ln in err[1:]] == [  # one difference per line (issue 19)
        "- h: missing (role 'plant' must publish it: output Real [m])",
        "- airspeed: missing (role 'plant' must publish it: output Real [m/s])"]
    assert not (tmp_path / "out").exists()


def test_a_parameter_missing_from_an_older_build_says_rebuild():
    """A scenario setting a parameter the built FMU lacks but this version's component
    declares (fmus/ built before a `git pull`): the error says the build is older than the
    sources and how to rebuild it; a name no version has gets no such hint."""
    from dataclasses import replace

    from mavigc.components.supervisor.interface import DECLARATION
    from mavigc.cosim.system import interface_of_declaration
    from mavigc.mission.scenario import _stale_hint

    itf = replace(interface_of_declaration(DECLARATION),
                  path=Path("fmus/native/WaypointSupervisor.fmu"))
    hint = _stale_hint(itf, "rollhold_tight")
    assert "built from older sources" in hint and "mav-igc build --native --out fmus/native" in hint
    assert _stale_hint(itf, "rollhold_tightt") == ""
