"""The built MavEnvironment and MavSensors FMUs through fmpy (integration).

References: FMI 2.0.4 section 2.1.8 (get/set/serialize FMU state), `fmpy validate`; the
components' steppers (`environment.stepper`, `sensors.stepper`) as the reference: the FMU
must give their outputs bit for bit, whatever the grouping of communication steps, and
continue the same noise sequence after fmi2SetFMUstate and after deserialising the state
into a fresh instance. Each fmpy run is in a subprocess (pythonfmu 0.7.0's exit-time
use-after-free, docs/interop.md); floats travel as JSON (repr: exact).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.integration

DRIVE = textwrap.dedent(r"""
    import json, math, os, shutil, sys
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    spec = json.loads(sys.argv[1])
    md = read_model_description(spec["fmu"])
    var = {v.name: v for v in md.modelVariables}
    outs = [v for v in md.modelVariables if v.causality == "output"]
    unz = extract(spec["fmu"])

    def value(v, x):
        return {"Real": float, "Integer": int, "Boolean": bool, "String": str}[v.type](x)

    def setv(s, name, x):
        v = var[name]
        getattr(s, "set" + v.type)([v.valueReference], [value(v, x)])

    def make(name):
        s = FMU2Slave(guid=md.guid, unzipDirectory=unz,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        s.instantiate(loggingOn=True)
        s.setupExperiment(startTime=0.0)
        for k, x in spec["params"].items():
            setv(s, k, x)
        s.enterInitializationMode()
        s.exitInitializationMode()
        return s

    def inputs(s, t):  # truth for the sensors: a MAV turning at 8 m/s (values at t)
        for name, (a, b, c, w) in spec.get("drive", {}).items():
            setv(s, name, a + b * t + c * math.sin(w * t))

    def get(s):
        row = []
        for v in outs:
            row.append(getattr(s, "get" + v.type)([v.valueReference])[0])
        return row

    def run(s, t, steps):
        rows = []
        for dt in steps:
            inputs(s, t)
            s.doStep(currentCommunicationPoint=t, communicationStepSize=dt)
            t += dt
            rows.append(get(s))
        return t, rows

    steps, cut = spec["steps"], spec["cut"]
    a = make("a")
    rows0 = [get(a)]
    t, first = run(a, 0.0, steps[:cut])
    state = a.getFMUstate()
    blob = a.serializeFMUstate(state)
    _, rest = run(a, t, steps[cut:])
    a.setFMUstate(state)
    _, again = run(a, t, steps[cut:])
    b = make("b")
    run(b, 0.0, steps[:3])  # somewhere else entirely
    b.setFMUstate(b.deSerializeFMUstate(bytes(blob)))
    _, restored = run(b, t, steps[cut:])
    print(json.dumps({"names": [v.name for v in outs], "rows0": rows0,
                      "rows": first + rest, "again": again, "restored": restored}))
    sys.stdout.flush()
    os._exit(0)
""")


def drive_fmu(path, params, steps, cut, drive=None):
    spec = {"fmu": str(path), "params": params, "steps": steps, "cut": cut,
            "drive": drive or {}}
    proc = subprocess.run([sys.executable, "-c", DRIVE, json.dumps(spec)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def drive_stepper(stepper, params, steps, drive=None):
    """The same as the FMU run, in process: rows after each step (inputs at t)."""
    decl = stepper.declaration
    cfg = stepper.configure(stepper.parameter_values(params))

    def u(t):
        vals = decl.start_values("input")
        for name, (a, b, c, w) in (drive or {}).items():
            vals[name] = a + b * t + c * math.sin(w * t)
        return decl.Inputs(**vals)

    x = stepper.initial(0.0, decl.Inputs(**decl.start_values("input")), cfg)  # as the
    # FMU: the script sets no input before initialisation; the first step retakes sample 0
    rows, t = [list(x.y)], 0.0
    for dt in steps:
        x, y = stepper.step(t, dt, x, u(t), cfg)
        t += dt
        rows.append(list(y))
    return rows


TRUTH = {"north": [0.0, 8.0, 0.0, 0.0], "east": [0.0, 1.0, 3.0, 0.2], "h": [20.0, 0.0, 0.5, 1.0],
         "u": [7.8, 0.0, 0.2, 0.7], "v": [-0.4, 0.0, 0.1, 1.1], "w": [1.8, 0.0, 0.1, 0.9],
         "p": [0.0, 0.0, 0.1, 2.0], "q": [0.0, 0.0, 0.05, 3.0], "r": [0.0, 0.0, 0.1, 0.5],
         "phi": [-0.03, 0.0, 0.2, 0.4], "theta": [0.23, 0.0, 0.02, 1.3],
         "psi": [0.0, 0.05, 0.0, 0.0]}


@pytest.fixture(scope="module")
def env_fmu(built_fmus):
    return built_fmus("MavEnvironment")


@pytest.fixture(scope="module")
def sensors_fmu(built_fmus):
    return built_fmus("MavSensors")


@pytest.mark.parametrize("name", ["MavEnvironment", "MavSensors"])
def test_fmpy_validate(built_fmus, name):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(built_fmus(name))) == []


def test_environment_fmu_equals_stepper_and_restores_its_sequence(env_fmu):
    from mavigc.components.environment.stepper import STEPPER

    params = {"w20": 7.7, "seed": 42, "mean_wind_north": -1.0, "turbulence_axis": 2.5,
              "gusts": "0.6,1.0,0.0,2.0,-1.0"}
    steps = [0.02] * 120
    out = drive_fmu(env_fmu, params, steps, 47)
    ref = drive_stepper(STEPPER, params, steps)
    assert out["names"] == list(STEPPER.declaration.outputs)
    assert [out["rows0"][0]] + out["rows"] == ref  # bit for bit (JSON floats are exact)
    assert out["again"] == out["rows"][47:] == out["restored"]
    coarse = drive_fmu(env_fmu, params, [0.04] * 60, 20)  # grouping: the same samples
    assert coarse["rows"] == ref[2::2]
    assert len({r[0] for r in ref}) > 100  # the turbulence moves


def test_sensors_fmu_equals_stepper_and_restores_its_sequence(sensors_fmu):
    from mavigc.components.sensors.stepper import STEPPER

    params = {"seed": 7}  # the typical errors, 0.12 s GPS latency
    steps = [0.02] * 160
    out = drive_fmu(sensors_fmu, params, steps, 71, TRUTH)
    ref = drive_stepper(STEPPER, params, steps, TRUTH)
    assert out["names"] == list(STEPPER.declaration.outputs)
    assert [out["rows0"][0]] + out["rows"] == ref
    assert out["again"] == out["rows"][71:] == out["restored"]
    fixes = STEPPER.declaration.outputs.index("gps_fixes")
    assert ref[-1][fixes] == 4  # initial fix + fixes at 1, 2, 3 s (3.12 s published by 3.2)
