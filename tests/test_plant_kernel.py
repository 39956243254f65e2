"""The compiled RK4 kernel (plant.kernel) against the Python stepper it is translated from.

Reference: `plant.integrate.python_step`, the plain RK4 loop over the plain functions of
`plant.dynamics` (`rhs` over the constants record). The kernel must give the same doubles
bit for bit (same operation order, no FMA, the same libm); the loader must never use a
library built from other source, and must say why it falls back; the C it runs is the C
it emits.
"""

from __future__ import annotations

import ctypes
import dataclasses
import json
import math
import random
import re
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from mavigc.components.plant import dynamics, kernel
from mavigc.components.plant.dynamics import saturate_inputs
from mavigc.components.plant.integrate import advance, python_step
from mavigc.components.plant.params import load_params
from mavigc.components.plant.state import N_STATES, S

P = load_params()
HAVE_CC = bool(shutil.which("cc") or shutil.which("gcc"))
needs_cc = pytest.mark.skipif(not HAVE_CC, reason="no C compiler: the Python stepper is used")


def _random_cases(n: int, seed: int = 7):
    """States and commands over the flight envelope and beyond it: post-stall alpha,
    sideslip, large rates, wind, commands past every limit, negative thrust command."""
    rng = random.Random(seed)
    for i in range(n):
        x = [0.0] * N_STATES
        x[S.U] = rng.uniform(2.0, 14.0)
        x[S.V] = rng.gauss(0.0, 1.5)
        x[S.W] = rng.uniform(-3.0, 8.0)
        x[S.P], x[S.Q], x[S.R] = (rng.gauss(0.0, 2.0) for _ in range(3))
        x[S.PHI] = rng.uniform(-1.2, 1.2)
        x[S.THETA] = rng.uniform(-1.0, 1.0)
        x[S.PSI] = rng.uniform(-math.pi, math.pi)
        x[S.NORTH], x[S.EAST], x[S.H] = rng.uniform(-100, 100), rng.uniform(-100, 100), 20.0
        x[S.DE], x[S.DR] = rng.uniform(-0.6, 0.3), rng.uniform(-0.5, 0.5)
        x[S.DE_DOT], x[S.DR_DOT] = rng.gauss(0.0, 3.0), rng.gauss(0.0, 3.0)
        wind = (rng.gauss(0, 2), rng.gauss(0, 2), rng.gauss(0, 0.5)) if i % 2 else (0, 0, 0)
        u = [rng.uniform(-0.8, 0.5), rng.uniform(-0.6, 0.6), rng.uniform(-0.1, 0.6), *wind]
        yield x, u


def _edge_cases():
    """Branches random states never reach: zero airspeed (alpha = beta = 0, no prop
    wash), pure sideslip (v/Va = 1 exactly: the asin clamp), zero thrust (rotor off)."""
    for vel, thrust in (((0.0, 0.0, 0.0), 0.2), ((0.0, 5.0, 0.0), 0.2),
                        ((0.0, -5.0, 0.0), 0.0), ((8.0, 0.0, 1.8), 0.0)):
        x = [0.0] * N_STATES
        x[S.U], x[S.V], x[S.W] = vel
        x[S.THETA], x[S.H] = 0.2, 20.0
        yield x, [-0.25, 0.12, thrust, 0.0, 0.0, 0.0]


def _inputs(u, p):
    de, dr, th = saturate_inputs(u, p)
    return (de, dr, th, u[3], u[4], u[5])


def _assert_bit_identical(k, p, cases):
    for case, (x, u) in enumerate(cases):
        want = list(x)
        for _ in range(4):
            want = python_step(want, u, 0.005, p)
        got = k.advance(x, _inputs(u, p), 0.005, 4)
        assert got == want, (case, [(S(i).name, a, b) for i, (a, b) in
                                    enumerate(zip(got, want, strict=True)) if a != b][:3])


@needs_cc
def test_kernel_is_bit_identical_to_the_python_stepper():
    k = kernel.kernel_for(P)
    assert k is not None, "a C compiler is present but no kernel was loaded"
    _assert_bit_identical(k, P, [*_edge_cases(), *_random_cases(400)])


