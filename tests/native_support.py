"""Shared by tests/test_native_*.py: native FMUs built once per test process, the C
compiler, the staged sources, runs of our master on scenarios with chosen FMU files."""

from __future__ import annotations

import atexit
import importlib
import math
import os
import shutil
import subprocess
import tempfile
import tomllib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent
_ROOT: list[Path] = []
_BUILT: dict[str, Path] = {}


def _root() -> Path:
    """This test process's build folder, removed when the process ends."""
    if not _ROOT:
        _ROOT.append(Path(tempfile.mkdtemp(prefix="native-tests-")))
        atexit.register(shutil.rmtree, _ROOT[0], ignore_errors=True)
    return _ROOT[0]


def cc() -> str:
    exe = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if exe is None:
        pytest.skip("no C compiler (cc, gcc or clang) on PATH")
    return exe


def native_fmu(name: str) -> Path:
    """The native FMU `name` (native.SPECS), built once per test process."""
    from mavigc.fmi.native.build import build_native_fmu
    from mavigc.mission.buildcli import NATIVE as SPECS

    cc()
    if name not in _BUILT:
        _BUILT[name] = build_native_fmu(SPECS[name], _root() / "fmus")
    return _BUILT[name]


def mission_fmus(build) -> dict[str, Path]:
    """The FMUs of a mission's required roles by role, each `build(name)` (`native_fmu`, or
    the `built_fmus` fixture for the pythonfmu ones): {"plant": MavPlant, "controller":
    IgcController, "supervisor": WaypointSupervisor} (the roles and their FMU names:
    mission.roles.ROLES)."""
    from mavigc.mission.roles import OPTIONAL_ROLES, ROLES

    return {role: build(spec.fmu_name) for role, spec in ROLES.items()
            if role not in OPTIONAL_ROLES}


def native_fixture(name: str):
    """A module-scoped fixture of the native FMU `name` (`native_fmu`), named by the
    module attribute it is bound to: `plant = native_fixture("MavPlant")`."""
    def fmu() -> Path:
        return native_fmu(name)
    return pytest.fixture(scope="module")(fmu)


def staged_sources(name: str) -> Path:
    """The sources/ folder of the native FMU `name` (unzipped from the build)."""
    import zipfile

    folder = _root() / f"src_{name}"
    if not folder.is_dir():
        with zipfile.ZipFile(native_fmu(name)) as z:
            z.extractall(folder)
    return folder / "sources"


def compile_probe(source: Path, sources: Path, exe: Path) -> Path:
    """A C test program that #includes an FMU's translation unit."""
    from mavigc.fmi.native.build import CFLAGS, fmi2_headers

    flags = [f for f in CFLAGS if f not in ("-shared", "-fPIC", "-fvisibility=hidden")]
    cmd = [cc(), *flags, "-Wno-unused-function", f"-I{fmi2_headers()}", f"-I{sources}",
           str(source), "-o", str(exe), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stderr}"
    return exe


def mission_system(scenario: Path, fmus: dict[str, Path], scheme: str | None = None,
                   **overrides):
    """(System, RunOptions) of `scenario` with the FMU files `fmus` by role; `overrides`
    set scenario keys ("plant.parameters.param_file": ...)."""
    from dataclasses import replace

    from mavigc.mission.campaign.spec import set_key
    from mavigc.mission.scenario import build_system, load_scenario

    doc = tomllib.loads(Path(scenario).read_text(encoding="utf-8"))
    for role, path in fmus.items():
        doc.setdefault(role, {})["fmu"] = str(path)
    for key, value in overrides.items():
        set_key(doc, key, value)
    sc = load_scenario(scenario, data=doc)
    if scheme is not None:
        sc = replace(sc, scheme=scheme)
    return build_system(sc)


def run_mission(scenario: Path, fmus: dict[str, Path], scheme: str | None = None,
                **overrides):
    """Our master (cosim.engine.run_system) on `scenario` with the FMU files `fmus`."""
    from mavigc.cosim.engine import run_system

    return run_system(*mission_system(scenario, fmus, scheme, **overrides))


def max_difference(a, b) -> float:
    """The largest |a - b| over two RunResults' data (same shape; NaN == NaN)."""
    import numpy as np

    assert a.columns == b.columns, (a.columns, b.columns)
    assert a.data.shape == b.data.shape, (a.data.shape, b.data.shape)
    both_nan = np.isnan(a.data) & np.isnan(b.data)
    d = np.where(both_nan, 0.0, np.abs(a.data - b.data))
    return float(np.nanmax(d)) if d.size else 0.0


#: the missions the native FMUs are flown on: the paper's two and scenarios/suite/
#: (issue 10's mission suite), as paths relative to scenarios/
PAPER_MISSIONS = ("straight", "rectangle")
SUITE_MISSIONS = tuple(f"suite/{p.stem}" for p in sorted((REPO / "scenarios" / "suite")
                                                          .glob("*.toml")))
#: with MAV_IGC_SLOW=1 the per-component mission checks fly the suite too
SLOW = os.environ.get("MAV_IGC_SLOW", "") not in ("", "0")


