"""The baseline flying missions in the IGC's place (`[controller] component = "baseline"`).

References: issue 19 item 3's acceptance (every scenario file of scenarios/ and
scenarios/suite/ completes under Gauss-Seidel and Jacobi, with PN and with L1); the
supervisor's reach rule (a waypoint is reached when r_a < r_t = 10 m, so each reached
waypoint's closest approach is below 10 m); the direct loop equals the FMU master on every
signal (tests/test_direct.py's rule, 1e-12) for the baseline's pythonfmu FMU too. The
cross-track bounds are the measured figures of the baseline README "Measured" plus about
10 %.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from mavigc.mission.campaign.worker import _cross_track
from mavigc.mission.run import run_direct
from mavigc.mission.scenario import build_system, load_scenario

REPO = Path(__file__).resolve().parents[1]
SCHEMES = ("gauss-seidel", "jacobi")


def scenario_paths() -> list[Path]:
    """Every scenario file of scenarios/ and scenarios/suite/ (mav-igc robustness's set)."""
    return sorted((REPO / "scenarios").glob("*.toml")) + sorted(
        (REPO / "scenarios" / "suite").glob("*.toml"))


def _doc(path: Path, guidance: str, fmu: Path | None = None) -> dict:
    doc = tomllib.loads(Path(path).read_text())
    doc["controller"] = ({"fmu": str(fmu)} if fmu else {"component": "baseline"}) | {
        "parameters": {"guidance": guidance}}
    return doc


def scenario(path: Path, guidance: str = "pn", fmu: Path | None = None, doc=None):
    """The scenario `path` with the baseline (or its FMU `fmu`) in the controller role."""
    d = _doc(path, guidance, fmu) if doc is None else doc
    return load_scenario(path, check_fmus=fmu is not None, data=d)


def fly(path: Path, scheme: str | None = None, guidance: str = "pn", doc=None):
    """(RunResult, summary, Scenario) of the scenario flown in process by the baseline."""
    run = run_direct(scenario(path, guidance, doc=doc), scheme=scheme)
    return run.result, run.summary, run.scenario


def metrics(result, summary: dict, sc) -> dict:
    """Outcome counts, closest approaches, cross-track error, saturation, airspeed."""
    wps = summary["waypoints"]
    e = _cross_track(result, sc.waypoints)
    return {"status": summary["status"], "reason": summary["reason"],
            **{s: sum(w["status"] == s for w in wps) for s in ("reached", "infeasible",
                                                                 "missed")},
            "closest_approach_m": [w["closest_approach_m"] for w in wps],
            "cross_track_rms_m": float(np.sqrt(np.mean(e ** 2))),
            "cross_track_max_m": float(np.max(e)),
            "saturation_s": {c: float(result.signal(f"plant.sat_time_{c}")[-1])
                             for c in ("elevator", "rudder", "thrust")},
            "airspeed_min": float(np.min(result.signal("plant.airspeed"))),
            "airspeed_max": float(np.max(result.signal("plant.airspeed")))}


RECTANGLE = REPO / "scenarios" / "rectangle.toml"
#: measured (README "Measured") rectangle cross-track RMS / max [m] plus about 10 %
RECT_BOUNDS = {"pn": (17.0, 39.0), "l1": (7.4, 21.5)}


@pytest.mark.parametrize("guidance", ["pn", "l1"])
@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
def test_the_baseline_flies_the_rectangle_to_completion(guidance, scheme):
    """The paper's rectangle in the direct loop: complete, every waypoint reached (none
    skipped or missed), within r_t of each; the cross-track error against the leg lines and
    the airspeed inside their measured bands; no actuator saturated."""
    result, summary, sc = fly(RECTANGLE, scheme, guidance)
    m = metrics(result, summary, sc)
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
    system, _ = build_system(scenario(REPO / "scenarios" / "rectangle_turbulence_light.toml",
                                      "l1"), direct=True)
    src = {c.to_var: f"{c.from_role}.{c.from_var}" for c in system.connections
           if c.to_role == "controller"}
    assert src["q"] == "sensors.q_meas" and src["airspeed"] == "sensors.airspeed_meas"
    assert src["gps_v_north"] == "sensors.gps_v_north"
    assert src["cross_track"] == "supervisor.cross_track"
    assert src["track_angle_error"] == "supervisor.track_angle_error"
    assert sorted(src) == sorted(system.component("controller").stepper.declaration.inputs)
    plain, _ = build_system(scenario(RECTANGLE), direct=True)
    assert {c.from_role for c in plain.connections if c.to_role == "controller"} == {
        "plant", "supervisor"}


def test_a_sensor_seed_is_flown_whole_with_l1():
    """The light-turbulence rectangle with typical sensor errors (a different sample of
    both than the file's seeds) completes with L1 under Gauss-Seidel."""
    path = REPO / "scenarios" / "rectangle_turbulence_light.toml"
    doc = _doc(path, "l1")
    doc["environment"]["seed"] = 7
    doc["sensors"]["seed"] = 11
    _, s, _ = fly(path, doc=doc)
    assert s["status"] == "complete", s["reason"]


@pytest.mark.slow
@pytest.mark.parametrize("guidance", ["pn", "l1"])
def test_every_scenario_completes_under_both_schemes(guidance):
    """Issue 19's acceptance: every scenario file (the 18 of the robustness matrix),
    Gauss-Seidel and Jacobi (36 flights per guidance)."""
    failed = []
    for path in scenario_paths():
        for scheme in SCHEMES:
            _, s, _ = fly(path, scheme, guidance)
            if s["status"] != "complete":
                failed.append(f"{path.stem}/{scheme}: {s['reason']}")
    assert len(scenario_paths()) == 18 and not failed, failed


@pytest.mark.integration
def test_the_pythonfmu_baseline_flies_as_the_direct_loop(built_fmus, tmp_path):
    """The baseline's pythonfmu FMU (its registry build: the baseline and mavigc.fmi only,
    the host-side design, linear model and report excluded) in the FMU master, with the
    plant and supervisor FMUs: every signal of every step equal to the in-process loop."""
    import shutil

    from mavigc.cosim.engine import run_system
    from mavigc.cosim.system import read_interface

    fmu = built_fmus("BaselineController")
    itf = read_interface(fmu)
    assert itf.model_name == "BaselineController" and itf.step == 0.02
    (tmp_path / "fmus").mkdir()
    for name in ("MavPlant", "WaypointSupervisor"):
        shutil.copy(built_fmus(name), tmp_path / "fmus" / f"{name}.fmu")
    for guidance in ("pn", "l1"):
        doc = _doc(RECTANGLE, guidance, fmu)
        doc["plant"]["fmu"] = str(tmp_path / "fmus" / "MavPlant.fmu")
        doc["supervisor"]["fmu"] = str(tmp_path / "fmus" / "WaypointSupervisor.fmu")
        system, options = build_system(scenario(RECTANGLE, guidance, fmu, doc))
        got = run_system(system, options)
        ref, _, _ = fly(RECTANGLE, None, guidance)
        assert got.status == ref.status == "complete", got.reason
        assert got.columns == ref.columns
        np.testing.assert_array_equal(got.time, ref.time)
        for c in ref.columns:
            np.testing.assert_array_equal(got.signal(c), ref.signal(c), err_msg=c)
