"""The native FMI 3.0 builds (issue 23): the same model as the FMI 2.0 builds behind the
FMI 3.0 entry layer (src/mavigc/fmi/native/c/mavfmu_shell3.c), described from the same Declaration
(fmi.native.modeldesc3).

References: the FMI 2.0 native builds, themselves bit for bit the pythonfmu FMUs and the
Python steppers (tests/test_native_*.py); the FMI 3.0 standard's state machine and status
rules for the refusals (each case names the rule).
"""

from __future__ import annotations

import ctypes
import importlib
import re
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest

from mavigc.registry import components
from native_support import REPO, _root, cc, max_difference, native_fmu, run_mission

pytestmark = pytest.mark.integration

ROLES = {"plant": "MavPlant", "controller": "IgcController", "supervisor": "WaypointSupervisor"}
DECLS = {u.model_name: u.declaration_ref.partition(":")[0]
         for u in components().values() if u.native is not None}
_BUILT3: dict[str, Path] = {}


def native3_fmu(name: str) -> Path:
    """The FMI 3.0 native FMU `name`, built once per test process."""
    from mavigc.fmi.native.build import build_native_fmu
    from mavigc.mission.buildcli import NATIVE as SPECS

    cc()
    if name not in _BUILT3:
        _BUILT3[name] = build_native_fmu(SPECS[name], _root() / "fmus3", fmi=3)
    return _BUILT3[name]


def _md(path: Path) -> ET.Element:
    with zipfile.ZipFile(path) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


# ------------------------------------------------------------------ the description
@pytest.mark.parametrize("name", list(DECLS))
def test_fmpy_validate_accepts_the_fmi3_build(name):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(native3_fmu(name))) == []


@pytest.mark.parametrize("name", list(DECLS))
def test_fmi3_description_says_what_the_fmi2_one_says(name):
    """Names, value references, causality, variability, initial, units, starts, ranges:
    the FMI 2.0 build's, in FMI 3.0's types; `time` (independent) after them."""
    from fmpy import read_model_description

    d2 = read_model_description(str(native_fmu(name)))
    d3 = read_model_description(str(native3_fmu(name)))
    types = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean", "String": "String"}
    v3 = [v for v in d3.modelVariables if v.causality != "independent"]
    (time,) = [v for v in d3.modelVariables if v.causality == "independent"]
    assert (time.name, time.type, int(time.valueReference)) == (
        "time", "Float64", len(d2.modelVariables))
    assert len(v3) == len(d2.modelVariables)
    for a, b in zip(d2.modelVariables, v3, strict=True):
        assert (a.name, a.valueReference, a.type, a.causality, a.variability, a.initial,
                a.unit, a.displayUnit, a.min, a.max, a.nominal, a.start) == (
            b.name, b.valueReference, types[b.type], b.causality, b.variability, b.initial,
            b.unit, b.displayUnit, b.min, b.max, b.nominal, b.start), a.name
    assert d3.defaultExperiment.stepSize == d2.defaultExperiment.stepSize
    assert d3.coSimulation.canHandleVariableCommunicationStepSize == \
        d2.coSimulation.canHandleVariableCommunicationStepSize
    decl = importlib.import_module(DECLS[name]).DECLARATION
    fixed = d3.coSimulation.fixedInternalStepSize  # fmpy keeps the text
    assert (None if fixed is None else float(fixed)) == decl.fixed_internal_step
    with zipfile.ZipFile(native3_fmu(name)) as z:
        assert f"binaries/x86_64-linux/{name}.so" in z.namelist()
        build = ET.fromstring(z.read("sources/buildDescription.xml"))
    assert [f.get("name") for f in build.iter("SourceFile")] == [f"{name}_fmu.c"]


@pytest.mark.parametrize("name", list(DECLS))
def test_fmpy_simulates_each_fmi3_fmu_alone(name):
    """fmpy's own FMI 3.0 loop (FMU3Slave, simulate_fmu with its defaults: the output
    interval is fixedInternalStepSize or the DefaultExperiment step), each FMU alone."""
    from fmpy import simulate_fmu

    result = simulate_fmu(str(native3_fmu(name)), stop_time=1.0)
    assert len(result) == 51 and result["time"][-1] == 1.0


