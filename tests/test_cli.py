"""The `mav-igc` command line: JSON schemas of `trim` / `modes`, exit codes, lazy imports."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from master.cli import main


def test_trim_json_keys_and_units(capsys):
    assert main(["trim", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    for k in ("airspeed", "alpha", "beta", "theta", "phi", "elevator", "rudder", "thrust",
              "u", "v", "w"):
        assert isinstance(d[k], float), k
    assert d["airspeed"] == pytest.approx(8.0)  # SI: m/s, not km/h or knots
    assert abs(d["alpha"]) < 1.0  # radians, not degrees


def test_modes_json_schema(capsys):
    assert main(["modes", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    for k in ("short_period", "phugoid", "dutch_roll"):
        assert set(d[k]) == {"wn", "zeta", "lateral_share"}, k
    for k in ("roll_subsidence", "spiral"):
        assert set(d[k]) == {"pole", "lateral_share"}, k
    assert set(d["decoupled_spiral"]) == {"pole"}


@pytest.mark.parametrize("argv, fragment", [
    (["trim", "--airspeed", "fast"], "--airspeed must be a number"),
    (["trim", "--airspeed", "nan"], "--airspeed must be finite"),
    (["trim", "--params", "/no/such/file.toml"], "plant data file not found"),
    (["trim", "--airspeed", "-3"], "airspeed must be a positive number"),
])
def test_bad_input_is_one_line_exit_2(argv, fragment):
    p = subprocess.run([sys.executable, "-m", "master.cli", *argv], capture_output=True,
                       text=True)
    assert p.returncode == 2, p.stderr
    assert fragment in p.stderr and "Traceback" not in p.stderr, p.stderr
    assert p.stdout == ""


def test_mission_commands_do_not_import_the_synthesis_stack():
    """A run imports what it needs to fly, not cvxpy (memory target of the benchmarks)."""
    code = ("import sys; from master.cli import _parser; _parser(); import master.run; "
            "print('cvxpy' in sys.modules, 'scipy.optimize' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out[0] == "False", "building the CLI or importing the runner imported cvxpy"
