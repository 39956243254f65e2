"""The native FMUs in hosts we did not write in Python (issue 14, "Checks"): a C master
(tests/c_host/mission_host.c) without LD_PRELOAD or PYTHONHOME, the same under valgrind,
fmpy in a virtual environment that has fmpy and nothing else it can do without (no
numpy), `fmpy validate` on the command line, the sources rebuilt by the documented
command. References: our master's run of the same system (cosim.engine.run_system),
bit for bit; valgrind's memcheck.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from native_support import (
    REPO,
    compile_host,
    max_difference,
    mission_fmus,
    native_fmu,
    read_host_rows,
    run_mission,
    write_system_file,
)
from test_conformance import clean_env

pytestmark = pytest.mark.integration


def host_env() -> dict:
    """A C host's environment: no Python anywhere (no LD_PRELOAD, PYTHONHOME, PYTHONPATH)."""
    env = clean_env()
    for k in ("LD_PRELOAD", "PYTHONHOME", "PYTHONPATH", "LD_LIBRARY_PATH"):
        env.pop(k, None)
    return env


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> Path:
    return compile_host(tmp_path_factory.mktemp("host") / "mission_host")


def _plant_system(plant: Path):
    """The native plant alone, the rectangle's initial state, commands off trim (so the
    state, the GPS and the saturation timers all move)."""
    import tomllib

    from mavigc.cosim.system import Component, System

    doc = tomllib.loads((REPO / "scenarios" / "rectangle.toml").read_text())
    params = dict(doc["plant"]["parameters"], elevator_cmd=-0.31, rudder_cmd=0.45,
                  thrust_cmd=0.2, wind_east=0.7)
    return System((Component("plant", plant, params, 0.02),), (), ("plant",))


def _run_host(exe: Path, system_file: Path, valgrind: list[str] | None = None,
              timeout: float = 600):
    return subprocess.run([*(valgrind or []), str(exe), str(system_file)], capture_output=True,
                          text=True, env=host_env(), timeout=timeout)


def test_c_host_flies_the_native_plant_without_python_like_our_master(host, tmp_path):
    from mavigc.cosim.engine import run_system
    from mavigc.cosim.result import RunOptions

    system = _plant_system(native_fmu("MavPlant"))
    ref = run_system(system, RunOptions(duration=30.0))
    assert ref.status == "complete", ref.reason
    spec = write_system_file(system, len(ref.time) - 1, ref.columns, tmp_path)
    proc = _run_host(host, spec)
    assert proc.returncode == 0, proc.stderr[-3000:]
    rows = read_host_rows(proc.stdout)
    assert rows.shape == (len(ref.time), 1 + len(ref.columns))
    assert (rows[:, 0] == ref.time).all()
    assert (rows[:, 1:] == ref.data).all()  # bit for bit
    assert ref.signal("plant.sat_time_rudder")[-1] > 10.0  # the rudder sat on its limit


def _native_rectangle():
    from native_support import mission_system

    return mission_system(REPO / "scenarios" / "rectangle.toml", mission_fmus(native_fmu))


def test_c_host_flies_the_rectangle_with_the_native_fmus_like_our_master(host, tmp_path):
    """The paper's rectangle, all three native FMUs, in a C master with no Python in the
    process: every signal of every tick equal to our master's run."""
    from mavigc.cosim.engine import run_system

    system, options = _native_rectangle()
    ref = run_system(system, options)
    assert ref.status == "complete" and ref.signal("supervisor.mission_complete")[-1] == 1
    spec = write_system_file(system, len(ref.time) - 1, ref.columns, tmp_path)
    proc = _run_host(host, spec)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "LOG" not in proc.stderr  # no FMU complained
    rows = read_host_rows(proc.stdout)
    assert rows.shape == (len(ref.time), 1 + len(ref.columns))
    assert (rows[:, 0] == ref.time).all() and (rows[:, 1:] == ref.data).all()


