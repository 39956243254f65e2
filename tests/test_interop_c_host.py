"""A host that is not Python: tests/c_host/fmu_host.c loads each FMU's binary with dlopen,
instantiates it, steps it, and prints its Real outputs; they equal fmpy's to the last bit.

The C program is compiled here with the system's C compiler against the FMI 2 headers that
fmpy ships (site-packages/fmpy/c-code), so nothing is downloaded. pythonfmu's Linux binary
leaves the CPython symbols unresolved, so a C host needs libpython preloaded (the test
proves both: without LD_PRELOAD dlopen fails with "undefined symbol: _Py_...", with it the
samples match). The command line is the one in docs/interop.md:

    LD_PRELOAD=$LIBDIR/$INSTSONAME PYTHONHOME=$BASE_PREFIX PYTHONPATH=$NUMPY_SITE \
        fmu_host DIR MODEL_IDENTIFIER GUID N_STEPS STEP_SIZE OUT_VRS [VR=VALUE ...]
"""

from __future__ import annotations

import shutil
import subprocess
import sysconfig
import zipfile
from pathlib import Path

import pytest

from test_conformance import NAMES, STEP, Fmu, Instance, clean_env, require_source

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "c_host" / "fmu_host.c"
# One Real input per FMU moved off its start value, so the run is not trivial.
START = {"MavPlant": {"elevator_cmd": -0.25, "rudder_cmd": 0.14},
         "WaypointSupervisor": {"gps_east": 7.0, "psi": 0.3},
         "IgcController": {"h": 19.0, "phi": 0.05},
         "MavEnvironment": {"w20": 7.7},  # light turbulence: the outputs move
         "MavSensors": {"north": 3.0, "phi": 0.1},
         "BaselineController": {"h": 19.0, "phi": 0.05}}
N_STEPS = 60

pytestmark = pytest.mark.integration


def fmi2_headers() -> Path:
    import fmpy

    inc = Path(fmpy.__file__).parent / "c-code"
    assert (inc / "fmi2Functions.h").is_file(), f"fmpy ships no FMI 2 headers in {inc}"
    return inc


def libpython() -> Path:
    """The shared libpython of the interpreter running the tests (what to LD_PRELOAD)."""
    libdir, soname = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME")
    path = Path(libdir or "") / (soname or "")
    if not path.is_file():
        pytest.skip(f"this Python has no shared libpython ({path}); a C host cannot embed it")
    return path


def host_env() -> dict:
    """LD_PRELOAD libpython; PYTHONHOME = its prefix; PYTHONPATH = where numpy is (only)."""
    import sys

    import numpy

    env = clean_env()
    env["LD_PRELOAD"] = str(libpython())
    env["PYTHONHOME"] = sys.base_prefix
    env["PYTHONPATH"] = str(Path(numpy.__file__).resolve().parents[1])
    return env


@pytest.fixture(scope="module")
def c_host(tmp_path_factory) -> Path:
    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if cc is None:
        pytest.skip("no C compiler (cc, gcc or clang) on PATH")
    exe = tmp_path_factory.mktemp("c_host") / "fmu_host"
    cmd = [cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-O1", f"-I{fmi2_headers()}",
           str(SOURCE), "-o", str(exe), "-ldl"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stderr}"
    return exe


def _unzip(fmu: Path, folder: Path):
    from fmpy import read_model_description

    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(folder)
    return read_model_description(str(fmu))


def _run_host(exe, folder, md, steps, env, start):
    var = {v.name: v for v in md.modelVariables}
    outs = [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    args = [str(exe), str(folder), md.coSimulation.modelIdentifier, md.guid, str(steps),
            repr(STEP), ",".join(str(v.valueReference) for v in outs)]
    args += [f"{var[k].valueReference}={v!r}" for k, v in start.items()]
    proc = subprocess.run(args, capture_output=True, text=True, env=env, timeout=900)
    return proc, outs


@pytest.mark.parametrize("name", NAMES)
def test_c_host_steps_each_fmu_like_fmpy(name, built_fmus, c_host, tmp_path):
    require_source(name)
    path = built_fmus(name)
    md = _unzip(path, tmp_path / "fmu")
    proc, outs = _run_host(c_host, tmp_path / "fmu", md, N_STEPS, host_env(), START[name])
    assert proc.returncode == 0, proc.stderr[-3000:]
    rows = [[float(x) for x in line.split(",")] for line in proc.stdout.splitlines()]
    assert len(rows) == N_STEPS + 1

    f = Fmu(path)  # the same run through fmpy, in this process
    inst = Instance(f, "fmpy", START[name], None)
    idx = [i for i, v in enumerate(f.outputs) if v.type == "Real"]
    ref = [[row[i] for i in idx] for row in [inst.outputs()]]
    for k in range(N_STEPS):
        inst.step(k * STEP, STEP)
        ref.append([inst.outputs()[i] for i in idx])
    inst.close()
    f.close()
    for k, (got, want) in enumerate(zip(rows, ref, strict=True)):
        assert got[0] == k * STEP
        assert got[1:] == want, f"{name}: step {k}: C host {got[1:]} != fmpy {want}"
    if name != "WaypointSupervisor":  # its outputs are a function of the (constant) inputs
        assert len({tuple(r[1:]) for r in rows}) > 1, f"{name}: outputs never moved"
    assert any(x != 0.0 for x in rows[-1][1:]), f"{name}: all outputs zero"
    assert [v.name for v in outs]


def test_c_host_needs_libpython_preloaded(built_fmus, c_host, tmp_path):
    """Without LD_PRELOAD the binary cannot be loaded: CPython symbols are unresolved."""
    path = built_fmus("MavPlant")
    md = _unzip(path, tmp_path / "fmu")
    env = host_env()
    del env["LD_PRELOAD"]
    proc, _ = _run_host(c_host, tmp_path / "fmu", md, 1, env, {})
    assert proc.returncode == 1
    assert "undefined symbol: _Py" in proc.stderr or "undefined symbol: Py" in proc.stderr, \
        proc.stderr


def test_c_host_shows_the_fmu_error_message(built_fmus, c_host, tmp_path):
    """A NaN command makes the plant discard the step; the C logger prints its message."""
    path = built_fmus("MavPlant")
    md = _unzip(path, tmp_path / "fmu")
    proc, _ = _run_host(c_host, tmp_path / "fmu", md, 2, host_env(), {"elevator_cmd": float("nan")})
    assert proc.returncode == 1
    assert "fmi2DoStep returned status 2" in proc.stderr, proc.stderr
    assert "elevator_cmd" in proc.stderr and "not finite" in proc.stderr, proc.stderr
