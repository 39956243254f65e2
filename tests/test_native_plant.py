"""The native MavPlant (plant/c, issue 14) against its reference, the pythonfmu MavPlant
and the Python it is generated from: bit for bit.

References: the pythonfmu build of the same declaration (mavigc.fmi); plant.params.load_params
and dynamics.constants (the data file and the folded constants); tomllib (the TOML reader,
differential); plant/stepper.py (GPS grid, saturation timers, finiteness).
"""

from __future__ import annotations

import math
import random
import subprocess
import zipfile
from pathlib import Path

import pytest

from native_support import (
    HERE,
    PAPER_MISSIONS,
    REPO,
    SLOW,
    SUITE_MISSIONS,
    compile_probe,
    max_difference,
    native_fixture,
    pythonfmu_run,
    run_mission,
    staged_sources,
)
from test_conformance import trajectory

pytestmark = pytest.mark.integration

DATA = REPO / "src" / "mavigc" / "components" / "plant" / "data"
plant = native_fixture("MavPlant")


@pytest.fixture(scope="module")
def probe(tmp_path_factory) -> Path:
    exe = tmp_path_factory.mktemp("probe") / "plant_probe"
    return compile_probe(HERE / "native" / "plant_probe.c", staged_sources("MavPlant"), exe)


def _probe(exe: Path, *args: str) -> str:
    proc = subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.strip()


def _params(exe: Path, path: str):
    out = _probe(exe, "params", path)
    if out.startswith("ERROR "):
        return out[len("ERROR "):]
    lines = dict(line.split(" ", 1) for line in out.splitlines())
    return ([float.fromhex(x) for x in lines["P"].split()],
            [float.fromhex(x) for x in lines["K"].split()])


# ------------------------------------------------------------------ the binary
def test_validates_and_needs_only_libc_and_libm(plant, tmp_path):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(plant)) == []
    with zipfile.ZipFile(plant) as z:
        z.extractall(tmp_path)
        names = z.namelist()
    so = tmp_path / "binaries" / "linux64" / "MavPlant.so"
    assert "sources/MavPlant_fmu.c" in names and "resources/mav150.toml" in names
    assert not [n for n in names if n.endswith(".py")], "a native FMU ships no Python"
    nm = subprocess.run(["nm", "-D", "--undefined-only", str(so)], capture_output=True,
                        text=True)
    if nm.returncode != 0:
        pytest.skip("no nm (binutils) to list the binary's symbols")
    undefined = {line.split()[-1].split("@")[0] for line in nm.stdout.splitlines()}
    assert not {s for s in undefined if s.lstrip("_").startswith("Py")}, undefined
    needed = subprocess.run(["readelf", "-d", str(so)], capture_output=True, text=True).stdout
    libs = {line.split("[")[1].rstrip("]") for line in needed.splitlines() if "NEEDED" in line}
    assert libs <= {"libc.so.6", "libm.so.6"}, libs
    defined = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True,
                             text=True).stdout.split()
    exported = {s for s in defined if s.startswith("fmi2")}
    assert len(exported) == 34, sorted(exported)  # FMI 2.0 common + co-simulation
    assert not [s for s in defined if s.startswith(("mav_", "plant_", "toml_", "model_"))]


# ------------------------------------------------------------------ behaviour
_SATURATING = {"elevator_cmd": [-0.2592, 0.0, 0.5, 3.0],  # through both limits
               "rudder_cmd": [0.1255, 0.0, 0.6, 2.0],
               "thrust_cmd": [0.231, 0.0, 0.4, 1.0],
               "wind_north": [0.5, 0.0, 0.5, 0.2], "wind_east": [-1.0, 0.0, 0.0, 0.0]}


