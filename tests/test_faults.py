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


# ---- one writer per output folder (item 2) ---------------------------------------------

def _popen(argv, cwd, env=None):
    return subprocess.Popen([*MAV, *map(str, argv)], cwd=cwd, env=env or dict(os.environ),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_a_second_run_on_the_same_out_is_refused_while_the_first_writes(box):
    """Two `mav-igc run --out X` used to both exit 0 and say "results in X", one result
    silently replacing the other. Now the second is refused at once, one line naming the
    folder and the first process, exit 2; the first finishes its result."""
    from mavigc.mission.outlock import lock_path

    path = box.file("long.toml", long_scenario_text())
    out = box.root / "out"
    first = _popen(["run", path, "--direct", "--quiet", "--out", out], box.work, box.env())
    try:
        wait_for(lambda: lock_path(out).is_file() or first.poll() is not None,
                 what="the first run's lock")
        second = subprocess.run([*MAV, "run", str(box.file("s.toml", scenario_text())),
                                 "--direct", "--out", str(out)], cwd=box.work, env=box.env(),
                                capture_output=True, text=True, timeout=900)
        assert second.returncode == 2, second.stderr
        line = one_line(second.stderr.strip().splitlines(), f"--out {out}: another mav-igc "
                        "is writing it", f"(pid {first.pid}: ", "choose another --out")
        assert "run" in line and not out.exists()
    finally:
        first.send_signal(signal.SIGTERM)
        _, err = first.communicate(timeout=900)
    assert first.returncode == 143, err
    assert json.loads((out / "summary.json").read_text())["status"] == "interrupted"
    assert not lock_path(out).exists()  # removed by the holder when it ended
    assert sorted(p.name for p in box.root.iterdir()) == ["in", "out", "tmp", "work"]


def test_a_second_resume_of_one_campaign_is_refused(tmp_path):
    """Two `campaign --resume` on one folder used to both run every missing run (110 lines
    in runs.jsonl, 50 indices twice). Now the second is refused, one line, exit 2, and the
    first completes the campaign with one row per run."""
    from test_campaign import _GATE, _campaign, _site

    from mavigc.mission.outlock import lock_path

    path = _campaign(tmp_path, "", runs=6)
    out = tmp_path / "o"
    p = subprocess.run([*MAV, "campaign", str(path), "--out", str(out), "--runs", "2",
                        "--no-plots", "--quiet"], capture_output=True, text=True, cwd=ROOT,
                       timeout=900)
    assert p.returncode == 0, p.stderr
    gate = tmp_path / "go"
    env = {**_site(tmp_path, _GATE), "MAV_TEST_GATE": str(gate), "MAV_TEST_GATE_FROM": "3"}
    first = _popen(["campaign", path, "--out", out, "--resume", "--workers", "1",
                    "--no-plots", "--quiet"], ROOT, env)
    runs = out / "runs.jsonl"
    try:
        wait_for(lambda: len(runs.read_text().splitlines()) >= 3 or first.poll() is not None,
                 what="the first resume's run 2")
        assert lock_path(out).is_file()
        second = subprocess.run([*MAV, "campaign", str(path), "--out", str(out), "--resume",
                                 "--no-plots", "--quiet"], capture_output=True, text=True,
                                cwd=ROOT, timeout=900)
    finally:
        gate.touch()
        _, err = first.communicate(timeout=900)
    assert second.returncode == 2, second.stderr
    one_line(second.stderr.strip().splitlines(), f"--out {out}: another mav-igc is writing "
             "it", f"(pid {first.pid}: ")
    assert first.returncode == 0, err
    lines = runs.read_text().splitlines()
    assert sorted(json.loads(ln)["index"] for ln in lines) == list(range(6))


def test_a_lock_left_by_a_killed_writer_is_taken_over(tmp_path):
    """SIGKILL leaves the lock file but not the lock (the kernel drops a flock with its
    process): the next writer takes it, and removes it when done; the parents a writer
    made for its lock are gone when it ends, if still empty."""
    from mavigc.mission.outlock import OutputBusyError, hold, lock_path

    out = tmp_path / "a" / "b" / "out"
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time; from "
                               "mavigc.mission.outlock import hold\n"
                               f"with hold({str(out)!r}):\n print('held', flush=True)\n "
                               "sys.stdin.read()"], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(OutputBusyError, match=f"pid {holder.pid}"):
            with hold(out):
                pass
    finally:
        holder.kill()
        holder.wait()
    assert lock_path(out).is_file()  # left behind by the SIGKILL
    with hold(out) as lock:
        assert lock == lock_path(out)
    assert not lock_path(out).exists()
    fresh = tmp_path / "c" / "d" / "out"
    with hold(fresh):
        assert lock_path(fresh).is_file()
    assert not (tmp_path / "c").exists()


