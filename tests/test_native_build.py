"""`mav-igc build --native` / `build_fmus.py --native` (issue 14): what it builds, where,
and what it refuses."""

from __future__ import annotations

import argparse
import subprocess
import sys
import zipfile

import pytest

from native_support import REPO, cc

pytestmark = pytest.mark.integration


def test_build_fmus_native_builds_the_native_fmus(tmp_path):
    cc()
    out = tmp_path / "native"
    proc = subprocess.run([sys.executable, str(REPO / "build_fmus.py"), "--native", "--out",
                           str(out)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    from mavigc.mission.buildcli import NATIVE as SPECS

    built = sorted(p.name for p in out.glob("*.fmu"))
    assert built == sorted(f"{n}.fmu" for n in SPECS)
    for line, name in zip(proc.stdout.splitlines(), SPECS, strict=True):
        assert line.startswith(name) and line.endswith(" kB"), line
    with zipfile.ZipFile(out / "MavPlant.fmu") as z:
        assert "binaries/linux64/MavPlant.so" in z.namelist()


def test_native_default_folder_and_refused_names(tmp_path, monkeypatch, capsys):
    from mavigc.fmi.errors import InputError
    from mavigc.mission.buildcli import NATIVE_OUT, add_arguments_build, run_build

    parser = argparse.ArgumentParser()
    add_arguments_build(parser)
    assert parser.parse_args([]).out == "fmus"  # the pythonfmu default is unchanged
    args = parser.parse_args(["--native", "--only", "MavEnvironment"])
    with pytest.raises(InputError, match="no native build of MavEnvironment"):
        run_build(args)
    cc()
    monkeypatch.chdir(tmp_path)
    assert run_build(parser.parse_args(["--native", "--only", "MavPlant"])) == 0
    assert (tmp_path / NATIVE_OUT / "MavPlant.fmu").is_file()
    assert not (tmp_path / "fmus" / "MavPlant.fmu").exists()
    assert run_build(parser.parse_args(["--native", "--only", "MavPlant", "--out", "fmus"])) == 0
    assert (tmp_path / "fmus" / "MavPlant.fmu").is_file()  # an explicit --out is honoured
    capsys.readouterr()
