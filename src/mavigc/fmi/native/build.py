"""Build a native FMI 2.0 co-simulation FMU: C sources in sources/, a binary for this
platform, no Python at run time.

Per FMU (a `NativeSpec`): the generic shell (c/mavfmu_shell.c with mavfmu.h and
mavfmu_types.h), the variable table generated from the component's Declaration
(`<Name>_vars.h`, fmi.native.modeldesc), the component's generated C (its `generate` hook:
kernels, constants, tables from the Python) and its hand-written model code (c/<model>.c),
all tied into one translation unit `<Name>_fmu.c`, the one file listed in the
modelDescription's SourceFiles: rebuild anywhere with

    cc -O2 -std=c99 -ffp-contract=off -fno-fast-math -fPIC -shared -fvisibility=hidden \\
       -I<FMI 2 headers> -Isources sources/<Name>_fmu.c -o <Name>.so -lm

(`-ffp-contract=off -fno-fast-math`: IEEE double arithmetic in source order, which is
what makes the results the Python stepper's bit for bit). The GUID is a digest of the
sources and the modelDescription, so the same sources give the same FMU.

`fmi=3` builds the FMI 3.0 co-simulation FMU of the same spec: the same model code and
generated C, the FMI 3.0 entry layer (c/mavfmu_shell3.c, which includes the generic
shell), the modelDescription of fmi.native.modeldesc3 (instantiationToken = the digest) and
sources/buildDescription.xml. `targets` (fmi.native.cross) cross-compiles binaries for more
platforms into the same archive; by default one binary for this platform with the local
C compiler.
"""

from __future__ import annotations

import hashlib
import html
import importlib
import logging
import os
import shutil
import subprocess
import tempfile
import time
import uuid
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from mavigc.fmi.build import STEP_AND_SET_RULES_HTML
from mavigc.fmi.errors import FmuBuildError

__all__ = ["CFLAGS", "C_DIR", "NativeContractError", "NativeSpec", "build_native_fmu",
           "compile_flags", "model_source", "fmi2_headers", "stage_native_fmu"]

log = logging.getLogger(__name__)

C_DIR = Path(__file__).resolve().parent / "c"
"""The hand-written C: the shell and each component's model code."""

CFLAGS = ("-O2", "-std=c99", "-ffp-contract=off", "-fno-fast-math", "-fPIC", "-shared",
          "-fvisibility=hidden", "-Wall", "-Wextra")
_SHELL = ("mavfmu_types.h", "mavfmu.h", "mavfmu_shell.c")
_SHELL3 = ("mavfmu_shell3.c",)  # FMI 3.0: the entry layer over the generic shell
FMI_VERSIONS = (2, 3)
_NAMESPACE = uuid.UUID("6f1c7f55-5b8e-4a55-9a0d-2b2e3c4d5e6f")  # mav-igc native FMUs


class NativeContractError(RuntimeError):
    """A component's Python no longer has the shape its native C was written for (its
    `native.py` contract check says what changed and which files to update)."""


@dataclass(frozen=True)
class NativeSpec:
    """What to build.

    name: FMU name and modelIdentifier (the declaration's model_name).
    declaration: "module:NAME" of the component's mavigc.fmi Declaration.
    model_c: the hand-written model code (the model hooks of mavfmu.h), a path relative
        to the folder of the declaration's module (the component's own folder: "c/x.c").
    generate: "module:function" returning [(file name, text), ...]: generated C included
        before the model code, in order (kernels, constants, tables).
    uses: more of the shell's c/ folder to include before `generate`'s files (e.g. the TOML reader).
    resources: (name in resources/, "module:function" returning its path): data files
        shipped for the reader (the binary does not need them).
    stateful: canGetAndSetFMUstate / canSerializeFMUstate.
    """

    name: str
    declaration: str
    model_c: str
    generate: str | None = None
    uses: tuple[str, ...] = ()
    resources: tuple[tuple[str, str], ...] = ()
    stateful: bool = True
    notes: tuple[str, ...] = field(default=())


