"""C from Python: the generators the native FMUs are built with.

Two ways to turn a component's Python into C, so the C never restates what the Python
says (one source of truth, the Python the executable reference):

* `trace_to_c`: run a straight-line Python function (no branches on its inputs) on
  symbolic numbers and write what it computed as C, one assignment per operation, in
  Python's evaluation order. Every operation of a float is an IEEE operation with one
  result, so the C (built without contraction or fast-math) computes the same bits;
  `**` becomes `py_pow`, CPython's float_pow on the C library's pow, and the math
  functions are the C library's, as Python's `math` calls them. A branch on a traced value
  raises (`TraceError`): such a function is not straight-line.
* `translate_functions`: a statement translator (the plant kernel's) (if/else, conditional
  expressions, tuple assignment, calls of `math` and of each other) on other functions of
  a module, e.g. `plant.dynamics.air_data` next to the kernel's `rhs`.
"""

from __future__ import annotations

import ast
import math
import types
from collections.abc import Callable, Iterable
from typing import Any

__all__ = ["Sym", "TraceError", "c_double", "c_string", "trace_to_c", "translate_functions",
           "PY_POW_C", "expand_starred_returns"]


class TraceError(RuntimeError):
    """The function cannot be traced to straight-line C."""


def c_double(x: float) -> str:
    """An exact C literal of the double x (C99 hexadecimal float, with its decimal repr in
    a comment for the reader)."""
    x = float(x)
    if not math.isfinite(x):
        raise TraceError(f"a non-finite constant {x!r} cannot be a C literal")
    return f"{x.hex()} /* {x!r} */"


def c_string(text: str, width: int = 96) -> str:
    """`text` as concatenated C string literals (UTF-8 bytes, escaped), a line per piece."""
    pieces, cur = [], ""
    for ch in text.encode("utf-8"):
        c = chr(ch)
        if c == "\\":
            e = "\\\\"
        elif c == '"':
            e = '\\"'
        elif c == "\n":
            e = "\\n"
        elif c == "\t":
            e = "\\t"
        elif 0x20 <= ch < 0x7f and c != "?":  # '?' escaped: no trigraphs
            e = c
        else:
            e = f"\\{ch:03o}"
        cur += e
        if c == "\n" or len(cur) >= width:
            pieces.append(cur)
            cur = ""
    if cur or not pieces:
        pieces.append(cur)
    return "\n".join(f'    "{p}"' for p in pieces)


#: CPython's float_pow (Objects/floatobject.c) for finite arguments, on the C library's
#: pow: a negative base with an integral exponent is raised as |base| and the sign put
#: back; 1 ** w is 1. Python raises where this returns NaN or inf (0 ** negative,
#: negative ** fraction, overflow); the callers check the results are finite.
#: pow is called through a volatile pointer, so no compiler can substitute it: GCC 12
#: -O2 folds pow(x, 2.0) into x * x and pow(x, -1.0) into 1 / x even with
#: -fno-fast-math (LLVM's library-call simplifier does the same), but CPython calls the
#: library's pow, which is not correctly rounded (glibc: < 0.52 ulp) where x * x is: the
#: two differ in the last bit for some x (x = 40 / 102.21797116016499: the controller's
#: range-scaled miss distance, one ulp of rudder in the wind).
PY_POW_C = """\
/* the C library's pow, never a compiler's substitute (x * x for pow(x, 2.0)) */
static double (*volatile py_libm_pow)(double, double) = pow;

static double py_pow(double iv, double iw)
{
    int negate = 0;
    double ix;
    if (iw == 0.0) return 1.0;
    if (iv < 0.0 && iw == floor(iw)) {
        negate = fmod(fabs(iw), 2.0) == 1.0;
        iv = -iv;
    }
    if (iv == 1.0) return negate ? -1.0 : 1.0;
    ix = py_libm_pow(iv, iw);
    return negate ? -ix : ix;
}
"""


