"""FMI 2.0 conformance of the three mav-igc FMUs (issue "FMI conformance and interoperability").

Every test is parametrised over MavPlant, WaypointSupervisor and IgcController. The
controller is skipped with "controller FMU not built yet" only while the module
src/mavigc/components/igc/fmu.py does not exist; once it exists its build must succeed and pass.

References: FMI 2.0.4 standard (section 2.2.7 causality/variability/initial table,
2.1.8 FMU state, 2.1.5 reset, 4.2.1 logger), `fmpy validate` (fmpy 0.3.32), and the
checklist of /work/shared/notes/fmi-and-cosimulation.md section 4.

The FMUs are driven by one stdlib + fmpy script (`DRIVER`, below). The same text runs
in this process, in subprocesses (test_interop_modules.py) and in a fresh virtual
environment that has only fmpy and numpy (test_self_contained_in_fresh_venv).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SRC = REPO / "src"
NAMES = ("MavPlant", "WaypointSupervisor", "IgcController", "MavEnvironment", "MavSensors",
         "BaselineController")
SLAVE_MODULE = {"MavPlant": SRC / "mavigc" / "components" / "plant" / "fmu.py",
                "WaypointSupervisor": SRC / "mavigc" / "components" / "supervisor" / "fmu.py",
                "IgcController": SRC / "mavigc" / "components" / "igc" / "fmu.py",
                "MavEnvironment": SRC / "mavigc" / "components" / "environment" / "fmu.py",
                "MavSensors": SRC / "mavigc" / "components" / "sensors" / "fmu.py",
                "BaselineController": SRC / "mavigc" / "components" / "baseline" / "fmu.py"}
STEP = 0.02  # [s] docs/develop.md: every FMU runs at 0.02 s

# Inputs as offset + slope*t + amp*sin(omega*t) (Integer: rounded, Boolean: > 0.5);
# inputs not listed stay at their start values. Chosen so the internal state moves:
# the plant flies near the paper's trim with wiggling servos, the supervisor sees a
# MAV heading north-east past its first default waypoint, the controller sees a
# perturbed trim and a mode switch.
DRIVES = {
    "MavEnvironment": {"h": [20.0, 0.5, 1.0, 0.3]},
    "MavSensors": {"north": [0.0, 8.0, 0.0, 0.0], "east": [0.0, 1.0, 1.0, 0.4],
                   "h": [20.0, 0.0, 0.5, 0.5], "u": [7.78, 0.0, 0.1, 1.0],
                   "p": [0.0, 0.0, 0.05, 2.5], "phi": [0.0, 0.0, 0.1, 0.7],
                   "psi": [0.0, 0.1, 0.0, 0.0]},
    "MavPlant": {"elevator_cmd": [-0.2592, 0.0, 0.03, 3.0],
                 "rudder_cmd": [0.1255, 0.0, 0.02, 2.0],
                 "thrust_cmd": [0.231, 0.0, 0.02, 1.0]},
    "WaypointSupervisor": {"gps_north": [0.0, 8.0, 0.0, 0.0],
                           "gps_east": [0.0, 3.0, 2.0, 0.5],
                           "psi": [0.35, 0.0, 0.3, 0.7]},
    "IgcController": {"q": [0.0, 0.0, 0.05, 3.0], "theta": [0.2304, 0.0, 0.02, 2.0],
                      "h": [20.0, 0.0, 0.5, 0.5], "p": [0.0, 0.0, 0.05, 2.5],
                      "r": [0.0, 0.0, 0.05, 1.5], "phi": [-0.0361, 0.0, 0.05, 1.0],
                      "miss_distance": [5.0, -1.0, 0.0, 0.0],
                      "mode": [0.5, 0.0, 0.6, 3.0], "phi_ref": [0.17, 0.0, 0.0, 0.0],
                      "h_ref": [20.0, 0.0, 0.0, 0.0]},
    # the baseline (PN by default): a perturbed trim, a mode switch, the airspeed, the
    # range falling through r0, an altitude step, the L1 geometry and GPS velocity moving
    "BaselineController": {"q": [0.0, 0.0, 0.05, 3.0], "theta": [0.2304, 0.0, 0.02, 2.0],
                           "h": [20.0, 0.0, 0.5, 0.5], "r": [0.0, 0.0, 0.05, 1.5],
                           "phi": [-0.037, 0.0, 0.05, 1.0], "airspeed": [8.0, 0.0, 0.3, 0.8],
                           "gps_v_north": [8.0, 0.0, 0.5, 0.3],
                           "gps_v_east": [0.0, 0.0, 2.0, 0.4],
                           "miss_distance": [5.0, -1.0, 0.0, 0.0],
                           "range": [150.0, -14.0, 5.0, 1.3], "mode": [0.5, 0.0, 0.6, 3.0],
                           "phi_ref": [0.17, 0.0, 0.0, 0.0], "h_ref": [20.0, 0.0, 3.0, 0.2],
                           "cross_track": [5.0, 0.0, 10.0, 0.2],
                           "track_angle_error": [0.3, 0.0, 0.5, 0.4]},
}
# A bad start value per FMU and what its logged message must name.
BAD_START = {
    "MavPlant": ({"param_file": "/nonexistent/mav-igc/plant.toml"}, ["param_file", "nonexistent"]),
    "WaypointSupervisor": ({"waypoints": "north,east;x"}, ["waypoints"]),
    "IgcController": ({"gain_file": "/nonexistent/mav-igc/gains.json"}, ["nonexistent"]),
    "MavEnvironment": ({"gusts": "1,2"}, ["gusts"]),
    "MavSensors": ({"gps_period": -1.0}, ["gps_period"]),
    "BaselineController": ({"param_file": "/nonexistent/mav-igc/baseline.toml"},
                           ["nonexistent"]),
}
# Start values every instance gets, so that the drive moves the outputs: the environment in
# light turbulence (W20 = 7.7 m/s) with a wind shear the altitude drive acts through
BASE_START = {"MavEnvironment": {"w20": 7.7, "shear_east": 0.1}}
# Parameters that are meant to be tunable (changeable between steps). None today.
TUNABLE = {name: set() for name in NAMES}
# Third-party imports an FMU may make; everything else must be stdlib or shipped.
DECLARED_DEPS = {"numpy"}


def require_source(name: str) -> None:
    """Skip the controller only while its FMU module does not exist."""
    if not SLAVE_MODULE[name].is_file():
        pytest.skip("controller FMU not built yet")


@pytest.fixture(params=NAMES)
def fmu(request, built_fmus):
    """(name, path of the built .fmu)."""
    require_source(request.param)
    return request.param, built_fmus(request.param)


DRIVER = r'''
"""Drive FMI 2.0 co-simulation FMUs with fmpy only (stdlib + fmpy; no project code).

