"""The worked example of docs/develop.md "Adding a component", applied and flown (issue 20).

docs/examples/add_component/simple is a controller component; adding it is one folder
(copied to src/mavigc/components/simple of a copy of the sources) plus one line in
mavigc/registry.py. Then, with nothing else changed: the registry lists it, the controller
role takes it, a scenario selects it (`[controller] component = "simple"`) and flies the
rectangle in process, `mav-igc build --only SimpleController` builds its FMU, which flies
the same rectangle through the FMU master with every signal equal.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "docs" / "examples" / "add_component" / "simple"
REGISTRY_LINE = '    "simple",\n'


@pytest.fixture(scope="module")
def tree(tmp_path_factory):
    """A copy of src/ with the example applied: its folder and the one registry line."""
    root = tmp_path_factory.mktemp("added")
    src = root / "src"
    shutil.copytree(ROOT / "src", src, ignore=shutil.ignore_patterns(
        "__pycache__", "*.egg-info", "_native"))
    shutil.copytree(EXAMPLE, src / "mavigc" / "components" / "simple")
    reg = src / "mavigc" / "registry.py"
    text = reg.read_text()
    anchor = "COMPONENTS: tuple[str, ...] = (\n"
    assert text.count(anchor) == 1
    end = text.index(")\n", text.index(anchor))
    reg.write_text(text[:end] + REGISTRY_LINE + text[end:])
    return root


def _py(tree: Path, code: str, **kw) -> str:
    env = {**os.environ, "PYTHONPATH": str(tree / "src")}
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       env=env, cwd=ROOT, **kw)
    assert p.returncode == 0, p.stderr[-3000:]
    return p.stdout


def test_the_registry_change_is_one_line(tree):
    new = (tree / "src" / "mavigc" / "registry.py").read_text().splitlines()
    old = (ROOT / "src" / "mavigc" / "registry.py").read_text().splitlines()
    assert len(new) == len(old) + 1 and REGISTRY_LINE.rstrip("\n") in new
    assert [ln for ln in new if ln != REGISTRY_LINE.rstrip("\n")] == old


def test_the_added_component_flies_in_process_and_as_its_fmu(tree, built_fmus, tmp_path):
    out = tmp_path / "fmus"
    for name in ("MavPlant", "WaypointSupervisor"):
        out.mkdir(exist_ok=True)
        shutil.copy(built_fmus(name), out / f"{name}.fmu")
    code = f"""
import json, tomllib
from mavigc.registry import components, of_role
from mavigc.mission.roles import ROLES
from mavigc.mission.buildcli import SPECS
from mavigc.fmi.build import build_fmu
from mavigc.mission.run import run_direct
from mavigc.mission.scenario import load_scenario, build_system
from mavigc.cosim.engine import run_system

assert [u.name for u in of_role("controller")][-1] == "simple"
fmu = build_fmu(SPECS["SimpleController"], {str(out)!r})
path = "scenarios/rectangle.toml"
doc = tomllib.loads(open(path).read())
doc["controller"] = {{"component": "simple"}}
direct = run_direct(load_scenario(path, check_fmus=False, data=doc))
doc["controller"] = {{"fmu": str(fmu)}}
doc["plant"]["fmu"] = {str(out / "MavPlant.fmu")!r}
doc["supervisor"] = dict(doc["supervisor"], fmu={str(out / "WaypointSupervisor.fmu")!r})
system, options = build_system(load_scenario(path, data=doc))
fmi = run_system(system, options)
same = fmi.columns == direct.result.columns and all(
    (fmi.signal(c) == direct.result.signal(c)).all() for c in fmi.columns)
print(json.dumps({{"status": direct.summary["status"], "fmi": fmi.status, "same": same,
                   "reached": sum(w["status"] == "reached" for w in direct.summary["waypoints"]),
                   "table": components()["simple"].declaration.markdown_table()[:40]}}))
"""
    got = json.loads(_py(tree, code, timeout=900).strip().splitlines()[-1])
    assert got["status"] == "complete" and got["fmi"] == "complete", got
    assert got["reached"] == 7 and got["same"], got
    assert got["table"].startswith("| variable | causality |")