@pytest.mark.parametrize("drive", ["conformance", "saturating_in_wind"])
def test_driven_outputs_equal_the_pythonfmu_plant_bit_for_bit(plant, built_fmus, drive,
                                                              monkeypatch):
    import test_conformance

    if drive == "saturating_in_wind":
        monkeypatch.setitem(test_conformance.DRIVES, "MavPlant", _SATURATING)
    ref = trajectory(built_fmus("MavPlant"), "MavPlant", 400)
    got = trajectory(plant, "MavPlant", 400)
    assert got == ref  # every output of every step, == on floats
    from mavigc.components.plant.interface import DECLARATION

    names = list(DECLARATION.outputs)
    assert len(ref[0]) == len(names) == 25 and ref[0] != ref[-1]
    # the GPS fix's ground velocity: held between the 1 Hz fixes, new at each of the 8
    gps_v = {(r[names.index("gps_v_north")], r[names.index("gps_v_east")]) for r in ref}
    assert len(gps_v) == 9, len(gps_v)
    if drive == "saturating_in_wind":
        sat = ref[-1][-3:]  # sat_time_elevator, rudder, thrust [s]
        assert all(s > 0.5 for s in sat), sat  # the drive did saturate all three


@pytest.mark.parametrize("scenario", PAPER_MISSIONS + (SUITE_MISSIONS if SLOW else ()))
def test_missions_with_the_native_plant_equal_pythonfmu(plant, built_fmus, scenario):
    """A scenario mixing the native plant with pythonfmu components: every signal of our
    master's run equal to the all-pythonfmu run (max |difference| = 0); the mission suite
    with MAV_IGC_SLOW=1."""
    py, ref = pythonfmu_run(scenario, built_fmus)
    got = run_mission(REPO / "scenarios" / f"{scenario}.toml", dict(py, plant=plant))
    assert ref.status == got.status == "complete", (ref.reason, got.reason)
    assert max_difference(ref, got) == 0.0
    assert len(got.time) > 2000


# ------------------------------------------------------------------ the data file
def _scaled_files(tmp_path: Path, n: int) -> list[Path]:
    """Data files as a campaign writes them (mission.campaign.plantscale: the packaged
    file's entries times factors, dumped at full precision), random factors 0.7-1.3."""
    from mavigc.components.plant.params import SCHEMA
    from mavigc.mission.campaign.plantscale import dump_doc, scaled_doc

    rng = random.Random(14)
    out = []
    for i in range(n):
        keys = rng.sample(sorted(set(SCHEMA) - {"prop_sense"}), 12)
        factors = {k: rng.uniform(0.7, 1.3) for k in keys}
        path = tmp_path / f"scaled_{i}.toml"
        path.write_text(dump_doc(scaled_doc("", factors)), encoding="utf-8")
        out.append(path)
    return out


def test_values_and_folded_constants_equal_python_bit_for_bit(probe, tmp_path):
    """P (the data file's values) and K (dynamics.constants: the folding traced to C) for
    the packaged file, the priors and 25 campaign-scaled files."""
    from dataclasses import fields

    from mavigc.components.plant import dynamics
    from mavigc.components.plant.params import SCHEMA, load_params

    files = ["", str(DATA / "mav150.toml"), str(DATA / "mav150_priors.toml"),
             *map(str, _scaled_files(tmp_path, 25))]
    for f in files:
        got = _params(probe, f)
        assert not isinstance(got, str), f"{f}: {got}"
        p = load_params(f or None)
        k = dynamics.constants(p)
        assert got[0] == [getattr(p, n) for n in SCHEMA], f
        assert got[1] == [getattr(k, x.name) for x in fields(dynamics.Constants)], f


_ENTRY = '{ value = 1, unit = "%s", source = "x" }'
_BAD = {  # case -> (text to replace in mav150.toml, its replacement); Python says why
    "missing_key": ("\nmass = {", "\n#mass = {"),
    "two_missing": ("\nmass = {", "\n#mass = {", "\ng = {", "\n#g = {"),
    "unknown_key": ("[mass]\n", "[mass]\nweight = " + _ENTRY % "kg" + "\n"),
    "key_in_wrong_section": ("[mass]\n", "[mass]\nspan = " + _ENTRY % "m" + "\n"),
    "unknown_section": ("[servo]", "[extra]\nx = 1\n[servo]"),
    "wrong_unit": ('unit = "kg", source = "paper table 1 (take-off',
                   'unit = "g", source = "paper table 1 (take-off'),
    "string_value": ("value = 0.053,", 'value = "0.053",'),
    "bool_value": ("value = 0.053,", "value = true,"),
    "nan_value": ("value = 0.053,", "value = nan,"),
    "inf_value": ("value = 0.053,", "value = -inf,"),
    "empty_source": ('source = "standard gravity"', 'source = " \t"'),
    "missing_source": (', source = "standard gravity"', ""),
    "extra_field": ('source = "standard gravity"', 'source = "s", note = "n"'),
    "not_a_table": ("g = { value = 9.80665", "g = 9.80665 #"),
    "section_not_table": ("[servo]", "[servo_x]", "[environment]", "servo = 3\n[environment]"),
    "negative_mass": ("value = 0.053,", "value = -0.053,"),
    "zero_span": ('value = 0.15, unit = "m"', 'value = 0, unit = "m"'),
    "unrealisable_inertia": ('value = 1e-10, unit = "kg.m2"', 'value = 1e-3, unit = "kg.m2"'),
    "limits_crossed": None,
    "syntax": ("[servo]", "this is not toml\n[servo]"),
    "duplicate_key": ("[mass]\n", "[mass]\nmass = " + _ENTRY % "kg" + "\n"),
}


