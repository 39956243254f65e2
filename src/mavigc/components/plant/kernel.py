"""The plant's RK4 hot path as compiled C, translated from the Python source of `dynamics`.

One source of truth: the equations are the plain functions of `plant.dynamics` over its
constants record (`rhs` and what it calls: `loads`, `rotor`, `air_angles`). This module is
the project's one code generator: `c_source()` parses `dynamics.py`, translates `rhs` and
every function it calls, statement by statement, to C (the subset they use: float
arithmetic, comparisons, conditional expressions, `if`, tuple assignment and unpacking,
calls of `math` functions and of each other; `k.<field>` of the constants record becomes
`K[i]`, a module-level float constant a literal) and appends an RK4 driver with the
operation order of `plant.integrate.rk4`. The constants are not compiled in: their values
(`dynamics.Constants`, in field order) are passed at run time in one array, so one library
serves every data file. The Python stepper is the same functions run as written.

Named slots: `rhs(k, x, inputs)` must first unpack x into the names of the slots of
`plant.state.S` and inputs into those of `I` (lower case, in slot order) and return
`d_<slot>` for every state slot in order; the translator checks all three, so a slot
added, renamed or moved cannot be silently misnumbered in C (nor in the Python stepper,
whose tests run the translator).

Built with `cc -O2 -std=c99 -ffp-contract=off` (IEEE double arithmetic in source order,
no fused multiply-add) and calling the same C library functions as Python's `math`, the
kernel gives the same numbers as the Python stepper, bit for bit on this machine (the
tests check it); any host without a C compiler runs the Python stepper instead.

The C text is a build artefact you can read: `python -m plant.kernel --emit DIR` writes it;
every compiled library has its source `mav150_rk4_<digest>.c` beside it (the FMU's
`plant/_native/`, the user cache), with the command that rebuilds it in its header.

Where the library comes from (`load`):
  1. `_native/` next to this module (the FMU build puts one there for its platform);
  2. the user cache (`$MAV_IGC_CACHE`, else `$XDG_CACHE_HOME/mav-igc`, else
     `~/.cache/mav-igc`), compiled there on first use when `allow_compile` (host
     processes; an FMU never compiles on its host);
  3. none: the caller uses the Python stepper.
The file name carries a digest of the generated C text, so a changed equation never
loads a stale library. Beside each library a JSON sidecar records the constant order and
the SHA-256 of the Python files it was generated from (`dynamics.py`, `kernel.py`,
`state.py`): when those files are unchanged the library is loaded without translating
again (the translation costs about 15 ms, at every FMU instantiation otherwise).
`MAV_IGC_KERNEL=python` forces the Python stepper, `=c` makes a missing kernel an error
(`KernelError`).
"""

from __future__ import annotations

import argparse
import ast
import ctypes
import functools
import hashlib
import json
import logging
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass, fields
from pathlib import Path

from mavigc.components.plant import dynamics
from mavigc.components.plant.params import ParamsCache, PlantParams
from mavigc.components.plant.state import N_INPUTS, N_STATES, I, S

__all__ = ["Kernel", "KernelError", "build_native", "c_source", "compile_kernel", "emit",
           "library_name", "load", "kernel_for", "native_dir", "source_hashes",
           "source_name", "translate"]

log = logging.getLogger(__name__)

_ROOT = "rhs"  # the translated function; everything it calls is translated with it
_MATH = {math.cos: "cos", math.sin: "sin", math.sqrt: "sqrt", math.exp: "exp",
         math.atan2: "atan2", math.asin: "asin"}
_CFLAGS = ("-O2", "-std=c99", "-ffp-contract=off", "-fno-fast-math", "-fPIC", "-shared")
_BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/"}
_COMPARE = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==",
            ast.NotEq: "!="}
_RECORD = "k"  # the parameter that is the constants record (C: const double *K)
STATE_NAMES = tuple(s.name.lower() for s in S)  # rhs unpacks x into these
INPUT_NAMES = tuple(i.name.lower() for i in I)  # and its inputs into these


