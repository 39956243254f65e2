"""The bad-input corpus, fast tier (issue 12): CLI, files, signals without FMUs, campaigns.

Every case asserts the exit code, the one stderr line and what it names (the file, the key
or the option), and that nothing is left on disk: no result folder, nothing in the working
folder, nothing in a fresh TMPDIR (tests/badinput.py). The cases that need built FMUs
(FMU archives, signals through the FMU master) are in test_bad_input_fmus.py, the FMI
calls in test_fmi_guard.py.
"""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from badinput import (
    LONG_NAME,
    MAV,
    ROOT,
    in_process,
    long_scenario_text,
    one_line,
    scenario_text,
    signal_at_tick_env,
    start,
    subprocess_run,
    wait_for,
    with_fmus,
)

NOT_UTF8 = b'name = "caf\xe9"\nduration = 90.0\n'  # Latin-1, not UTF-8: byte 0xe9 at 11


# ---- files: scenario, plant data, campaign (gain and supervisor data: test_bad_input_loaders)

SCENARIO_FILES = {
    # case: (content or None for a folder, expected fragments)
    "not_utf8": (NOT_UTF8, ["scenario file is not UTF-8", "byte 0xe9 at offset 11, line 1"]),
    "folder": (None, ["scenario file is a folder"]),
    "non_numeric_duration": (scenario_text(duration='"ninety"'),
                             ["key 'duration'", "expected a number, got 'ninety'"]),
    "non_numeric_stall_time": (scenario_text().replace("stall_time = 2.0", "stall_time = [2]"),
                               ["key 'stop.stall_time'", "expected a number"]),
    "huge_duration": (scenario_text(duration="1e12"),
                      ["key 'duration'", "expected at most 3600, got 1e+12"]),
    "overflowing_duration": (scenario_text(duration="1e300"),
                             ["key 'duration'", "expected at most 3600, got 1e+300"]),
    "overflowing_stall_time": (scenario_text().replace("stall_time = 2.0", "stall_time = 1e300"),
                               ["key 'stop.stall_time'", "expected at most 3600"]),
    "huge_step": (scenario_text().replace("[plant]\n", "[plant]\nstep = 1e300\n"),
                  ["key 'plant.step'", "expected at most 3600"]),
    "bad_toml": ("name = 'x'\nduration = = 1\n", ["scenario file is not valid TOML", "line 2"]),
}


@pytest.mark.parametrize("case", sorted(SCENARIO_FILES))
def test_bad_scenario_file(case, box, capsys):
    content, fragments = SCENARIO_FILES[case]
    path = box.folder("s.toml") if content is None else box.file("s.toml", content)
    box.snapshot()
    out = box.root / "out"
    code, err, _ = in_process(["run", path, "--direct", "--quiet", "--out", out], capsys)
    assert code == 2
    one_line(err, f"mav-igc run: error: {path}: ", *fragments)
    box.assert_clean(out)


def test_scenario_path_longer_than_the_file_system_allows(box, capsys):
    path = box.inp / f"{LONG_NAME}.toml"
    box.snapshot()
    code, err, _ = in_process(["run", path, "--direct"], capsys)
    assert code == 2
    one_line(err, "scenario file: the file name is too long", str(box.inp))
    box.assert_clean()


def test_too_many_ticks_are_refused_before_anything_runs(box, capsys, monkeypatch):
    """The tick bound (MAX_TICKS) is checked where the tick is known: 90 s at 0.02 s are
    4500 ticks; with the bound lowered to 1000 the scenario is refused, nothing allocated."""
    import mavigc.mission.scenario

    monkeypatch.setattr(mavigc.mission.scenario, "MAX_TICKS", 1000)
    path = box.file("s.toml", scenario_text())
    box.snapshot()
    code, err, _ = in_process(["run", path, "--direct"], capsys)
    assert code == 2
    one_line(err, str(path), "key 'duration'", "4500 ticks of 0.02 s, more than the 1000")
    box.assert_clean()


def test_scenario_bounds_are_the_documented_ones():
    """scenarios/README.md states the bounds the loader enforces."""
    from mavigc.mission.scenario import MAX_DURATION, MAX_TICKS

    doc = (ROOT / "scenarios" / "README.md").read_text()
    assert f"{MAX_DURATION:g} s" in doc and f"{MAX_TICKS:_}".replace("_", " ") in doc