class _Tape:
    def __init__(self) -> None:
        self.lines: list[str] = []
        self.n = 0

    def emit(self, expr: str) -> Sym:
        name = f"t{self.n}"
        self.n += 1
        self.lines.append(f"    const double {name} = {expr};")
        return Sym(self, name)


def _operand(tape: _Tape, x: Any) -> str:
    if isinstance(x, Sym):
        if x.tape is not tape:
            raise TraceError("a value of another trace")
        return x.c
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise TraceError(f"the operand {x!r} ({type(x).__name__}) is not a number")
    return c_double(float(x))


class Sym:
    """A traced double: its C expression (an SSA name or an input) on a tape."""

    __slots__ = ("tape", "c")

    def __init__(self, tape: _Tape, c: str):
        self.tape, self.c = tape, c

    def _bin(self, other: Any, op: str, reflected: bool = False) -> Sym:
        a, b = _operand(self.tape, self), _operand(self.tape, other)
        if reflected:
            a, b = b, a
        if op == "**":
            return self.tape.emit(f"py_pow({a}, {b})")
        return self.tape.emit(f"{a} {op} {b}")

    def __add__(self, o): return self._bin(o, "+")
    def __radd__(self, o): return self._bin(o, "+", True)
    def __sub__(self, o): return self._bin(o, "-")
    def __rsub__(self, o): return self._bin(o, "-", True)
    def __mul__(self, o): return self._bin(o, "*")
    def __rmul__(self, o): return self._bin(o, "*", True)
    def __truediv__(self, o): return self._bin(o, "/")
    def __rtruediv__(self, o): return self._bin(o, "/", True)
    def __pow__(self, o): return self._bin(o, "**")
    def __rpow__(self, o): return self._bin(o, "**", True)
    def __neg__(self): return self.tape.emit(f"-{self.c}")
    def __pos__(self): return self

    def _refuse(self, *_a):
        raise TraceError("a branch, comparison or conversion on a traced value: the "
                         "function is not straight-line")

    __bool__ = __float__ = __int__ = __index__ = __lt__ = __le__ = __gt__ = __ge__ = _refuse
    __floordiv__ = __rfloordiv__ = __mod__ = __rmod__ = __abs__ = _refuse

    def __eq__(self, o):
        self._refuse()

    __hash__ = object.__hash__


_C_MATH = {"cos": "cos", "sin": "sin", "tan": "tan", "sqrt": "sqrt", "exp": "exp",
           "log": "log", "atan": "atan", "asin": "asin", "acos": "acos", "atan2": "atan2",
           "hypot": "hypot", "fabs": "fabs"}


def _math_function(tape: _Tape, fn: Callable, c_name: str) -> Callable:
    def traced(*args):
        if not any(isinstance(a, Sym) for a in args):
            return fn(*args)  # all constants: Python computes it (the same C function)
        return tape.emit(f"{c_name}({', '.join(_operand(tape, a) for a in args)})")
    return traced


def trace_to_c(fn: Callable, make_args: Callable[[Callable[[str], Sym]], tuple],
               outputs: Callable[[Any], Iterable[tuple[str, Any]]],
               name: str, signature: str) -> str:
    """C function `name` computing what `fn` computes on symbolic inputs.

    make_args(leaf) builds fn's arguments, where leaf(c_expr) is a symbolic input read in
    C as c_expr (e.g. "P[3]"); outputs(result) lists (c_lvalue, value) pairs to write (a
    traced value or a constant). Module functions `fn` calls by name from `math` (cos,
    sqrt, ...) are traced as the C library's. `signature` is the C parameter list.
    """
    tape = _Tape()
    glb = dict(fn.__globals__)
    for n, v in list(glb.items()):
        c_name = _C_MATH.get(getattr(v, "__name__", ""))
        if c_name and getattr(v, "__module__", None) == "math":
            glb[n] = _math_function(tape, v, c_name)  # from math import cos
        elif v is math:  # import math; math.cos(...)
            glb[n] = types.SimpleNamespace(**{
                k: (_math_function(tape, f, _C_MATH[k]) if k in _C_MATH else f)
                for k, f in vars(math).items() if not k.startswith("_")})
    traced = types.FunctionType(fn.__code__, glb, fn.__name__, fn.__defaults__,
                                fn.__closure__)
    result = traced(*make_args(lambda c: Sym(tape, c)))
    writes = [f"    {lvalue} = {_operand(tape, value)};" for lvalue, value in outputs(result)]
    body = _live(tape.lines, writes) + writes
    return "\n".join([f"static void {name}({signature})", "{", *body, "}"])


