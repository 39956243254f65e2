"""Toy FMUs built with mavigc.fmi.build and run through fmpy's low-level FMI 2.0 API.

References: analytic lag solution y(t) = u (1 - exp(-t/tau)) (toylag/model.py);
FMI 2.0.4 fmi2GetFMUstate/SetFMUstate/Reset semantics; fmpy.validation.validate_fmu.
"""

import math

import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from fmikit_toys.host import hosted
from fmikit_toys.specs import CLASH_A, CLASH_B, GUARDTOY, TOYLAG
from mavigc.fmi.errors import FmuBuildError
from mavigc.mission.buildcli import SPECS

pytestmark = pytest.mark.integration

H = 0.1  # s, communication step of the toy (its DefaultExperiment stepSize)
TAU = 0.5  # s, the toy's lag time constant (toylag/data/lag.toml)


def _run(host, fmu, t0_tick, n_steps):
    """Step n_steps from tick t0_tick on the integer grid t_k = k*H; sample y [m], count."""
    out = []
    for k in range(t0_tick, t0_tick + n_steps):
        fmu.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
        out.append((host.real(fmu, "y"), host.integer(fmu, "count")))
    return out


def test_toy_fmu_validates_with_units_and_structure(built_fmus):
    path = built_fmus(TOYLAG)
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path), validate=True)
    assert md.coSimulation.modelIdentifier == "ToyLag"
    assert md.defaultExperiment.stepSize == "0.1"
    units = {v.name: v.unit for v in md.modelVariables if v.type == "Real"}
    assert units == {"u": "m", "y": "m", "tau": "s", "substep": "s", "fail_at": "s"}
    assert {u.name for u in md.unitDefinitions} == {"m", "s"}
    assert {u.variable.name for u in md.initialUnknowns} == {"y", "count"}
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate


def test_min_max_display_unit_and_constant_pass_fmpy_validate(built_fmus):
    """add_real(min=, max=, display_unit=) and a constant local, as fmpy reads them."""
    path = built_fmus(GUARDTOY)
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path), validate=True)
    v = {x.name: x for x in md.modelVariables}
    assert (v["y"].min, v["y"].max, v["y"].unit, v["y"].displayUnit) == (
        "-100.0", "100.0", "rad", "deg")
    assert (v["gain"].variability, v["gain"].min, v["gain"].max) == ("tunable", "0.0", "10.0")
    assert (v["c"].variability, v["c"].initial, v["c"].start) == ("constant", "exact", "3")
    rad = next(u for u in md.unitDefinitions if u.name == "rad")
    assert [(d.name, d.factor, d.offset) for d in rad.displayUnits] == [
        ("deg", 180.0 / math.pi, 0.0)]
    assert md.defaultExperiment.stopTime == "100.0"
    assert md.coSimulation.canHandleVariableCommunicationStepSize is False


def test_toy_output_matches_analytic_lag(built_fmus):
    with hosted(built_fmus(TOYLAG)) as host:
        fmu = host.instantiate("lag", {"u": 2.0})
        samples = _run(host, fmu, 0, 10)
    for k, (y, count) in enumerate(samples, start=1):
        assert y == pytest.approx(2.0 * (1 - math.exp(-k * H / TAU)), rel=1e-12)
        assert count == 2 * k  # two 0.05 s substeps per 0.1 s step


def test_step_exception_text_reaches_fmpy_logger(built_fmus):
    with hosted(built_fmus(TOYLAG)) as host:
        fmu = host.instantiate("faulty", {"fail_at": 0.2})
        _run(host, fmu, 0, 2)
        with pytest.raises(FMICallException, match="status 2"):  # fmi2Discard
            fmu.doStep(currentCommunicationPoint=2 * H, communicationStepSize=H)
    errors = [m for m in host.messages if m[1] == 3]  # fmi2Error
    assert errors, host.messages
    instance, _, category, text = errors[0]
    assert (instance, category) == ("faulty", "logStatusError")
    assert "ZeroDivisionError: injected fault at t=0.2" in text
    assert "(100% sure)" in text  # '%' survived the printf formatting in the host
    assert "Traceback" in text and "toylag/fmu.py" in text