python fmu_driver.py SPEC.json OUT.json; SPEC = {"runs": [{"fmu", "instance", "start",
"drive", "steps", "dt"}], "interleave": bool, "absent": [module names]}.
OUT = {"runs": [{"names": [...], "rows": [[...], ...], "messages": [...], "error": str}],
"importable": [...], "executable": sys.executable}.
"""
import importlib.util
import json
import math
import os
import shutil
import sys
from ctypes import byref

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException, calloc, free
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.logging import addLoggerProxy

_KEEP = []  # callbacks must outlive their instances


class Fmu:
    def __init__(self, path):
        self.md = read_model_description(str(path))
        self.dir = extract(str(path))
        self.var = {v.name: v for v in self.md.modelVariables}
        self.outputs = [v for v in self.md.modelVariables if v.causality == "output"]

    def close(self):
        shutil.rmtree(self.dir, ignore_errors=True)


class Instance:
    def __init__(self, fmu, name, start=None, drive=None, init=True):
        self.fmu, self.name, self.drive = fmu, name, dict(drive or {})
        self.start = dict(start or {})
        self.messages = []

        def logger(env, inst, status, category, message):
            text = message.decode(errors="replace") if message else ""
            self.messages.append([status, category.decode() if category else "", text])

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(cb))
        _KEEP.append(cb)
        md = fmu.md
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=fmu.dir,
                               modelIdentifier=md.coSimulation.modelIdentifier,
                               instanceName=name)
        self.slave.instantiate(loggingOn=True, callbacks=cb)
        if init:
            self.initialize()

    def set(self, name, value):
        v = self.fmu.var[name]
        s = self.slave
        if v.type == "Real":
            s.setReal([v.valueReference], [float(value)])
        elif v.type == "Integer":
            s.setInteger([v.valueReference], [int(value)])
        elif v.type == "Boolean":
            s.setBoolean([v.valueReference], [bool(value)])
        else:
            s.setString([v.valueReference], [str(value)])

    def initialize(self, t0=0.0):
        self.slave.setupExperiment(startTime=t0)
        for k, val in self.start.items():
            if self.fmu.var[k].causality == "parameter":
                self.set(k, val)
        self.slave.enterInitializationMode()
        for k, val in self.start.items():
            self.set(k, val)
        self.apply_inputs(t0)
        self.slave.exitInitializationMode()

    def apply_inputs(self, t):
        for name, (a, b, c, w) in self.drive.items():
            x = a + b * t + c * math.sin(w * t)
            typ = self.fmu.var[name].type
            self.set(name, round(x) if typ == "Integer" else (x > 0.5 if typ == "Boolean" else x))

    def step(self, t, dt):
        self.apply_inputs(t)
        self.slave.doStep(currentCommunicationPoint=t, communicationStepSize=dt)

    def outputs(self):
        row = []
        s = self.slave
        for v in self.fmu.outputs:
            vr = [v.valueReference]
            if v.type == "Real":
                row.append(s.getReal(vr)[0])
            elif v.type == "Integer":
                row.append(s.getInteger(vr)[0])
            elif v.type == "Boolean":
                row.append(bool(s.getBoolean(vr)[0]))
        return row

    def close(self):
        self.slave.terminate()
        self.slave.freeInstance()


def main(spec_path, out_path):
    spec = json.load(open(spec_path))
    # before any FMU puts its resources/ folder on sys.path
    importable = [m for m in spec.get("absent", []) if importlib.util.find_spec(m) is not None]
    fmus, runs, out = {}, [], []
    for r in spec["runs"]:
        f = fmus.get(r["fmu"]) or fmus.setdefault(r["fmu"], Fmu(r["fmu"]))
        inst = Instance(f, r["instance"], r.get("start"), r.get("drive"), init=False)
        runs.append((r, inst))
        out.append({"names": [v.name for v in f.outputs], "rows": [], "messages": [],
                    "error": ""})
        try:
            inst.initialize()
        except FMICallException as exc:
            out[-1]["error"] = str(exc)
    order = [[i] for i in range(len(runs))]
    if spec.get("interleave", True):
        order = [list(range(len(runs)))]
    for group in order:
        n = max(runs[i][0]["steps"] for i in group)
        for k in range(n):
            for i in group:
                r, inst = runs[i]
                if k >= r["steps"] or out[i]["error"]:
                    continue
                dt = r.get("dt", 0.02)
                if k == 0:
                    out[i]["rows"].append(inst.outputs())
                try:
                    inst.step(k * dt, dt)
                except FMICallException as exc:
                    out[i]["error"] = str(exc)
                    continue
                out[i]["rows"].append(inst.outputs())
    for i, (r, inst) in enumerate(runs):
        out[i]["messages"] = inst.messages
        if not out[i]["error"]:
            inst.close()
    for f in fmus.values():
        f.close()
    with open(out_path, "w") as fh:
        json.dump({"runs": out, "importable": importable, "executable": sys.executable}, fh)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
    # pythonfmu 0.7.0's exit-time use-after-free can abort the process after the work
    # (docs/interop.md): skip the C exit handlers
    sys.stdout.flush()
    os._exit(0)
'''

_drv: dict = {"__name__": "fmu_driver"}
exec(compile(DRIVER, "fmu_driver.py", "exec"), _drv)  # the same code as in the subprocesses
Fmu, Instance = _drv["Fmu"], _drv["Instance"]
FMICallException = _drv["FMICallException"]


def write_driver(folder: Path) -> Path:
    path = folder / "fmu_driver.py"
    path.write_text(DRIVER)
    return path


def run_driver(python: str | Path, spec: dict, folder: Path, env: dict | None = None) -> dict:
    """Run DRIVER with interpreter `python` in `folder` (not the repo); return its result."""
    drv = write_driver(folder)
    (folder / "spec.json").write_text(json.dumps(spec))
    proc = subprocess.run([str(python), str(drv), "spec.json", "out.json"], cwd=folder,
                          env=env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, f"driver failed ({proc.returncode}):\n{proc.stderr[-3000:]}"
    return json.loads((folder / "out.json").read_text())


def clean_env() -> dict:
    """The environment without anything that would put project code on sys.path."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP", "VIRTUAL_ENV")}
    env["PYTHONNOUSERSITE"] = "1"
    return env