class KernelError(RuntimeError):
    """The compiled kernel was required (MAV_IGC_KERNEL=c) but cannot be had, or the
    Python source uses a construct the translator does not know."""


# ----------------------------------------------------------------- translation
@dataclass
class _Signature:
    """What a caller needs to know of a translated function."""

    name: str
    params: list[str]
    vectors: set[str]  # parameters unpacked as sequences (C: const double *)
    n_out: int  # values returned as a tuple (C: written to `out`), 0: one double


class _Translator:
    """Python AST of one module-level function -> C text (doubles only)."""

    def __init__(self, tree: ast.FunctionDef, sigs: dict[str, _Signature],
                 fields: dict[str, int], namespace: dict, filename: str):
        self.tree = tree
        self.sig = sigs[tree.name]
        self.sigs = sigs  # the functions translated before this one (its callees)
        self.fields = fields  # constants-record field -> index into K
        self.namespace = namespace  # the module's globals: math functions, float constants
        self.filename = filename
        self.locals: list[str] = []
        self.tmp = 0

    # names
    def _err(self, node, what: str) -> KernelError:
        return _error(self.filename, self.tree.name, node, what)

    def _local(self, name: str, node) -> str:
        if name in self.sig.vectors or name == _RECORD:
            raise self._err(node, f"an assignment to the parameter {name!r}")
        if name not in self.locals and name not in self.sig.params:
            self.locals.append(name)
        return f"v_{name}"

    def _name(self, node: ast.Name) -> str:
        n = node.id
        if n in self.sig.vectors or n == _RECORD:
            raise self._err(node, f"the name {n!r} as a value (the record is read as "
                                  f"{_RECORD}.<field>, a sequence only unpacked)")
        if n in self.locals or n in self.sig.params:
            return f"v_{n}"
        value = self.namespace.get(n)
        if isinstance(value, float):  # a module constant: its exact shortest repr
            return repr(value)
        raise self._err(node, f"the name {n!r}")

    # expressions
    def expr(self, node) -> str:
        if isinstance(node, ast.Constant):
            v = node.value
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise self._err(node, f"the constant {v!r}")
            return repr(float(v))  # every literal a double: C would do 1 / 2 in integers
        if isinstance(node, ast.Name):
            return self._name(node)
        if isinstance(node, ast.Attribute):
            if not (isinstance(node.value, ast.Name) and node.value.id == _RECORD
                    and _RECORD in self.sig.params):
                raise self._err(node, f"the attribute .{node.attr} (only {_RECORD}.<field> "
                                      "of the constants record)")
            if node.attr not in self.fields:
                raise self._err(node, f"{_RECORD}.{node.attr}: no such constant")
            return f"K[{self.fields[node.attr]}]"
        if isinstance(node, ast.BinOp):
            op = _BINOPS.get(type(node.op))
            if op is None:
                raise self._err(node, f"the operator {type(node.op).__name__}")
            return f"({self.expr(node.left)} {op} {self.expr(node.right)})"
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                return f"(-{self.expr(node.operand)})"
            raise self._err(node, f"the unary operator {type(node.op).__name__} as a value")
        if isinstance(node, ast.BoolOp):
            # Python's `x or y` is a value (x if truthy), C's || is 0 or 1: only in tests
            raise self._err(node, "and/or as a value (allowed in if / conditional tests only)")
        if isinstance(node, ast.Compare):
            parts, left = [], node.left
            for op, right in zip(node.ops, node.comparators, strict=True):
                c_op = _COMPARE.get(type(op))
                if c_op is None:
                    raise self._err(node, f"the comparison {type(op).__name__}")
                parts.append(f"({self.expr(left)} {c_op} {self.expr(right)})")
                left = right
            return "(" + " && ".join(parts) + ")"
        if isinstance(node, ast.IfExp):
            return (f"({self.test(node.test)} ? {self.expr(node.body)} : "
                    f"{self.expr(node.orelse)})")
        if isinstance(node, ast.Call):
            return self._call(node)
        raise self._err(node, f"the expression {type(node).__name__}")

    def test(self, node) -> str:
        """A condition (if, conditional expression): and/or/not allowed, as C's."""
        if isinstance(node, ast.BoolOp):
            op = " && " if isinstance(node.op, ast.And) else " || "
            return "(" + op.join(self.test(v) for v in node.values) + ")"
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not):
            return f"(!{self.test(node.operand)})"
        if isinstance(node, ast.Compare):
            return self.expr(node)
        raise self._err(node, f"the condition {type(node).__name__} (only comparisons, "
                              "and/or/not of comparisons)")

    def _call(self, node: ast.Call, out: str | None = None) -> str:
        if not isinstance(node.func, ast.Name) or node.keywords:
            raise self._err(node, "a call that is not f(positional args)")
        f = node.func.id
        if f in self.sigs:
            callee = self.sigs[f]
            if len(node.args) != len(callee.params):
                raise self._err(node, f"{f}() with {len(node.args)} arguments for "
                                      f"{len(callee.params)}")
            if callee.n_out and out is None:
                raise self._err(node, f"{f}() outside a tuple assignment")
            args = []
            for a, name in zip(node.args, callee.params, strict=True):
                if name == _RECORD or name in callee.vectors:
                    if not (isinstance(a, ast.Name) and a.id == name and
                            (name == _RECORD or name in self.sig.vectors)):
                        raise self._err(node, f"{f}(): pass its {name!r} through by name")
                    args.append("K" if name == _RECORD else f"v_{name}")
                else:
                    args.append(self.expr(a))
            if callee.n_out:
                args.append(out)
            return f"f_{f}({', '.join(args)})"
        if _MATH.get(self.namespace.get(f)) is not None:
            return f"{_MATH[self.namespace[f]]}({', '.join(self.expr(a) for a in node.args)})"
        raise self._err(node, f"a call of {f!r}")

    # statements
    def stmts(self, body, indent: str) -> list[str]:
        out: list[str] = []
        for node in body:
            out.extend(self.stmt(node, indent))
        return out

    def stmt(self, node, ind: str) -> list[str]:
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant):
            return []  # docstring
        if isinstance(node, ast.If):
            lines = [f"{ind}if ({self.test(node.test)}) {{"]
            lines += self.stmts(node.body, ind + "    ")
            if node.orelse:
                lines.append(f"{ind}}} else {{")
                lines += self.stmts(node.orelse, ind + "    ")
            return lines + [f"{ind}}}"]
        if isinstance(node, ast.AugAssign) and isinstance(node.target, ast.Name):
            op = _BINOPS.get(type(node.op))
            if op is None:
                raise self._err(node, "this augmented assignment")
            v = self._local(node.target.id, node)
            return [f"{ind}{v} = ({v} {op} {self.expr(node.value)});"]
        if isinstance(node, ast.Assign):
            return self._assign(node, ind)
        if isinstance(node, ast.Return):
            v = node.value
            if self.sig.n_out:
                lines = [f"{ind}out[{i}] = {self.expr(e)};" for i, e in enumerate(v.elts)]
                return lines + [f"{ind}return;"]
            return [f"{ind}return {self.expr(v)};"]
        raise self._err(node, f"the statement {type(node).__name__}")

    def _assign(self, node: ast.Assign, ind: str) -> list[str]:
        value = node.value
        if len(node.targets) == 1 and isinstance(node.targets[0], ast.Tuple):
            names = []
            for e in node.targets[0].elts:
                if not isinstance(e, ast.Name):
                    raise self._err(node, "a tuple target that is not names")
                names.append(e.id)
            if isinstance(value, ast.Name) and value.id in self.sig.vectors:
                return [f"{ind}{self._local(x, node)} = v_{value.id}[{i}];"
                        for i, x in enumerate(names) if x != "_"]
            if isinstance(value, ast.Call) and isinstance(value.func, ast.Name) \
                    and value.func.id in self.sigs and self.sigs[value.func.id].n_out:
                n = self.sigs[value.func.id].n_out
                if n != len(names):
                    raise self._err(node, f"unpacking {n} values into {len(names)}")
                buf = f"t_{self.tmp}"
                self.tmp += 1
                lines = [f"{ind}double {buf}[{n}];", f"{ind}{self._call(value, buf)};"]
                return lines + [f"{ind}{self._local(x, node)} = {buf}[{i}];"
                                for i, x in enumerate(names) if x != "_"]
            if not (isinstance(value, ast.Tuple) and len(value.elts) == len(names)):
                raise self._err(node, "this tuple assignment")
            # Python evaluates the whole right side first
            tmps, lines = [], []
            for e in value.elts:
                t = f"t_{self.tmp}"
                self.tmp += 1
                tmps.append(t)
                lines.append(f"{ind}const double {t} = {self.expr(e)};")
            return lines + [f"{ind}{self._local(x, node)} = {t};"
                            for x, t in zip(names, tmps, strict=True)]
        targets = []
        for t in node.targets:
            if not isinstance(t, ast.Name):
                raise self._err(node, "an assignment target that is not a name")
            targets.append(t.id)
        expr = self.expr(value)
        if len(targets) == 1:
            return [f"{ind}{self._local(targets[0], node)} = {expr};"]
        t = f"t_{self.tmp}"
        self.tmp += 1
        return [f"{ind}const double {t} = {expr};"] + [
            f"{ind}{self._local(x, node)} = {t};" for x in targets]

    def translate(self) -> str:
        body = self.stmts(self.tree.body, "    ")
        sig = self.sig
        params = [("const double *K" if x == _RECORD else
                   f"const double *v_{x}" if x in sig.vectors else f"double v_{x}")
                  for x in sig.params]
        if sig.n_out:
            params.append("double *out")
        head = [f"static {'void' if sig.n_out else 'double'} f_{sig.name}"
                f"({', '.join(params)})", "{"]
        head += [f"    double v_{x} = 0.0;" for x in self.locals]
        return "\n".join(head + body + ["}"])