def _live(lines: list[str], uses: list[str]) -> list[str]:
    """The assignments of `lines` that `uses` needs, directly or not (dead code dropped:
    e.g. a property Python evaluated twice, for hasattr and getattr)."""
    import re

    need = set(re.findall(r"\bt\d+\b", " ".join(uses)))
    kept = []
    for line in reversed(lines):
        name = line.split("=", 1)[0].split()[-1]
        if name in need:
            kept.append(line)
            need |= set(re.findall(r"\bt\d+\b", line.split("=", 1)[1]))
    return kept[::-1]


def translate_functions(translate: Callable, source: str, roots: Iterable[str],
                        fields: list[str], namespace: dict, filename: str, known: str = "",
                        normalise: Callable[[ast.Module], ast.Module] | None = None) -> str:
    """C of the module-level functions `roots` of `source` with the statement translator
    `translate(source, root, fields, namespace, filename) -> (C text, ...)` (the plant
    kernel's, `mavigc.components.plant.kernel.translate`).

    The callees' C is dropped when it is already in `known` (e.g. the kernel's text, in the
    same translation unit), so each function is defined once; a callee that is not in
    `known` is kept. `normalise` may rewrite the module's AST first (into the same meaning,
    in the translator's subset)."""
    tree = ast.parse(source)
    if normalise is not None:
        tree = normalise(tree)
    src = ast.unparse(tree)
    out = []
    for root in roots:
        text, _ = translate(src, root, fields, namespace, filename)
        for part in text.split("\n\n"):
            if part and part not in known and part not in out:
                out.append(part)
    return "\n\n".join(out)


def expand_starred_returns(tree: ast.Module, functions: Iterable[str]) -> ast.Module:
    """`return (a, b, *f(x))` -> `r0, r1, ... = f(x); return (a, b, r0, r1, ...)` in the
    named functions, where f is a module function returning a tuple of fixed length."""
    defs = {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}

    def arity(fname: str) -> int:
        sizes = {len(r.value.elts) for r in ast.walk(defs[fname])
                 if isinstance(r, ast.Return) and isinstance(r.value, ast.Tuple)}
        if len(sizes) != 1:
            raise TraceError(f"{fname}() does not return tuples of one length")
        return sizes.pop()

    for name in functions:
        fdef = defs[name]
        for parent in ast.walk(fdef):
            for field in ("body", "orelse"):
                stmts = getattr(parent, field, None)
                if not isinstance(stmts, list):
                    continue
                new = []
                for st in stmts:
                    if (isinstance(st, ast.Return) and isinstance(st.value, ast.Tuple)
                            and any(isinstance(e, ast.Starred) for e in st.value.elts)):
                        elts = []
                        for e in st.value.elts:
                            if isinstance(e, ast.Starred):
                                call = e.value
                                if not (isinstance(call, ast.Call)
                                        and isinstance(call.func, ast.Name)
                                        and call.func.id in defs):
                                    raise TraceError(f"{name}(): a starred value that is not "
                                                     "a call of a module function")
                                names = [f"_star{len(new)}_{i}"
                                         for i in range(arity(call.func.id))]
                                new.append(ast.Assign(
                                    targets=[ast.Tuple([ast.Name(n, ast.Store())
                                                        for n in names], ast.Store())],
                                    value=call, lineno=st.lineno))
                                elts += [ast.Name(n, ast.Load()) for n in names]
                            else:
                                elts.append(e)
                        new.append(ast.Return(ast.Tuple(elts, ast.Load()), lineno=st.lineno))
                    else:
                        new.append(st)
                stmts[:] = new
    return ast.fix_missing_locations(tree)