def test_the_rates_reach_a_tool():
    """Controller 50 Hz (fixed), supervisor 50 Hz (its sample period), plant none."""
    steps = {n: _md(native3_fmu(n)).find("CoSimulation").get("fixedInternalStepSize")
             for n in ROLES.values()}
    assert steps == {"MavPlant": None, "IgcController": "0.02", "WaypointSupervisor": "0.02"}


def test_mode_declares_its_range_on_both_sides():
    sup = {v.get("name"): v for v in _md(native3_fmu("WaypointSupervisor")).iter("Int32")}
    ctl = {v.get("name"): v for v in _md(native3_fmu("IgcController")).iter("Int32")}
    assert (sup["mode"].get("min"), sup["mode"].get("max")) == ("0", "1")
    assert (ctl["mode"].get("min"), ctl["mode"].get("max")) == ("0", "1")


# ------------------------------------------------------------------ flights
@pytest.fixture(scope="module")
def fmi2_rectangle():
    fmus = {r: native_fmu(n) for r, n in ROLES.items()}
    return run_mission(REPO / "scenarios" / "rectangle.toml", fmus)


@pytest.mark.parametrize("versions", [
    {"plant": 3, "controller": 3, "supervisor": 3},
    {"plant": 3, "controller": 2, "supervisor": 3},
    {"plant": 2, "controller": 3, "supervisor": 2},
], ids=["all-3.0", "plant-supervisor-3.0", "controller-3.0"])
def test_the_rectangle_with_fmi3_components_is_the_fmi2_flight_bit_for_bit(fmi2_rectangle,
                                                                           versions):
    fmus = {r: (native3_fmu(n) if versions[r] == 3 else native_fmu(n))
            for r, n in ROLES.items()}
    run = run_mission(REPO / "scenarios" / "rectangle.toml", fmus)
    assert run.status == fmi2_rectangle.status == "complete", run.reason
    assert run.reason == fmi2_rectangle.reason  # mission complete at t = 95.02 s
    assert run.columns == fmi2_rectangle.columns
    assert max_difference(run, fmi2_rectangle) == 0.0


def test_the_straight_mission_under_jacobi_too(built_fmus):
    fmus2 = {r: native_fmu(n) for r, n in ROLES.items()}
    fmus3 = {r: native3_fmu(n) for r, n in ROLES.items()}
    sc = REPO / "scenarios" / "straight.toml"
    a, b = run_mission(sc, fmus2, "jacobi"), run_mission(sc, fmus3, "jacobi")
    assert a.status == b.status and max_difference(a, b) == 0.0


# ------------------------------------------------------------------ the API and its rules
class Fmi3:
    """The raw FMI 3.0 calls of one extracted FMU, with the messages it logged."""

    def __init__(self, name: str, tmp: Path):
        with zipfile.ZipFile(native3_fmu(name)) as z:
            z.extractall(tmp)
        md = _md(native3_fmu(name))
        self.token = md.get("instantiationToken")
        self.vr = {v.get("name"): int(v.get("valueReference")) for v in md.find("ModelVariables")}
        self.lib = ctypes.CDLL(str(tmp / "binaries" / "x86_64-linux" / f"{name}.so"))
        self.messages: list[tuple[int, str, str]] = []
        proto = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_int, ctypes.c_char_p,
                                 ctypes.c_char_p)
        self._cb = proto(lambda env, st, cat, msg: self.messages.append(
            (st, (cat or b"").decode(), (msg or b"").decode())))
        self.resources = (str(tmp / "resources") + "/").encode()
        f = self.lib.fmi3InstantiateCoSimulation
        f.restype = ctypes.c_void_p
        f.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_bool,
                      ctypes.c_bool, ctypes.c_bool, ctypes.c_bool, ctypes.c_void_p,
                      ctypes.c_size_t, ctypes.c_void_p, proto, ctypes.c_void_p]
        self.c = None

    def instantiate(self, token=None, event_mode=False, logging=True):
        return self.lib.fmi3InstantiateCoSimulation(
            b"probe", (token or self.token).encode(), self.resources, False, logging,
            event_mode, False, None, 0, None, self._cb, None)

    def start(self):
        self.c = ctypes.c_void_p(self.instantiate())
        assert self.c.value
        return self

    def call(self, name, *args):
        f = getattr(self.lib, name)
        f.restype = ctypes.c_int
        return f(self.c, *args)

    def init(self, t0=0.0):
        assert self.call("fmi3EnterInitializationMode", ctypes.c_bool(False),
                         ctypes.c_double(0), ctypes.c_double(t0), ctypes.c_bool(False),
                         ctypes.c_double(0)) == 0
        assert self.call("fmi3ExitInitializationMode") == 0

    def step(self, t, dt):
        flags = [ctypes.c_bool() for _ in range(3)]
        last = ctypes.c_double()
        st = self.call("fmi3DoStep", ctypes.c_double(t), ctypes.c_double(dt),
                       ctypes.c_bool(True), *map(ctypes.byref, flags), ctypes.byref(last))
        return st, [f.value for f in flags], last.value

    def get64(self, *names, n_values=None):
        vr = (ctypes.c_uint32 * len(names))(*[self.vr[n] for n in names])
        out = (ctypes.c_double * len(names))()
        st = self.call("fmi3GetFloat64", vr, ctypes.c_size_t(len(names)), out,
                       ctypes.c_size_t(len(names) if n_values is None else n_values))
        return st, list(out)

    def set64(self, name, value):
        vr = (ctypes.c_uint32 * 1)(self.vr[name])
        val = (ctypes.c_double * 1)(value)
        return self.call("fmi3SetFloat64", vr, ctypes.c_size_t(1), val, ctypes.c_size_t(1))

    def last_error(self) -> str:
        errors = [m for st, cat, m in self.messages if st == 3]
        assert errors, self.messages
        return errors[-1]

    def free(self):
        if self.c is not None:
            self.lib.fmi3FreeInstance.argtypes = [ctypes.c_void_p]
            self.lib.fmi3FreeInstance(self.c)
            self.c = None