def test_the_documented_fmu_host_command_runs_a_native_fmu_without_python(tmp_path):
    """docs/interop.md's single-FMU C host (tests/c_host/fmu_host.c) on the native plant,
    no LD_PRELOAD: the rows fmpy gives in this process."""
    import zipfile

    from native_support import HERE

    exe = compile_host(tmp_path / "fmu_host", HERE / "c_host" / "fmu_host.c")
    plant = native_fmu("MavPlant")
    folder = tmp_path / "MavPlant"
    with zipfile.ZipFile(plant) as z:
        z.extractall(folder)
    from fmpy import read_model_description

    md = read_model_description(str(plant))
    proc = subprocess.run([str(exe), str(folder), "MavPlant", md.guid, "50", "0.02", "6,7,8",
                           "0=-0.25"], capture_output=True, text=True, env=host_env(),
                          timeout=900)
    assert proc.returncode == 0, proc.stderr
    rows = [[float(x) for x in ln.split(",")] for ln in proc.stdout.splitlines()]
    f = __import__("test_conformance").Fmu(plant)
    try:
        inst = __import__("test_conformance").Instance(f, "x", {"elevator_cmd": -0.25}, None)
        want = [[0.0, *inst.slave.getReal([6, 7, 8])]]
        for k in range(50):
            inst.slave.doStep(currentCommunicationPoint=k * 0.02, communicationStepSize=0.02)
            want.append([(k + 1) * 0.02, *inst.slave.getReal([6, 7, 8])])
        inst.close()
    finally:
        f.close()
    assert rows == want


def _valgrind() -> str:
    exe = shutil.which("valgrind")
    if exe is None:
        pytest.skip("valgrind is not installed")
    return exe


def _memcheck(exe: Path, spec: Path, tmp_path: Path) -> tuple[subprocess.CompletedProcess, str]:
    log = tmp_path / "valgrind.log"
    proc = _run_host(exe, spec, [_valgrind(), "--tool=memcheck", "--leak-check=full",
                                 "--show-leak-kinds=all", "--errors-for-leak-kinds=all",
                                 "--error-exitcode=99", f"--log-file={log}"], timeout=1800)
    return proc, log.read_text()


def test_valgrind_finds_no_invalid_access_and_no_leak_in_a_plant_run(host, tmp_path):
    from mavigc.cosim.engine import run_system
    from mavigc.cosim.result import RunOptions

    system = _plant_system(native_fmu("MavPlant"))
    ref = run_system(system, RunOptions(duration=30.0))
    spec = write_system_file(system, len(ref.time) - 1, ref.columns, tmp_path)
    proc, log = _memcheck(host, spec, tmp_path)
    assert proc.returncode == 0, log[-4000:]
    assert "ERROR SUMMARY: 0 errors from 0 contexts" in log, log[-4000:]
    assert "All heap blocks were freed -- no leaks are possible" in log, log[-4000:]
    assert (read_host_rows(proc.stdout)[:, 1:] == ref.data).all()


def test_valgrind_on_the_whole_rectangle_mission_in_the_c_host(host, tmp_path):
    """memcheck on the C master flying the rectangle with the three native FMUs to
    mission complete: no invalid read or write, every heap block freed."""
    from mavigc.cosim.engine import run_system

    system, options = _native_rectangle()
    ref = run_system(system, options)
    spec = write_system_file(system, len(ref.time) - 1, ref.columns, tmp_path)
    proc, log = _memcheck(host, spec, tmp_path)
    assert proc.returncode == 0, log[-4000:]
    assert "ERROR SUMMARY: 0 errors from 0 contexts" in log, log[-4000:]
    assert "All heap blocks were freed -- no leaks are possible" in log, log[-4000:]
    assert (read_host_rows(proc.stdout)[:, 1:] == ref.data).all()
    print(next(ln for ln in log.splitlines() if "total heap usage" in ln))


