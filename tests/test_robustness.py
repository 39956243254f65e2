"""The robustness matrix (mission.robustness, `mav-igc robustness`) and the scenario keys of
issue 10 (initial state relative to the air, waypoint altitudes), a small slice: the full
matrix is a command (docs/robustness.md), not a test."""

from __future__ import annotations

import math
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from mavigc.mission.robustness import PERTURBATIONS, Case, Perturbation, delayed_stepper, fly
from mavigc.mission.run import run_direct
from mavigc.mission.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"


def test_the_matrix_is_issue_10s():
    """Nominal + 18: mass +-10 %, inertias +-20 % (all, and each second moment), each
    control's effectiveness +-20 %, one and two extra samples."""
    names = [p.name for p in PERTURBATIONS]
    assert len(names) == 19 == len(set(names)) and names[0] == "nominal"
    assert {p.delay for p in PERTURBATIONS} == {0, 1, 2}
    factors = sorted(f for p in PERTURBATIONS for _, f in p.factors)
    assert factors[0] == 0.8 and factors[-1] == 1.2


def test_delayed_controller_is_the_same_commands_n_samples_later():
    """A FIFO of n controller samples: the delayed stepper's outputs are the base's,
    shifted by n steps (identity on the recorded commands, open loop)."""
    from mavigc.components.igc.stepper import STEPPER

    cfg = STEPPER.configure(STEPPER.parameter_values())
    u = STEPPER.declaration.Inputs()
    rng = np.random.default_rng(3)
    base_x, slow = STEPPER.initial(0.0, u, cfg), delayed_stepper(STEPPER, 2)
    slow_x = slow.initial(0.0, u, cfg)
    ys, ds = [], []
    for k in range(12):
        uk = u._replace(miss_distance=float(rng.normal(0, 5)), q=float(rng.normal(0, 0.1)))
        base_x, y = STEPPER.step(0.02 * k, 0.02, base_x, uk, cfg)
        slow_x, d = slow.step(0.02 * k, 0.02, slow_x, uk, cfg)
        ys.append(tuple(y))
        ds.append(tuple(d))
    assert ds[2:] == ys[:-2]
    assert ds[0] == ds[1] == tuple(STEPPER.output(0.0, STEPPER.initial(0.0, u, cfg), u, cfg))
    saved = slow.save(slow_x)
    back = slow.restore(saved, cfg)
    assert back[1] == slow_x[1] and back[2] == slow_x[2]


@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
def test_straight_flies_nominal_delayed_and_weak_elevator(scheme):
    path = SCENARIOS / "straight.toml"
    perts = [PERTURBATIONS[0]] + [p for p in PERTURBATIONS
                                  if p.name in ("delay +2", "elevator x0.8")]
    for p in perts:
        f = fly(Case("straight", scheme, p, str(path)))
        assert f.ok, f.line()


def test_a_fault_is_a_result_not_an_exception(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\nduration = 1.0\n[supervisor]\nwaypoints = [[1.0]]\n')
    f = fly(Case("x", "gauss-seidel", Perturbation(), str(bad)))
    assert f.status == "error" and "supervisor.waypoints[0]" in f.reason


def test_cli_bad_perturbation_is_one_line_exit_2():
    p = subprocess.run([sys.executable, "-m", "mavigc.mission.cli", "robustness",
                        "--perturbations", "mass x9"], capture_output=True, text=True,
                       cwd=ROOT)
    assert p.returncode == 2 and p.stdout == ""
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "'mass x9'" in lines[0] and "mass x0.9" in lines[0], lines


def test_cli_table_for_one_mission(tmp_path):
    out = tmp_path / "t.md"
    p = subprocess.run([sys.executable, "-m", "mavigc.mission.cli", "robustness",
                        str(SCENARIOS / "suite" / "waypoint_astern.toml"), "--perturbations",
                        "nominal,delay +1", "--workers", "1", "--markdown", str(out)],
                       capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    text = out.read_text()
    assert "| waypoint_astern | 2/2 | 2/2 |" in text and "complete: 4 of 4" in text


# ---------------------------------------------------------------- scenario keys (issue 10)

def _doc(name: str) -> dict:
    return tomllib.loads((SCENARIOS / name).read_text())


def test_initial_velocity_is_relative_to_the_air_by_default():
    """In a steady wind the plant starts at the air-relative trim (Va, alpha, beta of
    still air, plant.dynamics.air_data): its air_relative_start adds the wind it receives
    at t = 0; 'ground' takes init_u, v, w as the state."""
    from mavigc.components.plant.dynamics import air_data
    from plant_support import start_velocity

    doc = _doc("suite/crosswind_line_3ms.toml")
    air = load_scenario(SCENARIOS / "straight.toml", check_fmus=False, data=doc)
    p = air.component("plant").parameters
    wind = (p.get("wind_north", 0.0), p.get("wind_east", 0.0), p.get("wind_down", 0.0))
    assert any(wind)
    windy = air_data(*start_velocity(p), p["init_phi"], p["init_theta"], p["init_psi"],
                     *wind)
    raw = doc["plant"]["parameters"]
    still = air_data(raw["init_u"], raw["init_v"], raw["init_w"], raw["init_phi"],
                     raw["init_theta"], raw["init_psi"], 0.0, 0.0, 0.0)
    assert np.allclose(windy[3:], still[3:], atol=1e-12)
    doc["plant"]["initial_velocity"] = "ground"
    ground = load_scenario(SCENARIOS / "straight.toml", check_fmus=False, data=doc)
    assert start_velocity(ground.component("plant").parameters)[0] == raw["init_u"]
    doc["plant"]["initial_velocity"] = "sky"
    with pytest.raises(Exception, match="plant.initial_velocity"):
        load_scenario(SCENARIOS / "straight.toml", check_fmus=False, data=doc)


def test_waypoint_altitude_is_the_reference_while_current():
    """[north, east, altitude]: the supervisor's h_ref output (the controller's reference)
    is the current waypoint's altitude, else the scenario's h_ref."""
    doc = _doc("straight.toml")
    doc["supervisor"]["waypoints"] = [[100.0, 60.0, 26.0], [200.0, 120.0]]
    doc["duration"] = 40.0
    run = run_direct(load_scenario(SCENARIOS / "straight.toml", check_fmus=False, data=doc))
    r = run.result
    wp, h_ref = r.signal("supervisor.waypoint_index"), r.signal("supervisor.h_ref")
    assert np.all(h_ref[wp == 0] == 26.0) and np.all(h_ref[wp == 1] == 20.0)
    assert run.summary["status"] == "complete"
    bad = dict(doc, supervisor={"waypoints": [[100.0, 60.0, -5.0]]})
    with pytest.raises(Exception, match=r"waypoints\[0\]'.*at or below the ground"):
        load_scenario(SCENARIOS / "straight.toml", check_fmus=False, data=bad)
    # the controller climbs towards it at the shaped rate (at most 1 m/s + settling)
    h = r.signal("plant.h")
    t_switch = r.time[np.argmax(wp == 1)]
    assert h[r.time <= t_switch].max() > 23.0
    assert math.isfinite(h.min()) and h.min() > 19.0
