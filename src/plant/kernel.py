"""The plant's RK4 hot path as compiled C, translated from the Python source of `dynamics`.

One source of truth: the equations stay in `plant.dynamics.Compiled` (the closures
`rotor`, `fm`, `rhs`). `c_source()` translates those three functions, statement by
statement, to C (the restricted subset they use: float arithmetic, comparisons,
conditional expressions, `if`, tuple assignment, calls of `math` functions and of each
other) and appends a fixed RK4 driver with the operation order of `plant.integrate`. The
parameters are not compiled in: every free variable of the closures (the constants
`Compiled` folds per parameter set) is passed at run time in one array, so one library
serves every data file.

Built with `cc -O2 -std=c99 -ffp-contract=off` (IEEE double arithmetic in source order,
no fused multiply-add) and calling the same C library functions as Python's `math`, the
kernel gives the same numbers as the Python stepper, bit for bit on this machine (the
tests check it); any host without a C compiler runs the Python stepper instead.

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
from pathlib import Path

from plant import dynamics
from plant.params import PlantParams, load_params
from plant.state import N_INPUTS, N_STATES  # inputs: saturated commands and the wind

__all__ = ["Kernel", "KernelError", "build_native", "c_source", "compile_kernel",
           "library_name", "load", "kernel_for", "native_dir", "source_hashes"]

log = logging.getLogger(__name__)

_FUNCTIONS = ("rotor", "fm", "rhs")  # translation order: callees first
_MATH = {math.cos: "cos", math.sin: "sin", math.sqrt: "sqrt", math.exp: "exp",
         math.atan2: "atan2", math.asin: "asin"}
_CFLAGS = ("-O2", "-std=c99", "-ffp-contract=off", "-fno-fast-math", "-fPIC", "-shared")
_BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/"}


class KernelError(RuntimeError):
    """The compiled kernel was required (MAV_IGC_KERNEL=c) but cannot be had, or the
    Python source uses a construct the translator does not know."""


# ----------------------------------------------------------------- translation
class _Translator:
    """Python AST of one nested function -> C text (doubles only)."""

    def __init__(self, fn, consts: dict[str, int], tuple_fns: dict[str, int]):
        self.fn = fn
        self.name = fn.__name__
        self.consts = consts  # constant name -> index into K
        self.tuple_fns = tuple_fns  # translated function -> number of returned values
        self.locals: list[str] = []
        self.tmp = 0
        self.n_out = 0

    # names
    def _err(self, node, what: str) -> KernelError:
        line = getattr(node, "lineno", None)
        where = f"dynamics.py:{line}" if line is not None else "dynamics.py"
        return KernelError(f"plant.kernel: cannot translate {what} in {self.name}() "
                           f"({where})")

    def _local(self, name: str) -> str:
        if name not in self.locals:
            self.locals.append(name)
        return f"v_{name}"

    def _name(self, node: ast.Name) -> str:
        n = node.id
        if n in self.locals or n in self.args:
            return f"v_{n}"
        if n in self.consts:
            return f"K[{self.consts[n]}]"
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
            ops = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==",
                   ast.NotEq: "!="}
            parts, left = [], node.left
            for op, right in zip(node.ops, node.comparators, strict=True):
                c_op = ops.get(type(op))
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

    def _call(self, node: ast.Call, out: str = "0") -> str:
        if not isinstance(node.func, ast.Name) or node.keywords:
            raise self._err(node, "a call that is not f(positional args)")
        f = node.func.id
        args = [self.expr(a) for a in node.args]
        if f in self.math:
            return f"{self.math[f]}({', '.join(args)})"
        if f in self.tuple_fns or f in self.scalar_fns:
            if f in self.tuple_fns and out == "0":
                raise self._err(node, f"{f}() outside a tuple assignment")
            packed = "(const double[]){" + ", ".join(args) + "}"
            return f"f_{f}(K, {packed}, {out})"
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
            if op is None or node.target.id not in self.locals + self.args:
                raise self._err(node, "this augmented assignment")
            v = f"v_{node.target.id}"
            return [f"{ind}{v} = ({v} {op} {self.expr(node.value)});"]
        if isinstance(node, ast.Assign):
            return self._assign(node, ind)
        if isinstance(node, ast.Return):
            v = node.value
            if isinstance(v, ast.Tuple):
                self.n_out = len(v.elts)
                lines = [f"{ind}out[{i}] = {self.expr(e)};" for i, e in enumerate(v.elts)]
                return lines + [f"{ind}return 0.0;"]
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
            if isinstance(value, ast.Call) and isinstance(value.func, ast.Name) \
                    and value.func.id in self.tuple_fns:
                n = self.tuple_fns[value.func.id]
                if n != len(names):
                    raise self._err(node, f"unpacking {n} values into {len(names)}")
                buf = f"t_{self.tmp}"
                self.tmp += 1
                lines = [f"{ind}double {buf}[{n}];", f"{ind}{self._call(value, buf)};"]
                lines += [f"{ind}{self._local(x)} = {buf}[{i}];"
                          for i, x in enumerate(names) if x != "_"]
                return lines
            if not (isinstance(value, ast.Tuple) and len(value.elts) == len(names)):
                raise self._err(node, "this tuple assignment")
            # Python evaluates the whole right side first
            tmps = []
            lines = []
            for e in value.elts:
                t = f"t_{self.tmp}"
                self.tmp += 1
                tmps.append(t)
                lines.append(f"{ind}const double {t} = {self.expr(e)};")
            return lines + [f"{ind}{self._local(x)} = {t};" for x, t in zip(names, tmps,
                                                                            strict=True)]
        targets = []
        for t in node.targets:
            if not isinstance(t, ast.Name):
                raise self._err(node, "an assignment target that is not a name")
            targets.append(t.id)
        expr = self.expr(value)
        if len(targets) == 1:
            return [f"{ind}{self._local(targets[0])} = {expr};"]
        t = f"t_{self.tmp}"
        self.tmp += 1
        return [f"{ind}const double {t} = {expr};"] + [
            f"{ind}{self._local(x)} = {t};" for x in targets]

    def translate(self, tree: ast.FunctionDef, math_names: dict[str, str],
                  scalar_fns: set[str]) -> str:
        self.math = math_names
        self.scalar_fns = scalar_fns
        a = tree.args
        if a.vararg or a.kwarg or a.kwonlyargs or a.defaults:
            raise self._err(tree, "a signature that is not plain positional")
        self.args = [x.arg for x in a.args]
        body = self.stmts(tree.body, "    ")
        head = [f"static double f_{self.name}(const double *K, const double *a, double *out)",
                "{"]
        head += [f"    double v_{x} = a[{i}];" for i, x in enumerate(self.args)]
        head += [f"    double v_{x} = 0.0;" for x in self.locals if x not in self.args]
        head.append("    (void)out;")
        return "\n".join(head + body + ["}"])


_SOURCES = ("dynamics.py", "kernel.py", "state.py")  # what the C text is generated from


def _read_sources(folder: Path) -> dict[str, bytes]:
    return {n: (folder / n).read_bytes() for n in _SOURCES}


def _hashes(sources: dict[str, bytes]) -> dict[str, str]:
    return {n: hashlib.sha256(b).hexdigest()[:16] for n, b in sources.items()}


# The bytes of the sources as this process imported them (dynamics and state are imported
# above, this module is being imported now): the translation parses these bytes and the
# sidecar records their hashes, so an edit on disk after import is never vouched for.
_IMPORTED = _read_sources(Path(__file__).resolve().parent)


def _function_trees() -> dict[str, ast.FunctionDef]:
    """The nested functions of Compiled.__init__, parsed from the imported dynamics.py
    bytes (the whole file, so node line numbers are the file's)."""
    tree = ast.parse(_IMPORTED["dynamics.py"].decode("utf-8"))
    cls = next((n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "Compiled"),
               None)
    init = cls and next((n for n in cls.body if isinstance(n, ast.FunctionDef)
                         and n.name == "__init__"), None)
    if init is None:
        raise KernelError("plant.kernel: dynamics.py has no class Compiled with __init__")
    found = {n.name: n for n in ast.walk(init)
             if isinstance(n, ast.FunctionDef) and n.name in _FUNCTIONS}
    missing = set(_FUNCTIONS) - set(found)
    if missing:
        raise KernelError(f"plant.kernel: Compiled.__init__ has no function(s) {sorted(missing)}")
    return found


def _closures(c: dynamics.Compiled) -> dict[str, object]:
    """Free variables and globals of the three functions -> their values for one `c`."""
    fns = {"rhs": c.rhs}
    fns["fm"] = _cell(c.rhs, "fm")
    fns["rotor"] = _cell(c.rhs, "rotor")
    values: dict[str, object] = {}
    for f in fns.values():
        for name, cell in zip(f.__code__.co_freevars, f.__closure__ or (), strict=True):
            values[name] = cell.cell_contents
        for name in f.__code__.co_names:
            if name in f.__globals__:
                values[name] = f.__globals__[name]
    return {"functions": fns, "values": values}


def _cell(f, name: str):
    return f.__closure__[f.__code__.co_freevars.index(name)].cell_contents


def _plan(c: dynamics.Compiled):
    """(C text, constant names in K order) for the structure of `c`'s closures."""
    info = _closures(c)
    fns, values = info["functions"], info["values"]
    math_names = {k: _MATH[v] for k, v in values.items()
                  if callable(v) and v in _MATH}
    consts = sorted(k for k, v in values.items()
                    if isinstance(v, (int, float)) and not isinstance(v, bool))
    index = {k: i for i, k in enumerate(consts)}
    trees = _function_trees()
    parts, tuple_fns, scalar_fns = [], {}, set()
    for name in _FUNCTIONS:
        tr = _Translator(fns[name], index, tuple_fns)
        text = tr.translate(trees[name], math_names, scalar_fns)
        if tr.n_out:
            tuple_fns[name] = tr.n_out
        else:
            scalar_fns.add(name)
        parts.append(text)
    if tuple_fns.get("rhs") != N_STATES:
        raise KernelError(f"plant.kernel: rhs() returns {tuple_fns.get('rhs')} values, "
                          f"expected {N_STATES}")
    return "\n\n".join(parts), consts


_DRIVER = """
/* RK4 with n equal substeps h and held inputs (plant.integrate, same operation order).
   x[16] in/out; in[6]: saturated elevator, rudder, thrust, wind N, E, D. */
int mav_rk4(const double *K, double *x, const double *in, double h, int n)
{
    double a[NX + NU], k1[NX], k2[NX], k3[NX], k4[NX];
    const double hh = 0.5 * h, h6 = h / 6.0;
    int i, s;
    for (i = 0; i < NU; ++i) a[NX + i] = in[i];
    for (s = 0; s < n; ++s) {
        for (i = 0; i < NX; ++i) a[i] = x[i];
        f_rhs(K, a, k1);
        for (i = 0; i < NX; ++i) a[i] = x[i] + hh * k1[i];
        f_rhs(K, a, k2);
        for (i = 0; i < NX; ++i) a[i] = x[i] + hh * k2[i];
        f_rhs(K, a, k3);
        for (i = 0; i < NX; ++i) a[i] = x[i] + h * k3[i];
        f_rhs(K, a, k4);
        for (i = 0; i < NX; ++i)
            x[i] = x[i] + h6 * (((k1[i] + (2.0 * k2[i])) + (2.0 * k3[i])) + k4[i]);
    }
    return 0;
}

const char *mav_kernel_digest(void) { return DIGEST; }
int mav_kernel_nconst(void) { return NK; }
"""


@functools.lru_cache(maxsize=1)
def c_source() -> tuple[str, list[str], str]:
    """(C source, constant names in K order, digest) for the current `plant.dynamics`."""
    body, consts = _plan(dynamics.compiled(load_params(None)))
    head = ["/* Generated by plant.kernel from plant.dynamics.Compiled: do not edit. */",
            "#include <math.h>", "#include <stddef.h>",
            f"#define NX {N_STATES}", f"#define NU {N_INPUTS}", f"#define NK {len(consts)}",
            "/* K: " + ", ".join(f"{i} {n}" for i, n in enumerate(consts)) + " */"]
    text = "\n".join(head) + "\n\n" + body + "\n" + _DRIVER
    digest = hashlib.sha256((text + " ".join(_CFLAGS)).encode()).hexdigest()[:16]
    text = text.replace("#define NK", f'#define DIGEST "{digest}"\n#define NK', 1)
    return text, consts, digest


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
    """Compile the kernel into folder `dest` (with its JSON sidecar); return the library.

    The sidecar records the hashes of the source bytes that were translated.
    Raises KernelError with the compiler's message when there is no C compiler or the
    compile fails. Written to a temporary name and renamed, so concurrent builds are safe.
    """
    text, consts, digest = c_source()
    dest = Path(dest)
    target = dest / library_name(digest)
    if not target.is_file():
        cc = cc or _compiler()
        if not cc:
            raise KernelError("plant.kernel: no C compiler (cc/gcc, or $CC) to build the kernel")
        dest.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(prefix="mav_kernel_") as tmp:
            c_file = Path(tmp) / "mav150_rk4.c"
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
    sidecar = {"library": target.name, "digest": digest, "consts": consts,
               "sources": source_hashes()}
    _replace(target.with_suffix(".json"), json.dumps(sidecar, indent=1).encode())
    return target


def build_native(dest: str | Path) -> Path:
    """FMU build hook, called on the *vendored* copy of this module (fmikit.build): the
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
    """The loaded library plus the constants of one parameter set."""

    def __init__(self, lib: ctypes.CDLL, path: Path, consts: list[str], c: dynamics.Compiled):
        self.path = path
        values = _closures(c)["values"]
        self._k = (ctypes.c_double * len(consts))(*[float(values[n]) for n in consts])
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


def kernel_for(p: PlantParams, allow_compile: bool = True) -> Kernel | None:
    """The compiled stepper for `p` (cached on the frozen parameter object), or None."""
    return p.derived(*_DERIVED[allow_compile])


def _build_kernel(p: PlantParams, allow_compile: bool) -> Kernel | None:
    if allow_compile not in _LOADED:
        _LOADED[allow_compile] = load(allow_compile)
    found = _LOADED[allow_compile]
    return None if found is None else Kernel(*found, dynamics.compiled(p))


#: allow_compile -> (cache key on PlantParams, builder)
_DERIVED = {flag: (f"_kernel_{flag}", functools.partial(_build_kernel, allow_compile=flag))
            for flag in (False, True)}