def trajectory(path: Path, name: str, steps: int, start=None, scale=1.0, instance="a",
               dt=STEP):
    """Outputs of a fresh instance driven by DRIVES[name] for `steps` steps (rows 0..steps)."""
    drive = {k: [a, b * scale, c * scale, w] for k, (a, b, c, w) in DRIVES[name].items()}
    f = Fmu(path)
    inst = Instance(f, instance, start, drive)
    rows = [inst.outputs()]
    for k in range(steps):
        inst.step(k * dt, dt)
        rows.append(inst.outputs())
    inst.close()
    f.close()
    return rows


def assert_rows_equal(a, b, what: str, tol: float = 0.0) -> None:
    assert len(a) == len(b), f"{what}: {len(a)} rows vs {len(b)}"
    for k, (ra, rb) in enumerate(zip(a, b, strict=True)):
        for j, (x, y) in enumerate(zip(ra, rb, strict=True)):
            same = (x == y) or (isinstance(x, float) and math.isnan(x) and math.isnan(y))
            if not same and not (tol and abs(x - y) <= tol):
                raise AssertionError(f"{what}: row {k} column {j}: {x!r} != {y!r}")


def raw_initial(path: Path) -> dict:
    """name -> the `initial` attribute as written in modelDescription.xml (None if absent)."""
    import xml.etree.ElementTree as ET

    with zipfile.ZipFile(path) as zf:
        root = ET.fromstring(zf.read("modelDescription.xml"))
    return {sv.get("name"): sv.get("initial") for sv in root.iter("ScalarVariable")}


