"""The engine's C tick loop (cosim.cloop, c/mavloop.c) against its Python loop, and the
per-process FMU extraction cache (`cosim.engine.fmu_cache`).

Reference: the Python loop of `cosim.engine` (MAV_IGC_LOOP=python), which makes the same
FMI calls in the same order; the C loop only moves the values, so the rows must be equal
to the last bit (np.array_equal, NaN == NaN), with the same status, reason and tick count,
on the rectangle (paper section V) with the native FMUs (Gauss-Seidel and Jacobi, FMI 2.0
and 3.0 mixed) and with the pythonfmu FMUs. tests/test_master_engine.py runs every engine
test (failures, stops, non-finite values, multi-rate) on both loops.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mavigc.cosim import cloop
from mavigc.cosim.engine import fmu_cache, run_system
from native_support import cc, mission_system, native_fmu

pytestmark = pytest.mark.integration

REPO = Path(__file__).resolve().parents[1]
RECT = REPO / "scenarios" / "rectangle.toml"
NATIVE = {"plant": "MavPlant", "controller": "IgcController",
          "supervisor": "WaypointSupervisor"}


def _both(monkeypatch, system, options):
    out = {}
    for mode in ("python", "c"):
        monkeypatch.setenv("MAV_IGC_LOOP", mode)
        out[mode] = run_system(system, options)
    return out["python"], out["c"]


def _same(a, b):
    assert (a.status, a.reason, a.failed_role) == (b.status, b.reason, b.failed_role)
    assert a.columns == b.columns and a.units == b.units
    np.testing.assert_array_equal(a.time, b.time)
    assert np.array_equal(a.data, b.data, equal_nan=True)


def test_the_c_loop_is_built_here():
    cc()  # a host with a C compiler runs the C loop; without one the engine falls back
    assert cloop.library() is not None


@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
def test_native_rectangle_equal_on_both_loops(monkeypatch, scheme):
    fmus = {r: native_fmu(n) for r, n in NATIVE.items()}
    a, b = _both(monkeypatch, *mission_system(RECT, fmus, scheme))
    _same(a, b)
    assert a.status == "complete" and len(a.time) > 4000


def test_fmi3_and_fmi2_mixed_equal_on_both_loops(monkeypatch):
    from test_native_fmi3 import native3_fmu

    fmus = {"plant": native3_fmu("MavPlant"), "controller": native_fmu("IgcController"),
            "supervisor": native3_fmu("WaypointSupervisor")}
    a, b = _both(monkeypatch, *mission_system(RECT, fmus))
    _same(a, b)
    assert a.status == "complete"


def test_pythonfmu_rectangle_equal_on_both_loops(monkeypatch, fmus):
    system, options = mission_system(RECT, fmus)
    from dataclasses import replace

    a, b = _both(monkeypatch, system, replace(options, duration=20.0))
    _same(a, b)


def test_fmus_extracted_once_inside_the_cache_and_removed_after(monkeypatch, tmp_path):
    import tempfile

    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.setattr(tempfile, "tempdir", None)
    fmus = {r: native_fmu(n) for r, n in NATIVE.items()}
    system, options = mission_system(RECT, fmus)
    from dataclasses import replace

    short = replace(options, duration=1.0)
    first = run_system(system, short)
    assert list(tmp_path.iterdir()) == []  # a run outside the cache removes its folders
    with fmu_cache():
        a = run_system(system, short)
        seen = sorted(tmp_path.iterdir())
        assert len(seen) == 3  # one folder per FMU
        b = run_system(system, short)
        assert sorted(tmp_path.iterdir()) == seen  # reused, not extracted again
        assert not any((d / "sources").exists() for d in seen)  # only what runs
    assert list(tmp_path.iterdir()) == []
    _same(first, a)
    _same(a, b)