def _error(filename: str, fn: str, node, what: str) -> KernelError:
    line = getattr(node, "lineno", None)
    where = f"{filename}:{line}" if line is not None else filename
    return KernelError(f"plant.kernel: cannot translate {what} in {fn}() ({where})")


def _signature(tree: ast.FunctionDef, filename: str) -> _Signature:
    a = tree.args
    if a.vararg or a.kwarg or a.kwonlyargs or a.defaults or a.posonlyargs:
        raise _error(filename, tree.name, tree, "a signature that is not plain positional")
    params = [x.arg for x in a.args]
    vectors = {n.value.id for n in ast.walk(tree) if isinstance(n, ast.Assign)
               and isinstance(n.targets[0], ast.Tuple) and isinstance(n.value, ast.Name)
               and n.value.id in params and n.value.id != _RECORD}
    returns = [n for n in ast.walk(tree) if isinstance(n, ast.Return)]
    if not returns or any(r.value is None for r in returns):
        raise _error(filename, tree.name, tree, "a function without a returned value")
    sizes = {len(r.value.elts) if isinstance(r.value, ast.Tuple) else 0 for r in returns}
    if len(sizes) != 1:
        raise _error(filename, tree.name, returns[-1], "returns of different sizes")
    return _Signature(tree.name, params, vectors, sizes.pop())