@needs_cc
def test_one_library_serves_another_data_file():
    """Every constant reaches C by its field name: with every value the equations read
    changed by 10 % (a constant in the wrong K slot would show), the same library steps
    bit-identically to the Python stepper, and not like the packaged aircraft."""
    changed = P.with_values(**{f.name: getattr(P, f.name) * 1.1
                               for f in dataclasses.fields(P)
                               if not f.name.endswith(("_min", "_max"))})
    k, k0 = kernel.kernel_for(changed), kernel.kernel_for(P)
    assert k is not None and k is not k0 and k.path == k0.path
    x, u = next(_random_cases(1, seed=9))
    assert k.advance(x, _inputs(u, changed), 0.005, 4) != k0.advance(x, _inputs(u, P),
                                                                      0.005, 4)
    _assert_bit_identical(k, changed, list(_random_cases(100, seed=5)))


@needs_cc
def test_advance_uses_the_kernel_and_matches_the_python_stepper_over_a_mission_second():
    x, u = next(_random_cases(1, seed=3))
    want = list(x)
    for _ in range(200):
        want = python_step(want, u, 0.005, P)
    assert advance(x, u, 0.005, 200, P) == want


@needs_cc
def test_library_carries_the_source_digest_a_sidecar_and_its_c(tmp_path):
    lib = kernel.compile_kernel(tmp_path)
    text, consts, digest = kernel.c_source()
    assert lib.name == kernel.library_name(digest) and digest in text
    side = json.loads(lib.with_suffix(".json").read_text())
    assert side["digest"] == digest and side["consts"] == consts
    assert side["sources"] == kernel.source_hashes()
    assert side["cflags"] == list(kernel._CFLAGS)
    assert (tmp_path / side["c_source"]).read_text() == text
    assert len(consts) == kernel._open(lib, consts, digest).mav_kernel_nconst()


def _compile(c_file: Path, out: Path) -> Path:
    """Rebuild a library from a generated C file by the command its header gives."""
    head = re.search(r"cc (.*) -o <library> <this file> -lm", c_file.read_text())
    assert head, "the C header names the command that rebuilds it"
    cc = shutil.which("cc") or shutil.which("gcc")
    subprocess.run([cc, *head.group(1).split(), "-o", str(out), str(c_file), "-lm"],
                   check=True, capture_output=True)
    return out


@needs_cc
def test_emitted_c_compiles_to_the_kernel_that_is_loaded(tmp_path):
    """`python -m plant.kernel --emit DIR` writes the C; built by its header's command it
    is the library the stepper loaded (same digest) and steps to the same doubles; the
    source kept beside the loaded library is the same text."""
    proc = subprocess.run([sys.executable, "-m", "mavigc.components.plant.kernel", "--emit",
                           str(tmp_path)],
                          capture_output=True, text=True, check=True)
    c_file = Path(proc.stdout.strip())
    loaded = kernel.kernel_for(P)
    assert c_file.parent == tmp_path and c_file.name == kernel.source_name(loaded.digest)
    assert (loaded.path.parent / c_file.name).read_bytes() == c_file.read_bytes()
    so = _compile(c_file, tmp_path / "rebuilt.so")
    lib = kernel._open(so, kernel.constant_names(), loaded.digest)
    rebuilt = kernel.Kernel(lib, so, kernel.constant_names(), dynamics.constants(P))
    for x, u in _random_cases(50, seed=4):
        inputs = _inputs(u, P)
        assert rebuilt.advance(x, inputs, 0.005, 4) == loaded.advance(x, inputs, 0.005, 4)


def test_the_kernel_command_wants_emit_or_build():
    proc = subprocess.run([sys.executable, "-m", "mavigc.components.plant.kernel"],
                          capture_output=True,
                          text=True)
    assert proc.returncode == 2 and "--emit" in proc.stderr


@needs_cc
def test_a_library_from_other_source_is_refused(tmp_path):
    lib = kernel.compile_kernel(tmp_path)
    _, consts, _ = kernel.c_source()
    with pytest.raises(kernel.KernelError, match="built from other source"):
        kernel._open(lib, consts, "0123456789abcdef")


