"""The built WaypointSupervisor FMU run through fmpy (integration).

References: docs/develop.md (WaypointSupervisor contract, DefaultExperiment 0.02 s);
shared/notes/fmi-and-cosimulation.md section 2.5 (fmpy validate must pass; exceptions
reach the FMI logger). Each fmpy run is in a fresh subprocess, as a user's `fmpy
simulate` is (mavigc.fmi's generated script fixes PythonFMU#228 for in-process reuse; the
conformance tests cover that).
"""

import json
import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.integration

RUN = textwrap.dedent("""
    import json, sys
    import numpy as np
    from fmpy import simulate_fmu
    fmu, waypoints = sys.argv[1], sys.argv[2]
    logs = []
    def logger(env, inst, status, cat, msg):
        logs.append(msg.decode())
    t = np.arange(0.0, 20.0, 0.02)
    inp = np.zeros(len(t), dtype=[("time", float), ("gps_north", float),
                                  ("gps_east", float), ("psi", float)])
    inp["time"] = t
    inp["gps_north"] = 8.0 * np.floor(t)   # 8 m/s north, 1 Hz fixes held
    try:
        res = simulate_fmu(fmu, stop_time=15.0, step_size=0.02, input=inp,
                           start_values={"waypoints": waypoints}, logger=logger,
                           debug_logging=True,
                           output=["range", "mode", "n_reached", "waypoint_index"])
        out = {n: res[n].tolist() for n in res.dtype.names}
        print(json.dumps({"ok": True, "res": out}))
    except Exception as exc:
        print(json.dumps({"ok": False, "error": str(exc), "logs": logs}))
    sys.stdout.flush()
    import os
    os._exit(0)  # pythonfmu 0.7.0's exit-time use-after-free (docs/interop.md)
""")


@pytest.fixture(scope="module")
def fmu_path(built_fmus):
    return built_fmus("WaypointSupervisor")  # the shipped spec; build_fmu validates with fmpy


def run(fmu_path, waypoints):
    proc = subprocess.run([sys.executable, "-c", RUN, str(fmu_path), waypoints],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_fmu_reaches_waypoint_straight_ahead(fmu_path):
    out = run(fmu_path, "80,0;80,100")
    assert out["ok"], out
    res = out["res"]
    # The fix at t = 9 s is 72 m north: r_a = 8 m < r_t -> reached in doStep(9.0), switch to
    # (80, 100). fmpy records the outputs after doStep(t) at t + dt, hence 9.02 s.
    k = res["n_reached"].index(1)
    assert res["time"][k] == pytest.approx(9.02)
    assert res["waypoint_index"][k] == 1 and res["mode"][k] == 1   # rho ~ 85 deg: roll-hold
    assert res["range"][0] == pytest.approx(80.0)


def test_fmu_bad_waypoints_fail_initialisation_with_entry_in_log(fmu_path):
    out = run(fmu_path, "80,0;80,x")
    assert not out["ok"]
    assert "ExitInitializationMode" in out["error"]
    assert any("entry 2" in m and "'80,x'" in m for m in out["logs"]), out["logs"]
