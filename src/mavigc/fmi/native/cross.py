"""Cross-compile a native FMU's one translation unit for more platforms with zig.

zig (the `ziglang` Python package: `pip install ziglang`, run as `python -m ziglang cc`)
is a clang with the C library of every target it knows, so one machine builds:

| target | zig -target | FMI 2.0 folder | FMI 3.0 folder | binary |
|---|---|---|---|---|
| x86_64-linux | x86_64-linux-gnu.2.17 (glibc >= 2.17) | linux64 | x86_64-linux | .so |
| aarch64-linux | aarch64-linux-gnu.2.17 | aarch64-linux (no FMI 2.0 name) | aarch64-linux | .so |
| x86_64-windows | x86_64-windows-gnu (mingw-w64) | win64 | x86_64-windows | .dll |
| x86_64-darwin | x86_64-macos | darwin64 | x86_64-darwin | .dylib |
| aarch64-darwin | aarch64-macos | darwin64 | aarch64-darwin | .dylib |

FMI 2.0 names one folder per OS and word size (FMI 2.0.4 section 2.4: win32, win64,
linux32, linux64, darwin32, darwin64) and none for an architecture: fmpy, FMIL and the
Compliance Checker on any 64-bit Linux look in linux64, on any 64-bit Mac in darwin64.
So in an FMI 2.0 archive linux64 holds the x86-64 binary and the aarch64 one goes to
binaries/aarch64-linux (FMI 3.0's name; an FMI 2.0 host on an aarch64 Linux needs it
copied to linux64), and darwin64 holds one universal Mach-O of both Mac binaries when
llvm-lipo (Debian package llvm) is there, else the x86-64 one (arm64 Macs run it under
Rosetta 2). An FMI 3.0 archive has every target in its own standard folder.

Same flags as the local build (fmi.native.build.CFLAGS): IEEE arithmetic in source order.
Results equal the local build bit for bit where the C library's libm is the same; on
another platform libm differs in the last bits of exp, pow, sin, ... (docs/interop.md
has the measured differences).
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from mavigc.fmi.errors import FmuBuildError, InputError

__all__ = ["TARGETS", "Target", "ZigMissing", "cross_compile", "darwin64_universal",
           "lipo", "zig_command", "zig_version"]


@dataclass(frozen=True)
class Target:
    """One platform a binary is built for."""

    name: str  # FMI 3.0 platform tuple, also our name for it
    zig: str  # zig cc -target
    fmi2: str  # the binaries/ folder in an FMI 2.0 archive
    ext: str  # shared library extension
    os: str  # "linux", "windows", "darwin"

    @property
    def fmi3(self) -> str:
        return self.name

    def folder(self, fmi: int) -> str:
        return self.fmi2 if fmi == 2 else self.fmi3


TARGETS: dict[str, Target] = {t.name: t for t in (
    Target("x86_64-linux", "x86_64-linux-gnu.2.17", "linux64", ".so", "linux"),
    Target("aarch64-linux", "aarch64-linux-gnu.2.17", "aarch64-linux", ".so", "linux"),
    Target("x86_64-windows", "x86_64-windows-gnu", "win64", ".dll", "windows"),
    Target("x86_64-darwin", "x86_64-macos", "darwin64", ".dylib", "darwin"),
    Target("aarch64-darwin", "aarch64-macos", "darwin64", ".dylib", "darwin"),
)}
"""Every cross target, by name (the FMI 3.0 platform tuple)."""


class ZigMissing(InputError):
    """A cross build was asked for and zig is not installed."""


def zig_command() -> list[str]:
    """How to run zig: $ZIG, a `zig` on PATH, or `python -m ziglang` (the PyPI package);
    ZigMissing naming the install command otherwise."""
    if os.environ.get("ZIG"):
        return [os.environ["ZIG"]]
    if importlib.util.find_spec("ziglang") is not None:
        return [sys.executable, "-m", "ziglang"]
    exe = shutil.which("zig")
    if exe:
        return [exe]
    raise ZigMissing("cross builds (--platforms) need zig, which is not installed: "
                     f"{sys.executable} -m pip install ziglang (or pip install "
                     "'mav-igc[cross]'); without --platforms the FMUs build for this "
                     "platform with the local C compiler")


def zig_version() -> str:
    proc = subprocess.run([*zig_command(), "version"], capture_output=True, text=True)
    return proc.stdout.strip() or "?"


def resolve_targets(names) -> list[Target]:
    """Target names (or "all") -> Targets, in TARGETS order; InputError for an unknown."""
    names = list(names)
    if "all" in names:
        return list(TARGETS.values())
    unknown = [n for n in names if n not in TARGETS]
    if unknown:
        raise InputError(f"unknown platform(s) {unknown}; known: {', '.join(TARGETS)} or all")
    return [TARGETS[n] for n in TARGETS if n in names]


def target_flags(target: Target, cflags) -> list[str]:
    flags = [f for f in cflags if not (target.os == "windows" and f == "-fPIC")]
    if target.os == "linux":
        flags.append("-Wl,-z,defs")  # every symbol resolved: libc and libm
    return flags


def cross_compile(target: Target, source: Path, include: list[Path], out: Path,
                  cflags) -> list[str]:
    """Compile `source` into the shared library `out` for `target`; the command run.
    FmuBuildError with zig's output on failure (a warning counts)."""
    cmd = [*zig_command(), "cc", "-target", target.zig, "-g0", *target_flags(target, cflags),
           *[f"-I{d}" for d in include], str(source), "-o", str(out)]
    if target.os != "windows":
        cmd.append("-lm")
    env = dict(os.environ)
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if proc.returncode != 0 or "warning" in proc.stderr:
        raise FmuBuildError(f"zig cc -target {target.zig} failed ({proc.returncode}):\n"
                            f"{' '.join(cmd)}\n{proc.stderr.strip()[:4000]}")
    for pattern in ("*.lib", "*.pdb"):  # a Windows DLL's import library, debug data
        for junk in out.parent.glob(pattern):
            junk.unlink()
    return cmd


def lipo() -> str | None:
    """llvm-lipo (a universal Mach-O from thin ones), if installed."""
    for name in ("llvm-lipo", "llvm-lipo-19", "llvm-lipo-16", "llvm-lipo-15", "llvm-lipo-14",
                 "lipo"):
        exe = shutil.which(name)
        if exe:
            return exe
    return None


def darwin64_universal(thin: list[Path], out: Path) -> bool:
    """One universal binary of the thin Mac binaries `thin` at `out`: True, or False when
    no llvm-lipo is installed (the caller keeps the x86-64 one)."""
    exe = lipo()
    if exe is None:
        return False
    proc = subprocess.run([exe, "-create", *map(str, thin), "-output", str(out)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise FmuBuildError(f"{exe} -create failed: {proc.stderr.strip()[:2000]}")
    return True