def translate(source: str, root: str, fields: list[str], namespace: dict,
              filename: str) -> tuple[str, dict[str, _Signature]]:
    """C text of the module-level function `root` of `source` and of every function it
    calls (callees first), and their signatures. `fields`: the constants record's fields
    in K order; `namespace`: the module's globals (math functions, float constants)."""
    defs = {n.name: n for n in ast.parse(source).body if isinstance(n, ast.FunctionDef)}
    if root not in defs:
        raise KernelError(f"plant.kernel: {filename} has no function {root}()")
    order: list[str] = []

    def visit(name: str, path: tuple[str, ...]) -> None:
        if name in order:
            return
        if name in path:
            raise _error(filename, name, defs[name], "a recursive call")
        for n in ast.walk(defs[name]):
            if isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.func.id in defs:
                visit(n.func.id, (*path, name))
        order.append(name)

    visit(root, ())
    index = {f: i for i, f in enumerate(fields)}
    sigs: dict[str, _Signature] = {}
    parts = []
    for name in order:
        sigs[name] = _signature(defs[name], filename)
        parts.append(_Translator(defs[name], sigs, index, namespace, filename).translate())
    return "\n\n".join(parts), sigs


def _check_slots(source: str, filename: str) -> None:
    """rhs(k, x, inputs) unpacks x into the S slots and inputs into the I slots, and returns
    d_<slot> for each S slot, all in slot order: the C driver indexes by slot."""
    tree = next(n for n in ast.parse(source).body
                if isinstance(n, ast.FunctionDef) and n.name == _ROOT)
    params = [a.arg for a in tree.args.args]
    if params != [_RECORD, "x", "inputs"]:
        raise _error(filename, _ROOT, tree, f"the signature ({', '.join(params)}): the "
                                            f"slots want ({_RECORD}, x, inputs)")
    body = [n for n in tree.body if not (isinstance(n, ast.Expr)
                                         and isinstance(n.value, ast.Constant))]
    for i, (vector, names, slots) in enumerate((("x", STATE_NAMES, "S"),
                                                 ("inputs", INPUT_NAMES, "I"))):
        node = body[i] if len(body) > i else tree
        got = (tuple(getattr(e, "id", "?") for e in node.targets[0].elts)
               if isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Tuple)
               and isinstance(node.value, ast.Name) and node.value.id == vector else None)
        if got != names:
            raise _error(filename, _ROOT, node, f"the unpacking {got} (statement {i + 1} must "
                                                f"unpack {vector} into the {slots} slots "
                                                f"{names})")
    want = tuple(f"d_{n}" for n in STATE_NAMES)
    for r in (n for n in ast.walk(tree) if isinstance(n, ast.Return)):
        got = tuple(getattr(e, "id", "?") for e in getattr(r.value, "elts", ()))
        if got != want:
            raise _error(filename, _ROOT, r, f"the return {got}: it must be the derivatives "
                                             f"d_<slot> of the S slots in order")


