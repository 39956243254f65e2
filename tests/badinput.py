"""Helpers of the bad-input corpus (tests/test_bad_input*.py, issue 12).

Every case runs a command in a sandbox: inputs in ``in/``, the working directory ``work/``
(empty, so a default ``results/`` would show) and a fresh TMPDIR ``tmp/`` (so an extracted
FMU or a temporary sibling left behind would show). `Sandbox.assert_clean` then checks that
nothing but the inputs is on disk.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STRAIGHT = (ROOT / "scenarios" / "straight.toml").read_text()
MAV = [sys.executable, "-m", "mavigc.mission.cli"]
LONG_NAME = "n" * 300  # longer than any Linux file system allows for one name (255 bytes)


def scenario_text(**changes) -> str:
    """scenarios/straight.toml with top-level lines `key = ...` replaced (value as TOML
    text) or appended, e.g. duration="1e12"."""
    text = STRAIGHT
    for key, value in changes.items():
        pattern = rf"^{re.escape(key)} = .*$"
        if re.search(pattern, text, flags=re.M):
            text = re.sub(pattern, f"{key} = {value}", text, count=1, flags=re.M)
        else:
            text = f"{key} = {value}\n" + text
    return text


def long_scenario_text(duration: float = 3600.0, fmus: dict | None = None) -> str:
    """A mission that flies `duration` s (collinear waypoints 116.6 m apart, 30 km of
    them), no plots: long enough to be interrupted in the middle."""
    wps = ", ".join(f"[{100.0 * i}, {60.0 * i}]" for i in range(1, 260))
    text = re.sub(r"waypoints = \[.*?\n\]", f"waypoints = [{wps}]", STRAIGHT, flags=re.S)
    text = re.sub(r"^duration = .*$", f"duration = {duration}", text, count=1, flags=re.M)
    text = text.replace("plots = true", "plots = false")
    return with_fmus(text, fmus or {})


def with_fmus(text: str, fmus: dict) -> str:
    """`text` with `[role] fmu = path` for each role -> path."""
    for role, path in fmus.items():
        text = text.replace(f"\n[{role}]\n", f"\n[{role}]\nfmu = '{path}'\n", 1)
    return text


class Sandbox:
    def __init__(self, tmp_path: Path, monkeypatch=None):
        self.root = tmp_path
        self.inp = tmp_path / "in"
        self.work = tmp_path / "work"
        self.tmp = tmp_path / "tmp"
        for d in (self.inp, self.work, self.tmp):
            d.mkdir()
        if monkeypatch is not None:  # in process: cwd, TMPDIR and tempfile's cached dir
            monkeypatch.chdir(self.work)
            monkeypatch.setenv("TMPDIR", str(self.tmp))
            monkeypatch.setattr(tempfile, "tempdir", str(self.tmp))
        self._inputs: set[str] | None = None

    def file(self, name: str, content: str | bytes) -> Path:
        p = self.inp / name
        p.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, bytes):
            p.write_bytes(content)
        else:
            p.write_text(content, encoding="utf-8")
        return p

    def folder(self, name: str) -> Path:
        p = self.inp / name
        p.mkdir(parents=True)
        return p

    def snapshot(self) -> None:
        """Remember the inputs: `assert_clean` compares with them."""
        self._inputs = self._tree(self.inp)

    @staticmethod
    def _tree(root: Path) -> set[str]:
        return {str(p.relative_to(root)) for p in root.rglob("*")}

    def env(self) -> dict:
        return {**os.environ, "TMPDIR": str(self.tmp)}

    def assert_clean(self, *outputs: Path) -> None:
        """No result folder, nothing in the working folder or TMPDIR, the inputs as they
        were, none of `outputs` exists."""
        left = sorted(self.work.iterdir())
        assert left == [], f"left in the working folder: {left}"
        assert sorted(self.tmp.iterdir()) == [], f"left in TMPDIR: {list(self.tmp.iterdir())}"
        if self._inputs is not None:
            assert self._tree(self.inp) == self._inputs, "the inputs changed"
        for o in outputs:
            assert not os.path.lexists(o), f"{o} was written"
        assert sorted(p.name for p in self.root.iterdir() if p.name != "site") == [
            "in", "tmp", "work"]


def in_process(argv: list[str], capsys) -> tuple[int, list[str], str]:
    """`mission.cli.main(argv)`: (exit code, stderr lines, stdout); a usage error's
    SystemExit gives its code."""
    from mavigc.mission.cli import main

    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:
        code = exc.code
    cap = capsys.readouterr()
    return code, cap.err.strip().splitlines(), cap.out


def subprocess_run(argv: list[str], box: Sandbox,
                   timeout: float = 900) -> tuple[int, list[str], str]:
    """`python -m mavigc.mission.cli argv` in the sandbox (cwd work/, TMPDIR tmp/)."""
    p = subprocess.run([*MAV, *map(str, argv)], cwd=box.work, env=box.env(), capture_output=True,
                       text=True, timeout=timeout)
    return p.returncode, p.stderr.strip().splitlines(), p.stdout


def one_line(err: list[str], *fragments: str) -> str:
    """The one stderr line, with every fragment in it and no traceback."""
    assert len(err) == 1, "expected one line on stderr, got:\n" + "\n".join(err)
    line = err[0]
    assert "Traceback" not in line
    for f in fragments:
        assert f in line, f"{f!r} not in {line!r}"
    return line


def assert_component_rejects(box: Sandbox, capsys, text: str, role: str, key: str,
                             *fragments: str, monkeypatch=None) -> None:
    """`mav-igc run` (in process, through the FMUs, not quiet) of scenario `text`: exit 2,
    one stderr line "<scenario>: key '<key>': ..." with `fragments` (the component's own
    check, run before anything starts: `mission.precheck`), nothing left on disk. With
    `monkeypatch`, also with that check off: the FMU refuses it at initialisation, and the
    line still names the key (and the component), not the exception class."""
    path = box.file("s.toml", text)
    box.snapshot()
    out = box.root / "out"
    code, err, _ = in_process(["run", path, "--out", out], capsys)
    assert code == 2
    line = one_line(err, f"{path}: key '{key}': ", *fragments)
    assert "Error:" not in line.split(": key ", 1)[1], line
    box.assert_clean(out)
    if monkeypatch is None:
        return
    import mavigc.mission.precheck

    monkeypatch.setattr(mavigc.mission.precheck, "check_parameters", lambda *a: None)
    code, err, _ = in_process(["run", path, "--quiet", "--out", out], capsys)
    assert code == 2
    one_line(err, f"{path}: key '{key}': component '{role}' refused it: ", *fragments)
    box.assert_clean(out)


# The process signals itself at its n-th read of the executors' interrupt flag
# (cosim.interrupt.PENDING: read once a tick by the Python loops, once a chunk of ticks by
# the C loop), then again at each later count listed: a signal "in the middle of the run"
# whatever the machine's load, where a signal sent "0.5 s after the start" found runs that
# had not taken a step (issue 22).
_SIGNAL_AT_TICK = """
import os, signal
import mavigc.cosim.interrupt as _interrupt
_plan = [tuple(map(int, p.split(":"))) for p in os.environ["MAV_TEST_SIGNAL_AT_TICK"].split(",")]