def test_fmu_state_and_error_paths_under_valgrind(tmp_path):
    """The paths a mission does not take: FMU state get/set/serialize/deserialize, a
    damaged state, refused calls, reset, a bad param_file, SetDebugLogging, freeing in
    state Error: a C program (tests/c_host/shell_paths.c) under memcheck."""
    from native_support import HERE, compile_probe, staged_sources

    exe = compile_probe(HERE / "c_host" / "shell_paths.c", staged_sources("MavPlant"),
                        tmp_path / "shell_paths")
    log = tmp_path / "valgrind.log"
    proc = subprocess.run([_valgrind(), "--leak-check=full", "--show-leak-kinds=all",
                           "--errors-for-leak-kinds=all", "--error-exitcode=99",
                           f"--log-file={log}", str(exe)], capture_output=True, text=True,
                          env=host_env(), timeout=900)
    text = log.read_text()
    assert proc.returncode == 0, (proc.stdout[-2000:], text[-4000:])
    assert "ERROR SUMMARY: 0 errors from 0 contexts" in text, text[-4000:]
    assert "All heap blocks were freed -- no leaks are possible" in text, text[-4000:]
    assert proc.stdout.strip().endswith("; all checks passed"), proc.stdout


# settings per FMU for tests/c_host/model_paths.c: the model code's own paths (the
# supervisor's waypoint arrays reallocated at each reconfiguration, the statuses, the
# controller's 12 law slots through a transfer, the plant's data file read again)
_MODEL_PATHS = {
    "MavPlant": ["thrust_cmd=0.5", "init_h=25", "wind_east=2.5"],
    "IgcController": ["transfer_time=2.5", "h_ref=26", "mode=1", "range=120",
                      "waypoint_index=3", "climb_rate_max=0.5"],
    "WaypointSupervisor": ["waypoints=40,5,22;80,-10;120,30,18.5", "gps_north=3",
                           "gps_v_north=7.5", "gps_v_east=2.5", "psi=0.6",
                           "waypoints=30,1;60,10,21;60,50;20,45,19;0,0",
                           "rollhold_extend=0", "rollhold_extend=1"],
    "BaselineController": ["guidance=l1", "h_ref=26", "cross_track=6", "range=120",
                           "gps_v_east=2.5", "guidance=pn", "mode=1", "guidance=l1"],
}


@pytest.mark.parametrize("name", sorted(_MODEL_PATHS))
def test_model_state_and_initialization_paths_under_valgrind(name, tmp_path):
    """tests/c_host/model_paths.c on each native FMU under memcheck: values set in
    initialization mode with reads in between (each a reconfiguration), the FMU state got,
    overwritten, serialised into another instance, reset and a second run: no invalid
    read or write, every heap block freed, the checks of the program hold."""
    from mavigc.fmi.native.build import CFLAGS, fmi2_headers
    from native_support import HERE, cc, staged_sources

    exe = tmp_path / "model_paths"
    flags = [f for f in CFLAGS if f not in ("-shared", "-fPIC", "-fvisibility=hidden")]
    cmd = [cc(), *flags, "-Wno-unused-function", f"-I{fmi2_headers()}",
           f"-I{staged_sources(name)}", f"-DMODEL_FMU_C=\"{name}_fmu.c\"",
           str(HERE / "c_host" / "model_paths.c"), "-o", str(exe), "-lm"]
    built = subprocess.run(cmd, capture_output=True, text=True)
    assert built.returncode == 0, built.stderr
    log = tmp_path / "valgrind.log"
    proc = subprocess.run([_valgrind(), "--leak-check=full", "--show-leak-kinds=all",
                           "--errors-for-leak-kinds=all", "--error-exitcode=99",
                           f"--log-file={log}", str(exe), *_MODEL_PATHS[name]],
                          capture_output=True, text=True, env=host_env(), timeout=900)
    text = log.read_text()
    assert proc.returncode == 0, (proc.stdout[-2000:], text[-4000:])
    assert "ERROR SUMMARY: 0 errors from 0 contexts" in text, text[-4000:]
    assert "All heap blocks were freed -- no leaks are possible" in text, text[-4000:]
    assert proc.stdout.strip().endswith("; all checks passed"), proc.stdout