# ------------------------------------------------------------------ static checks
def test_fmpy_validate_reports_no_problem(fmu):
    from fmpy.validation import validate_fmu

    name, path = fmu
    problems = validate_fmu(str(path))
    assert problems == [], f"{name}: fmpy validate: {problems}"


def test_every_real_has_a_defined_unit(fmu):
    from fmpy import read_model_description

    name, path = fmu
    md = read_model_description(str(path))
    defined = {u.name: u for u in md.unitDefinitions}
    for u in defined.values():
        assert u.baseUnit is not None, f"{name}: unit {u.name} has no BaseUnit"
    for v in md.modelVariables:
        if v.type == "Real":
            assert v.unit, f"{name}: Real '{v.name}' has no unit"
            assert v.unit in defined, f"{name}: unit {v.unit!r} of '{v.name}' is not defined"


def test_causality_variability_initial(fmu):
    """FMI 2.0 section 2.2.7: the table, plus the project's intent (docs/develop.md)."""
    from fmpy import read_model_description

    name, path = fmu
    md = read_model_description(str(path))
    raw = raw_initial(path)  # fmpy fills in defaults; the table is about what is written
    tunable = set()
    for v in md.modelVariables:
        where = f"{name}: {v.causality} '{v.name}'"
        discrete_type = v.type in ("Integer", "Boolean", "String")
        if v.causality == "input":
            assert v.start is not None, f"{where} has no start value"
            assert raw[v.name] is None, f"{where}: inputs take no 'initial'"
            assert v.variability == ("discrete" if discrete_type else "continuous"), where
        elif v.causality == "output":
            assert v.initial in (None, "calculated"), f"{where}: initial={v.initial}"
            if discrete_type:
                assert v.variability == "discrete", f"{where}: variability={v.variability}"
            else:
                assert v.variability in ("continuous", "discrete"), where
        elif v.causality == "parameter":
            assert v.variability in ("fixed", "tunable"), f"{where}: {v.variability}"
            assert v.start is not None, f"{where} has no start value"
            assert v.initial in (None, "exact"), f"{where}: initial={v.initial}"
            if v.variability == "tunable":
                tunable.add(v.name)
        elif v.causality == "calculatedParameter":
            assert v.initial in (None, "calculated", "approx"), where
        else:
            assert v.causality in ("local", "independent"), where
    assert tunable == TUNABLE[name], f"{name}: tunable parameters {tunable} are not intended"
    outputs = {v.name for v in md.modelVariables if v.causality == "output"}
    assert outputs, f"{name}: no outputs"
    assert {u.variable.name for u in md.outputs} == outputs
    assert outputs <= {u.variable.name for u in md.initialUnknowns}


def test_default_experiment_is_the_component_rate(fmu):
    from fmpy import read_model_description

    name, path = fmu
    md = read_model_description(str(path))
    assert md.defaultExperiment is not None and md.defaultExperiment.stepSize is not None
    step = float(md.defaultExperiment.stepSize)
    assert step == STEP, f"{name}: stepSize {step} s, docs/develop.md says {STEP} s"
    # a component-level default (mavigc.fmi.base.MavFmuBase.default_stop_time; tools default
    # to 1 s without one); the paper's missions take 160 s and about 70 s
    assert float(md.defaultExperiment.startTime) == 0.0
    assert float(md.defaultExperiment.stopTime) == 100.0
    var = {v.name: v for v in md.modelVariables}
    if "sample_period" in var:  # supervisor, controller: the step is their own period
        assert float(var["sample_period"].start) == step
    if "substep" in var:  # plant: the step is a whole number of integration substeps
        n = step / float(var["substep"].start)
        assert abs(n - round(n)) < 1e-9 and round(n) >= 1


