"""The native campaign runner (`runner = "native"`: the native C FMUs through the
engine's C tick loop, `mission.native`) against the direct runner, table for table.

Reference: the direct runner (`cosim.direct`, the Python steppers in process), which
tests/test_direct.py holds equal to the FMU master row for row; the native C does the
steppers' operations in the same order, so the campaign tables must be equal byte for
byte (table.csv) and the rows equal field for field but the wall time: a wind campaign on
the whole rectangle (the issue's workload), plant scalings (the native plant reads the
run's scaled data file), and control effectiveness (which needs the in-process plant:
those runs fly in process, and say so).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mavigc.mission.campaign.execute import run_campaign
from mavigc.mission.campaign.spec import load_campaign
from mavigc.mission.campaign.store import read_rows
from mavigc.mission.native import available, plan
from mavigc.mission.scenario import load_scenario

pytestmark = [pytest.mark.integration,
              pytest.mark.skipif(not available(), reason="no C compiler for the native FMUs")]

ROOT = Path(__file__).resolve().parents[1]
RECT = ROOT / "scenarios" / "rectangle.toml"


def _file(tmp_path: Path, body: str, runs: int, name: str = "c.toml") -> Path:
    p = tmp_path / name
    p.write_text(f'name = "n"\nscenarios = ["{RECT}"]\nruns = {runs}\nseed = 11\n'
                 f"timeout = 120.0\n{body}\n")
    return p


def _both(tmp_path: Path, path: Path):
    out = {}
    for runner in ("direct", "native"):
        camp = load_campaign(path, runner=runner)
        res = run_campaign(camp, tmp_path / runner, workers=2, progress=False, plots=False)
        out[runner] = res.out_dir
    return out["direct"], out["native"]


def _rows(folder: Path) -> list[dict]:
    rows = sorted(read_rows(folder / "runs.jsonl"), key=lambda r: r["index"])
    for r in rows:
        r.pop("wall_time_s")
    return rows


def test_wind_campaign_table_equals_the_direct_runners_byte_for_byte(tmp_path):
    body = ('[wind]\ninitial = "air"\nspeed = { dist = "uniform", low = 0.0, high = 3.0 }\n'
            'from = { dist = "uniform", low = 0.0, high = 6.283185307179586 }\n')
    direct, native = _both(tmp_path, _file(tmp_path, body, 6))
    table = (direct / "table.csv").read_bytes()
    assert table == (native / "table.csv").read_bytes()
    assert _rows(direct) == _rows(native)
    rows = _rows(native)
    assert len(rows) == 6 and sum(r["status"] == "complete" for r in rows) >= 4
    assert json.loads((native / "campaign.json").read_text())["identity"]["runner"] == "native"


def test_plant_scaling_and_effectiveness_equal_too(tmp_path):
    body = ('[dispersions]\n"duration" = 30.0\n'
            '"system.scheme" = { dist = "grid", values = ["gauss-seidel", "jacobi"] }\n'
            "[plant_scaling]\nmass = { dist = \"uniform\", low = 0.9, high = 1.1 }\n"
            's_zz = { dist = "uniform", low = 0.8, high = 1.2 }\n')
    direct, native = _both(tmp_path / "a", _file(tmp_path, body, 4))
    assert (direct / "table.csv").read_bytes() == (native / "table.csv").read_bytes()
    eff = body + 'elevator_effectiveness = { dist = "choice", values = [0.8, 1.2] }\n'
    path = _file(tmp_path, eff, 2, "e.toml")
    assert "control effectiveness" in load_campaign(path, runner="native").runner_label()
    direct, native = _both(tmp_path / "b", path)
    assert (direct / "table.csv").read_bytes() == (native / "table.csv").read_bytes()


def test_the_plan_flies_native_where_every_role_has_a_native_build():
    sc = load_scenario(RECT, check_fmus=False)
    p = plan(sc)
    assert p.fmus is not None and set(p.fmus) == {"plant", "controller", "supervisor"}
    turb = load_scenario(ROOT / "scenarios" / "rectangle_turbulence_light.toml",
                         check_fmus=False)
    p = plan(turb)  # the environment has no native C: in process, said so
    assert p.fmus is None and "environment" in p.why


@pytest.mark.parametrize("name", ["nominal", "mass x1.1", "s_zz x0.8", "thrust x0.8",
                                  "delay +1"])
def test_robustness_cases_fly_the_same_native_and_in_process(name):
    """The robustness matrix's native runner (the default; effectiveness and extra delay
    stay in process) gives the direct runner's flight: status, reason, waypoints, metrics."""
    from dataclasses import replace

    from mavigc.mission.robustness import PERTURBATIONS, Case, fly

    pert = next(p for p in PERTURBATIONS if p.name == name)
    case = Case("rectangle", "jacobi", pert, str(RECT))
    assert case.runner == "native"
    native, direct = fly(case), fly(replace(case, runner="direct"))
    assert native == direct and native.status == "complete"