# ---- an FMU that changes between validation and extraction (item 4) ----------------------

@pytest.mark.integration
def test_an_fmu_cut_to_nothing_after_it_was_checked_is_one_line(fmus, box, capsys,
                                                                 monkeypatch):
    """The plant FMU truncated to 0 bytes after the scenario was checked (a build writing
    it): it was a 27-line traceback ending in zipfile.BadZipFile and an empty temporary
    folder. Now one line naming the scenario, the component and the file, exit 2, nothing
    left in TMPDIR and no result folder."""
    import shutil

    import mavigc.mission.run as run_module
    from badinput import in_process, with_fmus

    plant = box.inp / "MavPlant.fmu"
    shutil.copy(fmus["plant"], plant)
    path = box.file("s.toml", with_fmus(scenario_text(), {**fmus, "plant": plant}))
    real = run_module.build_system

    def build_then_cut(*a, **k):
        built = real(*a, **k)
        plant.write_bytes(b"")  # after the check, before the engine extracts it
        return built

    monkeypatch.setattr(run_module, "build_system", build_then_cut)
    box.snapshot()
    out = box.root / "out"
    code, err, _ = in_process(["run", path, "--quiet", "--out", out], capsys)
    assert code == 2
    one_line(err, f"mav-igc run: error: {path}: component 'plant': FMU {plant} cannot be "
             "extracted (BadZipFile", "did it change")
    assert sorted(box.tmp.iterdir()) == [] and not out.exists()
    assert sorted(box.work.iterdir()) == []


def _helper_folders(tmp: Path) -> list[Path]:
    return [p for p in tmp.iterdir() if p.name.startswith("mav-igc-helper-")]


def test_a_campaign_killed_with_sigkill_leaves_no_helper_folder(box):
    """SIGKILL on the campaign process (nothing of it runs after): its helper used to stay
    with an empty mav-igc-helper-* folder in TMPDIR. Now the helper notices its parent is
    gone, removes its folder and ends."""
    path = box.file("long.toml", long_scenario_text())
    camp = box.file("c.toml", f'name = "c"\nscenarios = ["{path}"]\nruns = 2\nseed = 3\n')
    out = box.root / "out"
    proc = _popen(["campaign", camp, "--out", out, "--workers", "1", "--no-plots", "--quiet"],
                  box.work, box.env())
    try:
        wait_for(lambda: _helper_folders(box.tmp) or proc.poll() is not None,
                 what="the helper's folder")
    finally:
        proc.kill()
        proc.wait()
    assert _helper_folders(box.tmp), "the campaign ended before its helper started"
    wait_for(lambda: not _helper_folders(box.tmp), what="the helper's folder to go")
    assert sorted(box.tmp.iterdir()) == []


def test_stale_helper_folders_of_dead_processes_are_removed(box):
    """What a SIGKILL of helper and parent together leaves (nothing can clean up then) goes
    when the next campaign starts its first helper: the folders named after a process
    that is gone; a live process's folder and an unknown name stay."""
    dead = subprocess.Popen(["true"])
    dead.wait()
    stale = box.tmp / f"mav-igc-helper-{dead.pid}-abc123"
    (stale / "tmpxyz").mkdir(parents=True)
    alive = box.tmp / f"mav-igc-helper-{os.getpid()}-def456"
    alive.mkdir()
    other = box.tmp / "mav-igc-helper-legacy"
    other.mkdir()
    scen = box.file("s.toml", long_scenario_text(duration=1.0))
    camp = box.file("c.toml", f'name = "c"\nscenarios = ["{scen}"]\nruns = 1\nseed = 3\n')
    p = subprocess.run([*MAV, "campaign", str(camp), "--out", str(box.root / "out"),
                        "--workers", "1", "--no-plots", "--quiet"], cwd=box.work,
                       env=box.env(), capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr
    assert sorted(box.tmp.iterdir()) == sorted([alive, other])