def test_descriptions_say_what_each_variable_is(fmu):
    from fmpy import read_model_description

    name, path = fmu
    md = read_model_description(str(path))
    assert md.description and len(md.description.split()) >= 3, f"{name}: model description"
    for v in md.modelVariables:
        d = (v.description or "").strip()
        assert len(d.split()) >= 2 and d != v.name, f"{name}: '{v.name}' description {d!r}"


def test_capability_flags_are_deliberate(fmu):
    """The flags a master relies on: no external tool, several instances per process."""
    from fmpy import read_model_description

    name, path = fmu
    cs = read_model_description(str(path)).coSimulation
    with zipfile.ZipFile(path) as zf:
        python = "resources/slavemodule.txt" in zf.namelist()
        deps = (zf.read("documentation/externalDependencies.html").decode() if python
                else "")
    # a pythonfmu FMU: the host's interpreter is the execution tool (CPython >= 3.11 with
    # numpy), its external resources documented (FMI 2.0 section 2.4); a native one needs
    # nothing but the C library
    assert cs.needsExecutionTool is python
    if python:
        assert "CPython &gt;= 3.11" in deps and "numpy" in deps
    assert cs.canBeInstantiatedOnlyOncePerProcess is False  # proven below
    if cs.canSerializeFMUstate:
        assert cs.canGetAndSetFMUstate


def zip_locator(zf: zipfile.ZipFile):
    """mavigc.fmi.build locator over an FMU's resources/ (what the host's sys.path sees)."""
    files = {n[len("resources/"):]: n for n in zf.namelist()
             if n.startswith("resources/") and n.endswith(".py")}

    def locate(mod: str):
        base = mod.replace(".", "/")
        for rel, is_package in ((f"{base}.py", False), (f"{base}/__init__.py", True)):
            if rel in files:
                return rel, zf.read(files[rel]).decode(), is_package
        return None
    return locate, files


def shipped_closure(path: Path):
    """(closure of the slave module over the shipped files, the shipped .py files).

    The same `mavigc.fmi.build.import_closure` that chooses what to vendor, run on the built
    archive: follows imports (also inside functions) through every shipped module the
    slave module (resources/slavemodule.txt) reaches.
    """
    from mavigc.fmi.build import import_closure

    with zipfile.ZipFile(path) as zf:
        locate, files = zip_locator(zf)
        shipped = {n.split("/")[0].removesuffix(".py") for n in files}
        start = zf.read("resources/slavemodule.txt").decode().strip()
        return import_closure([start], locate, shipped.__contains__), files


def reachable_imports(path: Path) -> tuple[set[str], set[str]]:
    """(top-level names imported by the code the FMU can run, shipped top-level names)."""
    closure, files = shipped_closure(path)
    imports = set(closure.external) | {m.split(".")[0] for m in closure.modules}
    return imports, {n.split("/")[0].removesuffix(".py") for n in files}


def test_shipped_code_imports_only_declared_dependencies(fmu):
    """Everything the FMU can import is stdlib, shipped (vendored tree, pythonfmu) or numpy."""
    name, path = fmu
    imports, shipped = reachable_imports(path)
    third_party = imports - shipped - set(sys.stdlib_module_names) - {"__future__"}
    assert third_party <= DECLARED_DEPS, f"{name}: undeclared imports {sorted(third_party)}"
    assert "pythonfmu" in shipped, f"{name}: pythonfmu must ship inside the FMU"


def test_ships_its_import_closure_and_declared_data_only(fmu):
    """Issue 11 item 4: every vendored .py is reached from the slave module; the other
    vendored files are the spec's data and native parts; every .pyc is the hash-checked
    bytecode of a shipped source (no __pycache__ leftovers)."""
    import importlib.util
    from pathlib import PurePosixPath

    from mavigc.mission.buildcli import SPECS

    name, path = fmu
    closure, files = shipped_closure(path)
    spec = SPECS[name]
    with zipfile.ZipFile(path) as zf:
        names = zf.namelist()
        vendor = zf.read("resources/slavemodule.txt").decode().strip().removesuffix("_slave")
        vendored = {n for n in files if n.startswith(vendor + "/")}
        reached = set(closure.modules.values())
        assert vendored - reached == set(), f"{name}: shipped but never imported"
        assert not closure.missing, f"{name}: imports that do not resolve {closure.missing}"
        other = sorted(n[len(f"resources/{vendor}/"):] for n in names
                       if n.startswith(f"resources/{vendor}/") and not n.endswith((".py", ".pyc")))
        for rel in other:
            assert any(PurePosixPath(rel).match(p) for p in spec.data) or any(
                rel.startswith(folder + "/") for folder, _ in spec.native), (name, rel)
        for n in (n for n in names if n.endswith(".pyc")):
            p = PurePosixPath(n)
            assert p.parent.name == "__pycache__", n
            src = str(p.parent.parent / (p.name.split(".")[0] + ".py"))
            assert src in names, f"{name}: {n} has no source (a leftover)"
            head = zf.read(n)[:16]
            assert int.from_bytes(head[4:8], "little") == 0b11, n  # CHECKED_HASH
            assert head[8:16] == importlib.util.source_hash(zf.read(src)), n
    if name == "IgcController":  # the example: one constant from plant.paper
        assert f"{vendor}/mavigc/components/plant/paper.py" in vendored
        for rel in ("mavigc/components/plant/dynamics.py", "mavigc/components/plant/fmu.py",
                    "mavigc/components/igc/synthesis.py",
                    "mavigc/components/igc/designer.py"):
            assert f"{vendor}/{rel}" not in vendored, rel
    if name == "MavSensors":  # plant.dynamics.ground_velocity, not the plant's model
        assert f"{vendor}/mavigc/components/plant/dynamics.py" in vendored
        for rel in ("stepper.py", "fmu.py", "kernel.py", "integrate.py"):
            rel = f"mavigc/components/plant/{rel}"
            assert f"{vendor}/{rel}" not in vendored, rel