def pythonfmu_run(scenario: str, built_fmus):
    """Our master on scenarios/<scenario>.toml with the three pythonfmu FMUs (the
    reference run), once per test process."""
    if scenario not in _PY_RUNS:
        py = mission_fmus(built_fmus)
        _PY_RUNS[scenario] = (py, run_mission(REPO / "scenarios" / f"{scenario}.toml", py))
    return _PY_RUNS[scenario]


_PY_RUNS: dict = {}


# ------------------------------------------------------------------ the C mission host
def compile_host(exe: Path, source: Path | None = None) -> Path:
    """tests/c_host/mission_host.c (no Python in it), against fmpy's FMI 2 headers."""
    from mavigc.fmi.native.build import fmi2_headers

    src = source or HERE / "c_host" / "mission_host.c"
    cmd = [cc(), "-std=c99", "-Wall", "-Wextra", "-Werror", "-O1", "-g", f"-I{fmi2_headers()}",
           str(src), "-o", str(exe), "-ldl"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stderr}"
    return exe


def _escape(text: str) -> str:
    return text.replace("\\", "\\\\").replace("\t", "\\t").replace("\n", "\\n")


def write_system_file(system, n_ticks: int, columns: list[str], folder: Path) -> Path:
    """The system file mission_host.c reads: the FMUs (extracted into `folder`), their
    start values in fmpy's phases (as cosim.engine applies them), connections, order,
    scheme, periods, the tick, `n_ticks`, and the recorded `columns` ("role.variable")."""
    import zipfile

    from fmpy.simulation import settable_in_initialization_mode, settable_in_instantiated

    from mavigc.cosim.system import resolve

    system = resolve(system)
    code = {"Real": "R", "Integer": "I", "Boolean": "B", "String": "S"}
    lines = []
    for c in system.components:
        itf = c.interface
        unzip = folder / c.role
        with zipfile.ZipFile(itf.path) as z:
            z.extractall(unzip)
        lines.append(f"fmu\t{c.role}\t{unzip}\t{itf.model_identifier}\t{itf.guid}")
    for c in system.components:
        md = c.interface.md
        pending = dict(c.parameters)
        for phase, settable in (("inst", settable_in_instantiated),
                                ("init", settable_in_initialization_mode)):
            for v in md.modelVariables:
                if v.name not in pending or not settable(v):
                    continue
                value = pending.pop(v.name)
                text = (repr(float(value)) if v.type == "Real" else str(int(bool(value)))
                        if v.type == "Boolean" else str(int(value)) if v.type == "Integer"
                        else _escape(str(value)))
                lines.append(f"start\t{c.role}\t{phase}\t{code[v.type]}\t{v.valueReference}"
                             f"\t{text}")
        assert not pending, pending
    for con in system.connections:
        src = system.component(con.from_role).interface.variables[con.from_var]
        dst = system.component(con.to_role).interface.variables[con.to_var]
        lines.append(f"conn\t{con.from_role}\t{src.vr}\t{con.to_role}\t{dst.vr}"
                     f"\t{code[dst.type]}")
    lines.append("order\t" + "\t".join(system.order))
    lines.append(f"scheme\t{system.scheme}")
    for c in system.components:
        lines.append(f"period\t{c.role}\t{system.period_ticks(c.role)}")
    lines.append(f"run\t{system.tick_ns}\t{n_ticks}")
    for col in columns:
        role, name = col.split(".", 1)
        v = system.component(role).interface.variables[name]
        lines.append(f"out\t{role}\t{code[v.type]}\t{v.vr}")
    path = folder / "system.txt"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def read_host_rows(stdout: str):
    import numpy as np

    rows = [[float(x) for x in line.split(",")] for line in stdout.splitlines() if line]
    return np.asarray(rows, dtype=np.float64)


def stepper_trajectory(component: str, steps: int, drive: dict, dt: float, start=None,
                       states: list | None = None) -> list[list[float]]:
    """The STEPPER of mavigc.components.<component> driven as test_conformance.trajectory
    drives an FMU (input = a + b t + c sin(w t) per `drive` entry, Integers rounded;
    parameters `start`): the output rows, the law's state after each step appended to
    `states`."""
    pkg = f"mavigc.components.{component}"
    d = importlib.import_module(f"{pkg}.interface").DECLARATION
    stepper = importlib.import_module(f"{pkg}.stepper").STEPPER

    def inputs(t):
        u = d.start_values("input")
        for name, (a, b, c, w) in drive.items():
            x = a + b * t + c * math.sin(w * t)
            u[name] = round(x) if d.var(name).type == "Integer" else x
        return d.Inputs(**u)

    cfg = stepper.configure(stepper.parameter_values(start))
    x = stepper.initial(0.0, inputs(0.0), cfg)
    rows = [list(stepper.output(0.0, x, inputs(0.0), cfg))]
    for k in range(steps):
        x, y = stepper.step(k * dt, dt, x, inputs(k * dt), cfg)
        rows.append(list(y))
        if states is not None:
            states.append(list(x))
    return rows
