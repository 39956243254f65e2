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

import numpy as np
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
    from mavigc.mission.outlock import lock_path
    from test_campaign import _GATE, _campaign, _site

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


# ---- a full disk (item 5) -----------------------------------------------------------------

def test_a_full_disk_while_a_campaign_records_names_the_file_and_resume(tmp_path):
    """runs.jsonl on a full disk (a link to /dev/full, where every write fails with
    ENOSPC): the campaign said `error: No space left on device`, naming no file, not
    saying that --resume completes it. Now one line with both, exit 1."""
    from test_campaign import _campaign

    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    path = _campaign(tmp_path, "", runs=2)
    out = tmp_path / "o"
    p = subprocess.run([*MAV, "campaign", str(path), "--out", str(out), "--runs", "1",
                        "--no-plots", "--quiet"], capture_output=True, text=True, cwd=ROOT,
                       timeout=900)
    assert p.returncode == 0, p.stderr
    runs = out / "runs.jsonl"
    runs.unlink()
    runs.symlink_to("/dev/full")
    p = subprocess.run([*MAV, "campaign", str(path), "--out", str(out), "--resume",
                        "--no-plots", "--quiet", "--workers", "1"], capture_output=True,
                       text=True, cwd=ROOT, timeout=900)
    assert p.returncode == 1, p.stderr
    one_line(p.stderr.strip().splitlines(), f"mav-igc campaign: error: {runs}: cannot write "
             "(No space left on device)", "make room, then --resume completes it")


def test_plots_that_do_not_fit_fail_the_run_not_a_summary_that_links_them(box, capsys,
                                                                          monkeypatch):
    """The disk fills up while the plots are saved: the run used to exit 0 with a warning
    and a summary.md linking plots that were not there. Now it is a failed write: one line
    naming the plot, exit 1, nothing written."""
    import matplotlib.figure

    from badinput import in_process

    real = matplotlib.figure.Figure.savefig

    def full(self, fname, *a, **k):
        if str(fname).endswith("states.png"):
            raise OSError(28, "No space left on device")
        return real(self, fname, *a, **k)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", full)
    path = box.file("s.toml", scenario_text())
    box.snapshot()
    out = box.root / "out"
    code, err, _ = in_process(["run", path, "--direct", "--quiet", "--out", out], capsys)
    assert code == 1
    one_line(err, f"mav-igc run: error: {out}/states.png: cannot write the result (No space "
             "left on device); nothing was written")
    box.assert_clean(out)


# ---- Ctrl-C while writing (item 10) ---------------------------------------------------------

def test_an_interrupted_run_writes_its_data_without_plots_and_says_so(box):
    """A run with plots, interrupted: the data are written, the plots skipped (they took
    up to 34 s after a Ctrl-C, in silence), and stderr says so and how to stop at once."""
    from badinput import signal_at_tick_env, start

    path = box.file("s.toml", scenario_text())
    out = box.root / "out"
    proc = start(["run", path, "--direct", "--out", out], box,
                 signal_at_tick_env(box, (50, signal.SIGINT)))
    _, err = proc.communicate(timeout=900)
    assert proc.returncode == 130, err
    assert (f"straight: interrupted: writing {out}/ without its plots (Ctrl-C again to stop "
            "now; nothing is then written)") in err.splitlines()
    assert sorted(p.name for p in out.iterdir()) == ["summary.json", "summary.md",
                                                     "timeseries.csv"]
    assert "## Plots" not in (out / "summary.md").read_text()


def test_plots_stopped_half_way_keep_the_data_and_list_only_what_is_there(tmp_path):
    """stop_plots (a signal while plotting) ends the plots after the current one: the
    folder is whole, summary.md links the plots written and only those."""
    from mavigc.mission.results import ResultWriter
    from mavigc.mission.run import run_direct

    run = run_direct(ROOT / "scenarios" / "straight.toml")
    w = ResultWriter(tmp_path / "out")
    made = w.finish(run.result, run.summary, plots=True, stop_plots=lambda: True)
    assert made == ["xy.png"] and w.plots_stopped
    md = (tmp_path / "out" / "summary.md").read_text()
    assert "(xy.png)" in md and "states.png" not in md
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "summary.json", "summary.md", "timeseries.csv", "xy.png"]