def test_declares_origin_license_and_host_python(fmu):
    """Issue 12 "What the FMUs declare": author, version (the project's), license,
    copyright, generationTool naming mav-igc and pythonfmu, the host's Python in the
    description and in documentation/index.html (FMI 2.0's documentation entry point)."""
    import tomllib
    import xml.etree.ElementTree as ET

    name, path = fmu
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    need = project["requires-python"].removeprefix(">=")
    with zipfile.ZipFile(path) as zf:
        root = ET.fromstring(zf.read("modelDescription.xml"))
        page = zf.read("documentation/index.html").decode()
        license_text = zf.read("documentation/licenses/license.txt").decode()
    a = root.attrib
    assert a["version"] == project["version"] and a["license"] == project["license"] == "MIT"
    assert a["author"] == "the mav-igc developers"
    assert a["copyright"].startswith("Copyright (c) 2026 the mav-igc developers")
    tool = f"mav-igc {project['version']} (mavigc.fmi.build) with pythonfmu 0.7.0"
    assert a["generationTool"] == tool
    assert f"CPython >= {need} with numpy" in a["description"]
    assert f"CPython &gt;= {need} in the host process" in page
    assert license_text == (REPO / "LICENSE").read_text()
    for v in root.iter("ScalarVariable"):
        assert f"<td>{v.get('name')}</td>" in page


# ------------------------------------------------------------------ behaviour
def test_fmu_state_restores_the_trajectory(fmu):
    """canGetAndSetFMUstate: save at t1, run to t2, restore, rerun: the same samples.

    Also, when serialisation is claimed: the serialised bytes restore the trajectory in
    a second, fresh instance (FMI 2.0 section 2.1.8).
    """
    from fmpy import read_model_description

    name, path = fmu
    cs = read_model_description(str(path)).coSimulation
    if not cs.canGetAndSetFMUstate:
        pytest.skip(f"{name} does not claim canGetAndSetFMUstate (nothing to prove)")
    f = Fmu(path)
    try:
        inst = Instance(f, "s", BASE_START.get(name), DRIVES[name])
        k1, k2 = 30, 80
        for k in range(k1):
            inst.step(k * STEP, STEP)
        state = inst.slave.getFMUstate()
        blob = inst.slave.serializeFMUstate(state) if cs.canSerializeFMUstate else None
        first = []
        for k in range(k1, k2):
            inst.step(k * STEP, STEP)
            first.append(inst.outputs())
        inst.slave.setFMUstate(state)
        again = []
        for k in range(k1, k2):
            inst.step(k * STEP, STEP)
            again.append(inst.outputs())
        assert_rows_equal(first, again, f"{name}: after setFMUstate")
        assert first[0] != first[-1], f"{name}: the drive does not move the outputs"
        inst.slave.freeFMUstate(state)
        if blob is not None:
            other = Instance(f, "t", BASE_START.get(name), DRIVES[name])
            for k in range(7):  # somewhere else entirely
                other.step(k * STEP, STEP)
            st2 = other.slave.deSerializeFMUstate(blob)
            other.slave.setFMUstate(st2)
            third = []
            for k in range(k1, k2):
                other.step(k * STEP, STEP)
                third.append(other.outputs())
            assert_rows_equal(first, third, f"{name}: deserialised state in a new instance")
            other.slave.freeFMUstate(st2)
            other.close()
        inst.close()
    finally:
        f.close()


