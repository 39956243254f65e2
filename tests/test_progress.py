"""What a person sees (issue 15): `mission.progress` (bars on a terminal only, one start and
one end line per stage in a log, nothing when quiet, a verdict), and the commands that use
it staying quiet in logs: no carriage return, no bar, no logger prefix when stdout and
stderr are pipes."""

from __future__ import annotations

import io
import json
import subprocess
import sys
from pathlib import Path

import pytest

from mavigc.mission.progress import Console, about, bars_wanted, duration

ROOT = Path(__file__).resolve().parents[1]
MAV = [sys.executable, "-m", "mavigc.mission.cli"]


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_durations_for_a_person():
    assert duration(0.42) == "0.4 s" and duration(12.4) == "12 s"
    assert duration(125) == "2 min 05 s" and duration(3780) == "1 h 03 min"
    assert about(14) == "about 15 s" and about(4) == "about 4 s"
    assert about(90) == "about 1.5 min" and about(600) == "about 10 min"


def test_bars_only_when_stdout_and_stderr_are_terminals(monkeypatch):
    monkeypatch.delenv("TERM", raising=False)
    assert bars_wanted(_Tty(), _Tty())
    assert not bars_wanted(io.StringIO(), _Tty())  # `mav-igc run ... > log`
    assert not bars_wanted(_Tty(), io.StringIO())  # `... 2> log`
    monkeypatch.setenv("TERM", "dumb")
    assert not bars_wanted(_Tty(), _Tty())


def test_in_a_log_a_stage_is_a_start_and_an_end_line():
    out, err = io.StringIO(), io.StringIO()
    ui = Console(out=out, err=err)
    assert not ui.bars
    ui.begin("design", stages=2, expected_s=90)
    with ui.stage("GA search", total=40, unit="generation") as st:
        for _ in range(40):
            st.advance(best="gamma 1.2")
        st.finish("best gamma 1.200")
    with ui.status("writing"):  # terminal-only: nothing in a log
        pass
    lines = err.getvalue().splitlines()
    assert lines[0] == "design: 2 stages, about 1.5 min"
    assert lines[1] == "[1/2] GA search (40 generations)..."
    assert lines[2].startswith("[1/2] GA search: done in ") and lines[2].endswith(
        "; best gamma 1.200")
    assert len(lines) == 3 and "\r" not in err.getvalue() and out.getvalue() == ""


class _Clock:
    """A clock the test moves: progress reads it instead of the machine's (no test waits
    on wall time, issue 22)."""

    def __init__(self):
        self.t = 1000.0

    def __call__(self):
        return self.t


def test_a_long_stage_in_a_log_says_it_is_alive_at_most_every_log_every_s(monkeypatch):
    import mavigc.mission.progress as progress

    clock = _Clock()
    monkeypatch.setattr(progress.time, "perf_counter", clock)
    err = io.StringIO()
    ui = Console(out=io.StringIO(), err=err, log_every_s=0.2)
    with ui.stage("GA search", total=6, unit="generation") as st:
        for _ in range(6):
            clock.t += 0.12  # 0.72 s of work in steps of 0.12 s: a line at 0.24, 0.48, 0.72
            st.advance(best="gamma 1.2")
        st.close()  # closing twice prints the end line once
    lines = err.getvalue().splitlines()
    beats = [ln for ln in lines if "so far)" in ln]
    assert len(beats) == 3, lines  # a line per >= 0.2 s of work, never more
    assert beats[0].startswith("GA search: ") and "/6 generations, best gamma 1.2" in beats[0]
    assert sum("done in" in ln for ln in lines) == 1


def test_a_stage_that_reports_nothing_still_beats_in_a_log():
    """A design that runs one long solver call must not be silent: the heartbeat thread
    prints on its own (waited for as a condition: two lines, however loaded the machine)."""
    from badinput import wait_for

    err = io.StringIO()
    ui = Console(out=io.StringIO(), err=err, log_every_s=0.2)

    def beats():
        return [ln for ln in err.getvalue().splitlines() if "so far)" in ln]

    with ui.stage("LMI certificate", total=1, unit="solve"):
        wait_for(lambda: len(beats()) >= 2, what="two heartbeat lines")
    assert beats()[0].startswith("LMI certificate: 0/1 solves (")


def test_on_a_terminal_a_bar_with_the_status_then_the_end_line():
    from badinput import wait_for

    out, err = _Tty(), _Tty()
    ui = Console(out=out, err=err, bars=True)
    with ui.stage("runs", total=4, unit="run") as st:
        for k in range(4):
            st.advance(failures=k)
            # drawn within 0.25 s or by the heartbeat's refresh: a condition, not a sleep
            wait_for(lambda k=k: f"{k + 1}/4" in err.getvalue(), what=f"the bar at {k + 1}")
    text = err.getvalue()
    assert "\r" in text and "runs:" in text and "failures 3" in text and "run/s" in text
    assert text.rstrip().splitlines()[-1].split("\r")[-1].startswith("runs: done in")