# ---- memory: the rows streamed to disk (item 6) ------------------------------------------

def test_a_spooled_run_gives_the_rows_and_summary_of_the_same_run_in_memory(tmp_path,
                                                                            monkeypatch):
    """RunOptions.spool: the rows go to a file in blocks (here 997 rows, so a block ends
    mid-mission); the result read back in blocks is the run in memory, bit for bit, and so
    are its summary and its timeseries.csv (reference: the in-memory run)."""
    from dataclasses import replace

    import mavigc.cosim.direct as direct
    from mavigc.mission.results import summarize, write_csv
    from mavigc.mission.scenario import build_system, load_scenario

    sc = load_scenario(ROOT / "scenarios" / "rectangle.toml", check_fmus=False)
    system, options = build_system(sc, direct=True)
    mem = direct.run_direct(system, options)
    monkeypatch.setattr(direct, "CHUNK_ROWS", 997)
    spooled = direct.run_direct(system, replace(options, spool=str(tmp_path / "rows")))
    assert type(spooled).__name__ == "SpooledRunResult" and spooled.n_rows == mem.n_rows
    assert (tmp_path / "rows").stat().st_size == mem.data.nbytes
    assert np.array_equal(spooled.data, mem.data) and np.array_equal(spooled.time, mem.time)
    assert np.array_equal(spooled.signal("plant.north"), mem.signal("plant.north"))
    a, b = (summarize(r, sc.name, sc.waypoints) for r in (mem, spooled))
    assert {**a, "wall_time_s": 0} == {**b, "wall_time_s": 0}
    write_csv(tmp_path / "a.csv", mem)
    write_csv(tmp_path / "b.csv", spooled)
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()


@pytest.mark.integration
def test_the_fmu_engine_spools_the_same_rows(fmus, tmp_path, monkeypatch):
    """The FMI executor with a spool (blocks of 997 rows): the same rows as in memory."""
    from dataclasses import replace

    import mavigc.cosim.engine as engine
    from badinput import with_fmus
    from mavigc.mission.scenario import build_system, load_scenario

    path = tmp_path / "s.toml"
    path.write_text(with_fmus(scenario_text(), fmus))
    sc = load_scenario(path)
    system, options = build_system(sc)
    mem = engine.run_system(system, options)
    monkeypatch.setattr(engine, "CHUNK_ROWS", 997)
    spooled = engine.run_system(system, replace(options, spool=str(tmp_path / "rows")))
    assert mem.status == spooled.status == "complete" and spooled.n_rows == mem.n_rows > 997
    assert np.array_equal(spooled.data, mem.data)


_PEAK = ("import resource, subprocess, sys\n"
         "code = subprocess.run(sys.argv[1:]).returncode\n"
         "print(code, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")


def _peak_rss_mb(cmd, cwd) -> float:
    """Peak RSS [MB] of `cmd`, measured by a fresh parent whose one child it is."""
    p = subprocess.run([sys.executable, "-c", _PEAK, *map(str, cmd)], cwd=cwd,
                       capture_output=True, text=True, timeout=1800)
    code, kb = p.stdout.split()[-2:]
    assert code in ("0", "1"), p.stderr  # 1: the leg is not flown to its end
    return int(kb) / 1024


@pytest.mark.slow  # a 3600 s flight
def test_peak_memory_does_not_grow_with_the_flight(tmp_path):
    """Peak RSS of `mav-igc run --direct` with its plots, flying and writing, for 600 s and
    3600 s of one straight leg: the rows stream to disk, the summary and the CSV read them
    in blocks and the plots draw at most MAX_ROWS points a line, so the peak is the same
    within a few MB (measured 108 and 112 MB; main 4f493dc before issue 22: 122 and
    262 MB)."""
    import re

    text = re.sub(r"waypoints = \[.*?\n\]", "waypoints = [[30000.0, 0.0]]",
                  scenario_text(), flags=re.S)
    peaks = {}
    for d in (600, 3600):
        f = tmp_path / f"far{d}.toml"
        f.write_text(re.sub(r"^duration = .*$", f"duration = {d}.0", text, count=1,
                            flags=re.M))
        peaks[d] = _peak_rss_mb([*MAV, "run", f, "--direct", "--quiet", "--out",
                                 tmp_path / f"o{d}"], tmp_path)
    assert (tmp_path / "o3600" / "xy.png").is_file()
    assert peaks[3600] - peaks[600] < 15.0, peaks
    assert peaks[3600] < 300.0, peaks


