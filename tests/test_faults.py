"""Faults of issue 22, each reproduced, then held: signals while a command starts, a lock on
every output folder, an FMU that changes under us, a full disk, stale helper folders.

No test waits on wall time: each waits on a condition (a file, a line, a process gone);
the deadlines of `wait_for` only turn a hang into a failure.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from badinput import MAV, ROOT, long_scenario_text, one_line, scenario_text, wait_for

EXE = [str(Path(sys.executable).with_name("mav-igc"))]

# A signal sent to itself by the process when it imports module X: deterministic, whatever
# the machine's load (a signal "0.1 s after the start" lands anywhere).
_SIGNAL_AT_IMPORT = """
import os, sys
_target, _sig = os.environ["MAV_TEST_SIGNAL_AT"].split(":")


class _SignalAtImport:
    def find_spec(self, name, path=None, target=None):
        if name == _target:
            sys.meta_path.remove(self)
            os.kill(os.getpid(), int(_sig))
        return None


sys.meta_path.insert(0, _SignalAtImport())
"""


def _signal_site(tmp_path: Path) -> Path:
    site = tmp_path / "site"
    site.mkdir(exist_ok=True)
    (site / "sitecustomize.py").write_text(_SIGNAL_AT_IMPORT)
    return site


@pytest.mark.parametrize("cmd", [EXE, MAV], ids=["mav-igc", "python-m"])
@pytest.mark.parametrize("module", ["argparse", "mavigc.mission.runcli", "mavigc.mission.run"])
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_while_the_command_starts_is_one_line_and_128_plus_it(tmp_path, cmd, module,
                                                                       sig):
    """Ctrl-C while `mav-igc run` imports (argparse: the command line module;
    mission.runcli: the sub-commands; mission.run: the run's own imports) used to be a
    38-line KeyboardInterrupt traceback and exit 1; SIGTERM killed it with no message.
    Now: exit 130 / 143 and one line, nothing written."""
    if cmd is EXE and not Path(EXE[0]).is_file():
        pytest.skip("no mav-igc executable beside this Python")
    site = _signal_site(tmp_path)
    env = {**os.environ, "MAV_TEST_SIGNAL_AT": f"{module}:{int(sig)}",
           "PYTHONPATH": os.pathsep.join(p for p in (str(site), os.environ.get("PYTHONPATH"))
                                         if p)}
    out = tmp_path / "out"
    p = subprocess.run([*cmd, "run", str(ROOT / "scenarios" / "straight.toml"), "--direct",
                        "--out", str(out)], cwd=tmp_path, env=env, capture_output=True,
                       text=True, timeout=900,
                       preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert p.returncode == 128 + sig, p.stderr
    one_line(p.stderr.strip().splitlines(), f"interrupted by {signal.Signals(sig).name}")
    assert not out.exists()