_SOURCES = ("dynamics.py", "kernel.py", "state.py")  # what the C text is generated from


def _read_sources(folder: Path) -> dict[str, bytes]:
    return {n: (folder / n).read_bytes() for n in _SOURCES}


def _hashes(sources: dict[str, bytes]) -> dict[str, str]:
    return {n: hashlib.sha256(b).hexdigest()[:16] for n, b in sources.items()}


# The bytes of the sources as this process imported them (dynamics and state are imported
# above, this module is being imported now): the translation parses these bytes and the
# sidecar records their hashes, so an edit on disk after import is never vouched for.
_IMPORTED = _read_sources(Path(__file__).resolve().parent)


_DRIVER = """
/* RK4 with n equal substeps h and held inputs: plant.integrate.rk4, the same operation
   order. x[NX] in/out (the S slots); in[NU]: the I slots, commands saturated. */
int mav_rk4(const double *K, double *x, const double *in, double h, int n)
{
    double a[NX], k1[NX], k2[NX], k3[NX], k4[NX];
    const double hh = 0.5 * h, h6 = h / 6.0;
    int i, s;
    for (s = 0; s < n; ++s) {
        f_rhs(K, x, in, k1);
        for (i = 0; i < NX; ++i) a[i] = x[i] + hh * k1[i];
        f_rhs(K, a, in, k2);
        for (i = 0; i < NX; ++i) a[i] = x[i] + hh * k2[i];
        f_rhs(K, a, in, k3);
        for (i = 0; i < NX; ++i) a[i] = x[i] + h * k3[i];
        f_rhs(K, a, in, k4);
        for (i = 0; i < NX; ++i)
            x[i] = x[i] + h6 * (((k1[i] + (2.0 * k2[i])) + (2.0 * k3[i])) + k4[i]);
    }
    return 0;
}

const char *mav_kernel_digest(void) { return DIGEST; }
int mav_kernel_nconst(void) { return NK; }
"""


