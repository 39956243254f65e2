"""The plant FMU built into a temporary folder, validated and stepped through fmpy.

Reference: the in-process model (plant.integrate with the same substep) must agree to
round-off; the FMU adds only variable copies. fmpy's validator is the conformance gate.
"""

from __future__ import annotations

import numpy as np
import pytest

from fmikit_toys.host import hosted

pytestmark = pytest.mark.integration


def test_plant_fmu_validates_and_has_units(built_fmus):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu
    path = built_fmus("MavPlant")
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    reals = [v for v in md.modelVariables if v.type == "Real"]
    assert reals and all(v.unit for v in reals)
    units = {v.name: v.unit for v in reals}
    assert units["airspeed"] == "m/s" and units["phi"] == "rad" and units["thrust_cmd"] == "N"
    assert md.defaultExperiment.stepSize == "0.02" or float(md.defaultExperiment.stepSize) == 0.02


def test_plant_fmu_matches_in_process_model(built_fmus):
    from mavigc.components.plant.integrate import integrate
    from mavigc.components.plant.interface import PAPER_INITIAL
    from mavigc.components.plant.params import load_params
    from mavigc.components.plant.state import N_INPUTS, N_STATES, S

    with hosted(built_fmus("MavPlant")) as host:
        fmu, vr = host.instantiate("plant"), host.vr
        p = load_params()
        x = [0.0] * N_STATES
        for k, s in (("u", S.U), ("v", S.V), ("w", S.W), ("phi", S.PHI), ("theta", S.THETA),
                     ("h", S.H), ("elevator", S.DE), ("rudder", S.DR)):
            x[s] = PAPER_INITIAL[k]
        names = ["north", "east", "h", "u", "v", "w", "p", "q", "r", "phi", "theta", "psi",
                 "gps_north", "gps_east"]
        slots = [S.NORTH, S.EAST, S.H, S.U, S.V, S.W, S.P, S.Q, S.R, S.PHI, S.THETA, S.PSI]
        gps = (0.0, 0.0)
        for k in range(150):
            cmd = [-0.2592 + 0.05 * np.sin(0.3 * k), 0.1255 - 0.04 * np.cos(0.2 * k), 0.231]
            fmu.setReal([vr["elevator_cmd"], vr["rudder_cmd"], vr["thrust_cmd"]], cmd)
            fmu.doStep(k * 0.02, 0.02)
            u = [0.0] * N_INPUTS
            u[:3] = cmd
            x = integrate(x, u, 0.02, 0.005, p)
            if (k + 1) % 50 == 0:  # 1 Hz GPS fix at t = 1, 2, 3 s
                gps = (x[S.NORTH], x[S.EAST])
            got = fmu.getReal([vr[n] for n in names])
            want = [x[s] for s in slots] + list(gps)
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12,
                                       err_msg=f"step {k}")


def test_plant_fmu_non_finite_input_reaches_the_log(built_fmus):
    from fmpy.fmi1 import FMICallException
    with hosted(built_fmus("MavPlant")) as host:
        fmu = host.instantiate("plant")
        host.set(fmu, "thrust_cmd", float("nan"))
        with pytest.raises(FMICallException):
            fmu.doStep(0.0, 0.02)
    texts = [m[3] for m in host.messages]
    assert any("thrust_cmd" in t and "not finite" in t for t in texts), texts


def test_plant_gps_fixes_every_period_for_any_step(built_fmus):
    """GPS instants are k * gps_period whatever the communication step (here 1/64 s,
    not a multiple of the 5 ms substep): the held fix changes once per second."""
    with hosted(built_fmus("MavPlant")) as host:
        fmu = host.instantiate("plant")
        dt, changes, last = 1 / 64, [], host.real(fmu, "gps_north")
        for k in range(64 * 4):
            fmu.doStep(k * dt, dt)
            g = host.real(fmu, "gps_north")
            if g != last:
                changes.append((k + 1) * dt)
                last = g
    np.testing.assert_allclose(changes, [1.0, 2.0, 3.0, 4.0], atol=0.005)


_HAVE_CC = bool(__import__("shutil").which("cc") or __import__("shutil").which("gcc"))


