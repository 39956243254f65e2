"""docs/develop.md's worked example holds: adding an output touches two files only.

docs/examples/add_output.patch (generated from EDITS here; MAV_IGC_REGENERATE=1)
adds `speed` = |(u, v, w)| [m/s] to the plant by editing
src/mavigc/components/plant/interface.py (the declaration) and
src/mavigc/components/plant/stepper.py (the stepper) and nothing else. Applied to a copy of
the sources: the FMU built from the copy has the new output
(modelDescription, fmpy validate clean through the build), the FMU master records it as
`plant.speed` in a mission with the real supervisor and controller, and, in a process on the
copied sources, the role, the README table and the in-process executor have it too.
Reference: the identity speed = sqrt(u^2 + v^2 + w^2) on the recorded u, v, w.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from regen import regenerating

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[1]


#: the worked example: (file, anchor, replacement); the anchor must occur once
EDITS = (
    ("src/mavigc/components/plant/interface.py",
     '             nominal=PAPER_TRIM["airspeed"]),\n',
     '             nominal=PAPER_TRIM["airspeed"]),\n'
     '        real("speed", "output", "m/s", "speed relative to NED, |(u, v, w)|",\n'
     '             PAPER_TRIM["airspeed"]),\n'),
    ("src/mavigc/components/plant/stepper.py",
     "    return _new(_Outputs, _STATE_OUT(x) + (va, alpha, beta,",
     "    speed = math.sqrt(x[_U] ** 2 + x[_V] ** 2 + x[_W] ** 2)\n"
     "    return _new(_Outputs, _STATE_OUT(x) + (va, speed, alpha, beta,"),
)
PATCH = ROOT / "docs" / "examples" / "add_output.patch"


def _patch_text() -> str:
    """The unified diff of EDITS against the current sources (what the doc shows)."""
    import difflib

    out = []
    for rel, anchor, new in EDITS:
        old = (ROOT / rel).read_text()
        assert old.count(anchor) == 1, (f"{rel}: the worked example's anchor is gone or "
                                        f"ambiguous; update EDITS in {__file__}")
        out += difflib.unified_diff(old.splitlines(True),
                                    old.replace(anchor, new).splitlines(True),
                                    f"a/{rel}", f"b/{rel}")
    return "".join(out)


def test_the_documented_patch_is_the_worked_example():
    text = _patch_text()
    if regenerating():
        PATCH.write_text(text)
        return
    assert PATCH.read_text() == text, ("docs/examples/add_output.patch is not the worked "
                                       "example on the current sources; "
                                       "MAV_IGC_REGENERATE=1 rewrites it")


@pytest.fixture(scope="module")
def patched_src(tmp_path_factory) -> Path:
    tree = tmp_path_factory.mktemp("worked_example")
    shutil.copytree(ROOT / "src", tree / "src", ignore=shutil.ignore_patterns("__pycache__"))
    assert {rel for rel, _a, _n in EDITS} == {"src/mavigc/components/plant/interface.py",
                                              "src/mavigc/components/plant/stepper.py"}
    for rel, anchor, new in EDITS:
        path = tree / rel
        path.write_text(path.read_text().replace(anchor, new))
    return tree / "src"


def test_fmu_built_from_the_patched_sources_records_the_new_output(patched_src, built_fmus,
                                                                 tmp_path):
    from mavigc.cosim.engine import run_system
    from mavigc.mission.buildcli import SPECS
    from mavigc.mission.scenario import build_system, load_scenario

    plant = built_fmus(replace(SPECS["MavPlant"], source_roots=(patched_src,)))
    text = (ROOT / "scenarios" / "rectangle.toml").read_text().replace(
        "[plant.parameters]", f'[plant]\nfmu = "{plant}"\n\n[plant.parameters]')
    text = text.replace("duration = ", "duration = 4.0  # was ", 1)
    text = text.replace("[supervisor]\n",
                        f'[supervisor]\nfmu = "{built_fmus("WaypointSupervisor")}"\n')
    text += f'\n[controller]\nfmu = "{built_fmus("IgcController")}"\n'
    path = tmp_path / "rectangle.toml"
    path.write_text(text)
    r = run_system(*build_system(load_scenario(path)))
    speed = r.signal("plant.speed")
    u, v, w = (r.signal(f"plant.{c}") for c in "uvw")
    np.testing.assert_allclose(speed, np.sqrt(u**2 + v**2 + w**2), rtol=1e-15, atol=0)
    assert len(speed) == 201 and r.units[r.columns.index("plant.speed")] == "m/s"


def test_role_table_and_direct_loop_follow_in_the_patched_tree(patched_src):
    code = (
        "from mavigc.mission.roles import ROLES\n"
        "from mavigc.components.plant.interface import DECLARATION\n"
        "from mavigc.mission.run import run_direct\n"
        "assert 'speed' in ROLES['plant'].variables\n"
        "assert '| `speed` | output | Real | m/s |' in DECLARATION.markdown_table()\n"
        f"r = run_direct({str(ROOT / 'scenarios' / 'straight.toml')!r}, duration=1.0).result\n"
        "print(r.columns.index('plant.speed'), r.signal('plant.speed')[-1])\n")
    out = subprocess.run([sys.executable, "-c", code], env={"PYTHONPATH": str(patched_src),
                         "PATH": "/usr/bin:/bin"}, capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr
    index, value = out.stdout.split()
    assert int(index) == 15 and 7.0 < float(value) < 9.0
