"""The compiled RK4 kernel (plant.kernel) against the Python stepper it is translated from.

Reference: `plant.integrate.python_step`, the generated Python RK4 over
`plant.dynamics.Compiled.rhs`. The kernel must give the same doubles bit for bit (same
operation order, no FMA, the same libm); the loader must never use a library built from
other source, and must say why it falls back.
"""

from __future__ import annotations

import ast
import json
import math
import random
import shutil
import textwrap

import pytest

from plant import kernel
from plant.dynamics import saturate_inputs
from plant.integrate import advance, python_step
from plant.params import load_params
from plant.state import N_STATES, S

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


@needs_cc
def test_kernel_is_bit_identical_to_the_python_stepper():
    k = kernel.kernel_for(P)
    assert k is not None, "a C compiler is present but no kernel was loaded"
    cases = [*_edge_cases(), *_random_cases(400)]
    for case, (x, u) in enumerate(cases):
        want = list(x)
        for _ in range(4):
            want = python_step(want, u, 0.005, P)
        de, dr, th = saturate_inputs(u, P)
        got = k.advance(x, (de, dr, th, u[3], u[4], u[5]), 0.005, 4)
        assert got == want, (case, [(S(i).name, a, b) for i, (a, b) in
                                    enumerate(zip(got, want, strict=True)) if a != b][:3])


@needs_cc
def test_advance_uses_the_kernel_and_matches_the_python_stepper_over_a_mission_second():
    x, u = next(_random_cases(1, seed=3))
    want = list(x)
    for _ in range(200):
        want = python_step(want, u, 0.005, P)
    assert advance(x, u, 0.005, 200, P) == want


@needs_cc
def test_library_carries_the_source_digest_and_a_sidecar(tmp_path):
    lib = kernel.compile_kernel(tmp_path)
    text, consts, digest = kernel.c_source()
    assert lib.name == kernel.library_name(digest) and digest in text
    side = json.loads(lib.with_suffix(".json").read_text())
    assert side["digest"] == digest and side["consts"] == consts
    assert side["sources"] == kernel.source_hashes()
    assert len(consts) == kernel._open(lib, consts, digest).mav_kernel_nconst()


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


@pytest.mark.parametrize("body, what", [
    ("for i in (1, 2):\n    y = x", "the statement For"),
    ("y = x ** 2", "the operator Pow"),
    ("y = abs(x)", "a call of 'abs'"),
    ("y = z", "the name 'z'"),
    ("y = x or 3.0", "and/or as a value"),  # Python: x if truthy; C: 0 or 1
    ("y = not x", "the unary operator Not as a value"),
    ("y = 1.0 if x else 2.0", "the condition Name"),
])
def test_translator_names_what_it_cannot_translate(body, what):
    src = "def f(x):\n" + textwrap.indent(body, "    ") + "\n    return (x, x)\n"
    tree = ast.parse(src).body[0]

    def f(x):
        return (x, x)

    tr = kernel._Translator(f, {}, {})
    with pytest.raises(kernel.KernelError, match=what.replace("(", r"\(")):
        tr.translate(tree, {}, set())


def test_integer_literals_become_doubles():
    """Python's 1 / 2 is 0.5; C's would be 0: every literal is emitted as a double."""
    tree = ast.parse("def f(x):\n    y = 1 / 2 * x\n    return (y, y)\n").body[0]

    def f(x):
        return (x, x)

    text = kernel._Translator(f, {}, {}).translate(tree, {}, set())
    assert "(1.0 / 2.0)" in text


def test_translation_errors_name_the_file_line():
    tree = ast.parse("def f(x):\n    y = x ** 2\n    return (y, y)\n").body[0]

    def f(x):
        return (x, x)

    tr = kernel._Translator(f, {}, {})
    with pytest.raises(kernel.KernelError, match=r"in f\(\) \(dynamics.py:2\)"):
        tr.translate(tree, {}, set())


def test_translation_of_the_model_is_complete():
    """Every free variable of rotor/fm/rhs is either a math function, a translated
    function or a constant in K; rhs returns the 16 derivatives."""
    text, consts, digest = kernel.c_source()
    assert "f_rhs" in text and "f_fm" in text and "f_rotor" in text
    assert len(digest) == 16 and len(set(consts)) == len(consts)
    assert "_TWO_PI" in consts and "g" in consts and "rho" in consts