@pytest.mark.parametrize("key", ["controller.gain_file", "plant.fmu"])
@pytest.mark.parametrize("kind", ["folder", "long_name"])
def test_scenario_names_a_file_that_cannot_be(key, kind, box, capsys):
    """A gain file or FMU that is a folder, or whose name is too long: the scenario key.
    (The other FMUs are files, so the one key is what stops the scenario.)"""
    role, name = key.split(".")
    target = box.folder("thing") if kind == "folder" else box.inp / LONG_NAME
    fmus = {r: box.file(f"{r}.fmu", "") for r in ("plant", "controller", "supervisor")}
    text = with_fmus(scenario_text(), {r: p for r, p in fmus.items() if f"{r}.fmu" != key})
    text = text.replace(f"\n[{role}]\n", f"\n[{role}]\n{name} = '{target}'\n", 1)
    path = box.file("s.toml", text)
    box.snapshot()
    code, err, _ = in_process(["run", path, "--quiet"], capsys)
    assert code == 2
    why = "is a folder" if kind == "folder" else "the name is too long"
    one_line(err, str(path), f"key '{key}'", why)
    box.assert_clean()


PLANT_FILES = {
    "not_utf8": (b"[aero]\nCL0 = { value = 0.1, unit = \"1\", source = \"\xff\" }\n",
                 ["plant data file is not UTF-8", "line 2"]),
    "folder": (None, ["plant data file is a folder"]),
    "non_numeric": (None, ["key 'aero.CL0'", "value must be a number, got 'abc'"]),
    "bad_toml": (b"[aero\n", ["plant data file is not valid TOML"]),
}


def _plant_file(box, case):
    content, fragments = PLANT_FILES[case]
    if case == "folder":
        return box.folder("p.toml"), fragments
    if case == "non_numeric":  # the packaged file with CL0's value the string 'abc'
        lines = [('CL0 = { value = "abc", unit = "1", source = "test" }'
                  if ln.startswith("CL0 = {") else ln)
                 for ln in (ROOT / "src/mavigc/components/plant/data/mav150.toml").read_text()
                 .splitlines()]
        assert any("abc" in ln for ln in lines)
        return box.file("p.toml", "\n".join(lines) + "\n"), fragments
    return box.file("p.toml", content), fragments


@pytest.mark.parametrize("case", sorted(PLANT_FILES))
def test_bad_plant_data_file_for_trim(case, box, capsys):
    path, fragments = _plant_file(box, case)
    box.snapshot()
    code, err, out = in_process(["trim", "--params", path], capsys)
    assert code == 2 and out == ""
    one_line(err, f"mav-igc trim: error: {path}: ", *fragments)
    box.assert_clean()


def test_plant_data_file_with_a_long_name_for_modes(box, capsys):
    path = box.inp / LONG_NAME
    box.snapshot()
    code, err, out = in_process(["modes", "--params", path], capsys)
    assert code == 2 and out == ""
    one_line(err, "mav-igc modes: error:", "plant data file: the file name is too long")
    box.assert_clean()


def test_bad_plant_data_file_named_by_a_scenario(box, capsys):
    """The in-process run configures the plant from the file the scenario names."""
    bad = box.file("p.toml", PLANT_FILES["not_utf8"][0])
    text = scenario_text().replace("[plant.parameters]\n",
                                   f"[plant.parameters]\nparam_file = '{bad}'\n", 1)
    path = box.file("s.toml", text)
    box.snapshot()
    out = box.root / "out"
    code, err, _ = in_process(["run", path, "--direct", "--quiet", "--out", out], capsys)
    assert code == 2
    one_line(err, str(path), f"{bad}: plant data file is not UTF-8")
    box.assert_clean(out)


CAMPAIGN = (f'name = "c"\nscenarios = ["{ROOT / "scenarios" / "straight.toml"}"]\nruns = 2\n'
            "seed = 1\n")
CAMPAIGN_FILES = {
    "not_utf8": (b'name = "\xff"\n', ["campaign file is not UTF-8", "byte 0xff at offset 8"]),
    "folder": (None, ["campaign file is a folder"]),
    "non_numeric_runs": (CAMPAIGN.replace("runs = 2", 'runs = "many"'),
                         ["key 'runs'", "expected an integer in [1, 100000], got 'many'"]),
    "huge_runs": (CAMPAIGN.replace("runs = 2", "runs = 1_000_000_000"),
                  ["key 'runs'", "got 1000000000"]),
    "overflowing_timeout": (CAMPAIGN + "timeout = 1e300\n",
                            ["key 'timeout'", "in (0, 86400]"]),
    "huge_dispersed_duration": (CAMPAIGN + '[dispersions]\n"duration" = { dist = "uniform", '
                                'low = 100.0, high = 1e12 }\n',
                                ["key 'duration'", "expected at most 3600"]),
}