# ------------------------------------------------------------------ fmpy alone
def _venv_with_fmpy_only(root: Path, base: str | None = None) -> Path:
    """A fresh venv (no system site-packages, not this project) where only `pip install
    fmpy` ran. fmpy brings its own dependencies (numpy among them: fmpy's package imports
    it); the FMU itself needs none of them (its binary links only libc and libm,
    test_native_plant.py)."""
    venv = root / "venv"
    base = base or getattr(sys, "_base_executable", sys.executable)
    subprocess.run([base, "-m", "venv", str(venv)], check=True, env=clean_env(),
                   capture_output=True, timeout=900)
    py = venv / "bin" / "python"
    proc = subprocess.run([str(py), "-m", "pip", "install", "--quiet", "--only-binary", ":all:",
                           "fmpy"], env=clean_env(), capture_output=True, text=True,
                          timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return py


_FMPY_ONLY = r'''
import json, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu
path = sys.argv[1]
md = read_model_description(path)
d = extract(path)
f = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
              instanceName="venv")
f.instantiate(loggingOn=True)
f.setupExperiment(startTime=0.0)
f.enterInitializationMode()
f.exitInitializationMode()
vrs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
rows = [f.getReal(vrs)]
for k in range(200):
    f.doStep(currentCommunicationPoint=k * 0.02, communicationStepSize=0.02)
    rows.append(f.getReal(vrs))
f.terminate()
f.freeInstance()
print(json.dumps({"rows": rows, "problems": validate_fmu(path),
                  "python": sys.version.split()[0]}))
'''


def _interpreters() -> list[str]:
    """This test's Python and, when the machine has one, a CPython older than the
    project's 3.11 (test_conformance._older_python: pythonfmu FMUs fail there)."""
    from test_conformance import _older_python

    return ["base"] + (["older"] if _older_python() else [])


@pytest.mark.parametrize("which", _interpreters())
def test_fmpy_alone_in_a_fresh_venv_runs_the_native_plant(tmp_path, which):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from test_conformance import _older_python

    plant = native_fmu("MavPlant")
    py = _venv_with_fmpy_only(tmp_path, _older_python() if which == "older" else None)
    script = tmp_path / "run.py"
    script.write_text(_FMPY_ONLY)
    proc = subprocess.run([str(py), str(script), str(plant)], capture_output=True, text=True,
                          env=clean_env(), cwd=tmp_path, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["problems"] == []
    if which == "older":
        assert out["python"].startswith("3.10"), out["python"]
    md = read_model_description(str(plant))  # the same in this process
    f = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(plant)),
                  modelIdentifier="MavPlant", instanceName="here")
    f.instantiate()
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.exitInitializationMode()
    vrs = [v.valueReference for v in md.modelVariables
           if v.causality == "output" and v.type == "Real"]
    rows = [f.getReal(vrs)]
    for k in range(200):
        f.doStep(currentCommunicationPoint=k * 0.02, communicationStepSize=0.02)
        rows.append(f.getReal(vrs))
    f.terminate()
    f.freeInstance()
    assert out["rows"] == rows
    for name in ("MavPlant", "IgcController", "WaypointSupervisor"):
        cli = subprocess.run([str(py.parent / "fmpy"), "validate", str(native_fmu(name))],
                             capture_output=True, text=True, env=clean_env(), timeout=900)
        assert cli.returncode == 0 and "No problems found" in cli.stdout, (name, cli.stdout,
                                                                          cli.stderr)
    csv = tmp_path / "plant.csv"
    sim = subprocess.run([str(py.parent / "fmpy"), "simulate", str(plant), "--stop-time", "1",
                          "--output-file", str(csv)], capture_output=True, text=True,
                         env=clean_env(), cwd=tmp_path, timeout=900)
    assert sim.returncode == 0, sim.stderr[-2000:]
    lines = csv.read_text().splitlines()
    assert lines[0].startswith('"time"') and len(lines) > 40, lines[:3]