def test_a_sidecar_for_other_sources_is_not_trusted(tmp_path):
    side = {"library": "x.so", "digest": "d", "consts": [],
            "sources": {n: "0" * 16 for n in kernel.source_hashes()}}
    stem = kernel.library_name("0" * 16).rsplit(".", 1)[0]
    (tmp_path / f"{stem}.json").write_text(json.dumps(side))
    (tmp_path / "x.so").write_bytes(b"")
    assert kernel._from_sidecar([tmp_path]) is None


@needs_cc
def test_a_matching_sidecar_loads_without_translating(monkeypatch, tmp_path):
    """The sidecar path really is taken: with translation made impossible, a library whose
    sidecar records the running sources still loads (and equals the translated one)."""
    lib = kernel.compile_kernel(tmp_path)
    monkeypatch.setenv("MAV_IGC_CACHE", str(tmp_path))
    monkeypatch.setattr(kernel, "native_dir", lambda: tmp_path / "no_native")

    def no_translation():
        raise AssertionError("translated although a matching sidecar exists")

    monkeypatch.setattr(kernel, "c_source", no_translation)
    found = kernel.load(allow_compile=False)
    assert found is not None and found[1] == lib


def test_mode_switch(monkeypatch, tmp_path):
    monkeypatch.setenv("MAV_IGC_KERNEL", "python")
    assert kernel.load() is None
    monkeypatch.setenv("MAV_IGC_KERNEL", "fast")
    with pytest.raises(kernel.KernelError, match="MAV_IGC_KERNEL must be"):
        kernel.load()
    # required but nowhere to be found and not allowed to compile: an error naming it
    monkeypatch.setenv("MAV_IGC_KERNEL", "c")
    monkeypatch.setenv("MAV_IGC_CACHE", str(tmp_path / "empty"))
    monkeypatch.setattr(kernel, "native_dir", lambda: tmp_path / "no_native")
    with pytest.raises(kernel.KernelError, match="no library mav150_rk4_"):
        kernel.load(allow_compile=False)
    # auto: the same situation falls back to the Python stepper
    monkeypatch.setenv("MAV_IGC_KERNEL", "auto")
    assert kernel.load(allow_compile=False) is None


def test_no_compiler_is_a_clear_error(tmp_path):
    with pytest.raises(kernel.KernelError, match="cannot run the C compiler .*no-such-cc"):
        kernel.compile_kernel(tmp_path / "out", cc=str(tmp_path / "no-such-cc"))


# ----------------------------------------------------------------- the translator
def _translate(src: str, fields=()) -> str:
    """C text of the function f of a small module `src` (globals: sqrt, TWO = 2.0)."""
    ns = {"sqrt": math.sqrt, "TWO": 2.0}
    return kernel.translate(textwrap.dedent(src), "f", list(fields), ns, "dynamics.py")[0]


@pytest.mark.parametrize("body, what", [
    ("for i in (1, 2):\n    y = x", "the statement For"),
    ("y = x ** 2", "the operator Pow"),
    ("y = abs(x)", "a call of 'abs'"),
    ("y = z", "the name 'z'"),
    ("y = x or 3.0", "and/or as a value"),  # Python: x if truthy; C: 0 or 1
    ("y = not x", "the unary operator Not as a value"),
    ("y = 1.0 if x else 2.0", "the condition Name"),
    ("y = x.real", "the attribute .real"),
    ("y = k.nope", "k.nope: no such constant"),
    ("y = k", "the name 'k' as a value"),
])
def test_translator_names_what_it_cannot_translate(body, what):
    src = "def f(k, x):\n" + textwrap.indent(body, "    ") + "\n    return (x, x)\n"
    with pytest.raises(kernel.KernelError, match=re.escape(what)):
        _translate(src, fields=("a",))


def test_integer_literals_become_doubles():
    """Python's 1 / 2 is 0.5; C's would be 0: every literal is emitted as a double."""
    assert "(1.0 / 2.0)" in _translate("def f(x):\n    y = 1 / 2 * x\n    return (y, y)\n")