def _bad_text(case: str) -> str:
    text = (DATA / "mav150.toml").read_text(encoding="utf-8")
    edits = _BAD[case]
    if edits is None:
        return _limits_crossed(text)
    for old, new in zip(edits[::2], edits[1::2], strict=True):
        assert old in text, (case, old)
        text = text.replace(old, new, 1)
    return text


def _limits_crossed(text: str) -> str:
    import re

    return re.sub(r"thrust_min = \{ value = [^,]+,", "thrust_min = { value = 9.0,", text)


@pytest.mark.parametrize("case", sorted(_BAD))
def test_a_bad_data_file_is_refused_with_pythons_message(probe, tmp_path, case):
    from mavigc.components.plant.params import ParameterFileError, load_params

    path = tmp_path / f"{case}.toml"
    path.write_text(_bad_text(case), encoding="utf-8")
    with pytest.raises(ParameterFileError) as info:
        load_params(path)
    got = _params(probe, str(path))
    assert isinstance(got, str), f"{case}: the native plant accepted what Python refuses"
    want = str(info.value)
    if case in ("syntax", "duplicate_key"):  # tomllib words TOML errors its own way
        assert got.startswith(f"ParameterFileError: {path}: not valid TOML (line "), got
    else:
        assert got == f"ParameterFileError: {want}"


def test_missing_param_file_fails_initialization_naming_it(plant):
    """The FMU-level path: fmi2ExitInitializationMode returns fmi2Error and the logged line
    names the call, the file and the parameter."""
    from test_conformance import FMICallException, Fmu, Instance

    f = Fmu(plant)
    try:
        inst = Instance(f, "bad", {"param_file": "/nonexistent/mav-igc/plant.toml"}, None,
                        init=False)
        with pytest.raises(FMICallException) as info:
            inst.initialize()
        assert info.value.status == 3  # fmi2Error
    finally:
        f.close()
    text = [m[2] for m in inst.messages if m[0] == 3]
    assert text == ["MavPlant 'bad' fmi2ExitInitializationMode failed: ParameterFileError: "
                    "/nonexistent/mav-igc/plant.toml: plant data file not found (parameter "
                    "'param_file')"], inst.messages


@pytest.mark.parametrize("which", ["packaged_path", "priors", "scaled"])
def test_param_file_flies_like_the_pythonfmu_plant(plant, built_fmus, tmp_path, which):
    path = {"packaged_path": DATA / "mav150.toml", "priors": DATA / "mav150_priors.toml",
            "scaled": None}[which] or _scaled_files(tmp_path, 1)[0]
    start = {"param_file": str(path)}
    ref = trajectory(built_fmus("MavPlant"), "MavPlant", 250, start)
    got = trajectory(plant, "MavPlant", 250, start)
    assert got == ref
    if which != "packaged_path":
        assert got != trajectory(plant, "MavPlant", 250), "the file changed nothing"