def test_variable_step_claim_holds(fmu):
    """canHandleVariableCommunicationStepSize: two half steps (inputs held over each 0.02 s)
    land on the same outputs at the 0.02 s grid as one full step."""
    from fmpy import read_model_description

    name, path = fmu
    cs = read_model_description(str(path)).coSimulation
    if not cs.canHandleVariableCommunicationStepSize:
        pytest.skip(f"{name} declares a fixed communication step")
    f = Fmu(path)
    try:
        full = Instance(f, "full", None, DRIVES[name])
        half = Instance(f, "half", None, DRIVES[name])
        for k in range(60):
            t = k * STEP
            full.step(t, STEP)
            half.step(t, STEP / 2)
            half.slave.doStep(currentCommunicationPoint=t + STEP / 2,
                              communicationStepSize=STEP / 2)  # inputs held
            assert_rows_equal([full.outputs()], [half.outputs()], f"{name}: t={t + STEP:.2f}",
                              tol=1e-12)
        full.close()
        half.close()
    finally:
        f.close()


def test_reset_gives_the_trajectory_of_a_fresh_instance(fmu):
    name, path = fmu
    fresh = trajectory(path, name, 60)
    f = Fmu(path)
    try:
        inst = Instance(f, "r", None, DRIVES[name])
        for k in range(45):  # go somewhere, then reset
            inst.step(k * STEP, STEP)
        inst.slave.reset()
        inst.initialize()
        rows = [inst.outputs()]
        for k in range(60):
            inst.step(k * STEP, STEP)
            rows.append(inst.outputs())
        inst.close()
    finally:
        f.close()
    assert_rows_equal(fresh, rows, f"{name}: after fmi2Reset")


def test_two_instances_in_one_process_stay_independent(fmu):
    """Interleaved instances with different drives equal their solo runs, sample for sample."""
    name, path = fmu
    start = BASE_START.get(name)
    solo_a = trajectory(path, name, 50, start, scale=1.0)
    solo_b = trajectory(path, name, 50, start, scale=-0.5)
    assert solo_a != solo_b
    f = Fmu(path)
    try:
        da = DRIVES[name]
        db = {k: [a, -0.5 * b, -0.5 * c, w] for k, (a, b, c, w) in da.items()}
        a = Instance(f, "a", start, da)
        b = Instance(f, "b", start, db)
        ra, rb = [a.outputs()], [b.outputs()]
        for k in range(50):
            a.step(k * STEP, STEP)
            b.step(k * STEP, STEP)
            ra.append(a.outputs())
            rb.append(b.outputs())
        a.close()
        b.close()
    finally:
        f.close()
    assert_rows_equal(solo_a, ra, f"{name}: instance a beside b")
    assert_rows_equal(solo_b, rb, f"{name}: instance b beside a")


def test_exception_in_the_fmu_reaches_the_host_logger(fmu):
    """A bad start value raises inside the FMU; its message reaches the logger callback."""
    name, path = fmu
    start, words = BAD_START[name]
    f = Fmu(path)
    try:
        inst = Instance(f, "bad", start, DRIVES[name], init=False)
        with pytest.raises(FMICallException) as info:
            inst.initialize()
        assert info.value.status in (3, 4)  # Error or Fatal, never OK
        # The failed instance is dropped, not used (FMI 2.0: after Fatal, no more calls).
    finally:
        f.close()
    text = "\n".join(m[2] for m in inst.messages)
    for w in words:
        assert w in text, f"{name}: {w!r} not in the logged messages:\n{text}"
    assert any(m[0] >= 3 for m in inst.messages), inst.messages


def test_plant_nan_command_is_discarded_with_its_message(built_fmus):
    path = built_fmus("MavPlant")
    f = Fmu(path)
    try:
        inst = Instance(f, "nan", None, {})
        inst.step(0.0, STEP)
        inst.set("elevator_cmd", float("nan"))
        with pytest.raises(FMICallException) as info:
            inst.slave.doStep(currentCommunicationPoint=STEP, communicationStepSize=STEP)
        assert info.value.status == 2  # Discard (mavigc.fmi README: "stop the run")
        text = "\n".join(m[2] for m in inst.messages)
        assert "elevator_cmd" in text and "not finite" in text, text
        assert any(m[1] == "logStatusError" for m in inst.messages)
        inst.close()
    finally:
        f.close()