@pytest.fixture
def plant(tmp_path):
    fmu = Fmi3("MavPlant", tmp_path)
    yield fmu
    fmu.free()


@pytest.fixture
def controller(tmp_path):
    fmu = Fmi3("IgcController", tmp_path)
    yield fmu
    fmu.free()


def test_exports_exactly_the_fmi3_api():
    """Every function of FMI 3.0's fmi3Functions.h (fmpy loads them all), nothing else."""
    import subprocess

    from mavigc.fmi.native.build import fmi_headers

    header = (fmi_headers(3) / "fmi3FunctionTypes.h").read_text()
    api = set(re.findall(r"typedef\s+[\w\s\*]+?\b(fmi3\w+)TYPE\s*\(", header))
    api -= {"fmi3LogMessageCallback", "fmi3ClockUpdateCallback",
            "fmi3IntermediateUpdateCallback", "fmi3LockPreemptionCallback",
            "fmi3UnlockPreemptionCallback"}
    with zipfile.ZipFile(native3_fmu("MavPlant")) as z:
        so = _root() / "exports3.so"
        so.write_bytes(z.read("binaries/x86_64-linux/MavPlant.so"))
    out = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True,
                         text=True, check=True).stdout
    exported = {line.split()[-1] for line in out.splitlines() if " T " in line}
    assert exported == api, (sorted(api - exported), sorted(exported - api))
    assert len(api) == 75  # the FMI 3.0 API of fmpy 0.3.32's headers


def test_flies_time_and_outputs_through_the_raw_api(plant):
    plant.start().init()
    assert plant.get64("time") == (0, [0.0])
    st, flags, last = plant.step(0.0, 0.02)
    assert (st, flags, last) == (0, [False, False, False], 0.02)
    assert plant.get64("time") == (0, [0.02])