@pytest.mark.parametrize("case", sorted(CAMPAIGN_FILES))
def test_bad_campaign_file(case, box, capsys):
    content, fragments = CAMPAIGN_FILES[case]
    path = box.folder("c.toml") if content is None else box.file("c.toml", content)
    box.snapshot()
    out = box.root / "out"
    code, err, _ = in_process(["campaign", path, "--out", out, "--quiet"], capsys)
    assert code == 2
    one_line(err, f"mav-igc campaign: error: {path}: ", *fragments)
    box.assert_clean(out)


def test_campaign_runs_option_above_the_bound(box, capsys):
    path = box.file("c.toml", CAMPAIGN)
    box.snapshot()
    out = box.root / "out"
    code, err, _ = in_process(["campaign", path, "--runs", 10**7, "--out", out], capsys)
    assert code == 2
    one_line(err, str(path), "--runs 10000000", "at most 100000")
    box.assert_clean(out)


# ---- output folders ------------------------------------------------------------------------

@pytest.mark.parametrize("out, fragments", [
    ("/sys/mav-igc-out", ["--out /sys/mav-igc-out", "cannot write in /sys"]),
    ("/proc/mav-igc/out", ["--out /proc/mav-igc/out", "cannot write in /proc"]),
    ("LONG", ["the name is too long for the file system"]),
    ("SIBLING", ["as 14 are needed for the temporary sibling"]),
    ("FILE/out", ["is a file, not a folder"]),
], ids=["sys", "proc", "long_name", "long_with_sibling", "file_in_the_way"])
def test_output_folder_that_cannot_be_written_is_refused_before_the_run(
        out, fragments, box, capsys, monkeypatch):
    """Checked before the mission runs (the run would be lost): the run itself is made to
    fail loudly, so a check that came after it would show."""
    import mavigc.mission.run

    def no_run(*a, **k):
        raise AssertionError("the mission ran although its output folder is unusable")

    monkeypatch.setattr(mavigc.mission.run, "run_direct_system", no_run)
    target = {"LONG": box.root / LONG_NAME, "SIBLING": box.root / ("s" * 250),
              "FILE/out": box.file("f.txt", "x") / "out"}.get(out, Path(out))
    path = box.file("s.toml", scenario_text())
    box.snapshot()
    code, err, _ = in_process(["run", path, "--direct", "--quiet", "--out", target], capsys)
    assert code == 2
    one_line(err, "mav-igc run: error: --out", *fragments)
    box.assert_clean(target)


def test_too_long_scenario_name_leaves_no_results_folder(box, capsys):
    """The default folder results/<name>: refused before the run, no empty results/."""
    path = box.file("s.toml", scenario_text(name=f'"{"x" * 250}"'))
    box.snapshot()
    code, err, _ = in_process(["run", path, "--direct", "--quiet"], capsys)
    assert code == 2
    one_line(err, "--out results/x", "too long for the file system")
    box.assert_clean()


def test_a_write_that_fails_midway_leaves_nothing(box, capsys, monkeypatch):
    """The disk fills up while the result is written: one line naming the file (exit 1:
    not bad input, issue 22), no half-written folder, no temporary sibling, not even the
    parent folders the write created."""
    import mavigc.mission.results

    def full(path, result):
        Path(path).write_text("time [s]\n0.0\n")  # part of the file is out
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(mavigc.mission.results, "write_csv", full)
    path = box.file("s.toml", scenario_text())
    box.snapshot()
    out = box.root / "new" / "deeper" / "out"
    code, err, _ = in_process(["run", path, "--direct", "--quiet", "--no-plots", "--out", out],
                              capsys)
    assert code == 1
    one_line(err, f"mav-igc run: error: {out}/timeseries.csv: cannot write the result (No "
             f"space left on device); nothing was written to --out {out}", "run it again")
    assert not (box.root / "new").exists()
    box.assert_clean(out)


@pytest.mark.parametrize("argv, fragments", [
    (["build", "--out", "/sys/fmus"], ["mav-igc build: error: --out /sys/fmus", "cannot write"]),
    (["export-ssp", ROOT / "scenarios" / "straight.toml", "--out", "/sys/x.ssp"],
     ["--out /sys/x.ssp", "cannot write in /sys"]),
    (["design", "--quick", "--out", "/proc/none/g.json"], ["--out /proc/none/g.json",
                                                           "cannot write in /proc"]),
], ids=["build", "export-ssp", "design"])
def test_other_commands_check_their_output_first(argv, fragments, box, capsys, monkeypatch):
    import mavigc.components.igc.designer
    import mavigc.mission.buildcli

    def no_work(*a, **k):
        raise AssertionError("the work started although its output cannot be written")

    monkeypatch.setattr(mavigc.components.igc.designer, "design_igc_robust", no_work)
    monkeypatch.setattr(mavigc.mission.buildcli, "build_all", no_work)
    box.snapshot()
    code, err, _ = in_process(argv, capsys)
    assert code == 2
    one_line(err, *fragments)
    box.assert_clean()


