"""Binaries for every platform from one command (issue 23): the native FMUs cross-compiled
with zig (`build_fmus.py --native --platforms all`, fmi.native.cross), FMI 2.0 and 3.0.

What runs here (Linux x86-64):
- glibc symbol versions of every Linux binary (objdump -T): at most GLIBC_2.17;
- the exported symbols of every binary (Linux: nm, macOS: llvm-nm, Windows: llvm-readobj):
  exactly the FMI API;
- the zig x86-64 Linux build in our master: the rectangle equal to the local cc build;
- slow (MAV_IGC_PLATFORMS=1, `make check-platforms`): the aarch64 build under qemu-user
  and the Windows DLLs under wine, each flying the rectangle in tests/c_host/mission_host.c
  cross-compiled the same way, against the Linux C host on the linux64 binaries of the
  same archives (different libm: within 1e-9 m, every difference reported).
The macOS binaries are only built and inspected: nothing here runs them.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest

from native_support import (
    HERE,
    REPO,
    _root,
    cc,
    compile_host,
    mission_system,
    read_host_rows,
    write_system_file,
)

pytestmark = pytest.mark.integration

NAMES = ("MavPlant", "IgcController", "WaypointSupervisor")
ROLES = {"plant": "MavPlant", "controller": "IgcController", "supervisor": "WaypointSupervisor"}
SLOW = os.environ.get("MAV_IGC_PLATFORMS", "") not in ("", "0")
#: the rectangle in metres: the cross-platform tolerance of the issue (different libm)
TOL_M = 1e-9


def _zig():
    from mavigc.fmi.native.cross import ZigMissing, zig_command

    try:
        return zig_command()
    except ZigMissing as exc:
        pytest.skip(str(exc))


_CROSS: dict[int, dict[str, Path]] = {}


def cross_fmus(fmi: int) -> dict[str, Path]:
    """The three native FMUs of FMI `fmi`, every platform, built once per process."""
    from mavigc.fmi.native.build import build_native_fmu
    from mavigc.fmi.native.cross import TARGETS
    from mavigc.mission.buildcli import NATIVE as SPECS

    _zig()
    if fmi not in _CROSS:
        out = _root() / f"cross{fmi}"
        _CROSS[fmi] = {n: build_native_fmu(SPECS[n], out, fmi=fmi,
                                           targets=list(TARGETS.values())) for n in NAMES}
    return _CROSS[fmi]


def _members(fmu: Path, folder: str) -> dict[str, bytes]:
    with zipfile.ZipFile(fmu) as z:
        return {n: z.read(n) for n in z.namelist() if n.startswith(f"binaries/{folder}/")}


def _extract(fmu: Path, member: str, tmp: Path) -> Path:
    out = tmp / member.replace("/", "_")
    with zipfile.ZipFile(fmu) as z:
        out.write_bytes(z.read(member))
    return out


def _api(fmi: int) -> set[str]:
    from mavigc.fmi.native.build import fmi_headers

    text = (fmi_headers(fmi) / f"fmi{fmi}FunctionTypes.h").read_text()
    names = set(re.findall(rf"typedef\s+[\w\s\*]+?\b(fmi{fmi}\w+)TYPE\s*\(", text))
    names = {n for n in names if "Callback" not in n}
    if fmi == 2:  # FMI 2.0 co-simulation: the common and co-simulation functions only
        names -= {f"fmi2{n}" for n in (
            "EnterEventMode", "NewDiscreteStates", "EnterContinuousTimeMode",
            "CompletedIntegratorStep", "SetTime", "SetContinuousStates", "GetDerivatives",
            "GetEventIndicators", "GetContinuousStates", "GetNominalsOfContinuousStates")}
    return names


FOLDERS = {2: ("linux64", "aarch64-linux", "win64", "darwin64"),
           3: ("x86_64-linux", "aarch64-linux", "x86_64-windows", "x86_64-darwin",
               "aarch64-darwin")}


@pytest.mark.parametrize("fmi", [2, 3])
def test_one_archive_holds_every_platform_and_validates(fmi):
    from fmpy.validation import validate_fmu

    for name, fmu in cross_fmus(fmi).items():
        with zipfile.ZipFile(fmu) as z:
            folders = {n.split("/")[1] for n in z.namelist() if n.startswith("binaries/")}
        assert folders == set(FOLDERS[fmi]), (name, folders)
        assert validate_fmu(str(fmu)) == [], name


@pytest.mark.parametrize("fmi", [2, 3])
def test_every_linux_binary_needs_glibc_2_17_at_most(fmi, tmp_path):
    """objdump -T: the newest GLIBC_ symbol version each Linux binary needs."""
    newest = {}
    for fmu in cross_fmus(fmi).values():
        for folder in FOLDERS[fmi][:2]:
            (member,) = _members(fmu, folder)
            out = subprocess.run(["objdump", "-T", str(_extract(fmu, member, tmp_path))],
                                 capture_output=True, text=True, check=True).stdout
            versions = {tuple(map(int, v.split("."))) for v in re.findall(r"GLIBC_([\d.]+)", out)}
            newest[member] = max(versions)
    print({k: "GLIBC_" + ".".join(map(str, v)) for k, v in newest.items()})
    assert all(v <= (2, 17) for v in newest.values()), newest


def _symbols(tool: list[str], path: Path, pattern: str) -> set[str]:
    out = subprocess.run([*tool, str(path)], capture_output=True, text=True, check=True).stdout
    return set(re.findall(pattern, out))


@pytest.mark.parametrize("fmi", [2, 3])
def test_every_binary_exports_exactly_the_fmi_api(fmi, tmp_path):
    """Linux: nm -D; Windows: llvm-readobj --coff-exports; macOS (thin and universal):
    llvm-nm -g --defined-only. Each exports the FMI functions and nothing else."""
    from mavigc.fmi.native.cross import lipo

    nm = shutil.which("llvm-nm") or shutil.which("llvm-nm-14")
    readobj = shutil.which("llvm-readobj") or shutil.which("llvm-readobj-14")
    if not (nm and readobj):
        pytest.skip("llvm-nm / llvm-readobj missing (Debian package llvm)")
    api = _api(fmi)
    assert len(api) == (34 if fmi == 2 else 75)  # fmpy 0.3.32's headers
    fmu = cross_fmus(fmi)["MavPlant"]
    with zipfile.ZipFile(fmu) as z:
        members = [n for n in z.namelist() if n.startswith("binaries/")]
    for member in members:
        path = _extract(fmu, member, tmp_path)
        if member.endswith(".so"):
            got = {line.split()[-1] for line in subprocess.run(
                ["nm", "-D", "--defined-only", str(path)], capture_output=True, text=True,
                check=True).stdout.splitlines() if " T " in line}
        elif member.endswith(".dll"):
            got = _symbols([readobj, "--coff-exports"], path, r"Name: (\w+)")
        else:
            got = {s.lstrip("_") for s in _symbols([nm, "-g", "--defined-only"], path,
                                                   r" T (_\w+)")}
            if member.startswith("binaries/darwin64/") and lipo():
                info = subprocess.run([lipo(), "-info", str(path)], capture_output=True,
                                      text=True).stdout
                assert "x86_64" in info and "arm64" in info, info
        assert got == api, (member, sorted(api - got), sorted(got - api))


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_zig_linux_build_flies_the_rectangle_like_the_local_build(fmi):
    """Our master on the cross archives (their x86_64 Linux binary: zig, glibc 2.17
    symbols) against the local cc build of the same FMI version."""
    from native_support import max_difference, native_fmu, run_mission

    local = native_fmu if fmi == 2 else __import__("test_native_fmi3").native3_fmu
    sc = REPO / "scenarios" / "rectangle.toml"
    ref = run_mission(sc, {r: local(n) for r, n in ROLES.items()})
    run = run_mission(sc, {r: cross_fmus(fmi)[n] for r, n in ROLES.items()})
    assert run.status == ref.status == "complete"
    diff = max_difference(run, ref)
    print(f"FMI {fmi}: zig x86_64-linux vs local cc, max |difference| = {diff!r}")
    assert diff == 0.0


# ------------------------------------------------------------------ slow: qemu and wine
slow = pytest.mark.skipif(not SLOW, reason="qemu / wine flights: MAV_IGC_PLATFORMS=1 "
                                          "(make check-platforms)")


def _cross_host(target: str, exe: Path) -> Path:
    from mavigc.fmi.native.build import fmi2_headers

    cmd = [*_zig(), "cc", "-target", target, "-std=gnu99", "-O1", "-Wall", "-Wextra",
           "-Werror", f"-I{fmi2_headers()}", str(HERE / "c_host" / "mission_host.c"), "-o",
           str(exe)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stderr}"
    return exe


@pytest.fixture(scope="module")
def rectangle_linux(tmp_path_factory):
    """The rectangle in the Linux C host on the cross FMI 2.0 archives' linux64 binaries:
    (system, columns, rows)."""
    from mavigc.cosim.engine import run_system

    cc()
    fmus = {r: cross_fmus(2)[n] for r, n in ROLES.items()}
    system, options = mission_system(REPO / "scenarios" / "rectangle.toml", fmus)
    ref = run_system(system, options)
    assert ref.status == "complete", ref.reason
    folder = tmp_path_factory.mktemp("linux")
    spec = write_system_file(system, len(ref.time) - 1, ref.columns, folder)
    host = compile_host(folder / "mission_host")
    proc = subprocess.run([str(host), str(spec)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    rows = read_host_rows(proc.stdout)
    assert (rows[:, 1:] == ref.data).all()  # the C host is our master, bit for bit
    return system, ref.columns, rows


def _compare(columns, rows, ref_rows, what: str) -> dict[str, float]:
    import numpy as np

    assert rows.shape == ref_rows.shape, (rows.shape, ref_rows.shape)
    diff = np.abs(rows - ref_rows)
    worst = {c: float(diff[:, 1 + i].max()) for i, c in enumerate(columns)}
    top = sorted(worst.items(), key=lambda kv: -kv[1])[:6]
    print(f"{what}: max |difference| vs Linux over {len(rows)} rows: "
          + ", ".join(f"{k} {v:.3g}" for k, v in top))
    return worst


def _positions(worst: dict[str, float]) -> dict[str, float]:
    return {k: v for k, v in worst.items()
            if k.split(".")[1] in ("north", "east", "h", "gps_north", "gps_east")}


@slow
def test_the_aarch64_build_flies_the_rectangle_under_qemu(rectangle_linux, tmp_path):
    qemu = shutil.which("qemu-aarch64")
    sysroot = Path("/usr/aarch64-linux-gnu")
    if not qemu or not (sysroot / "lib" / "ld-linux-aarch64.so.1").exists():
        pytest.fail("needs qemu-user and libc6-arm64-cross (make check-platforms installs "
                    "them)")
    system, columns, ref_rows = rectangle_linux
    spec = write_system_file(system, len(ref_rows) - 1, columns, tmp_path)
    host = _cross_host("aarch64-linux-gnu.2.17", tmp_path / "mission_host_aarch64")
    proc = subprocess.run([qemu, "-L", str(sysroot), str(host), str(spec)],
                          capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "LOG" not in proc.stderr, proc.stderr[-3000:]
    rows = read_host_rows(proc.stdout)
    worst = _compare(columns, rows, ref_rows, "aarch64 under qemu-user")
    assert rows[-1, 1 + columns.index("supervisor.mission_complete")] == 1
    assert max(_positions(worst).values()) <= TOL_M, _positions(worst)


@slow
def test_the_windows_dlls_fly_the_rectangle_under_wine(rectangle_linux, tmp_path):
    wine = shutil.which("wine64") or shutil.which("wine")
    if not wine:
        pytest.fail("needs wine64 (make check-platforms installs it)")
    system, columns, ref_rows = rectangle_linux
    spec = write_system_file(system, len(ref_rows) - 1, columns, tmp_path)
    # the FMU folders as the Windows side sees them (wine's Z: is /)
    text = spec.read_text().splitlines()
    spec.write_text("\n".join(
        "\t".join(f[:2] + ["Z:" + f[2]] + f[3:]) if f[0] == "fmu" else line
        for line in text for f in [line.split("\t")]) + "\n")
    host = _cross_host("x86_64-windows-gnu", tmp_path / "mission_host.exe")
    env = dict(os.environ, WINEDEBUG="-all", WINEPREFIX=str(_root() / "wineprefix"))
    proc = subprocess.run([wine, str(host), "Z:" + str(spec)], capture_output=True,
                          text=True, timeout=1800, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "LOG" not in proc.stderr, proc.stderr[-3000:]
    rows = read_host_rows(proc.stdout)
    worst = _compare(columns, rows, ref_rows, "x86_64-windows under wine")
    assert rows[-1, 1 + columns.index("supervisor.mission_complete")] == 1
    assert max(_positions(worst).values()) <= TOL_M, _positions(worst)