@pytest.mark.parametrize("what, words", [
    ("step before init", ["fmi3DoStep", "called in state Instantiated", "Step Mode"]),
    ("set an output", ["fmi3SetFloat64", "refused: 'north'", "an output"]),
    ("set time", ["'time'", "independent variable", "never be set"]),
    ("nValues", ["fmi3GetFloat64", "nValues = 2", "must be 1"]),
    ("other type", ["fmi3GetFloat32", "'elevator_cmd', a Float64, not a Float32"]),
    ("event mode", ["fmi3EnterEventMode", "no event mode"]),
    ("model exchange call", ["fmi3SetTime", "co-simulation instance", "Model Exchange"]),
    ("bad step", ["fmi3DoStep", "communicationStepSize must be finite and > 0"]),
])
def test_a_forbidden_call_is_fmi3_error_with_a_message_then_terminated(plant, what, words):
    """FMI 3.0: a function that returns fmi3Error puts the FMU in state Terminated; here
    every refusal is fmi3Error with one logged line naming the call and the rule."""
    plant.start()
    if what == "step before init":
        st = plant.step(0.0, 0.02)[0]
    else:
        plant.init()
        if what == "set an output":
            st = plant.set64("north", 1.0)
        elif what == "set time":
            st = plant.set64("time", 1.0)
        elif what == "nValues":
            st = plant.get64("north", n_values=2)[0]
        elif what == "other type":
            vr = (ctypes.c_uint32 * 1)(plant.vr["elevator_cmd"])
            out = (ctypes.c_float * 1)()
            st = plant.call("fmi3GetFloat32", vr, ctypes.c_size_t(1), out, ctypes.c_size_t(1))
        elif what == "event mode":
            st = plant.call("fmi3EnterEventMode")
        elif what == "model exchange call":
            st = plant.call("fmi3SetTime", ctypes.c_double(0.0))
        else:
            st = plant.step(0.0, 0.0)[0]
    assert st == 3  # fmi3Error, never OK
    text = plant.last_error()
    assert all(w in text for w in words), text
    # then state Terminated: a step is refused, a get still answers, reset recovers
    assert plant.step(0.0, 0.02)[0] == 3
    assert "state Terminated" in plant.last_error()
    assert plant.get64("north")[0] == 0
    assert plant.call("fmi3Reset") == 0
    plant.init()
    assert plant.step(0.0, 0.02)[0] == 0


def test_instantiation_refusals_are_null_with_a_message(plant):
    assert not plant.instantiate(token="{not-this-build}")
    assert "instantiationToken" in plant.messages[-1][2]
    assert not plant.instantiate(event_mode=True)
    assert "eventModeUsed = true" in plant.messages[-1][2]
    assert "hasEventMode = false" in plant.messages[-1][2]


def test_errors_are_logged_with_logging_off(plant):
    plant.c = ctypes.c_void_p(plant.instantiate(logging=False))
    plant.init()
    assert plant.set64("north", 1.0) == 3
    assert "refused: 'north'" in plant.last_error()


def test_a_hash_in_a_message_is_escaped(plant):
    """FMI 3.0: '#' in a message is written '##' (#<vr># references a variable)."""
    plant.start()
    vr = (ctypes.c_uint32 * 1)(plant.vr["param_file"])
    val = (ctypes.c_char_p * 1)(b"/no/such#file.toml")
    assert plant.call("fmi3SetString", vr, ctypes.c_size_t(1), val, ctypes.c_size_t(1)) == 0
    assert plant.call("fmi3EnterInitializationMode", ctypes.c_bool(False), ctypes.c_double(0),
                      ctypes.c_double(0), ctypes.c_bool(False), ctypes.c_double(0)) == 0
    assert plant.call("fmi3ExitInitializationMode") == 3
    assert "no/such##file.toml" in plant.last_error()


def test_the_controller_keeps_its_fixed_step(controller):
    controller.start().init()
    assert controller.step(0.0, 0.02)[0] == 0
    assert controller.step(0.02, 0.01)[0] == 3
    assert "must stay 0.02 s" in controller.last_error()


def test_fmu_state_round_trips_through_serialization(plant):
    """Save at t = 0.2 s, fly on, restore a deserialized copy, fly again: equal."""
    plant.start().init()
    for k in range(10):
        assert plant.step(k * 0.02, 0.02)[0] == 0
    state = ctypes.c_void_p()
    assert plant.call("fmi3GetFMUState", ctypes.byref(state)) == 0
    size = ctypes.c_size_t()
    assert plant.call("fmi3SerializedFMUStateSize", state, ctypes.byref(size)) == 0
    buf = (ctypes.c_ubyte * size.value)()
    assert plant.call("fmi3SerializeFMUState", state, buf, size) == 0
    for k in range(10, 20):
        assert plant.step(k * 0.02, 0.02)[0] == 0
    first = plant.get64("north", "h", "psi")[1]
    copy = ctypes.c_void_p()
    assert plant.call("fmi3DeserializeFMUState", buf, size, ctypes.byref(copy)) == 0
    assert plant.call("fmi3SetFMUState", copy) == 0
    for k in range(10, 20):
        assert plant.step(k * 0.02, 0.02)[0] == 0
    assert plant.get64("north", "h", "psi")[1] == first
    for s in (state, copy):
        assert plant.call("fmi3FreeFMUState", ctypes.byref(s)) == 0