# ---- command line --------------------------------------------------------------------------

@pytest.mark.parametrize("argv, fragments", [
    (["trim", "--airspeed"], ["mav-igc trim: error: argument --airspeed: expected one"]),
    (["fly"], ["mav-igc: error: argument COMMAND: invalid choice: 'fly'"]),
    (["run"], ["mav-igc run: error: the following arguments are required: scenario"]),
], ids=["missing_value", "unknown_command", "missing_argument"])
def test_usage_errors_are_one_line_exit_2(argv, fragments, box, capsys):
    """argparse's usage errors: one line (no usage block), exit 2, as any bad input."""
    box.snapshot()
    code, err, out = in_process(argv, capsys)
    assert code == 2 and out == ""
    one_line(err, *fragments)
    box.assert_clean()


@pytest.mark.parametrize("argv", [["trim", "--airspeed", "20"], ["modes", "--airspeed", "20"],
                                  ["modes", "--airspeed", "20", "--json"],
                                  ["modes", "--igc", "--airspeed", "20"]],
                         ids=["trim", "modes", "modes_json", "modes_igc"])
def test_a_point_that_cannot_be_trimmed_exits_1_in_every_command(argv, box, capsys):
    """20 m/s needs more thrust than the plant has: `trim` says so with exit 1, and the
    modes of that point are those of no flight, so `modes` exits 1 too."""
    code, err, out = in_process(argv, capsys)
    assert code == 1, out
    if "--igc" in argv:  # the IGC table has no trim line: one line on stderr says it
        one_line(err, "mav-igc modes: the trim at 20 m/s", "is NOT feasible")
    else:
        assert "NOT" in out or '"feasible": false' in out
    box.assert_clean()