def constant_names() -> list[str]:
    """The constants record's fields in K order (`dynamics.Constants`)."""
    return [f.name for f in fields(dynamics.Constants)]


@functools.lru_cache(maxsize=1)
def c_source() -> tuple[str, list[str], str]:
    """(C source, constant names in K order, digest) for the imported `plant.dynamics`."""
    source = _IMPORTED["dynamics.py"].decode("utf-8")
    _check_slots(source, "dynamics.py")
    consts = constant_names()
    body, _ = translate(source, _ROOT, consts, vars(dynamics), "dynamics.py")
    head = ["/* Generated by plant.kernel from plant/dynamics.py (rhs and its callees) and",
            "   plant/state.py: do not edit, edit dynamics.py. Rebuild:",
            f"   cc {' '.join(_CFLAGS)} -o <library> <this file> -lm */",
            "#include <math.h>", "#include <stddef.h>",
            f"#define NX {N_STATES}  /* state slots: {', '.join(STATE_NAMES)} */",
            f"#define NU {N_INPUTS}  /* input slots: {', '.join(INPUT_NAMES)} */",
            f"#define NK {len(consts)}",
            "/* K: " + ", ".join(f"{i} {n}" for i, n in enumerate(consts)) + " */"]
    text = "\n".join(head) + "\n\n" + body + "\n" + _DRIVER
    digest = hashlib.sha256((text + " ".join(_CFLAGS)).encode()).hexdigest()[:16]
    text = text.replace("#define NK", f'#define DIGEST "{digest}"\n#define NK', 1)
    return text, consts, digest


def source_name(digest: str) -> str:
    """File name of the generated C source of this digest (platform-independent)."""
    return f"mav150_rk4_{digest}.c"


# ----------------------------------------------------------------- building, loading
def library_name(digest: str) -> str:
    """File name of the kernel library for this platform and source digest."""
    machine = platform.machine().lower() or "unknown"
    ext = ".dll" if sys.platform == "win32" else ".dylib" if sys.platform == "darwin" else ".so"
    return f"mav150_rk4_{sys.platform}_{machine}_{digest}{ext}"


def native_dir() -> Path:
    """`_native/` beside this module: where an FMU build puts the library."""
    return Path(__file__).resolve().parent / "_native"