# ------------------------------------------------------------------ the TOML reader
_VALID = [
    'a = 1\nb = -0\nc = +17\nd = 1_000\ne = 0x1F\nf = 0o17\ng = 0b101\n',
    'x = 1.5\ny = -2e-3\nz = 6.626E+34\nw = 1_0.2_5\nv = inf\nu = -inf\nt = nan\ns = 1e5\n',
    'r = 0.1\nq = 9.00001e-05\np = 123456789012345678901234567890\n',
    's1 = "a\\tb\\n\\"q\\" \\\\ \\u00e9 \\U0001F600"\ns2 = \'C:\\\\path\'\ns3 = ""\n',
    '# comment\n\n[t1]\nk = "v" # trailing\n[t2]\n"quoted key" = true\nbare-key_1 = false\n',
    '[a]\nx = { value = 1, unit = "m", source = "s" }\ny = {}\nz = { p = { q = 1 } }\n',
    'arr = [1, 2.5, "x", [true], {a = 1}]\nempty = []\nml = [\n  1, # one\n  2,\n]\n',
    '[a.b]\nc = 1\n[a]\nd = 2\n',
    'a.b.c = 1\na.d = 2\n',
    '[f]\napple.color = "red"\n[f.apple.texture]\nsmooth = true\n',
    'k = "caf\u00e9 \u2014 \u00b1"\r\nj = 2\r\n',
]
_INVALID = ['a = 1\na = 2\n', '[t]\n[t]\n', 'a = \n', 'a = 01\n', 'a = 1__0\n', 'a = _1\n',
            'a = 1.\n', 'a = .5\n', 'a = {x = 1,}\n', 'a = "open\n', 'a = 1 b = 2\n',
            'a = "\\x41"\n', 'a = "\\ud800"\n', 'a = TRUE\n', '= 1\n', '[a\n', 'a = [1 2]\n',
            'a = {x = 1\n', 'a = 1e\n', 'a = 0x\n', 'a = +0x10\n', 'a = 1\r\rb = 2\n',
            'a = {x = 1}\n[a]\n', 'a = 1\na.b = 2\n', 'a = "tab\x01"\n',
            '[f]\napple.color = 1\n[f.apple]\n', 'a.b = 1\n[a]\n', '[a.b]\n[a]\nb.c = 1\n']
_UNSUPPORTED = {'a = """multi\nline"""\n': "multi-line string",
                "a = '''lit'''\n": "multi-line string",
                "a = 1979-05-27\n": "date or time", "a = 07:32:00\n": "date or time",
                "[[t]]\nx = 1\n": "array of tables"}


def _canon(value):
    """tomllib's document in plant_probe's JSON form."""
    if isinstance(value, dict):
        return {k: _canon(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_canon(v) for v in value]
    if isinstance(value, bool):
        return value
    if isinstance(value, int):
        return {"int": str(value)}
    if isinstance(value, float):
        return {"float": "nan" if math.isnan(value) else _c_hex(value)}
    return value


def _c_hex(x: float) -> str:
    """C's %a of x (glibc: 0x1.8p+0; infinities inf/-inf)."""
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    if x == 0.0:
        return "-0x0p+0" if math.copysign(1.0, x) < 0 else "0x0p+0"
    h = x.hex()  # 0x1.8000000000000p+0
    mant, exp = h.split("p")
    if "." in mant:
        mant = mant.rstrip("0").rstrip(".")
    return f"{mant}p{exp}"


def test_toml_reader_gives_tomllibs_document(probe, tmp_path):
    import json
    import tomllib

    for i, text in enumerate(_VALID):
        path = tmp_path / f"v{i}.toml"
        path.write_bytes(text.encode("utf-8"))
        got = _probe(probe, "toml", str(path))
        assert not got.startswith("ERROR"), f"{text!r}: {got}"
        assert json.loads(got) == _canon(tomllib.loads(text)), text
    for i, text in enumerate(_INVALID):
        path = tmp_path / f"i{i}.toml"
        path.write_bytes(text.encode("utf-8"))
        with pytest.raises(tomllib.TOMLDecodeError):
            tomllib.loads(text)
        got = _probe(probe, "toml", str(path))
        assert got.startswith("ERROR line "), f"accepted {text!r}: {got}"
    for i, (text, what) in enumerate(_UNSUPPORTED.items()):
        path = tmp_path / f"u{i}.toml"
        path.write_bytes(text.encode("utf-8"))
        got = _probe(probe, "toml", str(path))
        assert got.startswith("ERROR line 1: ") and what in got and "not supported" in got, got
    bad = tmp_path / "latin1.toml"
    bad.write_bytes('a = "caf\xe9"\n'.encode("latin-1"))
    assert _probe(probe, "toml", str(bad)).startswith("ERROR invalid UTF-8 at 8")