def _closed_stdout(argv, box) -> tuple[int, str]:
    """Run with stdout a pipe whose reader is gone before anything is written."""
    p = subprocess.Popen([*MAV, *argv], cwd=box.work, env=box.env(), stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    p.stdout.close()
    err = p.stderr.read()
    return p.wait(timeout=900), err


@pytest.mark.parametrize("argv, code", [(["trim", "--airspeed", "20"], 1), (["trim"], 0),
                                        (["modes", "--json", "--airspeed", "20"], 1)],
                         ids=["failure", "success", "modes_failure"])
def test_closed_pipe_keeps_the_exit_code(argv, code, box):
    """`mav-igc trim --airspeed 20 | head -0`: the failure stays exit 1 (it was 0), with
    nothing on stderr (no BrokenPipeError, no 'Exception ignored')."""
    rc, err = _closed_stdout(argv, box)
    assert rc == code and err == "", err
    box.assert_clean()


# ---- signals (in process, no FMUs) ---------------------------------------------------------

def _wait_started(proc) -> list[str]:
    """Read stderr up to the run's first log line (the run starts right after it)."""
    seen = []
    while True:
        line = proc.stderr.readline()
        assert line, f"the run ended before it started: {seen}"
        seen.append(line.rstrip("\n"))
        if " ticks), " in line:  # the run's intro line (mission.run)
            return seen


@pytest.fixture(scope="module")
def compiled_plant():
    """The plant's C kernel compiled into this session's cache (MAV_IGC_CACHE, which the
    subprocesses inherit), so a run starts flying at once instead of compiling first."""
    from mavigc.components.plant.integrate import uses_kernel
    from mavigc.components.plant.params import load_params

    uses_kernel(load_params())


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_direct_run_interrupted_writes_its_partial_result(sig, box, compiled_plant):
    """Ctrl-C / SIGTERM in the middle of `mav-igc run --direct` (at its 50th read of the
    interrupt flag: a condition, not "0.5 s after the start", which on a loaded machine
    came before the first step): the run stops at the next step, its rows so far are
    written with status "interrupted", exit 128 + signal."""
    path = box.file("long.toml", long_scenario_text())
    box.snapshot()
    out = box.root / "out"
    proc = start(["run", path, "--direct", "--out", out], box,
                 signal_at_tick_env(box, (50, sig)))
    stdout, rest = proc.communicate(timeout=900)
    assert proc.returncode == 128 + sig, rest
    name = signal.Signals(sig).name
    lines = rest.strip().splitlines()
    assert "Traceback" not in rest and len(lines) == 3, rest  # intro, writing, the outcome
    line = one_line(lines[-1:], f"mav-igc run: interrupted by {name} at t=",
                    f"written to {out}")
    summary = json.loads((out / "summary.json").read_text())
    t = summary["sim_time_s"]
    assert summary["status"] == "interrupted" and f"t={t:g} s" in line
    assert 0.0 < t < 3600.0 and "INTERRUPTED" in stdout  # the 50th read of the flag
    rows = (out / "timeseries.csv").read_text().splitlines()
    assert len(rows) == 1 + round(t / 0.02) + 1  # header, t = 0 .. t in 0.02 s steps
    assert sorted(box.work.iterdir()) == [] and sorted(box.tmp.iterdir()) == []


def test_deferred_signal_stops_the_executor_between_two_steps():
    """In process: a SIGTERM inside `deferred()` ends `run_direct` before its first step
    (status "interrupted", one row), and the handlers are back afterwards."""
    from mavigc.cosim.direct import run_direct
    from mavigc.cosim.interrupt import deferred
    from mavigc.mission.scenario import build_system, load_scenario

    scenario = load_scenario(ROOT / "scenarios" / "straight.toml", check_fmus=False)
    system, options = build_system(scenario, direct=True)
    before = signal.getsignal(signal.SIGTERM)
    with deferred() as d:
        os.kill(os.getpid(), signal.SIGTERM)  # delivered at once to the main thread
        result = run_direct(system, options)
    assert d.signum == signal.SIGTERM and result.interrupt_signal == signal.SIGTERM
    assert result.status == "interrupted" and len(result.time) == 1
    assert result.reason.startswith("interrupted by SIGTERM at t=0 s")
    assert signal.getsignal(signal.SIGTERM) is before


def test_interrupted_campaign_removes_its_helpers_temporary_folders(box):
    """SIGTERM during a campaign: exit 143 (SIGINT: 130, test_campaign.py), the finished
    runs kept, the helpers killed and their TMPDIR (FMUs extracted, scaled plant files)
    removed; --resume completes it."""
    scen = box.file("short.toml", long_scenario_text(duration=4.0))
    camp = box.file("c.toml", f'name = "c"\nscenarios = ["{scen}"]\nruns = 40\nseed = 3\n'
                              "[plant_scaling]\nmass = { dist = \"uniform\", low = 0.9, "
                              "high = 1.1 }\n")
    box.snapshot()
    out = box.root / "out"
    proc = start(["campaign", camp, "--out", out, "--workers", "1", "--no-plots", "--quiet"],
                 box)
    runs = out / "runs.jsonl"
    wait_for(lambda: runs.is_file() and len(runs.read_text().splitlines()) >= 2, what="2 rows")
    assert any(p.name.startswith("mav-igc-helper-") for p in box.tmp.iterdir())
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=900)
    assert proc.returncode == 143, err
    one_line(err.strip().splitlines(), "mav-igc campaign: interrupted by SIGTERM",
             f"runs kept in {out}", "--resume completes it")
    kept = (out / "runs.jsonl").read_text().splitlines()
    assert 2 <= len(kept) < 40
    assert sorted(box.tmp.iterdir()) == [] and sorted(box.work.iterdir()) == []
    code, err, _ = subprocess_run(["campaign", camp, "--out", out, "--resume", "--no-plots",
                                   "--quiet"], box)
    assert code == 0, err
    assert len((out / "runs.jsonl").read_text().splitlines()) == 40
    assert sorted(box.tmp.iterdir()) == [] and sorted(box.work.iterdir()) == []


def test_sigterm_during_a_command_is_143_and_one_line(box):
    """Any command: SIGTERM stops it like Ctrl-C (cleanups run), 143, one line."""
    proc = subprocess.Popen(
        [sys.executable, "-c", "import os, signal, sys; from mavigc.mission import cli; "
         "import mavigc.mission.plantcli as m; m.run_trim = lambda a: os.kill(os.getpid(), "
         "signal.SIGTERM) or 0; sys.exit(cli.main(['trim']))"],
        cwd=box.work, env=box.env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    out, err = proc.communicate(timeout=900)
    assert proc.returncode == 143, err
    one_line(err.strip().splitlines(), "mav-igc trim: interrupted by SIGTERM")
    box.assert_clean()