# ---- bad parameters caught before anything starts (item 7) -------------------------------

_BAD_PARAMETERS = {
    # case: (section, line, key, fragment)
    "gps_off_the_grid": ("plant", "gps_period = 0.05", "plant.parameters.gps_period",
                         "is not a whole number of the plant's 0.02 s communication steps"),
    "gps_negative": ("plant", "gps_period = -1.0", "plant.parameters.gps_period",
                     "below its least value 0.0"),
    "substep_zero": ("plant", "substep = 0.0", "plant.parameters.substep",
                     "parameter 'substep' must be a positive number of s, got 0.0"),
    "reach_check": ("supervisor", None, "supervisor.parameters.reach_check",
                    "must be one of ('igc', 'any'), got 'bogus'"),
}


def _bad_parameter_text(case: str, fmus: dict | None = None) -> str:
    from badinput import with_fmus

    section, line, _key, _f = _BAD_PARAMETERS[case]
    text = scenario_text()
    if line is None:
        text = text.replace('reach_check = "any"', 'reach_check = "bogus"')
    else:
        text = text.replace(f"\n[{section}.parameters]\n", f"\n[{section}.parameters]\n{line}\n",
                            1)
    return with_fmus(text, fmus or {})


@pytest.mark.parametrize("case", sorted(_BAD_PARAMETERS))
def test_a_parameter_the_component_refuses_is_one_line_before_anything_starts(case, box,
                                                                              capsys):
    """In process (--direct), not quiet: one stderr line naming the scenario key (no run
    banner before it, no exception class in it), exit 2, no --out folder."""
    from badinput import in_process

    path = box.file("s.toml", _bad_parameter_text(case))
    box.snapshot()
    out = box.root / "new" / "out"
    code, err, _ = in_process(["run", path, "--direct", "--out", out], capsys)
    assert code == 2
    _s, _l, key, fragment = _BAD_PARAMETERS[case]
    line = one_line(err, f"mav-igc run: error: {path}: key '{key}': ", fragment)
    assert "Error:" not in line
    box.assert_clean(out)
    assert not (box.root / "new").exists()


@pytest.mark.integration
@pytest.mark.parametrize("case", sorted(_BAD_PARAMETERS))
def test_the_same_through_the_fmus_before_any_fmu_is_extracted(case, fmus, box, capsys):
    """Through the FMUs these were caught by the FMU at initialisation, after the banner,
    as "component 'plant' rejected its parameters: ParameterError: ..."; gps_period off
    the grid was flown. Now the same one line as in process, nothing extracted."""
    from badinput import in_process

    path = box.file("s.toml", _bad_parameter_text(case, fmus))
    box.snapshot()
    out = box.root / "out"
    code, err, _ = in_process(["run", path, "--out", out], capsys)
    assert code == 2
    _s, _l, key, fragment = _BAD_PARAMETERS[case]
    one_line(err, f"mav-igc run: error: {path}: key '{key}': ", fragment)
    box.assert_clean(out)


def test_a_default_out_name_too_long_names_the_scenario(box, capsys):
    from badinput import in_process

    path = box.file("s.toml", scenario_text(name=f'"{"x" * 250}"'))
    box.snapshot()
    code, err, _ = in_process(["run", path, "--direct", "--quiet"], capsys)
    assert code == 2
    one_line(err, "too long for the file system", "the folder of scenario 'xxx", f"({path}, "
             "key 'name'); give --out or [output] dir")
    box.assert_clean()


# ---- relative FMU paths from a scenario outside the repository (item 11) ------------------

