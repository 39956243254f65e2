"""Waypoint parser and parameter loading (supervisor.params).

References: docs/develop.md "Rules" (InputError subclasses naming file/key/value, unknown
and non-finite keys rejected); R_min = Va^2 / (g tan phi_max) (coordinated level turn) with
the paper's Va = 8 m/s (Table I).
"""

import math
from pathlib import Path

import numpy as np
import pytest

from mavigc.components.supervisor.params import (
    DEFAULT_WAYPOINTS,
    SupervisorParamError,
    SupervisorParams,
    Waypoint,
    WaypointParseError,
    format_waypoints,
    load_params,
    min_turn_radius,
    parse_waypoints,
)
from mavigc.fmi.errors import InputError


def test_parse_waypoints_ok_with_whitespace_and_trailing_separator():
    wps = parse_waypoints(" 80, 0 ; 80,100.5;-20 ,-1e2; ")
    assert wps == (Waypoint(80.0, 0.0), Waypoint(80.0, 100.5), Waypoint(-20.0, -100.0))
    assert parse_waypoints(format_waypoints(wps)) == wps


@pytest.mark.parametrize("text, position, fragment", [
    ("", None, "empty"),
    ("  ;", None, "empty"),
    ("1,2;;3,4", 2, "empty entry"),
    ("1,2,3,4", 1, "needs 2 comma-separated numbers"),
    ("1,2;7", 2, "needs 2 comma-separated numbers"),
    ("1,2;3,4,x", 2, "altitude 'x' is not a number"),
    ("1,2;1,2,30", 2, "duplicates entry 1"),
    ("1,2;a,4", 2, "north 'a' is not a number"),
    ("1,2;3,b", 2, "east 'b' is not a number"),
    ("1,nan", 1, "not finite"),
    ("1,2;inf,0", 2, "not finite"),
    ("1,2;3,4;3,4", 3, "duplicates entry 2"),
])
def test_parse_waypoints_errors_name_entry(text, position, fragment):
    with pytest.raises(WaypointParseError) as info:
        parse_waypoints(text)
    err = info.value
    assert isinstance(err, InputError)
    assert err.position == position
    assert fragment in str(err)
    if position is not None:
        assert f"entry {position}" in str(err)
        assert repr(err.entry) in str(err)


def test_non_string_waypoints_rejected():
    with pytest.raises(WaypointParseError):
        parse_waypoints(None)


def test_min_turn_radius_numbers():
    # Va = 8 m/s (paper Table I), phi_max = 20 deg -> 64 / (9.80665 * 0.36397) = 17.93 m
    assert min_turn_radius(8.0, np.deg2rad(20.0)) == pytest.approx(17.9305, abs=1e-4)
    # stall bound at 8 m/s with V_stall = 6 m/s: n = (8/6)^2, phi = acos(1/n) = 55.77 deg
    phi_stall = math.acos((6.0 / 8.0) ** 2)
    assert np.rad2deg(phi_stall) == pytest.approx(55.77, abs=0.01)
    assert min_turn_radius(8.0, phi_stall) == pytest.approx(4.44, abs=0.01)
    with pytest.raises(SupervisorParamError):
        min_turn_radius(8.0, np.deg2rad(90.0))


def test_load_params_default_file_matches_dataclass_defaults():
    """The data file is the dataclass defaults (the paper's Algorithm I) with the documented
    extensions of issue 10 on top (README "Two configurations"): exactly these nine fields
    differ, with the values the README gives (feasibility_sin, reach_position,
    feasibility_target, rollhold_tight: issue 21)."""
    from dataclasses import replace

    from mavigc.components.supervisor.params import flight_extensions

    p = load_params()
    d = SupervisorParams(waypoints=DEFAULT_WAYPOINTS)
    ext = flight_extensions(p)
    assert set(ext) == {"reach_check", "chi_source", "rho_hysteresis", "missed_arming",
                        "rollhold_extend", "feasibility_sin", "reach_position",
                        "feasibility_target", "rollhold_tight"}
    assert (ext["reach_check"], ext["chi_source"], ext["missed_arming"],
            ext["rollhold_extend"], ext["feasibility_sin"]) == ("any", "course", "closing",
                                                                True, "abs")
    assert (ext["reach_position"], ext["feasibility_target"], ext["rollhold_tight"]) == (
        "propagated", "disc", True)
    assert p.propagation_max == d.propagation_max == 2.0
    assert ext["rho_hysteresis"] == pytest.approx(np.deg2rad(5.0), rel=1e-15)
    assert p == replace(d, **ext)
    assert len(p.waypoints) == 7 and p.waypoints[0] == Waypoint(80.0, 0.0)
    assert p.phi_r == pytest.approx(np.deg2rad(10.0)) and p.rho_switch == pytest.approx(
        np.deg2rad(20.0))


def test_load_params_overrides():
    p = load_params(R_min=25.0, waypoints="0,100")
    assert p.R_min == 25.0 and p.waypoints == (Waypoint(0.0, 100.0),)


def _write(tmp_path, text):
    path = tmp_path / "sup.toml"
    path.write_text(text)
    return path


def _default_text():
    from importlib import resources
    files = resources.files("mavigc.components.supervisor")
    return files.joinpath("data", "supervisor.toml").read_text()


