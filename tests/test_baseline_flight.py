"""The baseline flying missions in the IGC's place (tools/baseline_flights.py's driver).

References: issue 19 item 3's acceptance (every scenario file of scenarios/ and
scenarios/suite/ completes under Gauss-Seidel and Jacobi, with PN and with L1); the
supervisor's reach rule (a waypoint is reached when r_a < r_t = 10 m, so each reached
waypoint's closest approach is below 10 m); the direct loop equals the FMU master on every
signal (tests/test_direct.py's rule, 1e-12) for the baseline's pythonfmu FMU too. The
cross-track bounds are the measured figures of README "Measured" plus about 10 %.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
import baseline_flights as bf  # noqa: E402

RECTANGLE = bf.REPO / "scenarios" / "rectangle.toml"
#: measured (README "Measured") rectangle cross-track RMS / max [m] plus about 10 %
RECT_BOUNDS = {"pn": (17.0, 39.0), "l1": (7.4, 21.5)}


@pytest.mark.parametrize("guidance", ["pn", "l1"])
@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
def test_the_baseline_flies_the_rectangle_to_completion(guidance, scheme):
    """The paper's rectangle in the direct loop: complete, every waypoint reached (none
    skipped or missed), within r_t of each; the cross-track error against the leg lines and
    the airspeed inside their measured bands; no actuator saturated."""
    result, summary, scenario = bf.fly(RECTANGLE, scheme, "baseline", guidance)
    m = bf.metrics(result, summary, scenario)
    assert m["status"] == "complete", m["reason"]
    assert (m["reached"], m["infeasible"], m["missed"]) == (7, 0, 0)
    assert max(m["closest_approach_m"]) < 10.0
    rms, worst = RECT_BOUNDS[guidance]
    assert m["cross_track_rms_m"] < rms and m["cross_track_max_m"] < worst
    assert 7.3 < m["airspeed_min"] and m["airspeed_max"] < 8.6
    assert max(m["saturation_s"].values()) == 0.0
    h = result.signal("plant.h")
    assert np.max(np.abs(h - 20.0)) < 1.5  # the altitude held within 1.5 m of 20 m


def test_the_baseline_reads_the_signals_by_name_from_their_publishers():
    """With [sensors] the plant signals come measured (the IGC's sources), the leg geometry
    from the supervisor, the GPS velocity from the sensors; nothing feeds an input twice."""
    system, _, _ = bf.build(bf.REPO / "scenarios" / "rectangle_turbulence_light.toml",
                            controller="baseline", guidance="l1")
    src = {c.to_var: f"{c.from_role}.{c.from_var}" for c in system.connections
           if c.to_role == "controller"}
    assert src["q"] == "sensors.q_meas" and src["airspeed"] == "sensors.airspeed_meas"
    assert src["gps_v_north"] == "sensors.gps_v_north"
    assert src["cross_track"] == "supervisor.cross_track"
    assert src["track_angle_error"] == "supervisor.track_angle_error"
    assert sorted(src) == sorted(system.component("controller").stepper.declaration.inputs)
    plain, _, _ = bf.build(RECTANGLE, controller="baseline")
    assert {c.from_role for c in plain.connections if c.to_role == "controller"} == {
        "plant", "supervisor"}


def test_a_sensor_seed_is_flown_whole_with_l1():
    """The light-turbulence rectangle with typical sensor errors (a different sample of
    both than the file's seeds) completes with L1 under Gauss-Seidel."""
    import tomllib

    from mavigc.mission.scenario import load_scenario

    path = bf.REPO / "scenarios" / "rectangle_turbulence_light.toml"
    doc = tomllib.loads(path.read_text())
    doc["environment"]["seed"] = 7
    doc["sensors"]["seed"] = 11
    from dataclasses import replace

    from mavigc.cosim.direct import run_direct
    from mavigc.mission.results import summarize
    from mavigc.mission.scenario import build_system

    sc = load_scenario(path, check_fmus=False, data=doc)
    system, options = build_system(sc, direct=True)
    system = bf.swap_controller(system, bf.parameters("l1"))
    result = run_direct(system, replace(options, record=True))
    s = summarize(result, sc.name, sc.waypoints)
    assert s["status"] == "complete", s["reason"]


@pytest.mark.slow
@pytest.mark.parametrize("guidance", ["pn", "l1"])
def test_every_scenario_completes_under_both_schemes(guidance):
    """Issue 19's acceptance: every scenario file, Gauss-Seidel and Jacobi (32 flights per
    guidance, about 15 s)."""
    failed = []
    for path in bf.scenario_paths():
        for scheme in bf.SCHEMES:
            _, s, _ = bf.fly(path, scheme, "baseline", guidance)
            if s["status"] != "complete":
                failed.append(f"{path.stem}/{scheme}: {s['reason']}")
    assert len(bf.scenario_paths()) == 16 and not failed, failed


@pytest.mark.integration
def test_the_pythonfmu_baseline_flies_as_the_direct_loop(built_fmus):
    """The baseline built as a pythonfmu FMU (its import closure: baseline and fmikit only;
    the host-side design, linear model and report excluded) in the FMU master, with the
    plant and supervisor FMUs: every signal of every step equal to the in-process loop."""
    from mavigc.cosim.engine import run_system
    from mavigc.cosim.system import read_interface
    from mavigc.fmi.build import FmuSpec
    from native_support import mission_fmus, mission_system

    spec = FmuSpec("BaselineController", "mavigc.components.baseline.fmu:BaselineControllerSlave",
                   ("baseline", "fmikit"), data=("baseline/data/*",),
                   exclude=("*/report.py", "*/design.py", "*/linear.py", "fmikit/build*.py"))
    fmu = built_fmus(spec)
    itf = read_interface(fmu)
    assert itf.model_name == "BaselineController" and itf.step == 0.02
    fmus = mission_fmus(built_fmus)
    for guidance in ("pn", "l1"):
        system, options = mission_system(RECTANGLE, fmus)
        system = bf.swap_controller(system, bf.parameters(guidance), fmu=fmu)
        got = run_system(system, options)
        ref, _, _ = bf.fly(RECTANGLE, None, "baseline", guidance)
        assert got.status == ref.status == "complete", got.reason
        assert got.columns == ref.columns
        np.testing.assert_array_equal(got.time, ref.time)
        for c in ref.columns:
            np.testing.assert_allclose(got.signal(c), ref.signal(c), rtol=1e-12, atol=1e-12,
                                       err_msg=c)