def _outside(tmp_path: Path, fmu_line: str) -> Path:
    text = scenario_text().replace("\n[plant]\n", f"\n[plant]\n{fmu_line}\n", 1)
    p = tmp_path / "elsewhere" / "s.toml"
    p.parent.mkdir()
    p.write_text(text)
    return p


def test_a_scenario_outside_the_repository_finds_the_repository_fmus(tmp_path, monkeypatch):
    """`fmus/native/MavPlant.fmu` in a scenario outside the repository was found only from
    the repository root; now the repository mav-igc runs from is tried too."""
    from mavigc.mission.scenario import install_root, load_scenario

    root = install_root()
    if root is None or not (root / "fmus" / "MavPlant.fmu").is_file():
        pytest.skip("an editable install with fmus/ built (make fmus)")
    monkeypatch.chdir(tmp_path)
    sc = load_scenario(_outside(tmp_path, 'fmu = "fmus/MavPlant.fmu"'))
    assert sc.component("plant").fmu == (root / "fmus" / "MavPlant.fmu").resolve()


def test_the_hint_for_a_missing_fmu_says_where_it_is_or_how_to_build_it(tmp_path,
                                                                        monkeypatch):
    """The hint said `python build_fmus.py --out fmus` even when the FMU existed elsewhere,
    and never --native. Now: the file where it exists, else the build that makes it."""
    from mavigc.mission.errors import ScenarioError
    from mavigc.mission.scenario import load_scenario

    monkeypatch.chdir(tmp_path)
    (tmp_path / "fmus" / "native").mkdir(parents=True)
    (tmp_path / "fmus" / "native" / "Other.fmu").write_bytes(b"x")
    with pytest.raises(ScenarioError, match=r"fmus/native/Other.fmu exists: give that path"):
        load_scenario(_outside(tmp_path, 'fmu = "somewhere/Other.fmu"'))
    (tmp_path / "elsewhere" / "s.toml").unlink()
    (tmp_path / "elsewhere").rmdir()
    with pytest.raises(ScenarioError, match=r"mav-igc build --native --out fmus/native"):
        load_scenario(_outside(tmp_path, 'fmu = "fmus/native/Nowhere.fmu"'))


# ---- what a newcomer trips over (item 12) ---------------------------------------------

_BLOCK = """
import os, sys
_blocked = set(os.environ["MAV_TEST_BLOCK"].split(","))


class _NotInstalled:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in _blocked:
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None


sys.meta_path.insert(0, _NotInstalled())
"""


def _without(tmp_path: Path, *modules: str) -> dict:
    """The environment of a process in which `modules` are not installed."""
    site = tmp_path / "site-block"
    site.mkdir(exist_ok=True)
    (site / "sitecustomize.py").write_text(_BLOCK)
    return {**os.environ, "MAV_TEST_BLOCK": ",".join(modules),
            "PYTHONPATH": os.pathsep.join(p for p in (str(site), os.environ.get("PYTHONPATH"))
                                          if p)}


def test_design_without_the_design_extra_is_one_line_naming_it(tmp_path):
    """`pip install .` (no extras) and `mav-igc design`: was a ModuleNotFoundError
    traceback for cvxpy; now one line naming the extra, exit 1, before any work."""
    out = tmp_path / "g.json"
    p = subprocess.run([*MAV, "design", "--quick", "--out", str(out)], cwd=tmp_path,
                       env=_without(tmp_path, "cvxpy", "clarabel"), capture_output=True,
                       text=True, timeout=900)
    assert p.returncode == 1, p.stderr
    one_line(p.stderr.strip().splitlines(), "mav-igc design: error: mav-igc design needs the "
             "design extra (cvxpy is not installed): pip install 'mav-igc[design]'")
    assert not out.exists()


def test_plots_without_matplotlib_are_one_warning_and_the_data_are_written(tmp_path):
    out = tmp_path / "out"
    p = subprocess.run([*MAV, "run", str(ROOT / "scenarios" / "straight.toml"), "--direct",
                        "--quiet", "--out", str(out)], cwd=tmp_path,
                       env=_without(tmp_path, "matplotlib"), capture_output=True, text=True,
                       timeout=900)
    assert p.returncode == 0, p.stderr
    one_line(p.stderr.strip().splitlines(), "warning: plots skipped: No module named "
             "'matplotlib'", "pip install 'mav-igc[plots]'", "--no-plots skips them")
    assert sorted(x.name for x in out.iterdir()) == ["summary.json", "summary.md",
                                                     "timeseries.csv"]


