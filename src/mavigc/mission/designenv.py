"""The reference numerics of `mav-igc design`, its provenance record and the check that a
design reproduces a stored gain pair.

Why (issue 21): the design is a non-convex optimisation (L-BFGS from the zero gain, then a
line-searched LMI refinement) whose path amplifies round-off. The last bits of the
trim depend on which kernels the libraries pick at run time for the CPU: OpenBLAS's
DYNAMIC_ARCH core (numpy's and scipy's, the latter also Clarabel's BLAS/LAPACK) and numpy's
own SIMD dispatch (AVX-512 or AVX2 loops sum in different orders). Measured on the same
code and library versions: the trim's pitch angle moves in its 16th digit, the
linearisation by 3e-10, and the IGC gain lands 50 % away (matrix norm), the roll-hold
gain 30 % (auto-selected Haswell kernels vs the SkylakeX kernels the gains packaged on
2026-12-16 were made with; AVX-512 vs AVX2 numpy loops alone: 11 %). So the design runs on
*pinned* numerics: `console_main` re-executes `mav-igc design` with

    OPENBLAS_CORETYPE=Haswell     OpenBLAS's AVX2/FMA kernels (any x86-64-v3 CPU)
    OPENBLAS_NUM_THREADS=1        one thread (no partition-dependent sums)
    NPY_DISABLE_CPU_FEATURES=...  numpy's dispatch above x86-64-v3 (AVX-512) off

so an AVX2 and an AVX-512 machine compute the same bits. The gain file's `provenance`
records the command, the seed, a digest of the code that ran and this environment
(library versions, the OpenBLAS cores actually loaded, libc); `compare_docs` tells whether
a design reproduces a stored pair (everything but the timings and the informational git
description). MAV_IGC_NUMERICS=native skips the pin (the gain then records `pinned:
false`). Elsewhere (not x86-64, no AVX2/FMA) the design runs unpinned and says so.
"""

from __future__ import annotations

import ctypes
import glob
import hashlib
import importlib.metadata
import math
import os
import platform
import shlex
import subprocess
import sys
from pathlib import Path

__all__ = ["PINS", "pinned_env", "is_pinned", "maybe_reexec", "fingerprint",
           "code_digest", "canonical_command", "provenance", "compare_docs", "VOLATILE",
           "ENV_SWITCH"]

#: the pinned OpenBLAS settings (numpy's dispatch pin is computed: `_npy_disabled`)
PINS = {"OPENBLAS_CORETYPE": "Haswell", "OPENBLAS_NUM_THREADS": "1"}
#: environment variable: "native" skips the pin; set to "reference" in the pinned child
ENV_SWITCH = "MAV_IGC_NUMERICS"
#: our top-level package (the code digest covers its modules that the design loaded)
PACKAGES = ("mavigc",)
#: gain-file keys that differ between two runs of the same design (wall time, date), the
#: informational git description, and the code digest and numerical environment (which the
#: check reports apart: an edit that does not move the gains is no difference)
VOLATILE = ("created", "design_time_s", "design_time_total_s", "provenance.git",
            "provenance.design_code", "provenance.numerics")


def _npy_disabled() -> str:
    """numpy's dispatch targets above x86-64-v3 (AVX-512 and the v4 group), space-separated
    (from numpy's own list, so the names fit the installed version)."""
    from numpy._core._multiarray_umath import __cpu_dispatch__

    return " ".join(f for f in __cpu_dispatch__ if f.startswith("AVX512") or f == "X86_V4")


def _cpu_can_pin() -> str | None:
    """None if this machine runs the pinned kernels (x86-64 with AVX2 and FMA), else why
    not."""
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return f"not an x86-64 machine ({platform.machine()})"
    try:
        from numpy._core._multiarray_umath import __cpu_features__ as feat
    except ImportError:  # numpy < 2: the old module name
        from numpy.core._multiarray_umath import __cpu_features__ as feat
    missing = [f for f in ("AVX2", "FMA3") if not feat.get(f)]
    return f"the CPU lacks {', '.join(missing)}" if missing else None


def pinned_env() -> dict:
    """The environment variables of the reference numerics."""
    return {**PINS, "NPY_DISABLE_CPU_FEATURES": _npy_disabled()}


def is_pinned(env=None) -> bool:
    env = os.environ if env is None else env
    return all(env.get(k) == v for k, v in PINS.items()) and "NPY_DISABLE_CPU_FEATURES" in env


def maybe_reexec(argv: list[str], module: str) -> None:
    """Called by the `mav-igc` executable before anything heavy: for the `design` command
    on unpinned numerics, re-execute `python -m <module> argv` with the pins (never
    returns then); otherwise return. MAV_IGC_NUMERICS=native, a machine that cannot run the
    pinned kernels, or a platform without exec: return (the design runs unpinned and its
    gain file says so)."""
    cmd = next((a for a in argv if not a.startswith("-")), None)
    if cmd != "design" or os.environ.get(ENV_SWITCH) == "native" or is_pinned():
        return
    if _cpu_can_pin() is not None or not hasattr(os, "execve") or os.name != "posix":
        return
    env = {**os.environ, **pinned_env(), ENV_SWITCH: "reference"}
    sys.stdout.flush()
    sys.stderr.flush()
    os.execve(sys.executable, [sys.executable, "-m", module, *argv], env)


