"""The paper's two missions flown end to end through the three built FMUs and our master.

References: the paper's section V (straight line; 100 m x 200 m rectangle: every waypoint
reached), the stall speed of its table 1 (6 m/s), the 20 m altitude hold. Also a component
swap: the controller role filled by a second build with other gains.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from mavigc.mission.cli import main
from mavigc.mission.reproduction import load_run

pytestmark = pytest.mark.integration

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def _scenario_with(tmp_path: Path, name: str, fmus: dict[str, Path]) -> Path:
    """A copy of scenarios/<name>.toml whose roles use the given FMU files."""
    text = (SCENARIOS / f"{name}.toml").read_text()
    for role, fmu in fmus.items():
        line = f'fmu = "{fmu}"\n'
        if re.search(rf"^\[{role}\]\n", text, flags=re.M):
            text = re.sub(rf"^\[{role}\]\n", f"[{role}]\n{line}", text, count=1, flags=re.M)
        else:
            text += f"\n[{role}]\n{line}"
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("name", ["straight", "rectangle"])
def test_paper_mission_through_the_fmus(name, fmus, tmp_path):
    out = tmp_path / "out"
    assert main(["run", str(_scenario_with(tmp_path, name, fmus)), "--out", str(out),
                 "--quiet"]) == 0
    summary, ts = load_run(out)
    assert summary["status"] == "complete"
    assert [w["status"] for w in summary["waypoints"]] == ["reached"] * len(summary["waypoints"])
    m = summary["metrics"]
    assert m["airspeed_min"] > 6.0  # paper table 1 stall speed
    assert 15.0 < m["altitude_min"] and m["altitude_max"] < 25.0  # 20 m altitude hold
    for png in ("xy", "miss_rho", "states", "inputs", "altitude"):
        assert (out / f"{png}.png").stat().st_size > 10_000
    # the roll-hold phase at the start (first waypoint off the line of sight: straight)
    if name == "straight":
        assert ts["supervisor.mode"][0] == 1 and 0.5 < m["roll_hold_time_s"]


def test_controller_swapped_for_a_second_build_with_other_gains(fmus, built_fmus, tmp_path):
    """Same scenario, the controller role filled by another build (F scaled): the swap is
    accepted (same interface), the other gains are really used, and the line is still flown."""
    import dataclasses

    from mavigc.mission.buildcli import SPECS
    from test_interop_modules import _scaled_gain_tree

    tree, scale = _scaled_gain_tree(tmp_path / "src_b")
    fmu_b = built_fmus(dataclasses.replace(SPECS["IgcController"], source_roots=(tree,)))
    runs = {}
    for tag, ctrl in (("a", fmus["controller"]), ("b", fmu_b)):
        out = tmp_path / f"out_{tag}"
        code = main(["run", str(_scenario_with(tmp_path, "straight", {**fmus, "controller": ctrl})),
                     "--out", str(out), "--quiet"])
        runs[tag] = (code, *load_run(out))
    (code_a, _, ts_a), (code_b, sum_b, ts_b) = runs["a"], runs["b"]
    assert code_a == 0
    n = min(len(ts_a["time"]), len(ts_b["time"]))
    diff = np.max(np.abs(ts_a["controller.rudder_cmd"][:n] - ts_b["controller.rudder_cmd"][:n]))
    assert diff > 1e-4, f"gain scale {scale}: the second build's commands equal the first's"
    assert code_b == 0 and sum_b["status"] == "complete", json.dumps(sum_b["waypoints"])


def test_parameter_rejected_at_initialization_is_bad_input(fmus, tmp_path):
    """A scenario value an FMU refuses at initialization (here an unknown reach_check) is bad
    input: exit 2, one line naming the component and the value, no result folder. Run in a
    subprocess: after an fmi2Fatal, pythonfmu 0.7.0 crashes at interpreter exit, which the
    `mav-igc` executable sidesteps (mission.cli.console_main) but pytest's process would not."""
    import subprocess
    import sys

    scen = _scenario_with(tmp_path, "straight", fmus)
    scen.write_text(scen.read_text().replace('reach_check = "any"', 'reach_check = "all"'))
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "mavigc.mission.cli", "run", str(scen), "--out",
                        str(out), "--quiet"], capture_output=True, text=True, timeout=900)
    assert p.returncode == 2, p.stderr
    errors = [ln for ln in p.stderr.splitlines() if "error" in ln.lower()]
    assert errors == [errors[-1]] and "supervisor" in errors[-1] and "'all'" in errors[-1], \
        p.stderr
    assert "Traceback" not in p.stderr
    assert not out.exists()


def test_run_refuses_an_out_folder_with_other_files(fmus, tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    assert main(["run", str(_scenario_with(tmp_path, "straight", fmus)), "--out", str(mine),
                 "--quiet"]) == 2
    assert (mine / "notes.txt").read_text() == "keep me"
