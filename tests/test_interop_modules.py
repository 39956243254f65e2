"""Different FMUs in one process: our FMUs are immune to the shared `sys.modules`.

All pythonfmu FMUs in a process share one interpreter, so a module name seen first wins
for everybody (two FMUs that each ship `plant/` would silently share the first one's).
mavigc.fmi's builder vendors every FMU's packages under a name unique per FMU and per build
(src/mavigc/fmi/README.md). This test loads, in one fresh interpreter, the plant, the
supervisor and two builds of the controller that differ only in their built-in gain
(the second build's `igc_gain.json` has F scaled), in both load orders, steps them
interleaved, and checks that each produces exactly the samples it produces alone in its
own process. Both controller builds vendor a `plant` package too, as does the plant FMU.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import sys
import zipfile
from pathlib import Path

import pytest

from test_conformance import DRIVES, SLAVE_MODULE, SRC, assert_rows_equal, clean_env, run_driver

STEPS = 100
GAIN_SCALES = (0.8, 0.9, 1.1, 1.2)  # the first that still stabilises the design model is used

pytestmark = pytest.mark.integration


def _scaled_gain_tree(root: Path) -> tuple[Path, float]:
    """A copy of the controller's sources with F scaled in the built-in gain file its FMU
    loads (`igc.law.load_law_params`)."""
    from mavigc.components.igc.gains import default_gain_path, load_gain_file

    for pkg in ("mavigc/components/igc", "mavigc/components/plant", "mavigc/fmi"):
        shutil.copytree(SRC / pkg, root / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    for init in ("mavigc/__init__.py", "mavigc/components/__init__.py"):
        shutil.copy(SRC / init, root / init)
    gain = root / "mavigc/components/igc" / "data" / default_gain_path("igc").name
    doc = json.loads(gain.read_text())
    original = [row[:] for row in doc["F"]]
    for scale in GAIN_SCALES:
        doc["F"] = [[scale * x for x in row] for row in original]
        gain.write_text(json.dumps(doc, indent=1))
        try:
            load_gain_file(gain)  # the FMU refuses a gain that does not stabilise its model
        except Exception:  # noqa: BLE001 - try the next scale
            continue
        return root, scale
    pytest.fail(f"no scale in {GAIN_SCALES} keeps the gain file valid")


def _vendor(fmu: Path) -> str:
    with zipfile.ZipFile(fmu) as zf:
        return zf.read("resources/slavemodule.txt").decode().strip()


def test_plant_supervisor_and_two_controller_builds_in_one_process(built_fmus, tmp_path):
    if not SLAVE_MODULE["IgcController"].is_file():
        pytest.skip("controller FMU not built yet")
    from mavigc.mission.buildcli import SPECS

    tree, scale = _scaled_gain_tree(tmp_path / "src_b")
    spec_b = dataclasses.replace(SPECS["IgcController"], source_roots=(tree,))
    fmus = {"plant": built_fmus("MavPlant"), "supervisor": built_fmus("WaypointSupervisor"),
            "ctrl_a": built_fmus("IgcController"), "ctrl_b": built_fmus(spec_b)}
    vendors = {r: _vendor(p) for r, p in fmus.items()}
    assert len(set(vendors.values())) == 4, vendors  # unique per FMU and per build
    kind = {"plant": "MavPlant", "supervisor": "WaypointSupervisor",
            "ctrl_a": "IgcController", "ctrl_b": "IgcController"}

    def run(role):
        return {"fmu": str(fmus[role]), "instance": role, "drive": DRIVES[kind[role]],
                "steps": STEPS}

    env = clean_env()
    alone = {}
    for role in fmus:  # each FMU alone in its own, fresh process
        (tmp_path / f"alone_{role}").mkdir()
        out = run_driver(sys.executable, {"runs": [run(role)]}, tmp_path / f"alone_{role}", env)
        assert out["runs"][0]["error"] == "", out["runs"][0]
        alone[role] = out["runs"][0]["rows"]
    # the two builds really differ (so the check below can tell them apart)
    assert alone["ctrl_a"] != alone["ctrl_b"], "the scaled gain did not change the outputs"

    for order in (["plant", "supervisor", "ctrl_a", "ctrl_b"],
                  ["ctrl_b", "ctrl_a", "supervisor", "plant"]):
        folder = tmp_path / ("together_" + "_".join(order))
        folder.mkdir()
        out = run_driver(sys.executable, {"runs": [run(r) for r in order], "interleave": True},
                         folder, env)
        for role, res in zip(order, out["runs"], strict=True):
            assert res["error"] == "", (role, res)
            assert_rows_equal(alone[role], res["rows"],
                              f"{role} ({vendors[role]}) beside the others, order {order}")
    print(f"controller build B: F scaled by {scale}; vendors {vendors}")