def test_waypoints_within_r_t_of_the_one_before_are_warned(box, capsys, caplog):
    """Two waypoints closer than r_t were both "reached" at the same instant, silently."""
    import re

    from badinput import in_process

    text = re.sub(r"waypoints = \[.*?\n\]", "waypoints = [[100.0, 0.0], [104.0, 3.0], "
                  "[200.0, 0.0]]", scenario_text(), flags=re.S)
    path = box.file("s.toml", text)
    code, _err, _ = in_process(["run", path, "--direct", "--quiet", "--no-plots", "--out",
                                box.root / "out"], capsys)
    assert code in (0, 1)
    warned = [r.getMessage() for r in caplog.records if r.levelname == "WARNING"]
    one_line(warned, f"{path}: waypoint 1 (104, 3) is 5.0 m from waypoint 0, within "
             "r_t = 10 m", "key 'supervisor.waypoints[1]'")


def test_an_over_damped_mode_is_said_not_zeta_nan():
    from mavigc.mission.designcli import _mode

    text = _mode({"wn": 13.8, "zeta": float("nan"), "pole": -13.8, "poles": [[-13.8, 0.0]]})
    assert "nan" not in text and "over-damped: real pole -13.80 1/s" in text
    assert _mode({"wn": 36.6, "zeta": 0.475}) == "36.6 rad/s zeta 0.475"


def test_campaign_wind_direction_in_degrees_as_the_scenarios(tmp_path):
    """[wind] from_deg (degrees, as a scenario's wind_from_deg) gives the components
    `from` gives in radians; both at once are refused, naming the key."""
    from mavigc.mission.campaign.spec import CampaignError, load_campaign
    from test_campaign import _campaign

    base = '[wind]\ninitial = "air"\nspeed = 2.0\n'
    deg = load_campaign(_campaign(tmp_path, "", name="d.toml", runs=1,
                                  head=base + "from_deg = 270.0\n"))
    rad = load_campaign(_campaign(tmp_path, "", name="r.toml", runs=1,
                                  head=base + "from = 4.71238898038469\n"))
    _, a = deg.scenario_doc(deg.run(0))
    _, b = rad.scenario_doc(rad.run(0))
    assert a == pytest.approx(b, abs=1e-12) and a["plant.parameters.wind_east"] == \
        pytest.approx(2.0)  # from the west: the air moves east
    assert "wind.from_deg" in deg.columns()
    with pytest.raises(CampaignError, match="wind.from_deg"):
        load_campaign(_campaign(tmp_path, "", name="b.toml", runs=1,
                                head=base + "from = 1.0\nfrom_deg = 90.0\n"))


def test_campaign_summary_md_names_the_metrics_with_their_units(tmp_path):
    from test_campaign import _campaign

    out = tmp_path / "o"
    p = subprocess.run([*MAV, "campaign", str(_campaign(tmp_path, "", runs=2)), "--out",
                        str(out), "--no-plots", "--quiet"], capture_output=True, text=True,
                       cwd=ROOT, timeout=900)
    assert p.returncode == 0, p.stderr
    md = (out / "summary.md").read_text()
    assert "| cross-track error, RMS [m] (`cross_track_rms_m`) |" in md
    assert "| airspeed, least [m/s] (`airspeed_min`) |" in md