class _Counting(list):
    reads = 0

    def __getitem__(self, i):
        _Counting.reads += 1
        for n, sig in _plan:
            if _Counting.reads == n:
                os.kill(os.getpid(), sig)
        return list.__getitem__(self, i)


_interrupt.PENDING = _Counting(_interrupt.PENDING)
"""


def signal_at_tick_env(box: Sandbox, *plan: tuple[int, int]) -> dict:
    """The environment of a process that signals itself: plan = (n-th read, signal), ..."""
    site = box.root / "site"
    site.mkdir(exist_ok=True)
    (site / "sitecustomize.py").write_text(_SIGNAL_AT_TICK)
    env = box.env()
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(site), env.get("PYTHONPATH")) if p)
    env["MAV_TEST_SIGNAL_AT_TICK"] = ",".join(f"{n}:{int(s)}" for n, s in plan)
    return env


def start(argv: list[str], box: Sandbox, env: dict | None = None) -> subprocess.Popen:
    """`python -m mavigc.mission.cli argv` in the background, SIGINT not ignored (a shell's
    background job, `make test &`, would hand it down ignored)."""
    return subprocess.Popen([*MAV, *map(str, argv)], cwd=box.work, env=env or box.env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def wait_for(predicate, timeout: float = 900.0, what: str = "") -> None:
    """Wait until predicate() holds; the deadline only turns a hang into a failure (no
    test depends on how long something takes, issue 22)."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)
