"""The native generators without a C compiler (fast): the tracer, the translation helper,
the contract checks that stop a native build when the Python changed shape, the variable
table. References: Python's own evaluation of the traced functions; mavigc.fmi.base."""

from __future__ import annotations

import ast
import math
from dataclasses import replace

import pytest

from mavigc.fmi.native.cgen import (
    TraceError,
    c_double,
    c_string,
    expand_starred_returns,
    trace_to_c,
    translate_functions,
)


def test_c_double_is_exact_and_refuses_non_finite():
    for x in (0.1, -2.5e-300, 1.0, 17.930542524215287, 5e-324):
        lit = c_double(x)
        assert float.fromhex(lit.split()[0]) == x and repr(x) in lit
    with pytest.raises(TraceError):
        c_double(math.inf)


def test_c_string_escapes_so_the_bytes_survive():
    text = 'a "q" \\ ?? tab\there\nnext é ±'
    lit = c_string(text)
    assert "??" not in lit  # no trigraph
    # decode the C literal the way a compiler does (octal and simple escapes)
    body = "".join(line.strip()[1:-1] for line in lit.splitlines())
    out, i = bytearray(), 0
    while i < len(body):
        if body[i] == "\\":
            nxt = body[i + 1]
            if nxt.isdigit():
                out.append(int(body[i + 1:i + 4], 8))
                i += 4
                continue
            out += {"n": b"\n", "t": b"\t", "\\": b"\\", '"': b'"'}[nxt]
            i += 2
            continue
        out += body[i].encode()
        i += 1
    assert out.decode("utf-8") == text


def _tiny(p):
    a, b = p
    c = a * 2.0 - b / 3.0
    return (c ** 2, 1.0 / c, math.cos(a) * math.sqrt(b), 0.25 * math.pi * b)


def test_trace_writes_the_operations_in_pythons_order():
    code = trace_to_c(_tiny, lambda leaf: ((leaf("P[0]"), leaf("P[1]")),),
                      lambda r: [(f"K[{i}]", v) for i, v in enumerate(r)], "tiny",
                      "const double *P, double *K")
    assert "py_pow(" in code and "cos(P[0])" in code and "sqrt(P[1])" in code
    # 0.25 * pi is folded by Python first (a constant), then times b
    assert c_double(0.25 * math.pi).split()[0] in code
    # every assignment is one operation: a chain of t<n> in evaluation order
    lines = [ln.strip() for ln in code.splitlines() if ln.strip().startswith("const double")]
    assert lines[0].startswith("const double t0 = P[0] * 0x1")  # a * 2.0 first


def _branchy(p):
    a, b = p
    return (a if a > b else b,)


def test_a_branch_on_a_traced_value_is_refused():
    with pytest.raises(TraceError, match="not straight-line"):
        trace_to_c(_branchy, lambda leaf: ((leaf("x"), leaf("y")),),
                   lambda r: [("K[0]", r[0])], "b", "const double *x")


def test_dead_assignments_are_dropped():
    def twice(p):
        (a,) = p
        _unused = a * 3.0  # noqa: F841 - a value Python computes and never returns
        return (a + 1.0,)

    code = trace_to_c(twice, lambda leaf: ((leaf("P[0]"),),), lambda r: [("K[0]", r[0])],
                      "t", "const double *P, double *K")
    assert "0x1.8p+1" not in code  # the * 3.0 is gone


def test_expand_starred_returns_keeps_the_meaning():
    src = ("def g(x):\n    return (x, 2.0 * x)\n"
           "def f(a):\n    b = a + 1.0\n    return (b, *g(b))\n")
    tree = expand_starred_returns(ast.parse(src), ["f"])
    ns: dict = {}
    exec(compile(tree, "t", "exec"), ns)
    assert ns["f"](1.5) == (2.5, 2.5, 5.0)
    assert "*" not in ast.unparse(tree).split("def f")[1].split("return")[1]


def test_air_data_translates_and_reuses_the_kernels_callees():
    from mavigc.components.plant import dynamics, kernel
    from mavigc.components.plant.native import _air_data_c

    text, _, _ = kernel.c_source()
    c = _air_data_c(text)
    assert c.startswith("static void f_air_data(") and "f_air_angles(" in c
    assert "static void f_air_angles(" not in c  # defined once, by the kernel
    assert translate_functions(kernel.translate, "def h(k, x):\n    return x * 2.0\n", ["h"],
                               kernel.constant_names(), vars(dynamics), "t.py") \
        .startswith("static double f_h(")


def test_plant_contract_stops_a_build_when_the_declaration_changes(monkeypatch):
    from mavigc.components.plant import interface
    from mavigc.components.plant import native as native_plant
    from mavigc.fmi.component import real

    native_plant.check_contract()  # the current plant is what the C reads
    d = interface.DECLARATION
    extra = replace(d, variables=(*d.variables, real("speed", "output", "m/s", "speed", 8.0)))
    monkeypatch.setattr(interface, "DECLARATION", extra)
    with pytest.raises(native_plant.NativeContractError, match="outputs .*speed"):
        native_plant.check_contract()


def test_supervisor_and_controller_contracts(monkeypatch):
    from mavigc.components.igc import native as native_ctl
    from mavigc.components.supervisor import algorithm
    from mavigc.components.supervisor import native as native_sup

    native_ctl.check_contract()
    native_sup.check_contract()
    from dataclasses import make_dataclass

    grown = make_dataclass("SupervisorState", [("waypoint_index", int), ("mode", int),
                                               ("hysteresis", bool)])
    monkeypatch.setattr(algorithm, "SupervisorState", grown)
    with pytest.raises(native_sup.NativeContractError, match="SupervisorState fields"):
        native_sup.check_contract()


def test_physical_checks_are_read_from_plant_params():
    from mavigc.components.plant.native import _physical_checks

    positive, limits = _physical_checks()
    assert "mass" in positive and "s_zz" in positive and len(positive) == 11
    assert limits == [("elevator_min", "elevator_max"), ("rudder_min", "rudder_max"),
                      ("thrust_min", "thrust_max")]


def test_vars_header_lists_every_variable_with_its_rules():
    from mavigc.components.plant.interface import DECLARATION
    from mavigc.fmi.native.modeldesc import fmi_variables, vars_header

    h = vars_header(DECLARATION, "guid-x", None, "mavigc.components.plant.interface:DECLARATION")
    fv = fmi_variables(DECLARATION)
    assert f"#define MAV_N_VARS {len(fv)}" in h and '#define MAV_GUID "guid-x"' in h
    north = next(f for f in fv if f.var.name == "north")
    assert f"#define V_north (m->r[{north.slot}])" in h
    assert '{"north", MAV_REAL, MAV_OUTPUT, MAV_CONTINUOUS, ' in h and "0u, \"an output\"" in h
    init_h = next(f for f in fv if f.var.name == "init_h")
    assert init_h.settable == {"Instantiated", "Initialization Mode"}
