"""The engine's tick loop in C (c/mavloop.c), compiled on first use and loaded by ctypes.

`library()` is the loaded library or None: built once into the user cache
(`$MAV_IGC_CACHE`, else `$XDG_CACHE_HOME/mav-igc`, else `~/.cache/mav-igc`) as
`mavloop_<platform>_<digest>.so`, the digest that of the C source and the flags, written
under a temporary name and renamed (concurrent processes are safe). No C compiler, a
failed compile or `MAV_IGC_LOOP=python` give None and the engine runs its Python loop,
which makes the same calls in the same order (the rows are equal bit for bit:
tests/test_master_engine.py). `MAV_IGC_LOOP=c` makes a missing library an error.

The structures mirror c/mavloop.c (`MavCall`, `MavUnit`, `MavLoop`); the engine fills
them once per run (`cosim.engine._CLoop`).
"""

from __future__ import annotations

import ctypes
import hashlib
import logging
import os
import platform
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

__all__ = ["MavCall", "MavUnit", "MavLoop", "library", "mode", "DONE", "STOP", "NONFINITE",
           "FAIL", "TERMINATE", "KIND_REAL", "KIND_INT", "KIND_BOOL", "WHAT"]

log = logging.getLogger(__name__)

SOURCE = Path(__file__).resolve().parent / "c" / "mavloop.c"
CFLAGS = ("-O2", "-std=c99", "-fPIC", "-shared", "-Wall", "-Wextra")
ABI = 2
DONE, STOP, NONFINITE, FAIL, TERMINATE = range(5)
KIND_REAL, KIND_INT, KIND_BOOL = range(3)
WHAT = ("set inputs", "doStep", "get outputs")  # fail_what -> the engine's words

_p = ctypes.c_void_p
_i32, _i64 = ctypes.c_int32, ctypes.c_int64


class MavCall(ctypes.Structure):
    _fields_ = [("fn", _p), ("vr", _p), ("n", _i64), ("kind", _i32), ("off", _i32),
                ("src", _p), ("val", _p)]


class MavUnit(ctypes.Structure):
    _fields_ = [("comp", _p), ("do_step", _p), ("h", ctypes.c_double), ("fmi3", _i32),
                ("n_sets", _i32), ("n_gets", _i32), ("worst", _i32),
                ("sets", MavCall * 3), ("gets", MavCall * 3)]


class MavLoop(ctypes.Structure):
    _fields_ = [("n_units", _i32), ("jacobi", _i32), ("units", _p), ("hyper", _i32),
                ("sched_start", _p), ("sched_idx", _p), ("tick_ns", _i64),
                ("rbuf", _p), ("ibuf", _p), ("nr", _i32), ("ni", _i32),
                ("rows_r", _p), ("rows_i", _p), ("record", _i32), ("n_stops", _i32),
                ("stop_kind", _p), ("stop_idx", _p), ("stop_op", _p), ("stop_value", _p),
                ("stop_hold", _p), ("stop_held", _p), ("check_finite", _i32),
                ("stop_on_warning", _i32), ("hit", _i32), ("fail_unit", _i32),
                ("fail_what", _i32), ("fail_status", _i32), ("row_base", _i64)]


def mode() -> str:
    m = os.environ.get("MAV_IGC_LOOP", "auto").strip().lower()
    if m not in ("auto", "c", "python"):
        raise ValueError(f"MAV_IGC_LOOP must be 'auto', 'c' or 'python', got {m!r}")
    return m


def _cache_dir() -> Path:
    env = os.environ.get("MAV_IGC_CACHE")
    if env:
        return Path(env)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "mav-igc"


def _compiler() -> str | None:
    return os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")


def _name(text: bytes) -> str:
    digest = hashlib.sha256(text + " ".join(CFLAGS).encode()).hexdigest()[:16]
    machine = platform.machine().lower() or "unknown"
    ext = ".dll" if sys.platform == "win32" else ".dylib" if sys.platform == "darwin" else ".so"
    return f"mavloop_{sys.platform}_{machine}_{digest}{ext}"


def _build(target: Path, text: bytes) -> None:
    cc = _compiler()
    if not cc:
        raise OSError("no C compiler (cc/gcc, or $CC)")
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="mavloop_") as tmp:
        src = Path(tmp) / "mavloop.c"
        src.write_bytes(text)
        out = Path(tmp) / target.name
        proc = subprocess.run([cc, *CFLAGS, str(src), "-o", str(out), "-lm"],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            raise OSError(f"{cc} failed ({proc.returncode}): "
                          f"{(proc.stderr or proc.stdout).strip()[:400]}")
        part = target.parent / f".{target.name}.{os.getpid()}"
        shutil.copyfile(out, part)
        os.replace(part, target)


_LIB: list = []  # [library or None], once per process


def library():
    """The loaded loop library (its `mav_loop` ready to call), or None (see the module
    doc). Raises OSError when MAV_IGC_LOOP=c and it cannot be had."""
    m = mode()
    if m == "python":
        return None
    if _LIB:
        if _LIB[0] is None and m == "c":
            raise OSError("MAV_IGC_LOOP=c: the C loop could not be built (see the log)")
        return _LIB[0]
    lib = None
    try:
        text = SOURCE.read_bytes()
        target = _cache_dir() / _name(text)
        if not target.is_file():
            _build(target, text)
        lib = ctypes.CDLL(str(target))  # releases the GIL: FMU callbacks take it back
        if lib.mav_loop_abi() != ABI:
            raise OSError(f"{target.name}: ABI {lib.mav_loop_abi()}, expected {ABI}")
        fn = lib.mav_loop
        fn.restype = ctypes.c_int
        fn.argtypes = (ctypes.POINTER(MavLoop), _i64, _i64, ctypes.POINTER(_i64))
    except OSError as exc:
        log.info("cosim.cloop: the engine runs its Python tick loop (%s)", exc)
        lib = None
        if m == "c":
            _LIB.append(None)
            raise
    _LIB.append(lib)
    return lib