_FMPY_HOST = r'''
"""The system file of tests/c_host/mission_host.c, flown with fmpy's FMU2Slave alone: the
same lifecycle and tick loop (Gauss-Seidel), rows as JSON. Standard library + fmpy."""
import json, sys
from fmpy.fmi2 import FMU2Slave

fmus, starts, conns, cols, order, period = {}, [], [], [], [], {}
for line in open(sys.argv[1], encoding="utf-8").read().splitlines():
    f = line.split("\t")
    if f[0] == "fmu":
        fmus[f[1]] = FMU2Slave(guid=f[4], unzipDirectory=f[2], modelIdentifier=f[3],
                               instanceName=f[1])
    elif f[0] == "start":
        starts.append(f[1:])
    elif f[0] == "conn":
        conns.append(f[1:])
    elif f[0] == "order":
        order = f[1:]
    elif f[0] == "period":
        period[f[1]] = int(f[2])
    elif f[0] == "run":
        tick_ns, n = int(f[1]), int(f[2])
    elif f[0] == "out":
        cols.append(f[1:])
val = {}
def get(role):
    for r, t, vr in [c for c in cols if c[0] == role] + [(a, t, v) for a, v, _b, _w, t in conns
                                                           if a == role]:
        s = fmus[role]
        val[(r, vr)] = (s.getReal if t == "R" else s.getInteger if t == "I"
                        else s.getBoolean)([int(vr)])[0]
def put(role):
    for a, v, b, w, t in conns:
        if b == role:
            s = fmus[b]
            (s.setReal if t == "R" else s.setInteger if t == "I" else s.setBoolean)(
                [int(w)], [val[(a, v)]])
def apply(phase):
    for role, ph, t, vr, value in starts:
        if ph != phase:
            continue
        s, v = fmus[role], [int(vr)]
        {"R": lambda: s.setReal(v, [float(value)]), "I": lambda: s.setInteger(v, [int(value)]),
         "B": lambda: s.setBoolean(v, [bool(int(value))]),
         "S": lambda: s.setString(v, [value.replace("\\t", "\t").replace("\\n", "\n")
                                     .replace("\\\\", "\\")])}[t]()
for s in fmus.values():
    s.instantiate(loggingOn=True)
for s in fmus.values():
    s.setupExperiment(startTime=0.0)
apply("inst")
for s in fmus.values():
    s.enterInitializationMode()
apply("init")
for _ in fmus:  # one outputs -> inputs pass per component (cosim.system.init_passes)
    for r in order:
        get(r)
    for r in order:
        put(r)
for s in fmus.values():
    s.exitInitializationMode()
for r in order:
    get(r)
row = lambda t: [t] + [float(val[(r, vr)]) for r, _t, vr in cols]
rows = [row(0.0)]
for k in range(n):
    t = k * tick_ns / 1e9
    for r in order:
        if k % period[r]:
            continue
        put(r)
        fmus[r].doStep(currentCommunicationPoint=t, communicationStepSize=period[r] * tick_ns / 1e9)
        get(r)
    rows.append(row((k + 1) * tick_ns / 1e9))
for s in fmus.values():
    s.terminate()
    s.freeInstance()
print(json.dumps({"rows": rows, "python": sys.version.split()[0]}))
'''