def test_record_fields_module_constants_and_calls_translate():
    """k.<field> is K[its index], a module float constant its exact repr, a scalar
    function a C call, a tuple function a buffer unpacked, a sequence parameter indexed;
    callees come first."""
    text = _translate("""
        def g(k, a):
            return k.b * a
        def h(a):
            return a, TWO * a
        def f(k, x):
            p, q = x
            s, t = h(p)
            return g(k, s) + sqrt(t), q
        """, fields=("a", "b"))
    assert max(text.index(" f_g("), text.index(" f_h(")) < text.index(" f_f(")
    assert "(K[1] * v_a)" in text and "(2.0 * v_a)" in text
    assert "v_p = v_x[0];" in text and "v_q = v_x[1];" in text
    assert "f_h(v_p, t_0);" in text and "f_g(K, v_s)" in text and "sqrt(v_t)" in text


def test_translation_errors_name_the_file_line():
    with pytest.raises(kernel.KernelError, match=r"in f\(\) \(dynamics.py:3\)"):
        _translate('def f(x):\n    "doc"\n    y = x ** 2\n    return (y, y)\n')


def test_a_recursive_call_is_refused():
    with pytest.raises(kernel.KernelError, match="a recursive call"):
        _translate("def f(x):\n    return g(x)\ndef g(x):\n    return f(x)\n")


_DYNAMICS = Path(dynamics.__file__).read_text(encoding="utf-8")


@pytest.mark.parametrize("old, new, what", [
    # the state read in another order than the slots of S, the inputs than those of I
    ("    u, w, q, theta, h, v,", "    w, u, q, theta, h, v,",
     "statement 1 must unpack x into the S slots"),
    ("elevator_cmd, rudder_cmd, thrust_cmd, wind_n,", "rudder_cmd, elevator_cmd, thrust_cmd, "
     "wind_n,", "statement 2 must unpack inputs into the I slots"),
    ("    return (d_u, d_w, d_q,", "    return (d_w, d_u, d_q,", "the derivatives d_<slot>"),
    ("def rhs(k, x, inputs):", "def rhs(k, x, inputs, extra):", "the signature"),
])
def test_rhs_is_tied_to_the_state_and_input_slots_by_name(old, new, what):
    assert _DYNAMICS.count(old) == 1
    with pytest.raises(kernel.KernelError, match=re.escape(what)):
        kernel._check_slots(_DYNAMICS.replace(old, new), "dynamics.py")


def test_translation_of_the_model_is_complete():
    """rhs and everything it calls is translated; the constants are the record's fields in
    order; the real source passes the slot check."""
    text, consts, digest = kernel.c_source()
    for fn in ("rhs", "loads", "rotor", "air_angles"):
        assert f" f_{fn}(" in text
    assert consts == [f.name for f in dataclasses.fields(dynamics.Constants)]
    assert len(digest) == 16 and f"#define NK {len(consts)}" in text
    kernel._check_slots(_DYNAMICS, "dynamics.py")


# ----------------------------------------------------------------- the FMU's artefact
@pytest.mark.integration
@needs_cc
def test_the_fmu_ships_the_c_of_its_library(built_fmus, tmp_path):
    """plant/_native/ of the MavPlant FMU holds the generated C beside the library: its
    digest is the library's, and rebuilt by its header's command it loads as that kernel."""
    import zipfile

    with zipfile.ZipFile(built_fmus("MavPlant")) as z:
        names = z.namelist()
        lib = next(n for n in names if "/plant/_native/" in n and n.endswith(".so"))
        side = json.loads(z.read(lib[:-3] + ".json"))
        c_name = lib.rsplit("/", 1)[0] + "/" + side["c_source"]
        assert c_name in names and side["c_source"] == kernel.source_name(side["digest"])
        c_file = tmp_path / side["c_source"]
        c_file.write_bytes(z.read(c_name))
    assert f'#define DIGEST "{side["digest"]}"' in c_file.read_text()
    built = kernel._open(_compile(c_file, tmp_path / "fmu_rebuilt.so"), side["consts"],
                         side["digest"])
    assert isinstance(built, ctypes.CDLL)
