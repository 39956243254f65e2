"""Shared pytest fixtures (keep small and generic)."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest

# The compiled plant kernel (plant.kernel) is built on first use into a cache of this test
# session, not the user's ~/.cache: every session exercises the compile path.
os.environ.setdefault("MAV_IGC_CACHE", tempfile.mkdtemp(prefix="mav_igc_cache_"))


@pytest.fixture(scope="session")
def built_fmus(tmp_path_factory):
    """Build FMUs once per session: `built_fmus(spec_or_name) -> Path` of the .fmu.

    Accepts an `mavigc.fmi.build.FmuSpec` or a name from `mavigc.fmi.buildall.SPECS`
    ("MavPlant", "IgcController", "WaypointSupervisor"). Each spec is built once into
    its own folder of a session temp dir and reused by every later request.
    """
    from mavigc.fmi.build import build_fmu
    from mavigc.mission.buildcli import SPECS

    root = tmp_path_factory.mktemp("fmus")
    cache: dict = {}

    def build(spec) -> Path:
        spec = SPECS[spec] if isinstance(spec, str) else spec
        if spec not in cache:
            cache[spec] = build_fmu(spec, root / f"{spec.name}_{len(cache)}")
        return cache[spec]

    return build


@pytest.fixture(scope="session")
def fmus(built_fmus):
    """The built pythonfmu FMUs of a mission's required roles, by role
    (`native_support.mission_fmus`)."""
    from native_support import mission_fmus

    return mission_fmus(built_fmus)


@pytest.fixture
def box(tmp_path, monkeypatch):
    """A bad-input sandbox (tests/badinput.py) in this test's tmp_path, the process's
    working folder and TMPDIR in it."""
    from badinput import Sandbox

    return Sandbox(tmp_path, monkeypatch)


MASTER_TOYS = Path(__file__).parent / "master_toys"
#: what every toy script imports (shipped beside it in the FMU's resources/)
TOY_BASE = MASTER_TOYS / "unitslave.py"


@pytest.fixture(scope="session")
def toy_fmu(tmp_path_factory):
    """Build a pythonfmu script of tests/master_toys (with its base, TOY_BASE) once per
    session: `toy_fmu("toycounter") -> Path` of its .fmu (named after the script's class)."""
    pytest.importorskip("pythonfmu")
    from pythonfmu.builder import FmuBuilder

    root = tmp_path_factory.mktemp("master_toys")
    cache: dict[str, Path] = {}

    def build(stem: str) -> Path:
        if stem not in cache:
            dest = root / stem
            dest.mkdir()
            cache[stem] = Path(FmuBuilder.build_FMU(MASTER_TOYS / f"{stem}.py", dest=dest,
                                                    project_files=[TOY_BASE]))
        return cache[stem]

    return build