def test_fmpy_alone_flies_the_rectangle_with_the_native_fmus(tmp_path):
    """A fresh venv with only fmpy installed flies the rectangle with the three native
    FMUs (a Gauss-Seidel loop on FMU2Slave, the system file of mission_host.c): every
    signal equal to our master's run."""
    import numpy as np

    from mavigc.cosim.engine import run_system

    system, options = _native_rectangle()
    ref = run_system(system, options)
    (tmp_path / "sys").mkdir()
    spec = write_system_file(system, len(ref.time) - 1, ref.columns, tmp_path / "sys")
    py = _venv_with_fmpy_only(tmp_path)
    script = tmp_path / "fmpy_host.py"
    script.write_text(_FMPY_HOST)
    proc = subprocess.run([str(py), str(script), str(spec)], capture_output=True, text=True,
                          env=clean_env(), cwd=tmp_path, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    rows = np.array(json.loads(proc.stdout.strip().splitlines()[-1])["rows"], float)
    assert rows.shape == (len(ref.time), 1 + len(ref.columns))
    assert (rows[:, 0] == ref.time).all() and (rows[:, 1:] == ref.data).all()


# ------------------------------------------------------------------ rebuilt from sources
def test_the_documented_command_rebuilds_an_equal_binary(tmp_path, built_fmus):
    """sources/ is complete: the command in <Name>_fmu.c's header, with fmpy's FMI 2
    headers, builds a binary whose outputs equal the shipped one's bit for bit."""
    import zipfile

    from mavigc.fmi.native.build import CFLAGS, fmi2_headers
    from native_support import cc
    from test_conformance import trajectory

    plant = native_fmu("MavPlant")
    tree = tmp_path / "tree"
    with zipfile.ZipFile(plant) as z:
        z.extractall(tree)
    header = (tree / "sources" / "MavPlant_fmu.c").read_text()
    assert "cc " + " ".join(CFLAGS) in header
    so = tree / "binaries" / "linux64" / "MavPlant.so"
    so.unlink()
    proc = subprocess.run([cc(), *CFLAGS, f"-I{fmi2_headers()}", f"-I{tree / 'sources'}",
                           str(tree / "sources" / "MavPlant_fmu.c"), "-o", str(so), "-lm"],
                          capture_output=True, text=True, cwd=tree / "sources")
    assert proc.returncode == 0, proc.stderr
    rebuilt = tmp_path / "MavPlant.fmu"
    with zipfile.ZipFile(rebuilt, "w") as z:
        for p in sorted(tree.rglob("*")):
            if p.is_file():
                z.write(p, p.relative_to(tree).as_posix())
    assert trajectory(rebuilt, "MavPlant", 200) == trajectory(plant, "MavPlant", 200) \
        == trajectory(built_fmus("MavPlant"), "MavPlant", 200)


def test_mixed_scenario_native_plant_with_pythonfmu_components_in_a_fresh_process(
        built_fmus, tmp_path):
    """`mav-igc run` itself on a scenario that names the native plant (the CLI, the
    results folder): the same summary as the all-pythonfmu run."""
    import tomllib

    from mavigc.mission.campaign.spec import set_key

    doc = (REPO / "scenarios" / "straight.toml").read_text()
    fmus = dict(mission_fmus(built_fmus), plant=native_fmu("MavPlant"))
    data = tomllib.loads(doc)
    for role, p in fmus.items():
        set_key(data, f"{role}.fmu", str(p))
    out = {}
    for label, plant in (("native", fmus["plant"]), ("python", built_fmus("MavPlant"))):
        text = doc.replace("[plant]\n", f'[plant]\nfmu = "{plant}"\n', 1)
        for role in ("controller", "supervisor"):
            text = text.replace(f"[{role}]\n", f'[{role}]\nfmu = "{fmus[role]}"\n', 1)
        text = text.replace("plots = true", "plots = false")
        scn = tmp_path / f"straight_{label}.toml"
        scn.write_text(text)
        proc = subprocess.run([str(Path(sys.executable).with_name("mav-igc")), "run", str(scn),
                               "--quiet", "--out", str(tmp_path / label)], capture_output=True,
                              text=True, cwd=REPO, timeout=600, env=dict(os.environ))
        assert proc.returncode == 0, proc.stderr[-3000:]
        out[label] = json.loads((tmp_path / label / "summary.json").read_text())
    for s in out.values():
        s.pop("wall_time_s", None)
        s.pop("fmus", None)
    assert out["native"] == out["python"]
    assert max_difference(run_mission(REPO / "scenarios" / "straight.toml", fmus),
                          run_mission(REPO / "scenarios" / "straight.toml",
                                      dict(fmus, plant=built_fmus("MavPlant")))) == 0.0


# ------------------------------------------------------------------ libcosim
def _fmus(built_fmus, native: bool) -> dict[str, Path]:
    """The rectangle's three FMUs by role: pythonfmu, or native where a native build
    exists (native.SPECS)."""
    from mavigc.mission.buildcli import NATIVE as SPECS

    return mission_fmus(lambda n: native_fmu(n) if native and n in SPECS else built_fmus(n))


def test_libcosim_flies_the_rectangle_with_the_native_fmus(built_fmus, tmp_path):
    """libcosim (its own master: Jacobi, integer-ns time, dt from rounded times) on the
    rectangle, for as long as our master in libcosim's scheme flies it (with issue 10's
    flight stack the Jacobi loop completes it: 95.02 s, measured; 97.02 s in process (our
    master, Jacobi) with issue 21's
    gains; the earlier gains crashed it near t = 68 s):

    every native FMU is its pythonfmu twin bit for bit also here: all native, native
    controller with pythonfmu plant and supervisor, and all pythonfmu give the same
    numbers, every signal."""
    import numpy as np

    from mavigc.cosim.engine import run_system
    from native_support import mission_system
    from test_interop_libcosim import RUNNER, _libcosim_available

    reason = _libcosim_available()
    if reason:
        pytest.skip(reason)
    runner = tmp_path / "libcosim_runner.py"
    runner.write_text(RUNNER)
    py = _fmus(built_fmus, False)
    nat = _fmus(built_fmus, True)
    system, options = mission_system(REPO / "scenarios" / "rectangle.toml", py, "jacobi")
    jac = run_system(system, options)  # how long the Jacobi loop flies
    n = len(jac.time) - 1
    assert n > 1000, jac.reason
    cols = list(jac.columns)
    starts = {c.role: dict(c.parameters) for c in system.components}
    conns = [(c.from_role, c.from_var, c.to_role, c.to_var) for c in system.connections]
    out = {}
    for label, fmus in (("python", py), ("native", nat),
                        ("native_controller", dict(py, controller=nat["controller"]))):
        spec = {"fmus": {r: str(p) for r, p in fmus.items()}, "step_ns": system.tick_ns,
                "n_steps": n, "starts": starts, "connections": conns, "record": cols}
        sp, op = tmp_path / f"{label}.json", tmp_path / f"{label}_out.json"
        sp.write_text(json.dumps(spec))
        proc = subprocess.run([sys.executable, str(runner), str(sp), str(op)],
                              capture_output=True, text=True, timeout=900)
        assert proc.returncode == 0, proc.stderr[-3000:]
        res = json.loads(op.read_text())
        assert res["error"] == "", res["error"]
        out[label] = np.array(res["rows"], float)
    assert out["native"].shape == (n, len(cols))
    assert np.array_equal(out["native"], out["native_controller"], equal_nan=True)
    assert np.array_equal(out["native"], out["python"], equal_nan=True)
    print(f"libcosim: native = pythonfmu over {n * system.tick:.2f} s ({jac.status})")
    north = out["native"][:, cols.index("plant.north")]
    assert np.ptp(north) > 50.0  # it flew (libcosim vs our master: test_interop_libcosim)


def test_export_ssp_of_a_native_scenario_runs_in_libcosim(built_fmus, tmp_path):
    """`mav-igc export-ssp` of a scenario naming the native FMUs: the .ssp carries them and
    libcosim runs it exactly as when driven directly with the same FMUs and parameters."""
    import zipfile

    import numpy as np

    from mavigc.mission.cli import main
    from native_support import mission_system
    from test_interop_libcosim import RUNNER, _libcosim_available

    reason = _libcosim_available()
    if reason:
        pytest.skip(reason)
    nat = _fmus(built_fmus, True)
    text = (REPO / "scenarios" / "straight.toml").read_text()
    text = text.replace("[plant]\n", f'[plant]\nfmu = "{nat["plant"]}"\n', 1)
    for role in ("controller", "supervisor"):
        text = text.replace(f"[{role}]\n", f'[{role}]\nfmu = "{nat[role]}"\n', 1)
    scenario = tmp_path / "straight_native.toml"
    scenario.write_text(text)
    ssp = tmp_path / "straight_native.ssp"
    assert main(["export-ssp", str(scenario), "--out", str(ssp)]) == 0
    with zipfile.ZipFile(ssp) as z:
        packed = z.read("resources/MavPlant.fmu")
    assert packed == nat["plant"].read_bytes()
    system, _ = mission_system(scenario, nat)
    runner = tmp_path / "runner.py"
    runner.write_text(RUNNER)
    cols = ["plant.north", "plant.east", "plant.h", "supervisor.range",
            "controller.elevator_cmd"]
    starts = {c.role: dict(c.parameters) for c in system.components}
    conns = [(c.from_role, c.from_var, c.to_role, c.to_var) for c in system.connections]
    res = {}
    for label, spec in (("direct", {"fmus": {r: str(p) for r, p in nat.items()},
                                    "step_ns": system.tick_ns, "starts": starts,
                                    "connections": conns}), ("ssp", {"ssp": str(ssp)})):
        spec.update(n_steps=500, record=cols)
        sp, op = tmp_path / f"{label}.json", tmp_path / f"{label}_out.json"
        sp.write_text(json.dumps(spec))
        proc = subprocess.run([sys.executable, str(runner), str(sp), str(op)],
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stderr[-3000:]
        res[label] = json.loads(op.read_text())
        assert res[label]["error"] == ""
    assert np.array_equal(np.array(res["ssp"]["rows"]), np.array(res["direct"]["rows"]))


# ------------------------------------------------------------------ campaigns
def test_a_campaign_flies_the_native_fmus(built_fmus, tmp_path):
    """A plant-scaling campaign through the FMUs (runner = "fmu": each run's scaled data
    file set as param_file), GS and Jacobi: with the native plant among pythonfmu
    components the table is the all-pythonfmu table to the last digit; all three native,
    every number in it within 1e-9 (relative) of it."""
    import csv

    from mavigc.mission.campaign.execute import run_campaign
    from mavigc.mission.campaign.spec import load_campaign

    def campaign(name, fmus):
        body = "".join(f'"{r}.fmu" = "{p}"\n' for r, p in fmus.items())
        body += ('"system.scheme" = { dist = "grid", values = ["gauss-seidel", "jacobi"] }\n'
                 "[plant_scaling]\nmass = { dist = \"uniform\", low = 0.9, high = 1.1 }\n"
                 "s_xx = { dist = \"uniform\", low = 0.8, high = 1.2 }\n")
        text = (f'name = "n"\nscenarios = ["{REPO / "scenarios" / "rectangle.toml"}"]\n'
                f'runs = 4\nseed = 14\ntimeout = 300.0\nrunner = "fmu"\n\n[dispersions]\n'
                f'"duration" = 30.0\n{body}')
        path = tmp_path / f"{name}.toml"
        path.write_text(text)
        run_campaign(load_campaign(path), tmp_path / name, workers=1, progress=False,
                     plots=False)
        with open(tmp_path / name / "table.csv") as f:
            rows = list(csv.reader(f))
        fmu_cols = [i for i, h in enumerate(rows[0]) if h.endswith(".fmu")]
        return [[c for i, c in enumerate(r) if i not in fmu_cols] for r in rows]

    py = _fmus(built_fmus, False)
    nat = _fmus(built_fmus, True)
    ref = campaign("python", py)
    assert len(ref) == 5 and any("complete" in r or "incomplete" in r for r in ref[1:])
    assert campaign("native_plant", dict(py, plant=nat["plant"])) == ref
    got = campaign("native", nat)
    for a, b in zip(got, ref, strict=True):
        for x, y in zip(a, b, strict=True):
            try:
                fx, fy = float(x), float(y)
            except ValueError:
                assert x == y
                continue
            assert fx == fy or abs(fx - fy) <= 1e-9 * max(abs(fx), abs(fy)), (x, y)