def test_load_params_rejects_unknown_missing_nonfinite(tmp_path):
    base = _default_text()
    with pytest.raises(SupervisorParamError, match="key 'bogus': unknown key"):
        load_params(_write(tmp_path, base + '\n[bogus]\nvalue = 1.0\nunit = "m"\n'))
    missing = base.replace("[missed_margin]\nvalue = 2.0\n", "[zz_unused]\nvalue = 2.0\n")
    with pytest.raises(SupervisorParamError, match="unknown key"):
        load_params(_write(tmp_path, missing))
    missing = "\n".join(block for block in base.split("\n\n")
                        if not block.startswith("[missed_margin]"))
    with pytest.raises(SupervisorParamError, match="missing key 'missed_margin'"):
        load_params(_write(tmp_path, missing))
    nonfinite = base.replace("[missed_margin]\nvalue = 2.0", "[missed_margin]\nvalue = nan")
    with pytest.raises(SupervisorParamError, match="missed_margin.*finite"):
        load_params(_write(tmp_path, nonfinite))
    bad_wp = base.replace('"80,0;80,100;', '"80,0;80,x;')
    with pytest.raises(WaypointParseError, match="entry 2"):
        load_params(_write(tmp_path, bad_wp))
    with pytest.raises(SupervisorParamError, match="cannot read"):
        load_params(tmp_path / "nope.toml")


def test_dataclass_rejects_unknown_and_bad_values():
    with pytest.raises(SupervisorParamError, match="unknown.*R_mn"):
        SupervisorParams.from_mapping({"waypoints": "1,1", "R_mn": 3.0}, "test")
    with pytest.raises(SupervisorParamError, match="waypoints"):
        SupervisorParams.from_mapping({"r_t": 3.0}, "test")
    for kw in ({"r_t": -1.0}, {"R_min": math.inf}, {"on_missed": "loop"},
               {"reach_check": "sometimes"}, {"missed_samples": 0}, {"rho_switch": 4.0},
               {"phi_r": 0.0}):
        with pytest.raises(SupervisorParamError):
            SupervisorParams(waypoints="1,1", **kw)
    with pytest.raises(SupervisorParamError, match="entry 2"):
        SupervisorParams(waypoints=(Waypoint(1.0, 1.0), Waypoint(1.0, 1.0)))
    with pytest.raises(SupervisorParamError, match="entry 1"):
        SupervisorParams(waypoints=(Waypoint(math.nan, 1.0),))
    with pytest.raises(dataclass_frozen_error()):
        SupervisorParams(waypoints="1,1").r_t = 3.0


def dataclass_frozen_error():
    from dataclasses import FrozenInstanceError
    return FrozenInstanceError


def test_waypoint_altitude_is_optional_and_round_trips():
    """An entry may carry its altitude (north,east,h) [m]; without it the altitude is NaN
    and the supervisor's h_ref parameter applies."""
    wps = parse_waypoints("80,0;80,100,40; -20,100")
    assert math.isnan(wps[0].altitude) and wps[1].altitude == 40.0
    assert parse_waypoints(format_waypoints(wps)) == wps
    assert format_waypoints(wps) == "80.0,0.0;80.0,100.0,40.0;-20.0,100.0"


@pytest.mark.parametrize("path", sorted((Path(__file__).resolve().parents[1] / "scenarios"
                                         / "paper").glob("pure_*.toml")),
                         ids=lambda p: p.stem)
def test_the_pure_scenarios_switch_every_supervisor_extension_back(path):
    """docs/reproduction.md: scenarios/paper/pure_*.toml fly Algorithm I as printed, every
    extension of the data file set back to the paper's value (the dataclass default) in
    the scenario itself; the *_reach_first / *_paper_gains variants differ in reach_check
    alone. A new extension the pure files do not name fails here."""
    import tomllib

    from mavigc.components.supervisor.params import flight_extensions

    paper = SupervisorParams(waypoints=DEFAULT_WAYPOINTS)
    settings = tomllib.loads(path.read_text())["supervisor"]["parameters"]
    expected = {name: getattr(paper, name) for name in flight_extensions(load_params())}
    if path.stem not in ("pure_straight", "pure_rectangle"):
        expected["reach_check"] = "any"
    assert {k: settings.get(k) for k in expected} == expected


def test_the_readme_table_lists_every_flight_extension_with_both_values():
    """src/mavigc/components/supervisor/README.md, "Two configurations": a row per field
    the data file changes (`flight_extensions`), its paper and flight columns those of
    the dataclass and the data file (the README says a test holds it to them)."""
    import re

    from mavigc.components.supervisor.params import flight_extensions

    readme = (Path(__file__).resolve().parents[1] / "src" / "mavigc" / "components"
              / "supervisor" / "README.md").read_text()
    section = readme.split("## Two configurations", 1)[1].split("\n## ", 1)[0]
    rows = {m[1]: (m[2].strip(), m[3].strip())
            for m in re.finditer(r"^\| `(\w+)` \| ([^|]+) \| ([^|]+) \|", section, re.M)}

    def cell(v):
        """The table's cell of a value: strings quoted in code, Booleans bare; None for a
        number (the table gives it in its display unit)."""
        if isinstance(v, bool):
            return "true" if v else "false"
        return f'`"{v}"`' if isinstance(v, str) else None

    paper = SupervisorParams(waypoints=DEFAULT_WAYPOINTS)
    flight = load_params()
    ext = flight_extensions(flight)
    assert set(ext) <= set(rows), sorted(set(ext) - set(rows))
    for name in ext:
        want = (cell(getattr(paper, name)), cell(getattr(flight, name)))
        if None not in want:
            assert rows[name] == want, name
