"""The native WaypointSupervisor (Algorithm I in C) against its reference: the pythonfmu
WaypointSupervisor and supervisor.params / supervisor.algorithm themselves, bit for bit.

References: supervisor/algorithm.py (update, output, the missed-waypoint tracker),
supervisor/params.py (parse_waypoints, SupervisorParams checks and messages), Python's
float() and math.hypot (the C reproduces CPython's algorithms), mavigc.fmi.component.SampleClock.
"""

from __future__ import annotations

import math
import random
import subprocess
from pathlib import Path

import pytest

import test_conformance as tc
from native_support import (
    HERE,
    PAPER_MISSIONS,
    SLOW,
    SUITE_MISSIONS,
    compile_probe,
    native_fixture,
    staged_sources,
)

pytestmark = pytest.mark.integration

sup = native_fixture("WaypointSupervisor")


@pytest.fixture(scope="module")
def probe(tmp_path_factory) -> Path:
    exe = tmp_path_factory.mktemp("sprobe") / "supervisor_probe"
    return compile_probe(HERE / "native" / "supervisor_probe.c",
                         staged_sources("WaypointSupervisor"), exe)


def _lines(exe: Path, mode: str, lines: list[str], tmp_path: Path) -> list[str]:
    f = tmp_path / f"{mode}.txt"
    f.write_text("\n".join(lines) + "\n")
    proc = subprocess.run([str(exe), mode, str(f)], capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.splitlines()


# ------------------------------------------------------------------ behaviour
# (start values, drive) per case: flying north at 8 m/s with small wiggles past the
# first waypoints, so reached / missed / infeasible events and mode changes happen (each
# case checks that something did)
NORTH = {"gps_north": [0.0, 8.0, 0.0, 0.0], "gps_east": [0.0, 0.0, 0.3, 0.5],
         "psi": [0.0, 0.0, 0.01, 1.0]}
CASES = {
    "defaults": ({}, NORTH),
    "reach_any_advance": ({"reach_check": "any", "on_missed": "advance",
                           "waypoints": "50,15;70,-14;90,40"}, NORTH),
    "fly_by_missed": ({"waypoints": "50,15;120,0"}, NORTH),
    "close_waypoints": ({"waypoints": "10,2;25,10;40,11;60,0;60,30", "r_t": 4.0}, NORTH),
    "slow_clock": ({"sample_period": 0.06}, NORTH),  # steps of 0.02 s without a sample
    "infeasible": ({"R_min": 400.0, "missed_samples": 1, "missed_margin": 0.0,
                    "waypoints": "30,3;60,-2;90,8"}, NORTH),
    "turning": ({"waypoints": "-30,0;0,-40;30,30"},
                {"gps_north": [0.0, 3.0, 25.0, 0.3], "gps_east": [0.0, 0.0, 25.0, 0.3],
                 "psi": [0.0, 0.3, 0.0, 0.0]}),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_outputs_equal_the_pythonfmu_supervisor_bit_for_bit(sup, built_fmus, case,
                                                            monkeypatch):
    start, drive = CASES[case]
    monkeypatch.setitem(tc.DRIVES, "WaypointSupervisor", drive)
    ref = tc.trajectory(built_fmus("WaypointSupervisor"), "WaypointSupervisor", 600, start)
    got = tc.trajectory(sup, "WaypointSupervisor", 600, start)
    tc.assert_rows_equal(ref, got, f"supervisor {case}")
    names = [v for v, _ in _outputs()]
    last = dict(zip(names, ref[-1], strict=True))
    modes = {r[names.index("mode")] for r in ref}
    print(case, {k: last[k] for k in ("n_reached", "n_missed", "n_infeasible",
                                      "waypoint_index")}, "modes", modes)
    changes = sum(a[names.index("mode")] != b[names.index("mode")]
                  for a, b in zip(ref, ref[1:], strict=False))
    if case == "turning":  # circling: the mode flips, no waypoint is met
        assert changes >= 2, changes
    else:
        assert last["n_reached"] + last["n_missed"] + last["n_infeasible"] > 0, case
        assert len(modes) > 1, f"{case}: the mode never changed"


def _outputs():
    from mavigc.components.supervisor.interface import DECLARATION

    return [(v.name, v.type) for v in DECLARATION.variables if v.causality == "output"]


# ------------------------------------------------------------------ the flight extensions
def _flight(steps: int, wind=(0.0, 3.0), crab: bool = True, turn_at: float = 24.0,
            speed: float = 8.0) -> list[dict]:
    """The supervisor's inputs, step by step, of a point flying at `speed` relative to the
    air in a steady `wind` (north, east) [m/s]: heading north (crabbed into the wind when
    `crab`), a 270 deg right turn from `turn_at` s and a wiggle; the GPS (position and
    ground velocity) sampled at 1 Hz and held, as plant.stepper outputs them."""
    dt = tc.STEP
    n = e = 0.0
    psi0 = -math.asin(wind[1] / speed) if crab else 0.0
    rows, fix = [], None
    for k in range(steps + 1):
        t = k * dt
        psi = psi0 + 0.04 * math.sin(0.9 * t) + (
            0.6 * (min(t, turn_at + 1.5 * math.pi / 0.6) - turn_at) if t >= turn_at else 0.0)
        vn, ve = speed * math.cos(psi) + wind[0], speed * math.sin(psi) + wind[1]
        if k % 50 == 0:
            fix = (n, e, vn, ve)
        rows.append({"gps_north": fix[0], "gps_east": fix[1], "gps_v_north": fix[2],
                     "gps_v_east": fix[3], "psi": math.remainder(psi, 2 * math.pi)
                     if k % 3 else psi})  # psi also beyond (-pi, pi]
        n, e = n + vn * dt, e + ve * dt
    return rows


def _driven(path: Path, start: dict, inputs: list[dict]) -> list[list]:
    """Outputs of a fresh instance given `inputs[k]` before step k (and in initialization
    mode, inputs[0]), rows 0..len(inputs) - 1."""
    f = tc.Fmu(path)
    try:
        inst = tc.Instance(f, "a", start, None, init=False)
        inst.slave.setupExperiment(startTime=0.0)
        for k, val in start.items():
            inst.set(k, val)
        inst.slave.enterInitializationMode()
        for k, val in inputs[0].items():
            inst.set(k, val)
        inst.slave.exitInitializationMode()
        rows = [inst.outputs()]
        for k, u in enumerate(inputs[:-1]):
            for name, val in u.items():
                inst.set(name, val)
            inst.slave.doStep(currentCommunicationPoint=k * tc.STEP,
                              communicationStepSize=tc.STEP)
            rows.append(inst.outputs())
        inst.close()
        return rows
    finally:
        f.close()


_WPS = "60,-2;130,6,24.5;150,40;110,60,18;60,30;20,-5,22"
#: the first waypoint 5.5 m right of the track midway between the fixes at 4 and 5 s
#: (29.9, 0.63) and (37.2, 0.41) m: both fixes 6.5-6.7 m from it, the track passing 5.5 m
#: from it: a reach inside r_t = 6 m only at the propagated fix's closest approach
_PASS = "33.57,6.02;130,6,24.5;150,40;110,60,18;60,30;20,-5,22"
FLIGHT_CASES = {
    "flight_defaults": ({"waypoints": _WPS}, {}),
    "heading_as_course": ({"waypoints": _WPS, "chi_source": "heading"}, {}),
    "paper_order": ({"waypoints": _WPS, "reach_check": "igc", "feasibility": "igc",
                     "missed_arming": "igc", "rho_hysteresis": 0.0,
                     "rollhold_extend": False}, {}),
    "feasibility_always_advance": ({"waypoints": _WPS, "feasibility": "always",
                                    "on_missed": "advance", "R_min": 30.0}, {}),
    "feasibility_signed": ({"waypoints": _WPS, "feasibility": "always", "R_min": 30.0,
                            "feasibility_sin": "signed", "reach_check": "igc"}, {}),
    "no_extension_no_crab": ({"waypoints": _WPS, "rollhold_extend": False}, {"crab": False}),
    "extension_wide": ({"waypoints": "40,0;20,2,30;150,0", "R_rollhold": 80.0,
                        "rollhold_margin": 12.0, "h_ref_default": 17.5},
                       {"turn_at": 3.0}),
    "slow_ground_speed": ({"waypoints": "25,1;20,-30,21"},
                          {"wind": (-7.5, 0.0), "crab": False, "turn_at": 1e9}),
    # issue 21: registration between fixes, feasibility on the r_t disc, the tight turn
    "propagated_pass": ({"waypoints": _PASS, "r_t": 6.0}, {}),
    "propagated_pass_short": ({"waypoints": _PASS, "r_t": 6.0, "propagation_max": 0.3}, {}),
    "paper_registration": ({"waypoints": _PASS, "r_t": 6.0, "reach_position": "fix",
                            "feasibility_target": "point", "rollhold_tight": False}, {}),
    "disc_always": ({"waypoints": _WPS, "feasibility": "always", "R_min": 30.0,
                     "r_t": 12.0}, {}),
    "tight_wide": ({"waypoints": "40,0;20,2,30;150,0;140,-35", "R_rollhold": 80.0,
                    "rollhold_margin": 12.0}, {"turn_at": 3.0}),
    "tight_no_extension": ({"waypoints": _WPS, "rollhold_extend": False}, {}),
    "tight_signed": ({"waypoints": _WPS, "feasibility_sin": "signed", "R_min": 25.0,
                      "airspeed": 9.0}, {}),
}
#: the issue-21 cases and the parameter value whose effect on the outputs each must show
#: (the same drive with that value flies differently: the feature was exercised)
EXERCISED = {"propagated_pass": {"reach_position": "fix"},
             "propagated_pass_short": {"propagation_max": 2.0},
             "disc_always": {"feasibility_target": "point"},
             "tight_wide": {"rollhold_tight": False},
             "tight_no_extension": {"rollhold_tight": False},
             "tight_signed": {"rollhold_tight": False},
             "paper_registration": {"feasibility_target": "disc"}}


@pytest.mark.parametrize("case", sorted(FLIGHT_CASES))
def test_flight_extensions_equal_the_pythonfmu_supervisor_bit_for_bit(sup, built_fmus, case):
    """Course over ground (the crab at each new 1 Hz fix, propagated with psi), hysteresis,
    reach first, feasibility, missed arming, the roll-hold extension, per-waypoint altitude:
    every output of every step equal to the pythonfmu WaypointSupervisor's."""
    start, how = FLIGHT_CASES[case]
    inputs = _flight(2000, **how)
    ref = _driven(built_fmus("WaypointSupervisor"), start, inputs)
    got = _driven(sup, start, inputs)
    tc.assert_rows_equal(ref, got, f"supervisor {case}")
    if case in EXERCISED:  # the parameter this case is about matters on this drive
        other = _driven(sup, {**start, **EXERCISED[case]}, inputs)
        assert other != ref, f"{case}: {EXERCISED[case]} changes nothing here"
    names = [v for v, _ in _outputs()]
    col = {n: [r[names.index(n)] for r in ref] for n in names}
    events = col["n_reached"][-1] + col["n_missed"][-1] + col["n_infeasible"][-1]
    print(case, {n: col[n][-1] for n in ("n_reached", "n_missed", "n_infeasible",
                                         "waypoint_index")},
          "modes", sorted(set(col["mode"])), "h_ref", sorted(set(col["h_ref"])))
    assert events > 0 and len(set(col["mode"])) == 2, case
    # row k + 1 is the decision from inputs[k]: the crab = course - psi there
    crab = [abs(math.remainder(c - u["psi"], 2 * math.pi))
            for c, u in zip(col["course"][1:], inputs, strict=False)]
    if start.get("chi_source", "course") == "heading":
        assert col["course"][1:] == [u["psi"] for u in inputs[:-1]]
    elif how.get("wind", (0.0, 3.0)) == (-7.5, 0.0):  # ground speed 0.5 m/s: no GPS course
        assert max(crab) < 1e-12
    else:
        assert max(crab) > 0.3, max(crab)  # about 22 deg into a 3 m/s crosswind
    extended = any(m == 1 and not c and phi == 0.0 for m, c, phi in
                   zip(col["mode"], col["mission_complete"], col["phi_ref"], strict=True))
    print("   roll-hold extension flown:", extended)
    if case in ("flight_defaults", "extension_wide"):
        assert extended  # roll-hold wings level: the waypoint inside the turn circle
    if start.get("rollhold_extend") is False:
        assert not extended
    from mavigc.components.supervisor.params import parse_waypoints

    wps = parse_waypoints(start["waypoints"])
    default = start.get("h_ref_default", 20.0)
    assert set(col["h_ref"]) == {wps[i].altitude if math.isfinite(wps[i].altitude)
                                 else default for i in set(col["waypoint_index"])}


def test_the_crab_holds_below_the_minimum_course_speed(sup, built_fmus):
    """Ground speed 0.5 m/s (below MIN_COURSE_SPEED): the course is psi + the crab of the
    last fix that was fast enough, as in supervisor.algorithm._track_fix."""
    inputs = _flight(300)
    for u in inputs[120:]:
        u.update(gps_v_north=0.3, gps_v_east=0.4)
    start = {"waypoints": _WPS}
    ref = _driven(built_fmus("WaypointSupervisor"), start, inputs)
    assert _driven(sup, start, inputs) == ref
    names = [v for v, _ in _outputs()]
    crab = [math.remainder(r[names.index("course")] - u["psi"], 2 * math.pi)
            for r, u in zip(ref[1:], inputs, strict=False)]
    assert abs(crab[-1] - crab[110]) < 1e-9 and abs(crab[110]) > 0.3  # kept, about 22 deg


@pytest.mark.parametrize("scenario", PAPER_MISSIONS + (SUITE_MISSIONS if SLOW else ()))
def test_missions_fly_identically_with_the_native_supervisor(sup, built_fmus, scenario):
    """The native supervisor among pythonfmu components: every signal of every step equal
    to the all-pythonfmu run (the mission suite with MAV_IGC_SLOW=1; the all-native run
    of every mission is tests/test_native_controller.py's)."""
    from native_support import REPO, max_difference, pythonfmu_run, run_mission

    py, ref = pythonfmu_run(scenario, built_fmus)
    got = run_mission(REPO / "scenarios" / f"{scenario}.toml", dict(py, supervisor=sup))
    assert ref.status == got.status == "complete"
    assert max_difference(ref, got) == 0.0, scenario


# ------------------------------------------------------------------ parameters
_BAD_WAYPOINTS = ["", "  ;", "1,2;;3,4", "1,2,3,4", "1", "x,2", "1,nan", "1,-inf", "1,2;1,2",
                  "1,2 ; 3,4;3.0,4e0", "1_,2", "1__0,2", "0x10,2", "1,2;3", "1e,2",
                  " 5 , 6 ;7,8;", "1.5.2,3", "., 1", "1,2;\t;3,4", "1,2,x", "1,2, inf",
                  "1,2,", "1,2,3;1,2,4", "1,2,3,;5,6", "3,4;5,6,nan", ",,", "1,,2"]
_BAD_PARAMS = [{"r_t": 0.0}, {"R_min": -1.0}, {"phi_r": 0.0}, {"rho_switch": 3.5},
               {"rho_switch": 0.0}, {"missed_margin": -0.5}, {"missed_samples": 0},
               {"sample_period": -0.02}, {"on_missed": "stop"}, {"reach_check": "IGC"},
               {"on_missed": "it's"}, {"chi_source": "gps"}, {"feasibility": "IGC"},
               {"missed_arming": "never"}, {"rho_hysteresis": -0.1},
               {"rho_hysteresis": 2.8}, {"rho_switch": 1.0, "rho_hysteresis": 2.1415},
               {"R_rollhold": 0.0}, {"rollhold_margin": -1.0},
               {"R_rollhold": -3.0, "rollhold_margin": -1.0},
               {"rho_hysteresis": -1.0, "chi_source": "x", "missed_margin": -1.0},
               {"missed_samples": 0, "reach_check": "x"}, {"h_ref_default": -5.0},
               {"feasibility_sin": "Abs"}, {"feasibility_sin": "x", "on_missed": "x"},
               {"reach_position": "Propagated"}, {"feasibility_target": "disk"},
               {"propagation_max": -0.5},
               {"reach_position": "x", "feasibility_target": "y", "reach_check": "z"},
               {"propagation_max": -1.0, "rho_hysteresis": -1.0},
               {"feasibility_target": "x", "missed_margin": -1.0}]


def _python_error(start: dict) -> str | None:
    """What supervisor.stepper.configure says about these parameter values, or None."""
    from mavigc.components.supervisor.interface import DECLARATION
    from mavigc.components.supervisor.stepper import STEPPER

    values = DECLARATION.start_values("parameter")
    values.update(start)
    try:
        STEPPER.configure(values)
    except Exception as exc:  # noqa: BLE001 - the message is what is compared
        return f"{type(exc).__name__}: {exc}"
    return None


def _native_error(sup: Path, start: dict) -> str | None:
    f = tc.Fmu(sup)
    try:
        inst = tc.Instance(f, "p", start, None, init=False)
        try:
            inst.initialize()
        except tc.FMICallException as exc:
            assert exc.status == 3
            (line,) = [m[2] for m in inst.messages if m[0] == 3]
            return line.split(" fmi2ExitInitializationMode failed: ", 1)[1]
        inst.close()
        return None
    finally:
        f.close()


@pytest.mark.parametrize("start", [{"waypoints": w} for w in _BAD_WAYPOINTS] + _BAD_PARAMS,
                         ids=lambda s: repr(s)[:40])
def test_parameters_are_checked_with_pythons_messages(sup, start):
    want = _python_error(start)
    got = _native_error(sup, start)
    assert got == want


def test_valid_waypoint_spellings_mean_what_python_reads(sup, built_fmus):
    start = {"waypoints": " 1_000.5 , -2e1 ; .5,5. ;+7, -0;1e1_0,3;INF_X" }
    assert _python_error(start) is not None  # the last entry is refused by both
    start = {"waypoints": " 1_000.5 , -2e1 ; .5,5. ;+7, -0;1e1_0,3 ;"}
    assert _python_error(start) is None
    ref = tc.trajectory(built_fmus("WaypointSupervisor"), "WaypointSupervisor", 50, start)
    assert tc.trajectory(sup, "WaypointSupervisor", 50, start) == ref
    start = {"waypoints": "1,2,3; 4 , 5 , -6.5e1 ;7,8;9,10, 1_1 ;"}  # with altitudes
    assert _python_error(start) is None
    ref = tc.trajectory(built_fmus("WaypointSupervisor"), "WaypointSupervisor", 50, start)
    assert tc.trajectory(sup, "WaypointSupervisor", 50, start) == ref


# ------------------------------------------------------------------ Python's numerics
def test_py_float_is_pythons_float_on_ascii_text(probe, tmp_path):
    corpus = ["1", "-1", "+1", "1.", ".5", "1e5", "1E-5", "1e+5", "1_000", "1_0.2_5",
              "1e1_0", " 7 ", "\t8\n"[:-1], "inf", "-inf", "+INF", "Infinity", "-iNfInItY",
              "nan", "-NaN", "0.1", "123456789012345678901234567890", "4.9e-324", "2e-324",
              "1e309", "-0", "0.30000000000000004", "9007199254740993", "1_", "_1", "1__0",
              "1e", "e5", ".", "", " ", "0x10", "1.5.2", "1e5.5", "infin", "nan(1)", "1,5",
              "1_.5", "1._5", "1e_5", "--1", "+-1", "1 2", "٣"]
    rng = random.Random(5)
    corpus += [repr(rng.uniform(-1e3, 1e3)) for _ in range(2000)]
    corpus += [f"{rng.uniform(-1, 1):.{rng.randint(1, 25)}e}" for _ in range(2000)]
    got = _lines(probe, "float", corpus, tmp_path)
    for text, out in zip(corpus, got, strict=True):
        try:
            want = float(text)
        except ValueError:
            want = None
        if text == "٣":  # non-ASCII digits: Python reads them, the C reader does not
            assert want == 3.0 and out == "ValueError"
            continue
        if want is None:
            assert out == "ValueError", text
        elif math.isnan(want):
            assert out == "nan", text
        else:
            assert float.fromhex(out) == want and math.copysign(1, float.fromhex(out)) == \
                math.copysign(1, want), (text, out)


def test_py_hypot_is_math_hypot(probe, tmp_path):
    rng = random.Random(7)
    pairs = [(rng.uniform(-500, 500), rng.uniform(-500, 500)) for _ in range(100000)]
    pairs += [(rng.uniform(-1, 1) * 10 ** rng.randint(-300, 300),
               rng.uniform(-1, 1) * 10 ** rng.randint(-300, 300)) for _ in range(20000)]
    pairs += [(0.0, 0.0), (3.0, 4.0), (-0.0, 5.0), (1e308, 1e308), (math.inf, math.nan),
              (math.nan, 1.0), (5e-324, 0.0)]
    got = _lines(probe, "hypot", [f"{a.hex()} {b.hex()}" for a, b in pairs], tmp_path)
    bad = []
    for (a, b), out in zip(pairs, got, strict=True):
        want = math.hypot(a, b)
        x = float.fromhex(out) if out not in ("nan", "-nan") else math.nan
        if not (x == want or (math.isnan(x) and math.isnan(want))):
            bad.append((a, b, want, x))
    # CPython's algorithm, reproduced: equal but for subnormal results (< 2.2e-308)
    assert all(abs(w) < 2.2250738585072014e-308 for _a, _b, w, _x in bad), bad[:5]
    assert len(bad) < 10