def test_a_pool_child_of_the_executable_keeps_pythons_signal_handlers(tmp_path):
    """The robustness screen's spawn pool imports the `mav-igc` script again in each child:
    the start-up handler must not go with it (a pool ends its children with SIGTERM, which
    then printed "interrupted by SIGTERM while starting" into `design`'s output)."""
    code = ("import multiprocessing as mp, signal\n"
            "from mavigc.mission.entry import main  # as the mav-igc script: unguarded\n"
            "def handlers(_):\n"
            "    from mavigc.cosim.interrupt import _exit_now\n"
            "    return [signal.getsignal(s) is not _exit_now\n"
            "            for s in (signal.SIGTERM, signal.SIGINT)]\n"
            "if __name__ == '__main__':\n"
            "    with mp.get_context('spawn').Pool(1) as pool:\n"
            "        print(pool.map(handlers, [0]))\n")
    script = tmp_path / "mav-igc-like.py"
    script.write_text(code)
    p = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                       cwd=tmp_path, timeout=900)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "[[True, True]]" and p.stderr == ""


def test_an_interrupted_campaign_writes_its_table_without_plots_and_says_so(tmp_path):
    """Ctrl-C in a campaign with plots: the table and summary are written at once, the
    plots skipped (--resume draws them), and stderr says so and how to stop at once."""
    from test_campaign import _GATE, _campaign, _site

    path = _campaign(tmp_path, "", runs=4)
    out = tmp_path / "o"
    env = {**_site(tmp_path, _GATE), "MAV_TEST_GATE": str(tmp_path / "never"),
           "MAV_TEST_GATE_FROM": "1"}
    proc = subprocess.Popen([*MAV, "campaign", str(path), "--out", str(out), "--workers", "1",
                             "--quiet"], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    runs = out / "runs.jsonl"
    wait_for(lambda: runs.is_file() and len(runs.read_text().splitlines()) >= 1
             or proc.poll() is not None, what="run 0")
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=900)
    assert proc.returncode == 130, err
    lines = err.strip().splitlines()
    assert lines[0] == ("campaign t: interrupted: writing the table and summary without plots "
                        "(Ctrl-C again to stop now; runs.jsonl keeps every finished run, "
                        "--resume completes it and draws them)"), err
    assert not list(out.glob("*.png")) and (out / "table.csv").is_file()
    p = subprocess.run([*MAV, "campaign", str(path), "--out", str(out), "--resume", "--quiet"],
                       capture_output=True, text=True, cwd=ROOT, timeout=900)
    assert p.returncode == 0, p.stderr
    assert (out / "success.png").is_file() or (out / "trajectories.png").is_file()


@pytest.mark.parametrize("argv", [
    ["compare", "--no-suite", "--campaign", "CAMPAIGN"],
    ["campaign", "CAMPAIGN"],
    pytest.param(["export-ssp", "SCENARIO"], marks=pytest.mark.integration),
    ["build", "--only", "WaypointSupervisor"],
    ["design", "--quick"],
], ids=["compare", "campaign", "export-ssp", "build", "design"])
def test_every_writer_is_refused_while_another_process_holds_its_output(argv, tmp_path,
                                                                        request):
    """A process holds the lock of an output (mission.outlock, as a running writer does);
    each writer given that output is refused before it works: one line, exit 2."""
    from test_campaign import _campaign

    if "SCENARIO" in argv:  # export-ssp reads the FMUs first: built ones
        from badinput import with_fmus

        scen = tmp_path / "s.toml"
        scen.write_text(with_fmus(scenario_text(), request.getfixturevalue("fmus")))
        argv = [str(scen) if a == "SCENARIO" else a for a in argv]

    out = tmp_path / ("out.ssp" if "export-ssp" in argv else "out.json" if "design" in argv
                      else "out")
    holder = subprocess.Popen([sys.executable, "-c", "import sys; from "
                               "mavigc.mission.outlock import hold\n"
                               f"with hold({str(out)!r}, what='the test'):\n"
                               " print('held', flush=True)\n sys.stdin.read()"],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        camp = str(_campaign(tmp_path, "", runs=2))
        args = [camp if a == "CAMPAIGN" else a for a in argv]
        p = subprocess.run([*MAV, *args, "--out", str(out)], capture_output=True, text=True,
                           cwd=tmp_path, timeout=900)
    finally:
        holder.stdin.close()
        holder.wait()
    assert p.returncode == 2, p.stderr
    one_line(p.stderr.strip().splitlines(), f"--out {out}: another mav-igc is writing it "
             "(pid ", ": the test)")