def test_init_exception_text_reaches_logger_then_fatal(built_fmus):
    with hosted(built_fmus(TOYLAG)) as host:
        with pytest.raises(FMICallException, match="status 4"):  # fmi2Fatal
            host.instantiate("badinit", {"fail_init": True})
        host.instances.pop()  # after fmi2Fatal no further call to that instance
    texts = [m[3] for m in host.messages if m[0] == "badinit"]
    assert any("ValueError: fail_init requested (tau=0.5 s)" in t for t in texts), texts


def test_state_save_restore_reproduces_samples_exactly(built_fmus):
    with hosted(built_fmus(TOYLAG)) as host:
        fmu = host.instantiate("st", {"u": 1.0})
        _run(host, fmu, 0, 3)
        state = fmu.getFMUstate()  # t1 = 0.3 s
        host.set(fmu, "u", -1.0)
        first = _run(host, fmu, 3, 5)  # to t2 = 0.8 s
        fmu.setFMUstate(state)
        assert host.real(fmu, "u") == 1.0  # inputs are part of the state too
        host.set(fmu, "u", -1.0)
        again = _run(host, fmu, 3, 5)
        serialized = fmu.serializeFMUstate(state)
        fmu.setFMUstate(fmu.deSerializeFMUstate(serialized))
        host.set(fmu, "u", -1.0)
        third = _run(host, fmu, 3, 5)
        fmu.freeFMUstate(state)
    assert again == first and third == first  # bit-identical, hidden lag state included


def test_reset_gives_a_fresh_trajectory(built_fmus):
    with hosted(built_fmus(TOYLAG)) as host:
        fmu = host.instantiate("rs", {"u": 3.0})
        fresh = _run(host, fmu, 0, 4)
        fmu.reset()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        host.set(fmu, "u", 3.0)
        fmu.exitInitializationMode()
        assert _run(host, fmu, 0, 4) == fresh


def test_two_instances_of_one_fmu_stay_independent(built_fmus):
    with hosted(built_fmus(TOYLAG)) as host:
        a = host.instantiate("a", {"u": 1.0})
        b = host.instantiate("b", {"u": 5.0, "tau": 0.2})
        ya = _run(host, a, 0, 3)
        yb = _run(host, b, 0, 3)
        ya_more = _run(host, a, 3, 1)
    assert ya[-1][0] == pytest.approx(1.0 * (1 - math.exp(-0.3 / TAU)), rel=1e-12)
    # instance b was given tau = 0.2 s
    assert yb[-1][0] == pytest.approx(5.0 * (1 - math.exp(-0.3 / 0.2)), rel=1e-12)
    assert ya_more[0][1] == 8  # a's hidden counter was not advanced by b's steps


def test_two_builds_with_same_module_names_keep_their_own_modules(built_fmus):
    """toyhelper.constants.GAIN is 1.0 in ClashA and 2.0 in ClashB; one process, both loaded."""
    with hosted(built_fmus(CLASH_A)) as host_a, hosted(built_fmus(CLASH_B)) as host_b:
        a = host_a.instantiate("a", {"u": 3.0})
        b = host_b.instantiate("b", {"u": 3.0})
        for fmu in (a, b):
            fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=H)
        assert (host_a.real(a, "y"), host_b.real(b, "y")) == (3.0, 6.0)


@pytest.mark.parametrize("name", sorted(SPECS))
def test_project_fmus_build_and_validate(built_fmus, name):
    try:
        path = built_fmus(name)
    except FmuBuildError as exc:
        if "(yet)" in str(exc):
            pytest.skip(str(exc))
        raise
    assert validate_fmu(str(path)) == []


