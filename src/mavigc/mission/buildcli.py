"""The `build` sub-command (same code as `build_fmus.py`): every registered component.

The pythonfmu build of each component (`SPECS`, from `mavigc.registry`); `--native` builds
the native C FMUs of the components that have native C (`NATIVE`; no Python at run time,
see src/mavigc/fmi/native/) instead, by default into fmus/native.
`--fmi 3` builds their FMI 3.0 builds, by default into fmus/native3; `--platforms` adds
cross-compiled binaries (zig, mavigc.fmi.native.cross) for more platforms to the same
archives.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterable
from pathlib import Path

from mavigc.fmi.build import FmuSpec, build_fmu
from mavigc.fmi.errors import FmuBuildError, InputError
from mavigc.fmi.native.build import NativeSpec
from mavigc.registry import components

__all__ = ["NATIVE", "SPECS", "add_arguments_build", "build_all", "run_build"]

SPECS: dict[str, FmuSpec] = {u.model_name: u.fmu_spec() for u in components().values()}
"""FMU name (modelIdentifier) -> pythonfmu build spec."""

NATIVE: dict[str, NativeSpec] = {u.model_name: u.native_spec() for u in components().values()
                                 if u.native is not None}
"""FMU name -> native build spec, for the components with native C."""


def build_all(out_dir: str | Path, names: Iterable[str] | None = None) -> list[Path]:
    """Build the FMUs `names` (default: all of SPECS) into `out_dir`; return their paths.

    Raises:
        InputError: an unknown FMU name.
        FmuBuildError: a slave module/class does not exist yet, or a build fails.
    """
    names = list(SPECS) if names is None else list(names)
    unknown = [n for n in names if n not in SPECS]
    if unknown:
        raise InputError(f"unknown FMU name(s) {unknown}; known: {sorted(SPECS)}")
    return [build_fmu(SPECS[name], out_dir) for name in names]


class _DefaultOut(str):
    """The --out default ("fmus"), told apart from an explicit --out fmus."""


NATIVE_OUT = "fmus/native"
"""Where `--native` builds by default."""
NATIVE3_OUT = "fmus/native3"
"""Where `--native --fmi 3` builds by default."""


def add_arguments_build(parser: argparse.ArgumentParser) -> None:
    """Arguments of `mav-igc build` / `build_fmus.py`."""
    parser.add_argument("--out", metavar="DIR", default=_DefaultOut("fmus"),
                        help="output folder for the .fmu files (default: fmus; with "
                             f"--native: {NATIVE_OUT})")
    parser.add_argument("--only", metavar="NAME", nargs="+", choices=sorted(SPECS),
                        help="build only these FMUs")
    parser.add_argument("--native", action="store_true",
                        help="build the native C FMUs (no Python at run time) instead of "
                             "the pythonfmu ones")
    parser.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                        help="FMI version of the native FMUs (default 2; 3 needs --native; "
                             f"default --out {NATIVE3_OUT})")
    parser.add_argument("--platforms", metavar="PLATFORM", nargs="+",
                        help="with --native: cross-compile binaries for these platforms "
                             "with zig (pip install ziglang): x86_64-linux (glibc 2.17), "
                             "aarch64-linux, x86_64-windows, x86_64-darwin, aarch64-darwin, "
                             "or all; without it: this platform, the local C compiler")


def run_build(args: argparse.Namespace) -> int:
    """Build each FMU, printing one line per FMU: name, path, size [kB].

    A failing FMU is reported on stderr in one line and the others are still built,
    so one unfinished component does not block the rest. Exit code 1 if any failed.
    """
    from mavigc.fmi.paths import check_dir_out

    native = getattr(args, "native", False)
    fmi = getattr(args, "fmi", 2)
    platforms = getattr(args, "platforms", None)
    out = args.out
    if (fmi != 2 or platforms) and not native:
        raise InputError("--fmi 3 and --platforms are for the native FMUs: add --native "
                         "(the pythonfmu builds are FMI 2.0, for this platform)")
    if native:
        from mavigc.fmi.native.build import build_native_fmu

        targets = None
        if platforms:
            from mavigc.fmi.native.cross import resolve_targets, zig_command, zig_version

            targets = resolve_targets(platforms)
            zig_command()  # ZigMissing (an InputError) in one line when zig is absent
            print(f"cross-compiling with zig {zig_version()} for "
                  f"{', '.join(t.name for t in targets)}")
        if isinstance(out, _DefaultOut):
            out = NATIVE3_OUT if fmi == 3 else NATIVE_OUT
        names = args.only or list(NATIVE)
        missing = [n for n in names if n not in NATIVE]
        if missing:
            raise InputError(f"no native build of {', '.join(missing)} (native FMUs: "
                             f"{', '.join(NATIVE)}); build those without --native")

        def build_one(name):
            return build_native_fmu(NATIVE[name], out, fmi=fmi, targets=targets)
    else:
        names = args.only or list(SPECS)

        def build_one(name):
            (path,) = build_all(out, [name])
            return path
    from mavigc.mission.outlock import hold

    check_dir_out(out)
    with hold(out):  # one writer per folder
        return _build(names, build_one)


def _build(names, build_one) -> int:
    failed = []
    for name in names:
        try:
            path = build_one(name)
        except FmuBuildError as exc:
            failed.append(name)
            print(f"{name:<20} FAILED: {exc}", file=sys.stderr)
            continue
        print(f"{name:<20} {path}  {path.stat().st_size / 1024:.0f} kB")
    return 1 if failed else 0