def _resolve(ref: str):
    module, _, name = ref.partition(":")
    return getattr(importlib.import_module(module), name)


def model_source(spec: NativeSpec) -> Path:
    """The path of the spec's hand-written model code (in the component's folder)."""
    module = importlib.import_module(spec.declaration.partition(":")[0])
    return Path(module.__file__).resolve().parent / spec.model_c


def fmi_headers(fmi: int = 2) -> Path:
    """The FMI `fmi`.0 headers (fmi2Functions.h or fmi3Functions.h, ...) that fmpy ships."""
    if fmi == 2:
        return fmi2_headers()
    import fmpy

    inc = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (inc / "fmi3Functions.h").is_file():
        raise FmuBuildError(f"no FMI 3 headers in {inc} (fmpy's c-code folder)")
    return inc


def fmi2_headers() -> Path:
    """The FMI 2.0 headers (fmi2Functions.h, ...) that fmpy ships."""
    import fmpy

    inc = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (inc / "fmi2Functions.h").is_file():
        raise FmuBuildError(f"no FMI 2 headers in {inc} (fmpy's c-code folder)")
    return inc


def _compiler() -> str:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc") or \
        shutil.which("clang")
    if not cc:
        raise FmuBuildError("a native FMU needs a C compiler (cc, gcc or clang, or $CC)")
    return cc


def compile_flags() -> list[str]:
    """The flags of the binary (the platform's linker check on unresolved symbols)."""
    import sys

    flags = list(CFLAGS)
    if sys.platform.startswith("linux"):
        flags.append("-Wl,-z,defs")  # every symbol resolved at link time: libc and libm
    return flags


def _tu(spec: NativeSpec, generated: list[str], fmi: int = 2) -> str:
    head = [f"{spec.name}_vars.h", "mavfmu.h", *spec.uses]
    shell = "mavfmu_shell3.c" if fmi == 3 else "mavfmu_shell.c"
    quiet = [  # generated from Python: a local the Python unpacks but never reads
        "#if defined(__GNUC__)", "#pragma GCC diagnostic push",
        '#pragma GCC diagnostic ignored "-Wunused-variable"',
        '#pragma GCC diagnostic ignored "-Wunused-but-set-variable"', "#endif",
        *[f'#include "{n}"' for n in generated],
        "#if defined(__GNUC__)", "#pragma GCC diagnostic pop", "#endif"] if generated else []
    return "\n".join([
        f"/* {spec.name}_fmu.c: the one translation unit of the native {spec.name} FMU",
        "   (generated by fmi.native.build). Build, for example:",
        "     cc " + " ".join(CFLAGS) + f" -I<FMI {fmi} headers> -I. "
        f"{spec.name}_fmu.c -o {spec.name}.so -lm",
        "   -ffp-contract=off -fno-fast-math keep IEEE arithmetic in source order (the",
        "   results then equal the Python reference bit for bit). */",
        *(["#define MAV_FMI3 1 /* the FMI 3.0 API (mavfmu_shell3.c) */"] if fmi == 3 else []),
        "#if defined(__clang__)",
        "#pragma STDC FP_CONTRACT OFF",
        "#endif",
        "#define _POSIX_C_SOURCE 200809L",
        *[f'#include "{n}"' for n in head], *quiet,
        f'#include "{Path(spec.model_c).name}"', f'#include "{shell}"', ""])


def _metadata(spec: NativeSpec, decl) -> dict[str, str]:
    from mavigc.fmi.build import project_metadata

    meta = project_metadata()
    stamp = os.environ.get("SOURCE_DATE_EPOCH")
    t = time.gmtime(int(stamp)) if stamp and stamp.isdigit() else time.gmtime()
    return {"generationTool": f"{meta.name} {meta.version} (mavigc.fmi.native.build), native C",
            "generationDateAndTime": time.strftime("%Y-%m-%dT%H:%M:%S+00:00", t),
            "description": (f"{decl.description.rstrip('.')}. Native C: needs no Python; "
                            "C sources in sources/ (see documentation/index.html)"),
            "author": meta.author, "license": meta.license, "version": meta.version,
            "copyright": meta.copyright, "_license_text": meta.license_text}