def test_same_fmu_extracted_again_after_delete_still_loads(built_fmus):
    """fmpy.simulate_fmu extracts, runs and deletes per call; a second run in the same
    process must not reuse modules from the deleted folder (data file read at __init__)."""
    path = built_fmus(TOYLAG)
    for run in range(3):
        with hosted(path) as host:
            fmu = host.instantiate(f"run{run}", {"u": 1.0})
            assert _run(host, fmu, 0, 1)[0][1] == 2


def test_messages_need_logging_enabled(built_fmus):
    """pythonfmu drops all log messages unless loggingOn or fmi2SetDebugLogging(true)."""
    from fmpy.fmi2 import FMU2Slave

    with hosted(built_fmus(TOYLAG)) as host:
        for name, enable in (("quiet", False), ("loud", True)):
            fmu = FMU2Slave(guid=host.md.guid, unzipDirectory=host.dir,
                            modelIdentifier="ToyLag", instanceName=name)
            fmu.instantiate(loggingOn=False, callbacks=host.callbacks)
            host.instances.append(fmu)
            if enable:
                fmu.setDebugLogging(True, [])
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            host.set(fmu, "fail_at", 0.0)
            fmu.exitInitializationMode()
            with pytest.raises(FMICallException, match="status 2"):
                fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=H)
    assert {m[0] for m in host.messages} == {"loud"}


def test_project_fmus_declare_their_runtime_requirements(built_fmus):
    """resources/requirements.txt (read by `pythonfmu deploy`) names what the FMU imports."""
    import zipfile
    for name in SPECS:
        with zipfile.ZipFile(built_fmus(name)) as z:
            reqs = z.read("resources/requirements.txt").decode().split()
        assert reqs == ["numpy"], (name, reqs)


def test_every_python_file_ships_hash_checked_bytecode(built_fmus):
    """Each resources/*.py has a __pycache__ pyc for this Python that is CHECKED_HASH
    (PEP 552: flags 0b11) over exactly that source, so the fresh folder a host extracts
    per instantiation imports without compiling, and an edited source is recompiled."""
    import importlib.util
    import sys
    import zipfile
    from pathlib import PurePosixPath

    with zipfile.ZipFile(built_fmus(TOYLAG)) as z:
        names = set(z.namelist())
        sources = [n for n in names if n.startswith("resources/") and n.endswith(".py")]
        assert len(sources) > 5
        for name in sources:
            p = PurePosixPath(name)
            pyc = str(p.parent / "__pycache__" / f"{p.stem}.{sys.implementation.cache_tag}.pyc")
            assert pyc in names, name
            head = z.read(pyc)[:16]
            assert head[:4] == importlib.util.MAGIC_NUMBER, name
            assert int.from_bytes(head[4:8], "little") == 0b11, name
            assert head[8:16] == importlib.util.source_hash(z.read(name)), name


_IMPORT_COUNTING = """
import importlib, importlib.machinery, json, sys
from fmpy import extract
d = str(extract(sys.argv[1]))
compiled = []
orig = importlib.machinery.SourceFileLoader.source_to_code
def counting(self, data, path, *a, **k):
    compiled.append(str(path))
    return orig(self, data, path, *a, **k)
importlib.machinery.SourceFileLoader.source_to_code = counting
sys.dont_write_bytecode = True
sys.path.insert(0, d + "/resources")
vendor = open(d + "/resources/slavemodule.txt").read().strip().removesuffix("_slave")
mod = importlib.import_module(vendor + ".toylag.fmu")
print(json.dumps({"compiled": compiled, "cached": mod.__spec__.cached}), flush=True)
import os
os._exit(0)
"""


def test_vendored_modules_import_from_the_shipped_bytecode(built_fmus):
    """Importing the vendored package from a fresh extraction compiles nothing: every
    module comes from its shipped pyc (a source edit would be compiled, CHECKED_HASH)."""
    import json
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", _IMPORT_COUNTING, str(built_fmus(TOYLAG))],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    got = json.loads(proc.stdout.strip().splitlines()[-1])
    assert got["cached"] and got["cached"].endswith(".pyc")
    assert got["compiled"] == [], got["compiled"]