def test_quiet_says_nothing_but_warnings_and_a_failed_verdict():
    out, err = io.StringIO(), io.StringIO()
    ui = Console(quiet=True, out=out, err=err, bars=True)
    assert not ui.bars
    ui.say("hidden")
    with ui.stage("x", total=2) as st:
        st.advance(2)
    assert ui.verdict(True, "all good") == 0
    assert out.getvalue() == "" and err.getvalue() == ""
    ui.warn("warning: disk almost full")
    assert ui.verdict(False, "no gain found", ["GA: 40 generations"], ["try --seed 9"]) == 1
    assert err.getvalue().splitlines() == ["warning: disk almost full",
                                           "FAILED: no gain found", "  GA: 40 generations",
                                           "  next: try --seed 9"]


def test_verdict_ok_goes_to_stdout_with_details_and_next_steps():
    out, err = io.StringIO(), io.StringIO()
    code = Console(out=out, err=err).verdict(
        True, "gains written to g.json", ["spectral radius 0.98 (< 1)"], ["mav-igc run x"])
    assert code == 0 and err.getvalue() == ""
    assert out.getvalue().splitlines() == ["OK: gains written to g.json",
                                           "  spectral radius 0.98 (< 1)",
                                           "  next: mav-igc run x"]


def test_a_stage_left_by_an_exception_says_so():
    err = io.StringIO()
    ui = Console(out=io.StringIO(), err=err)
    with pytest.raises(KeyboardInterrupt), ui.stage("runs", total=3):
        raise KeyboardInterrupt
    with pytest.raises(ValueError), ui.stage("LMI"):
        raise ValueError("infeasible")
    lines = err.getvalue().splitlines()
    assert lines[1].startswith("runs: stopped after") and lines[3].startswith("LMI: failed")


def _run(args, **kw):
    return subprocess.run([*MAV, *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=900, **kw)


def test_run_in_a_log_one_line_on_stderr_the_summary_on_stdout(tmp_path):
    """`mav-igc run` with stdout and stderr piped (a log): no bar, no carriage return, no
    `INFO logger:` prefix; the run's line on stderr, the summary (stop reason said once,
    units spelled out, which wall time is which) on stdout."""
    p = _run(["run", "scenarios/straight.toml", "--direct", "--no-plots", "--out",
              str(tmp_path / "s")])
    assert p.returncode == 0, p.stderr
    assert "\r" not in p.stderr + p.stdout and "INFO" not in p.stderr + p.stdout
    assert p.stderr.splitlines() == [
        "straight: 3 components in process (plant, controller, supervisor), tick 0.02 s, "
        "up to 90 s simulated (4500 ticks), gauss-seidel",
        f"straight: writing {tmp_path / 's'}/ (timeseries.csv, summary)"]
    first = p.stdout.splitlines()[0]
    assert first.startswith("straight: COMPLETE - all waypoints done at t = ")
    assert first.endswith("; 4 of 4 waypoints reached") and "mission_complete" not in first
    assert "for the in-process loop" in p.stdout and "for the whole command" in p.stdout
    assert "time at a limit: elevator" in p.stdout and "e/r/t" not in p.stdout
    s = json.loads((tmp_path / "s" / "summary.json").read_text())
    assert s["reason"].count("at t=") == 1 and "(supervisor.mission_complete = 1)" in s["reason"]


def test_run_in_a_log_says_it_is_writing_plots(tmp_path):
    """The plots took most of a run's time in silence (issue 22): a log says the data and
    the plots are being written, how to stop them, and when they are done."""
    p = _run(["run", "scenarios/straight.toml", "--direct", "--out", str(tmp_path / "s")])
    assert p.returncode == 0, p.stderr
    lines = p.stderr.splitlines()
    assert lines[1] == (f"straight: writing {tmp_path / 's'}/ (timeseries.csv, summary, then "
                        "the plots; Ctrl-C stops them, the data kept)")
    assert lines[2] == "plots (5 plots)..." and lines[3].startswith("plots: done in ")
    assert len(lines) == 4


def test_run_quiet_prints_nothing_when_it_flies(tmp_path):
    p = _run(["run", "scenarios/straight.toml", "--direct", "--no-plots", "--quiet",
              "--out", str(tmp_path / "s")])
    assert p.returncode == 0 and p.stdout == "" and p.stderr == ""
    assert (tmp_path / "s" / "summary.md").is_file()


def test_campaign_in_a_log_has_no_bar(tmp_path):
    p = _run(["campaign", "campaigns/wind.toml", "--runs", "2", "--workers", "1",
              "--no-plots", "--out", str(tmp_path / "c")])
    assert p.returncode == 0, p.stderr
    assert "\r" not in p.stderr + p.stdout and "%|" not in p.stderr
    err = p.stderr.splitlines()
    from mavigc.mission.campaign.spec import default_runner

    assert err[0].startswith(f"campaign wind: 2 of 2 runs to do, runner {default_runner()}, "
                             "on 1 local")
    assert err[1] == "runs (2 runs)..." and err[2].startswith("runs: done in ")
    assert p.stdout.startswith("wind: 2 of 2 runs, ")
    q = _run(["campaign", "campaigns/wind.toml", "--runs", "2", "--workers", "1",
              "--no-plots", "--quiet", "--out", str(tmp_path / "q")])
    assert q.returncode == 0 and q.stdout == "" and q.stderr == ""