def stage_native_fmu(spec: NativeSpec, stage: Path, fmi: int = 2) -> tuple[Path, str]:
    """Write the FMU's tree (everything but the binary) into `stage`; (its sources
    folder, the GUID / instantiationToken). `fmi`: 2 or 3, the FMI version."""
    from mavigc.fmi.base import MavFmuBase
    from mavigc.fmi.native.modeldesc import check_start_values, model_description, vars_header
    from mavigc.fmi.native.modeldesc3 import build_description, model_description3

    if fmi not in FMI_VERSIONS:
        raise FmuBuildError(f"native {spec.name}: FMI version {fmi!r} (one of {FMI_VERSIONS})")

    decl = _resolve(spec.declaration)
    if decl.model_name != spec.name:
        raise FmuBuildError(f"native spec {spec.name}: the declaration is {decl.model_name}")
    check_start_values(decl)
    src = stage / "sources"
    src.mkdir(parents=True)
    files: dict[str, str] = {}
    for name in (*_SHELL, *(_SHELL3 if fmi == 3 else ()), *spec.uses):
        files[name] = (C_DIR / name).read_text(encoding="utf-8")
    model = model_source(spec)
    files[model.name] = model.read_text(encoding="utf-8")
    generated = list(_resolve(spec.generate)()) if spec.generate else []
    for name, text in generated:
        files[name] = text
    files[f"{spec.name}_fmu.c"] = _tu(spec, [n for n, _ in generated], fmi)
    fixed = None if decl.variable_step else decl.step
    meta = _metadata(spec, decl)
    tu = f"{spec.name}_fmu.c"
    stop = MavFmuBase.default_stop_time

    def describe(guid: str, date: str) -> str:
        m = dict(meta, generationDateAndTime=date)
        if fmi == 3:
            return model_description3(decl, token=guid, metadata=m, stateful=spec.stateful,
                                      stop_time=stop)
        return model_description(decl, guid=guid, metadata=m, stateful=spec.stateful,
                                 source_files=[tu], stop_time=stop)

    digest = hashlib.sha256()
    for name in sorted(files):
        digest.update(name.encode() + b"\0" + files[name].encode() + b"\0")
    digest.update(vars_header(decl, "", fixed, spec.declaration).encode())
    digest.update(describe("", "").encode())
    digest.update(" ".join(compile_flags()).encode())
    guid = str(uuid.uuid5(_NAMESPACE, digest.hexdigest()))
    files[f"{spec.name}_vars.h"] = vars_header(decl, guid, fixed, spec.declaration)
    if fmi == 3:
        files["buildDescription.xml"] = build_description(spec.name, tu)
    for name, text in files.items():
        (src / name).write_text(text, encoding="utf-8")
    (stage / "modelDescription.xml").write_text(
        describe(guid, meta["generationDateAndTime"]), encoding="utf-8")
    res = stage / "resources"
    res.mkdir()
    for name, ref in spec.resources:
        shutil.copyfile(_resolve(ref)(), res / name)
    doc = stage / "documentation"
    (doc / "licenses").mkdir(parents=True)
    if meta["_license_text"]:
        (doc / "licenses" / "license.txt").write_text(meta["_license_text"], encoding="utf-8")
    return src, guid