def _cache_dir() -> Path:
    env = os.environ.get("MAV_IGC_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "mav-igc"


def source_hashes(folder: str | Path | None = None) -> dict[str, str]:
    """SHA-256 (16 hex) of the files the kernel is generated from: as this process
    imported them (default), or as they are now in `folder`."""
    return _hashes(_IMPORTED if folder is None else _read_sources(Path(folder)))


def _compiler() -> str | None:
    return os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")


def compile_kernel(dest: str | Path, cc: str | None = None) -> Path:
    """Compile the kernel into folder `dest`; return the library.

    Beside it: its C source (`source_name(digest)`, the text that was compiled) and a JSON
    sidecar recording the constant order, the C flags and the hashes of the Python source
    bytes that were translated. Raises KernelError with the compiler's message when there
    is no C compiler or the compile fails. Written to temporary names and renamed, so
    concurrent builds are safe.
    """
    text, consts, digest = c_source()
    dest = Path(dest)
    target = dest / library_name(digest)
    c_name = source_name(digest)
    if not target.is_file():
        cc = cc or _compiler()
        if not cc:
            raise KernelError("plant.kernel: no C compiler (cc/gcc, or $CC) to build the kernel")
        dest.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(prefix="mav_kernel_") as tmp:
            c_file = Path(tmp) / c_name
            c_file.write_text(text, encoding="utf-8")
            out = Path(tmp) / target.name
            try:
                proc = subprocess.run([cc, *_CFLAGS, "-o", str(out), str(c_file), "-lm"],
                                      capture_output=True, text=True)
            except OSError as exc:
                raise KernelError(f"plant.kernel: cannot run the C compiler {cc!r}: "
                                  f"{exc}") from None
            if proc.returncode != 0:
                msg = (proc.stderr or proc.stdout).strip().splitlines()
                raise KernelError(f"plant.kernel: {cc} failed ({proc.returncode}): "
                                  f"{msg[0] if msg else 'no message'}")
            _replace(target, out.read_bytes())
    _replace(dest / c_name, text.encode("utf-8"))
    sidecar = {"library": target.name, "digest": digest, "c_source": c_name,
               "cflags": list(_CFLAGS), "consts": consts, "sources": source_hashes()}
    _replace(target.with_suffix(".json"), json.dumps(sidecar, indent=1).encode())
    return target


def emit(dest: str | Path) -> Path:
    """Write the generated C source into folder `dest`; return its path."""
    text, _, digest = c_source()
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    path = dest / source_name(digest)
    _replace(path, text.encode("utf-8"))
    return path


def build_native(dest: str | Path) -> Path:
    """FMU build hook, called on the *vendored* copy of this module (mavigc.fmi.build): the
    kernel of the vendored sources into `dest` (`<vendored plant>/_native`). Refuses when
    `dest` is not beside this module's own sources, so a sidecar can only vouch for the
    code the library was translated from."""
    dest = Path(dest)
    here = Path(__file__).resolve().parent
    if dest.resolve().parent != here or source_hashes(here) != source_hashes():
        raise KernelError(f"plant.kernel.build_native: {dest} is not the _native folder of "
                          f"the sources this module was imported from ({here})")
    return compile_kernel(dest)


def _replace(target: Path, data: bytes) -> None:
    tmp = target.parent / f".{target.name}.{os.getpid()}"
    tmp.write_bytes(data)
    os.replace(tmp, target)


def _from_sidecar(folders) -> tuple[Path, list[str], str] | None:
    """A library whose sidecar records exactly the running sources, or None."""
    mine = source_hashes()
    prefix = library_name("").rsplit(".", 1)[0]
    for folder in folders:
        if not folder.is_dir():
            continue
        for js in sorted(folder.glob(prefix + "*.json")):
            try:
                side = json.loads(js.read_text(encoding="utf-8"))
                if side.get("sources") == mine and (folder / side["library"]).is_file():
                    return folder / side["library"], list(side["consts"]), side["digest"]
            except (OSError, ValueError, KeyError, TypeError):
                continue  # a damaged sidecar: translate instead
    return None


class Kernel:
    """The loaded library plus the constant array of one parameter set."""

    def __init__(self, lib: ctypes.CDLL, path: Path, consts: list[str],
                 k: dynamics.Constants):
        self.path = path
        self.digest = lib.mav_kernel_digest().decode()
        self._k = (ctypes.c_double * len(consts))(*[getattr(k, n) for n in consts])
        self._x = (ctypes.c_double * N_STATES)()
        self._in = (ctypes.c_double * N_INPUTS)()
        fn = lib.mav_rk4
        fn.restype = ctypes.c_int
        fn.argtypes = None  # arguments are passed pre-converted (byref / c_double)
        self._fn = fn

    def advance(self, x, inputs, h: float, n: int) -> list[float]:
        """n RK4 substeps of h [s] from x with held (saturated) inputs; a new list."""
        self._x[:] = x
        self._in[:] = inputs
        self._fn(self._k, self._x, self._in, ctypes.c_double(h), ctypes.c_int(n))
        return self._x[:]


def _open(path: Path, consts: list[str], digest: str) -> ctypes.CDLL:
    """Load `path` and check it is the library of `digest` with len(consts) constants."""
    # ctypes releases the GIL during the call and a Kernel's buffers belong to one
    # parameter object: do not step one parameter object from two threads at once
    lib = ctypes.CDLL(str(path))
    lib.mav_kernel_digest.restype = ctypes.c_char_p
    if lib.mav_kernel_nconst() != len(consts):
        raise KernelError(f"plant.kernel: {path.name} expects {lib.mav_kernel_nconst()} "
                          f"constants, the source has {len(consts)}")
    got = lib.mav_kernel_digest()
    if got is None or got.decode() != digest:
        raise KernelError(f"plant.kernel: {path.name} was built from other source "
                          f"({got!r}, expected {digest!r})")
    return lib


def load(allow_compile: bool = True) -> tuple[ctypes.CDLL, Path, list[str]] | None:
    """The kernel library for the current source, or None (see the module doc)."""
    mode = os.environ.get("MAV_IGC_KERNEL", "auto").strip().lower()
    if mode not in ("auto", "c", "python"):
        raise KernelError(f"MAV_IGC_KERNEL must be 'auto', 'c' or 'python', got {mode!r}")
    if mode == "python":
        return None
    folders = [native_dir(), _cache_dir()]
    found = _from_sidecar(folders)
    if found is not None:
        try:
            return _open(*found), found[0], found[1]
        except (KernelError, OSError) as exc:
            log.info("plant.kernel: %s ignored (%s); translating", found[0], exc)
    try:
        _, consts, digest = c_source()
        name = library_name(digest)
        path = next((f / name for f in folders if (f / name).is_file()), None)
        if path is None and allow_compile:
            path = compile_kernel(_cache_dir())
        if path is None:
            raise KernelError(f"plant.kernel: no library {name} in {native_dir()} or "
                              f"{_cache_dir()} (and compiling is not allowed here)")
        return _open(path, consts, digest), path, consts
    except (KernelError, OSError) as exc:
        if mode == "c":
            raise KernelError(f"{exc} (MAV_IGC_KERNEL=c requires the compiled kernel)") from None
        # a host with a compiler expects the kernel: say so loudly; elsewhere it is normal
        level = logging.WARNING if allow_compile and _compiler() else logging.INFO
        log.log(level, "plant.kernel: using the Python stepper, about 15 x slower (%s)", exc)
        return None


_LOADED: dict[bool, object] = {}


def _build_kernel(p: PlantParams, allow_compile: bool) -> Kernel | None:
    if allow_compile not in _LOADED:
        _LOADED[allow_compile] = load(allow_compile)
    found = _LOADED[allow_compile]
    return None if found is None else Kernel(*found, dynamics.constants(p))


#: allow_compile -> the kernel of a parameter object (a cache apart from PlantParams)
_KERNELS = {flag: ParamsCache(functools.partial(_build_kernel, allow_compile=flag))
            for flag in (False, True)}


def kernel_for(p: PlantParams, allow_compile: bool = True) -> Kernel | None:
    """The compiled stepper for `p` (built once per parameter object), or None."""
    return _KERNELS[allow_compile](p)


def main(argv: list[str] | None = None) -> int:
    """`python -m plant.kernel --emit DIR | --build DIR`: write the generated C (emit) or
    compile the kernel with its C source and sidecar (build) into DIR."""
    ap = argparse.ArgumentParser(prog="python -m plant.kernel", description=main.__doc__)
    group = ap.add_mutually_exclusive_group(required=True)
    group.add_argument("--emit", metavar="DIR", help="write the C source into DIR")
    group.add_argument("--build", metavar="DIR", help="compile the library into DIR")
    args = ap.parse_args(argv)
    try:
        path = emit(args.emit) if args.emit else compile_kernel(args.build)
    except KernelError as exc:
        print(exc, file=sys.stderr)
        return 1
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