@pytest.mark.skipif(not _HAVE_CC, reason="no C compiler: the FMU ships no kernel")
def test_plant_fmu_runs_the_compiled_kernel_it_ships(built_fmus):
    """The build puts the kernel and its sidecar in the vendored plant package; the
    sidecar records the very files inside the FMU, so the FMU loads it without
    translating, and says so in its `compiled_kernel` variable."""
    import hashlib
    import json
    import zipfile
    from pathlib import PurePosixPath

    path = built_fmus("MavPlant")
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
        libs = [n for n in names if "/plant/_native/mav150_rk4_" in n and n.endswith(".so")]
        assert len(libs) == 1, libs
        side = json.loads(z.read(libs[0][:-3] + ".json"))
        plant_dir = PurePosixPath(libs[0]).parent.parent
        for name, digest in side["sources"].items():
            assert hashlib.sha256(z.read(f"{plant_dir}/{name}")).hexdigest()[:16] == digest
    with hosted(path) as host:
        fmu = host.instantiate("plant")
        assert host.integer(fmu, "compiled_kernel") == 1


_RUN = """
import json, sys
from fmpy import simulate_fmu
names = ["north", "east", "h", "phi", "theta", "psi", "p", "q", "r", "u", "v", "w",
         "gps_north", "airspeed", "alpha", "beta"]
r = simulate_fmu(sys.argv[1], stop_time=3.0, output_interval=0.02, output=names,
                 start_values={"rudder_cmd": 0.25, "elevator_cmd": -0.3})
print(json.dumps({n: [float(v) for v in r[n]] for n in names}), flush=True)
import os
os._exit(0)  # pythonfmu 0.7.0's exit-time use-after-free (docs/interop.md)
"""


def _run_modes(path: str) -> dict:
    import json
    import os
    import subprocess
    import sys

    out = {}
    for mode in ("python", "c"):
        env = dict(os.environ, MAV_IGC_KERNEL=mode)
        proc = subprocess.run([sys.executable, "-c", _RUN, path], env=env,
                              capture_output=True, text=True, timeout=900)
        assert proc.returncode == 0, proc.stderr[-2000:]
        out[mode] = json.loads(proc.stdout.strip().splitlines()[-1])
    return out


@pytest.mark.skipif(not _HAVE_CC, reason="no C compiler: the FMU ships no kernel")
def test_plant_fmu_python_and_compiled_paths_are_bit_identical(built_fmus):
    """MAV_IGC_KERNEL=python forces the FMU onto its Python stepper: 3 s of a rudder and
    elevator step from the paper's initial conditions through fmpy give the same doubles
    either way."""
    out = _run_modes(str(built_fmus("MavPlant")))
    assert len(out["c"]["phi"]) == 151
    assert out["python"] == out["c"]
    assert abs(out["c"]["phi"][-1]) > 0.1  # a real manoeuvre, not trim held


@pytest.mark.skipif(not _HAVE_CC, reason="no C compiler: the FMU ships no kernel")
def test_plant_fmu_kernel_is_built_from_the_sources_it_ships(tmp_path, built_fmus):
    """Build from a source tree whose equations differ from the host's (gravity doubled
    in u-dot): the FMU's library must be the translation of *those* sources (its digest
    differs from the host's), and its Python and compiled paths must still agree."""
    import shutil
    import zipfile

    from mavigc.components.plant.kernel import c_source
    from mavigc.fmi.build import SRC, FmuSpec, build_fmu
    from mavigc.mission.buildcli import SPECS

    root = tmp_path / "src"
    for pkg in ("mavigc/components/plant", "mavigc/fmi"):
        shutil.copytree(SRC / pkg, root / pkg, ignore=shutil.ignore_patterns("__pycache__",
                                                                             "_native"))
    for init in ("mavigc/__init__.py", "mavigc/components/__init__.py"):
        shutil.copy(SRC / init, root / init)
    dyn = root / "mavigc/components/plant" / "dynamics.py"
    text = dyn.read_text()
    assert text.count("fx * inv_m - g * st") == 1
    dyn.write_text(text.replace("fx * inv_m - g * st", "fx * inv_m - 2.0 * g * st"))
    base = SPECS["MavPlant"]
    spec = FmuSpec(base.name, base.slave, base.packages, data=base.data, exclude=base.exclude,
                   source_roots=(root,), native=base.native)
    path = build_fmu(spec, tmp_path / "out")
    with zipfile.ZipFile(path) as z:
        lib = next(n for n in z.namelist() if n.endswith(".so") and "/_native/" in n)
    assert c_source()[2] not in lib  # not the host's equations
    out = _run_modes(str(path))
    assert out["python"] == out["c"]
    normal = _run_modes(str(built_fmus("MavPlant")))["c"]
    assert abs(out["c"]["u"][-1] - normal["u"][-1]) > 0.1  # the doubled gravity shows