def _compile(spec: NativeSpec, src: Path, out: Path, fmi: int = 2) -> None:
    cmd = [_compiler(), *compile_flags(), f"-I{fmi_headers(fmi)}", f"-I{src}",
           str(src / f"{spec.name}_fmu.c"), "-o", str(out), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0 or (proc.stderr.strip() and "warning" in proc.stderr):
        raise FmuBuildError(f"native {spec.name}: {' '.join(cmd)} failed "
                            f"({proc.returncode}):\n{proc.stderr.strip()[:4000]}")


_RULES = """\
<h2>What a host may and may not do</h2>
<p>The FMU enforces the FMI 2.0 co-simulation state machine (FMI 2.0.4 section 4.2.4), the
causality and variability rules (section 2.2.7) and the step rules (section 4.2.2). A call
it refuses, and a computation that fails (a parameter it cannot use, a state that became
non-finite), returns <b>fmi2Error</b> with one log line (status fmi2Error, category
logStatusError) naming the instance, the call, the variable and the rule; nothing is
applied. The instance is then in state Error: it answers fmi2Get* (for debugging),
fmi2SetFMUstate (to a state saved before), fmi2Reset and fmi2FreeInstance. fmi2Fatal means
memory ran out. Messages of status fmi2Error and fmi2Fatal always reach the logger; the
others need loggingOn (and their category: fmi2SetDebugLogging).</p>
<ul>
<li>Sequence: fmi2Instantiate (the GUID is checked), fmi2SetupExperiment (once),
fmi2EnterInitializationMode, fmi2ExitInitializationMode, fmi2DoStep ..., fmi2Terminate,
fmi2FreeInstance; fmi2Reset returns to Instantiated.</li>
""" + STEP_AND_SET_RULES_HTML + """\
<li>FMU state: fmi2GetFMUstate / fmi2SetFMUstate / serialization cover the whole instance
(the state machine, every variable, the model's state); a serialized state restores in
any instance of the same build (the GUID is checked) on the same platform.</li>
<li>Log categories: logStatusWarning, logStatusDiscard, logStatusError, logStatusFatal,
logAll, logFmiCalls (every FMI call), logEvents (what the component decides).</li>
</ul>
"""


_RULES3 = """\
<h2>What a host may and may not do</h2>
<p>The FMU enforces the FMI 3.0 basic co-simulation state machine without event mode
(hasEventMode = false): fmi3InstantiateCoSimulation (the instantiationToken is checked;
eventModeUsed must be false), fmi3EnterInitializationMode (the start time),
fmi3ExitInitializationMode, fmi3DoStep ..., fmi3Terminate, fmi3FreeInstance;
fmi3Reset returns to Instantiated. The same causality, variability and step rules as the
FMI 2.0 build. A call it refuses, and a computation that fails, returns <b>fmi3Error</b>
with one log line naming the instance, the call, the variable and the rule; nothing is
applied; the instance is then in state Terminated, where it answers fmi3Get*,
fmi3SetFMUState (to a state saved before), fmi3Reset and fmi3FreeInstance. What it does
not have (event mode, clocks, model exchange, scheduled execution, structural parameters,
derivatives, variable types other than Float64, Int32, Boolean and String) is refused
with fmi3Error. fmi3Fatal means memory ran out. Variables are scalars: nValues = nvr.
Value references are the FMI 2.0 build's; <code>time</code> (the independent variable)
comes after them.</p>
"""


def _documentation(stage: Path, spec: NativeSpec, meta: dict[str, str], fmi: int = 2,
                   platforms: tuple[str, ...] = ()) -> None:
    from fmpy import read_model_description

    from mavigc.fmi.build import documentation_model_html

    md = read_model_description(str(stage / "modelDescription.xml"), validate=False)
    e = html.escape
    notes = "".join(f"<li>{e(n)}</li>" for n in spec.notes)
    built = ", ".join(platforms) or "this platform"
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{e(md.modelName)}</title></head>
<body>
<h1>{e(md.modelName)} {e(meta['version'])} (native)</h1>
<p>{e(md.description or "")}</p>
<p>{e(meta['copyright'])}. License: {e(meta['license'])} (licenses/license.txt).
Generated by {e(meta['generationTool'])}.</p>
<h2>What the host needs</h2>
<ul>
<li>Nothing but an FMI {fmi}.0 co-simulation importer: the binary needs only the C library
and libm (no Python, no numpy, no LD_PRELOAD). Binaries: {e(built)} (binaries/).</li>
<li>Another platform: build binaries/&lt;platform&gt;/{e(md.modelName)} from
sources/{e(md.modelName)}_fmu.c (the one file listed in {"SourceFiles" if fmi == 2 else
"sources/buildDescription.xml"}) with any C99 compiler and the FMI {fmi}.0 headers; keep
floating-point contraction off (-ffp-contract=off) for results equal to this build's.</li>
{notes}
</ul>
{_RULES if fmi == 2 else _RULES3}
{documentation_model_html(md)}</body></html>
"""
    (stage / "documentation" / "index.html").write_text(page, encoding="utf-8")


def _binaries(spec: NativeSpec, stage: Path, src: Path, fmi: int, targets) -> tuple[str, ...]:
    """Compile the binaries into stage/binaries; the platform folders written."""
    import fmpy

    if not targets:  # this platform, the local C compiler
        folder = fmpy.platform if fmi == 2 else fmpy.platform_tuple
        binaries = stage / "binaries" / folder
        binaries.mkdir(parents=True)
        _compile(spec, src, binaries / f"{spec.name}{fmpy.sharedLibraryExtension}", fmi)
        return (folder,)
    from mavigc.fmi.native.cross import cross_compile, darwin64_universal

    tu = src / f"{spec.name}_fmu.c"
    made: dict[str, Path] = {}
    for t in targets:
        folder = stage / "binaries" / (t.fmi3 if fmi == 3 or t.os == "darwin" else t.fmi2)
        folder.mkdir(parents=True, exist_ok=True)
        out = folder / f"{spec.name}{t.ext}"
        cross_compile(t, tu, [fmi_headers(fmi), src], out, CFLAGS)
        made[t.name] = out
    if fmi == 2:  # one darwin64 folder: a universal binary of both, or the x86-64 one
        macs = [made[n] for n in ("x86_64-darwin", "aarch64-darwin") if n in made]
        if macs:
            d64 = stage / "binaries" / "darwin64"
            d64.mkdir(parents=True, exist_ok=True)
            out = d64 / f"{spec.name}.dylib"
            if len(macs) == 1 or not darwin64_universal(macs, out):
                shutil.copyfile(made.get("x86_64-darwin", macs[0]), out)
            for thin in macs:
                shutil.rmtree(thin.parent)
    return tuple(sorted(p.name for p in (stage / "binaries").iterdir()))


def build_native_fmu(spec: NativeSpec, out_dir: str | Path, fmi: int = 2,
                     targets=None) -> Path:
    """Build `spec` into `out_dir/<name>.fmu`, validate it (fmpy) and return its path.

    fmi: 2 or 3 (the FMI version); targets: fmi.native.cross Targets to cross-compile with zig
    (None: this platform with the local C compiler).

    Raises FmuBuildError: no C compiler, the compile failed (warnings count), the
    component's Python changed shape (its contract), or fmpy validate found problems."""
    from fmpy.validation import validate_fmu

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="native_fmu_") as tmp:
        stage = Path(tmp) / "fmu"
        try:
            src, _guid = stage_native_fmu(spec, stage, fmi)
        except FmuBuildError:
            raise
        except Exception as exc:  # a generator refused the Python it reads
            raise FmuBuildError(f"native {spec.name}: {type(exc).__name__}: {exc}") from exc
        decl = _resolve(spec.declaration)
        meta = _metadata(spec, decl)
        platforms = _binaries(spec, stage, src, fmi, targets)
        _documentation(stage, spec, meta, fmi, platforms)
        target = out_dir / f"{spec.name}.fmu"
        part = out_dir / f".{spec.name}.fmu.{os.getpid()}"
        with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as z:
            for path in sorted(stage.rglob("*")):
                if path.is_file():
                    z.write(path, path.relative_to(stage).as_posix())
        os.replace(part, target)
    problems = validate_fmu(str(target))
    if problems:
        raise FmuBuildError(f"native FMU {spec.name} ({target}) fails fmpy validate:\n  "
                            + "\n  ".join(problems))
    log.info("built native %s (%d bytes)", target, target.stat().st_size)
    return target