# ------------------------------------------------------------------ fresh venv
def _fresh_venv(root: Path, base: str | None = None) -> Path:
    """A venv without system site-packages and without this project: pip install fmpy numpy.

    `base`: the interpreter to make it from (default: the one this venv was made from);
    pip's wheel cache makes a repeat install take ~10 s (measured; cold: downloads fmpy,
    numpy, lxml, cmake ...).
    """
    venv = root / "venv"
    base = base or getattr(sys, "_base_executable", sys.executable)
    subprocess.run([base, "-m", "venv", str(venv)], check=True, env=clean_env(),
                   capture_output=True, timeout=900)
    py = venv / "bin" / "python"
    proc = subprocess.run([str(py), "-m", "pip", "install", "--quiet", "--only-binary", ":all:",
                           "fmpy", "numpy"], env=clean_env(), capture_output=True, text=True,
                          timeout=900)
    assert proc.returncode == 0, f"pip install fmpy numpy failed:\n{proc.stderr[-3000:]}"
    return py


@pytest.mark.integration
def test_self_contained_in_fresh_venv(built_fmus, tmp_path):
    """Each FMU runs in a fresh venv that has fmpy and numpy only (no project, no pythonfmu,
    no scipy): the same samples as in the project's venv."""
    paths = {n: built_fmus(n) for n in NAMES if SLAVE_MODULE[n].is_file()}
    spec = {"runs": [{"fmu": str(p), "instance": n, "drive": DRIVES[n], "steps": 100}
                     for n, p in paths.items()],
            "interleave": True,
            "absent": ["mavigc", "plant", "supervisor", "controller", "master", "pythonfmu",
                       "scipy", "mav_igc"]}
    py = _fresh_venv(tmp_path)
    (tmp_path / "fresh").mkdir()
    (tmp_path / "ours").mkdir()
    fresh = run_driver(py, spec, tmp_path / "fresh", env=clean_env())
    ours = run_driver(sys.executable, spec, tmp_path / "ours", env=clean_env())
    assert fresh["importable"] == [], f"the fresh venv can import {fresh['importable']}"
    assert Path(fresh["executable"]).parent == py.parent
    for n, a, b in zip(paths, fresh["runs"], ours["runs"], strict=True):
        assert a["error"] == "" and b["error"] == "", (n, a, b["error"])
        assert len(a["rows"]) == 101
        assert_rows_equal(b["rows"], a["rows"], f"{n}: fresh venv vs project venv")
    if not SLAVE_MODULE["IgcController"].is_file():
        pytest.skip("controller FMU not built yet (plant and supervisor passed)")


def _older_python() -> str | None:
    """A CPython one minor version below the FMUs' requirement, if this machine has one
    (on PATH without pyenv's shims, which need pyenv's environment, or under ~/.pyenv)."""
    import shutil
    import tomllib

    need = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["requires-python"]
    major, minor = map(int, need.removeprefix(">=").split("."))
    exe = f"python{major}.{minor - 1}"
    path = os.pathsep.join(p for p in os.environ.get("PATH", "").split(os.pathsep)
                           if "shims" not in Path(p).parts)
    pyenv = Path.home() / ".pyenv" / "versions"
    candidates = [shutil.which(exe, path=path)] + sorted(
        str(p) for p in pyenv.glob(f"{major}.{minor - 1}.*/bin/{exe}"))
    for cand in filter(None, candidates):
        probe = subprocess.run([cand, "-c", "import sys; print(*sys.version_info[:2])"],
                               capture_output=True, text=True, env=clean_env())
        if probe.returncode == 0 and probe.stdout.split() == [str(major), str(minor - 1)]:
            return cand
    return None


@pytest.mark.integration
def test_older_python_host_gets_one_clear_line(built_fmus, tmp_path):
    """Issue 12: a Python 3.10 host failed at instantiate with a bare "No module named
    'tomllib'" (and pythonfmu passes no exception text on). Now instantiation succeeds and
    the first call fails (fmi2Fatal) with a line saying which Python the FMU needs."""
    older = _older_python()
    if older is None:
        pytest.skip("no CPython older than the requirement on this machine")
    py = _fresh_venv(tmp_path, base=older)
    spec = {"runs": [{"fmu": str(built_fmus(n)), "instance": n, "drive": DRIVES[n], "steps": 3}
                     for n in NAMES if SLAVE_MODULE[n].is_file()], "interleave": True}
    (tmp_path / "old").mkdir()
    out = run_driver(py, spec, tmp_path / "old", env=clean_env())
    version = subprocess.run([str(py), "-c", "import sys; print(sys.version.split()[0])"],
                             capture_output=True, text=True, check=True).stdout.strip()
    for run in out["runs"]:
        assert "fmi2SetupExperiment failed with status 4" in run["error"], run["error"]
        lines = [m[2] for m in run["messages"] if m[0] == 3 and m[1] == "logStatusError"]
        assert any("needs CPython >= 3.11 in the host process" in t
                   and f"embeds Python {version}" in t for t in lines), run["messages"]