def _openblas_cores() -> dict:
    """The OpenBLAS core each loaded OpenBLAS library chose (numpy's, scipy's), by file."""
    import numpy
    import scipy

    out = {}
    for pkg in (numpy, scipy):
        base = os.path.dirname(pkg.__file__)
        for lib in sorted(glob.glob(base + ".libs/*openblas*")) + sorted(
                glob.glob(os.path.join(base, ".dylibs", "*openblas*"))):
            try:
                handle = ctypes.CDLL(lib)
            except OSError:
                continue
            name = None
            for pre in ("scipy_", ""):
                for suf in ("64_", ""):
                    f = getattr(handle, f"{pre}openblas_get_corename{suf}", None)
                    if f is not None:
                        f.restype = ctypes.c_char_p
                        name = f().decode()
                        break
                if name:
                    break
            out[f"{pkg.__name__}:{os.path.basename(lib).split('-')[0]}"] = name or "unknown"
    return out


def _version(dist: str) -> str:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "absent"


def fingerprint() -> dict:
    """The numerical environment of this process: whether the numerics are pinned, the
    pins' values, the library versions, the OpenBLAS cores loaded, Python, machine, libc."""
    libc = " ".join(platform.libc_ver()).strip() or "unknown"
    return {"pinned": is_pinned(),
            "env": {k: os.environ.get(k) for k in (*PINS, "NPY_DISABLE_CPU_FEATURES")},
            "openblas_core": _openblas_cores(),
            "versions": {d: _version(d) for d in ("numpy", "scipy", "cvxpy", "clarabel")},
            "python": platform.python_version(), "machine": platform.machine(),
            "libc": libc}


def code_digest(extra_files=()) -> dict:
    """sha256 over the sources of every module of our packages loaded in this process
    (module name and bytes, sorted by name), the TOML data files of their packages
    (`<package>/data/*.toml`: the plant, supervisor, sensors, ... data) and `extra_files`
    (e.g. a --params file): the version of the code and data that ran. Returns {"sha256",
    "modules": n, "files": [data file names]}."""
    h = hashlib.sha256()
    mods = sorted(n for n, m in list(sys.modules.items())
                  if n.split(".")[0] in PACKAGES and getattr(m, "__file__", None))
    data = set()
    for n in mods:
        f = Path(sys.modules[n].__file__)
        h.update(n.encode() + b"\0" + f.read_bytes() + b"\0")
        data.update(f.parent.glob("data/*.toml"))
    files = sorted(data) + [Path(f) for f in extra_files]
    for p in files:
        h.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    return {"sha256": h.hexdigest(), "modules": len(mods),
            "files": [f"{p.parent.parent.name}/{p.parent.name}/{p.name}" for p in files]}


def _git_describe() -> str:
    root = Path(__file__).resolve().parents[3]
    try:
        p = subprocess.run(["git", "describe", "--always", "--dirty", "--abbrev=12"],
                           cwd=root, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return p.stdout.strip() if p.returncode == 0 and p.stdout.strip() else "unknown"


#: the design options that change the gains, their CLI spelling and default (everything
#: else: where the files go, how much is printed, the check itself)
_OPTIONS = (("method", "--method", "robust"), ("quick", "--quick", False),
            ("seed", "--seed", 1), ("airspeed", "--airspeed", 8.0),
            ("turn_rate", "--turn-rate", 0.8), ("climb_rate", "--climb-rate", 1.0),
            ("nav_constant", "--nav-constant", 3.0), ("outputs", "--outputs", "va"),
            ("reference_range", "--reference-range", 40.0),
            ("chi_source", "--chi-source", "course"), ("attempts", "--attempts", 3),
            ("params", "--params", None))


def canonical_command(args) -> str:
    """`mav-igc design` with the options that determine the gains: the seed always, every
    other one when it is not the default (the output paths, --quiet and --check are left
    out, so the packaged file and its check name the same command)."""
    words = ["mav-igc", "design"]
    for attr, flag, default in _OPTIONS:
        v = getattr(args, attr, default)
        if attr == "seed" or (v is not None and v != default):
            if isinstance(v, bool):
                words.append(flag)
            else:
                words += [flag, f"{v:g}" if isinstance(v, float) else str(v)]
    return shlex.join(words)


def provenance(args, data_files=()) -> dict:
    """The gain file's `provenance` record (see the module docstring)."""
    return {"command": canonical_command(args), "seed": int(args.seed),
            "design_code": code_digest(data_files), "git": _git_describe(),
            "numerics": fingerprint()}


def _walk(a, b, path, out, skip):
    if path in skip:
        return
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            p = f"{path}.{k}" if path else k
            if p in skip:
                continue
            if k not in a or k not in b:
                out.append(f"{p}: only in the {'new' if k not in a else 'stored'} file")
                continue
            _walk(a[k], b[k], p, out, skip)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{path}: length {len(a)} vs {len(b)}")
            return
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _walk(x, y, f"{path}[{i}]", out, skip)
    elif a != b and not (isinstance(a, float) and isinstance(b, float)
                         and math.isnan(a) and math.isnan(b)):
        out.append(f"{path}: {a!r} (stored) vs {b!r} (new)")


def compare_docs(stored: dict, new: dict, skip=VOLATILE) -> list[str]:
    """Every difference between two gain documents as loaded from JSON (exact: floats
    compared bit for bit), leaving out the `skip` keys (dotted paths); [] when the new
    design reproduces the stored one."""
    out: list[str] = []
    _walk(stored, new, "", out, set(skip))
    return out
