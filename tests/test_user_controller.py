"""A user's own controller in the controller role (issue 19): the role contract.

Reference: docs/components.md (the contract, generated from mission.roles) and
docs/examples/my_controller (a controller in plain pythonfmu 0.7, no mav-igc import).
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "docs" / "examples" / "my_controller"


def _documented(what: str) -> list[str]:
    """The command the example's docstring gives for `what` ("Build" or "Fly")."""
    text = (EXAMPLE / "my_controller.py").read_text(encoding="utf-8")
    line = re.search(rf"^{what}[^:]*:\s*(.+)$", text, re.M)
    assert line, f"my_controller.py documents no '{what}' command"
    return line[1].split()


def test_the_example_imports_nothing_of_ours():
    text = (EXAMPLE / "my_controller.py").read_text(encoding="utf-8")
    assert not re.search(r"^\s*(from|import)\s+mavigc", text, re.M)
    assert _documented("Build")[:2] == ["pythonfmu", "build"]


@pytest.fixture(scope="module")
def example(tmp_path_factory, built_fmus):
    """A folder laid out like a checkout: the example, our FMUs in fmus/, and the
    example's FMU built there by the documented command."""
    work = tmp_path_factory.mktemp("user")
    shutil.copytree(EXAMPLE, work / "docs" / "examples" / "my_controller")
    (work / "fmus").mkdir()
    for name in ("MavPlant", "WaypointSupervisor"):
        shutil.copy(built_fmus(name), work / "fmus" / f"{name}.fmu")
    cmd = _documented("Build")
    exe = Path(sys.executable).with_name(cmd[0])
    subprocess.run([str(exe), *cmd[1:]], cwd=work, check=True, capture_output=True)
    assert (work / "fmus" / "MyController.fmu").is_file()
    return work


@pytest.mark.integration
def test_the_example_controller_flies_the_rectangle(example):
    """Built with the documented command, flown with the documented `mav-igc run`: the
    rectangle completes, with one warning line for the units pythonfmu cannot declare."""
    cmd = _documented("Fly")
    assert cmd[:2] == ["mav-igc", "run"]
    p = subprocess.run([sys.executable, "-m", "mavigc.mission.cli", *cmd[1:], "--out",
                        str(example / "out"), "--no-plots"], cwd=example,
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "COMPLETE" in p.stdout and "7 of 7 waypoints reached" in p.stdout
    warnings = [ln for ln in p.stderr.splitlines() if ln.startswith("warning:")]
    assert len(warnings) == 1 and "MyController.fmu (controller) declares no unit" in \
        warnings[0]


@pytest.mark.integration
def test_a_plain_controller_passes_the_role_check_with_warnings(example):
    """No units, none of the IGC's inputs beyond what it reads, no gain_file: it fits the
    controller role (mission.roles.check_role raises nothing)."""
    from mavigc.cosim.system import read_interface
    from mavigc.mission.roles import ROLES, check_role, interface_diff

    itf = read_interface(example / "fmus" / "MyController.fmu")
    assert "gain_file" not in itf.variables and "mode" not in itf.variables
    assert interface_diff(itf, ROLES["controller"]) == []
    check_role(itf, ROLES["controller"])


@pytest.mark.integration
def test_a_wrong_controller_gets_one_line_per_difference(example, tmp_path):
    """A controller without rudder_cmd and with an output named like an input: the
    error lists each difference on its own line under a one-line headline."""
    src = (example / "docs/examples/my_controller/my_controller.py").read_text()
    bad = src.replace('for name in ("elevator", "rudder", "thrust"):',
                      'for name in ("elevator", "thrust"):').replace(
        "class MyController(", "class WrongController(").replace(
        "self.elevator_cmd, self.rudder_cmd, self.thrust_cmd = elevator, rudder, thrust",
        "self.elevator_cmd, self.thrust_cmd = elevator, thrust")
    bad = bad.replace('self.register_variable(Real(name, causality=Fmi2Causality.input))',
                      'self.register_variable(Real(name, causality=Fmi2Causality.input '
                      'if name != "q" else Fmi2Causality.output))')
    script = tmp_path / "wrong_controller.py"
    script.write_text(bad)
    exe = Path(sys.executable).with_name("pythonfmu")
    subprocess.run([str(exe), "build", "-f", str(script), "-d", str(tmp_path)], check=True,
                   capture_output=True)
    scen = tmp_path / "s.toml"
    scen.write_text((example / "docs/examples/my_controller/rectangle.toml").read_text()
                    .replace('fmu = "fmus/MyController.fmu"',
                             f'fmu = "{tmp_path / "WrongController.fmu"}"'))
    p = subprocess.run([sys.executable, "-m", "mavigc.mission.cli", "run", str(scen),
                        "--out", str(tmp_path / "out")], cwd=example, capture_output=True,
                       text=True)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert "does not fit role 'controller' (2 difference(s)):" in lines[0]
    assert sorted(ln.strip() for ln in lines[1:]) == [
        "- rudder_cmd: missing (role 'controller' must publish it: output Real [rad])",
        "~ q: expected input Real [rad/s], got output Real [-] (causality differ)"]
    assert not (tmp_path / "out").exists()


def test_an_input_nobody_publishes_is_named_with_the_signals_there_are():
    """mission.roles.missing_inputs: an input no registered component publishes."""
    from dataclasses import replace

    from mavigc.cosim.system import Variable, interface_of_declaration
    from mavigc.mission.roles import default_connections, missing_inputs
    from mavigc.registry import default_component

    itfs = {r: interface_of_declaration(default_component(r).declaration)
            for r in ("plant", "controller", "supervisor")}
    c = itfs["controller"]
    extra = Variable("wind_speed_estimate", 999, "Real", "input", "continuous", "exact", "m/s",
                     0.0)
    itfs["controller"] = replace(c, variables={**c.variables, extra.name: extra})
    lines = missing_inputs(itfs, default_connections(itfs))
    assert len(lines) == 1
    assert lines[0].startswith("controller.wind_speed_estimate: no component publishes "
                               "'wind_speed_estimate' (signals: ")
    assert "plant.airspeed" in lines[0] and "supervisor.range" in lines[0]
    # an input only an absent optional role publishes keeps its start value (calm air)
    w = Variable("wind_north", 998, "Real", "input", "continuous", "exact", "m/s", 0.0)
    itfs["controller"] = replace(c, variables={**c.variables, w.name: w})
    assert missing_inputs(itfs, default_connections(itfs)) == []
