"""`make bench`: every benchmark side by side in one run; table on stdout and
results/bench/bench.json. Medians of --repeat runs; each timed workload runs in a fresh
subprocess pinned to one core (benchmarks.worker). Figures are not asserted anywhere.

    python -m benchmarks.run [--repeat N] [--fmus DIR] [--native-fmus DIR] [--skip-design]
                             [--skip-campaign]
                             [--campaign-big RUNS] [--out FILE]

bench.json keys: realtime_factor, overhead_ratio, native_realtime_factor,
native_overhead_ratio (the same mission with the native C FMUs of --native-fmus, timed in
the same rounds), libcosim_ratio, design_s, design_quick_s,
per_step_us {plant, controller, supervisor, master}, peak_rss_mb, campaign_runs_per_s
{"1", "2"}, campaign_scaling, campaign_dask_overhead_per_run_s, campaign_1000_s (with
--campaign-big 1000; benchmarks.campaign), cores, python, plus targets, details (raw
runs), controller (what was timed) and skipped (row -> reason).
A row that cannot run (libcosimpy missing, `mav-igc design` not available) is null in
bench.json with its reason under "skipped".
"""

from __future__ import annotations

import argparse
import datetime as _dt
import importlib.util
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.scenario import ROOT, native_scenario_for_bench, scenario_for_bench
from mavigc.mission.progress import duration

TARGETS = {"realtime_factor": (">=", 200.0), "overhead_ratio": ("<=", 1.3),
           "native_realtime_factor": (">=", 1000.0), "native_overhead_ratio": ("<=", 1.3),
           "libcosim_ratio": (">=", 3.0), "design_s": ("<=", 300.0),
           "design_quick_s": ("<=", 30.0), "peak_rss_mb": ("<=", 300.0),
           "campaign_1000_s": ("<=", 600.0),
           # issue 24, on CPU time (process_time in each worker; whole processes:
           # getrusage of the child)
           "native_over_jsbsim_loop": (">=", 5.0), "native_over_jsbsim_process": (">=", 1.0),
           "overhead_over_floor": ("<=", 0.10), "native_process_cpu_s": ("<=", 0.3),
           "native_step_cpu_us": ("<=", 7.0), "native_fixed_cpu_ms": ("<=", 15.0),
           "campaign_native_runs_per_s": (">=", 40.0), "campaign_native_1000_s": ("<=", 30.0),
           "libcosim_native_ratio_cpu": (">=", 1.0), "libcosim_ratio_cpu": (">=", 1.0)}
MAV_IGC = Path(sys.executable).with_name("mav-igc")
#: what `make bench` takes, said up front (measured on the machine named below)
EXPECTED, EXPECTED_WHEN = "about 4 min", "2026-12-16, 2 idle cores; up to 16 min at load 4-8"


def _worker(kind: str, scenario: Path, repeats: int, *extra) -> dict:
    cmd = [sys.executable, "-m", "benchmarks.worker", kind, str(scenario), str(repeats),
           *map(str, extra)]
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"worker {kind} failed: {p.stderr.strip().splitlines()[-1:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def fmu_sim(runs) -> float:
    """Simulated time of the FMU missions so far [s]."""
    return runs["fmu"][0]["sim_s"]


def _median(runs, key):
    return statistics.median(r[key] for r in runs)


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _timed_child(cmd: list[str], cwd: Path, with_cpu: bool = False):
    """(wall s, peak RSS MB of the child, exit code, last stderr line[, CPU s]) of one
    command in a fresh wrapper process, so RUSAGE_CHILDREN sees that command only (and
    the processes it waited for: a campaign's helpers); CPU = user + system time."""
    code = ("import resource, subprocess, sys, time, json; t = time.perf_counter(); "
            f"r = subprocess.run({cmd!r}, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,"
            " text=True); w = time.perf_counter() - t; "
            "e = (r.stderr.strip().splitlines() or [''])[-1]; "
            "u = resource.getrusage(resource.RUSAGE_CHILDREN); "
            "print(json.dumps([w, u.ru_maxrss, r.returncode, e, u.ru_utime + u.ru_stime]))")
    p = subprocess.run([sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True,
                       check=True)
    wall, rss_kb, rc, err, cpu = json.loads(p.stdout.strip().splitlines()[-1])
    if with_cpu:
        return wall, rss_kb / 1024.0, rc, err, cpu
    return wall, rss_kb / 1024.0, rc, err


def _spread(values) -> float | None:
    """max / min of positive values (how much a figure moved over its rounds)."""
    v = [x for x in values if x]
    return max(v) / min(v) if v else None


JSBSIM_PROCESS = ("import time; from benchmarks.worker import jsbsim_flight, pin_one_core; "
                  "pin_one_core(); sim, _, _ = jsbsim_flight(); print(sim)")


def bench_missions(scenario: Path, rounds: int, per_round: int = 3,
                   with_libcosim: bool = True, stage=None, native: Path | None = None,
                   jsbsim: bool = False) -> dict:
    """Rounds of fresh worker processes, interleaved: fmu, direct, profile, libcosim,
    native (the scenario `native`: the same mission with the native FMUs) and a
    machine-speed probe in every round, `per_round` missions each (median per round).

    This VM's speed drifts by up to 1.5x over tens of seconds (the probe shows it), so
    the ratios are paired: FMU / direct and libcosim / FMU are taken within a round and
    their median over the rounds is reported; the real-time factor is the median of the
    rounds' FMU medians. stage: a `mission.progress.Stage`, advanced once per round.
    """
    kinds = ["fmu", "direct", "profile"] + (["libcosim"] if with_libcosim else []) + (
        ["native"] if native is not None else []) + (
        ["libcosim_native"] if with_libcosim and native is not None else []) + (
        ["jsbsim"] if jsbsim else [])
    runs = {k: [] for k in kinds}
    per_round_med = {k: [] for k in kinds}
    per_round_cpu = {k: [] for k in kinds}
    probe, probe_cpu, bridge = [], [], []
    process = {"native": [], "jsbsim": []}  # whole-process CPU s, per round
    ticks = None
    for _ in range(rounds):
        pr = _worker("probe", scenario, 1)["runs"][0]
        probe.append(pr["wall_s"])
        probe_cpu.append(pr["cpu_s"])
        bridge.append(_worker("bridge", scenario, 1)["runs"][0])
        for kind in kinds:
            extra = (ticks,) if kind.startswith("libcosim") else ()
            if kind == "native":  # the fmu workload on the native scenario, FMUs
                rr = _worker("fmu-cached", native, per_round)["runs"]  # extracted once
            elif kind == "libcosim_native":
                rr = _worker("libcosim", native, per_round, *extra)["runs"]
            elif kind == "jsbsim":
                rr = _worker("jsbsim", scenario, per_round)["runs"]
            else:
                rr = _worker(kind, scenario, per_round, *extra)["runs"]
            runs[kind] += rr
            per_round_med[kind].append(_median(rr, "wall_s"))
            per_round_cpu[kind].append(_median(rr, "cpu_s"))
            if kind == "fmu":
                ticks = rr[0]["ticks"]
        if native is not None:  # the whole `mav-igc run --no-plots`, a fresh process
            with tempfile.TemporaryDirectory() as tmp:
                w, _mb, rc, err, cpu = _timed_child(
                    [str(MAV_IGC), "run", str(native), "--no-plots", "--quiet", "--out",
                     str(Path(tmp) / "o")], ROOT, with_cpu=True)
            process["native"].append({"wall_s": w, "cpu_s": cpu, "exit_code": rc,
                                      "error": err if rc > 1 else ""})
        if jsbsim:
            w, _mb, rc, err, cpu = _timed_child([sys.executable, "-c", JSBSIM_PROCESS], ROOT,
                                                with_cpu=True)
            process["jsbsim"].append({"wall_s": w, "cpu_s": cpu, "exit_code": rc,
                                      "error": err if rc else ""})
        if stage is not None:
            f = per_round_med["fmu"][-1]
            stage.advance(1, **{"real-time factor": f"{fmu_sim(runs) / f:.0f}"})
    fmu, direct, prof = runs["fmu"], runs["direct"], runs["profile"]
    sim = fmu[0]["sim_s"]
    h_macro = sim / ticks
    fmu_wall = statistics.median(per_round_med["fmu"])
    direct_wall = statistics.median(per_round_med["direct"])
    n = prof[0]["ticks"]
    per = {k: statistics.median(r["profile"][k] for r in prof) / n * 1e6
           for k in ("plant", "controller", "supervisor", "loop")}
    fmu_step = fmu_wall / ticks * 1e6
    fixed = _median(fmu, "fixed_s")
    fmu_loop_step = (fmu_wall - fixed) / max(1, ticks - 1) * 1e6
    models = per["plant"] + per["controller"] + per["supervisor"]
    overhead = statistics.median(f / d for f, d in zip(per_round_med["fmu"],
                                                       per_round_med["direct"], strict=True))
    # the least the FMI path can add per tick: its calls at the cost of the cheapest call
    # (no copying, no bookkeeping), paired with the same round's direct loop
    floor_ratio = statistics.median(
        1.0 + b["floor_us"] * 1e-6 * ticks / d
        for b, d in zip(bridge, per_round_med["direct"], strict=True))
    out = {"sim_s": sim, "ticks": ticks, "status": fmu[0]["status"], "reason": fmu[0]["reason"],
           "fmu_wall_s": fmu_wall, "direct_wall_s": direct_wall,
           "direct_loop_s": _median(direct, "loop_s"),
           "realtime_factor": sim / fmu_wall, "direct_realtime_factor": sim / direct_wall,
           "realtime_factor_rounds": [sim / w for w in per_round_med["fmu"]],
           "overhead_ratio": overhead,
           "per_step_us": {"plant": per["plant"], "controller": per["controller"],
                           "supervisor": per["supervisor"],
                           # everything per step in the FMU run that is not model code:
                           # FMI get/set/doStep calls, pythonfmu's C->Python bridge, the
                           # FMUs' copy in/out, recording, stop checks (the fixed
                           # load/instantiate cost is reported apart)
                           "master": fmu_loop_step - models},
           "fmu_fixed_s": fixed, "fmu_loop_step_us": fmu_loop_step,
           # steady state, without the fixed cost: what a long mission tends to
           "realtime_factor_steady": h_macro / (fmu_loop_step * 1e-6),
           "overhead_ratio_per_step": fmu_loop_step / (per["plant"] + per["controller"]
                                                       + per["supervisor"] + per["loop"]),
           "fmu_step_us": fmu_step, "direct_step_us": direct_wall / ticks * 1e6,
           "direct_loop_own_us": per["loop"],
           "same_outcome": fmu[0]["reason"] == direct[0]["reason"],
           "probe_s": probe, "probe_spread": max(probe) / min(probe),
           "fmi_calls_per_tick": sum(bridge[0]["calls_per_tick"].values()),
           "fmi_call_floor_us": statistics.median(
               statistics.median(b["get1_us"].values()) for b in bridge),
           "bridge_floor_us": statistics.median(b["floor_us"] for b in bridge),
           "overhead_ratio_floor": floor_ratio,
           "rounds": rounds, "per_round": per_round,
           "runs": {"fmu": fmu, "direct": direct, "profile": prof}}
    med = statistics.median
    cpu = per_round_cpu
    fmu_loop_cpu = [r["cpu_s"] - r["fixed_cpu_s"] for r in fmu]
    out["cpu"] = {
        "probe_cpu_s": probe_cpu, "probe_cpu_spread": _spread(probe_cpu),
        "realtime_factor_cpu": sim / med(cpu["fmu"]),
        "realtime_factor_cpu_rounds": [sim / c for c in cpu["fmu"]],
        "fmu_step_cpu_us": med(fmu_loop_cpu) / max(1, ticks - 1) * 1e6,
        "fmu_fixed_cpu_s": _median(fmu, "fixed_cpu_s"),
        "direct_cpu_s": med(cpu["direct"]),
        "overhead_ratio_cpu_rounds": [f / d for f, d in zip(cpu["fmu"], cpu["direct"],
                                                             strict=True)],
        # the floor paired with the same round's direct loop on CPU time
        "overhead_floor_cpu_rounds": [1.0 + b["floor_us"] * 1e-6 * ticks / d
                                      for b, d in zip(bridge, cpu["direct"], strict=True)]}
    c = out["cpu"]
    c["overhead_ratio_cpu"] = med(c["overhead_ratio_cpu_rounds"])
    c["overhead_floor_cpu"] = med(c["overhead_floor_cpu_rounds"])
    c["overhead_over_floor"] = med(r / f - 1.0 for r, f in zip(
        c["overhead_ratio_cpu_rounds"], c["overhead_floor_cpu_rounds"], strict=True))
    for key in ("realtime_factor_cpu_rounds", "overhead_ratio_cpu_rounds"):
        c[key.replace("_rounds", "_spread")] = _spread(c[key])
    if native is not None:
        nat = runs["native"]
        loop = [r["cpu_s"] - r["fixed_cpu_s"] for r in nat]  # steady: minus a 1-tick run
        nsim = nat[0]["sim_s"]
        proc = process["native"]
        c.update({
            "native_realtime_factor_cpu": nsim / med(cpu["native"]),
            "native_loop_cpu_s": med(loop),
            "native_loop_realtime_factor_cpu": nsim / med(loop),
            "native_loop_rtf_cpu_spread": _spread([nsim / x for x in loop]),
            "native_step_cpu_us": med(loop) / max(1, nat[0]["ticks"] - 1) * 1e6,
            "native_fixed_cpu_s": _median(nat, "fixed_cpu_s"),
            "native_vs_pythonfmu_cpu": med(p / n for n, p in zip(cpu["native"], cpu["fmu"],
                                                                 strict=True)),
            "native_overhead_ratio_cpu": med(n / d for n, d in zip(
                cpu["native"], cpu["direct"], strict=True)),
            "native_process_cpu_s": med(r["cpu_s"] for r in proc),
            "native_process_realtime_factor_cpu": nsim / med(r["cpu_s"] for r in proc),
            "native_process_cpu_spread": _spread([r["cpu_s"] for r in proc]),
            "native_process_exit_codes": [r["exit_code"] for r in proc],
            "native_process_wall_s": med(r["wall_s"] for r in proc)})
        if jsbsim:
            js, jp = runs["jsbsim"], process["jsbsim"]
            jsim = js[0]["sim_s"]
            # paired per round: our real-time factor over JSBSim's, loop and process
            loop_rounds = [(nsim / n) / (jsim / j) for n, j in zip(
                [med(loop[i * per_round:(i + 1) * per_round]) for i in range(rounds)],
                cpu["jsbsim"], strict=True)]
            proc_rounds = [(nsim / n["cpu_s"]) / (jsim / j["cpu_s"])
                           for n, j in zip(proc, jp, strict=True)]
            c.update({
                "jsbsim_sim_s": jsim, "jsbsim_loop_cpu_s": med(cpu["jsbsim"]),
                "jsbsim_loop_realtime_factor_cpu": jsim / med(cpu["jsbsim"]),
                "jsbsim_loop_cpu_spread": _spread(cpu["jsbsim"]),
                "jsbsim_process_cpu_s": med(r["cpu_s"] for r in jp),
                "jsbsim_process_realtime_factor_cpu": jsim / med(r["cpu_s"] for r in jp),
                "jsbsim_process_cpu_spread": _spread([r["cpu_s"] for r in jp]),
                "native_over_jsbsim_loop": med(loop_rounds),
                "native_over_jsbsim_loop_spread": _spread(loop_rounds),
                "native_over_jsbsim_process": med(proc_rounds),
                "native_over_jsbsim_process_spread": _spread(proc_rounds)})
        if with_libcosim:
            lcn = runs["libcosim_native"]
            both = (nat[0]["status"] == "complete"
                    and all(r["final"].get("mission_complete") for r in lcn))
            lc_loop = [r["loop_cpu_s"] for r in lcn]
            rounds_lc = [med(lc_loop[i * per_round:(i + 1) * per_round])
                         / med(loop[i * per_round:(i + 1) * per_round]) for i in range(rounds)]
            c.update({
                "libcosim_native_loop_cpu_s": med(lc_loop),
                "libcosim_native_ratio_cpu": med(rounds_lc) if both else None,
                "libcosim_native_ratio_cpu_spread": _spread(rounds_lc) if both else None,
                "libcosim_native_whole_ratio_cpu": med(
                    a / b for a, b in zip(cpu["libcosim_native"], cpu["native"],
                                          strict=True)) if both else None,
                "libcosim_native_both_complete": both,
                "libcosim_native_final": lcn[0]["final"]})
        out["runs"]["libcosim_native"] = runs.get("libcosim_native")
        out["runs"]["jsbsim"] = runs.get("jsbsim")
        out["runs"]["process"] = process
        nat_wall = statistics.median(per_round_med["native"])
        nat_fixed = _median(nat, "fixed_s")
        out["native"] = {
            "native_wall_s": nat_wall, "native_realtime_factor": nat[0]["sim_s"] / nat_wall,
            "native_realtime_factor_rounds": [nat[0]["sim_s"] / w
                                              for w in per_round_med["native"]],
            # against this process's CPU time instead of the wall clock: what the figure
            # is on a core of its own (the machine is shared; the wall time also counts the
            # time slices other processes took)
            "native_realtime_factor_cpu": nat[0]["sim_s"] / _median(nat, "cpu_s"),
            "realtime_factor_cpu": fmu[0]["sim_s"] / _median(fmu, "cpu_s"),
            "native_overhead_ratio": statistics.median(
                f / d for f, d in zip(per_round_med["native"], per_round_med["direct"],
                                      strict=True)),
            "native_vs_pythonfmu_speedup": statistics.median(
                p / f for f, p in zip(per_round_med["native"], per_round_med["fmu"],
                                      strict=True)),
            "native_fixed_s": nat_fixed,
            "native_step_us": (nat_wall - nat_fixed) / max(1, ticks - 1) * 1e6,
            "native_realtime_factor_steady": h_macro / ((nat_wall - nat_fixed)
                                                        / max(1, ticks - 1)),
            "native_ticks": nat[0]["ticks"], "native_reason": nat[0]["reason"],
            "same_mission": (nat[0]["ticks"], nat[0]["reason"]) == (ticks, fmu[0]["reason"]),
            "runs": nat}
    if with_libcosim:
        lc = per_round_med["libcosim"]
        c["libcosim_ratio_cpu_rounds"] = [a / b for a, b in zip(cpu["libcosim"], cpu["fmu"],
                                                                strict=True)]
        c["libcosim_ratio_cpu"] = med(c["libcosim_ratio_cpu_rounds"])
        c["libcosim_ratio_cpu_spread"] = _spread(c["libcosim_ratio_cpu_rounds"])
        # the ratio counts only when both flew the same mission to completion
        both = fmu[0]["status"] == "complete" and all(
            r["final"].get("mission_complete") for r in runs["libcosim"])
        out["libcosim"] = {
            "libcosim_wall_s": statistics.median(lc),
            "libcosim_ratio": statistics.median(c / f for c, f in zip(
                lc, per_round_med["fmu"], strict=True)) if both else None,
            "libcosim_step_us": statistics.median(lc) / ticks * 1e6,
            "both_complete": both,
            "libcosim_final": runs["libcosim"][0]["final"],
            "runs": runs["libcosim"]}
    return out


def bench_design(repeats: int, stage=None):
    """Wall time of `mav-igc design --check` (once: it is long; the full design, compared
    bit for bit with the packaged gains: exit 0 when it reproduces them, `design_s_exit_codes`)
    and `--quick` (median of repeats, writing to a temporary folder). A run that exits
    non-zero is timed all the same and its exit code and last stderr line are kept (the
    figure is then flagged)."""
    if importlib.util.find_spec("mavigc.mission.designcli") is None:
        return None, "mav-igc design not available (mission.designcli missing)"
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for label, extra in (("design_s", ["--check"]), ("design_quick_s", ["--quick"])):
            walls, codes, errs = [], [], []
            for i in range(1 if "--check" in extra else repeats):
                target = Path(tmp) / f"{label}_{i}" / "igc_gain.json"
                where = [] if "--check" in extra else ["--out", str(target)]
                wall, _rss, rc, err = _timed_child([str(MAV_IGC), "design", *extra, *where],
                                                   ROOT)
                walls.append(wall)
                codes.append(rc)
                if rc:
                    errs.append(err)
                if stage is not None:
                    stage.advance(1, last=f"{' '.join(['design', *extra])} {wall:.0f} s"
                                  + (f" (exit {rc})" if rc else ""))
            out[label] = statistics.median(walls)
            out[label + "_runs"] = walls
            out[label + "_exit_codes"] = codes
            if errs:
                out[label + "_error"] = errs[-1][:300]
    return out, None


def bench_memory(scenario: Path, repeats: int, stage=None):
    rss, walls, codes = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeats):
            wall, mb, rc, _ = _timed_child([str(MAV_IGC), "run", str(scenario), "--quiet",
                                         "--out", str(Path(tmp) / f"r{i}")], ROOT)
            rss.append(mb)
            walls.append(wall)
            codes.append(rc)
            if stage is not None:
                stage.advance(1, last=f"{mb:.0f} MB")
    # the plots are what `mav-igc run` does by default; the bench scenario has plots off,
    # so measure both
    plots = scenario.with_name("rectangle_bench_plots.toml")
    plots.write_text(scenario.read_text().replace("plots = false", "plots = true"))
    with tempfile.TemporaryDirectory() as tmp:
        wall_p, mb_p, rc_p, _ = _timed_child([str(MAV_IGC), "run", str(plots), "--quiet",
                                           "--out", str(Path(tmp) / "p")], ROOT)
    if stage is not None:
        stage.advance(1, last=f"{mb_p:.0f} MB with plots")
    mods = subprocess.run([sys.executable, "-c", "import sys, mavigc.mission.cli as c; "
                           "c._parser(); print(int('cvxpy' in sys.modules))"],
                          cwd=ROOT, capture_output=True, text=True)
    return {"peak_rss_mb": max(mb_p, statistics.median(rss)), "peak_rss_mb_no_plots":
            statistics.median(rss), "peak_rss_mb_with_plots": mb_p,
            "run_process_wall_s": statistics.median(walls), "exit_codes": codes + [rc_p],
            "cvxpy_imported_by_cli": mods.stdout.strip() == "1"}


def _verdict(key, value):
    if value is None:
        return "skipped"
    op, lim = TARGETS[key]
    return "met" if (value >= lim if op == ">=" else value <= lim) else "MISSED"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.run", description=__doc__.split(
        "\n")[0])
    ap.add_argument("--repeat", type=int, default=5,
                    help="rounds of interleaved mission workloads (3 missions each), and "
                         "runs of the other figures (median)")
    ap.add_argument("--fmus", type=Path, default=ROOT / "fmus")
    ap.add_argument("--native-fmus", type=Path, default=ROOT / "fmus" / "native",
                    help="the native FMUs (mav-igc build --native); default fmus/native")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "bench" / "bench.json")
    ap.add_argument("--skip-design", action="store_true", help="skip the synthesis rows")
    ap.add_argument("--skip-campaign", action="store_true", help="skip the campaign rows")
    ap.add_argument("--campaign-big", type=int, default=None, metavar="RUNS",
                    help="also time one campaign of RUNS runs (the issue's 1000; ~6 min)")
    ap.add_argument("--quiet", action="store_true", help="no progress, only the table")
    args = ap.parse_args(argv)
    from mavigc.mission.progress import Console

    ui = Console(quiet=args.quiet)
    t_all = time.perf_counter()
    load0 = os.getloadavg()[0]
    # this environment may set PYTHONDONTWRITEBYTECODE=1: then every fresh process would
    # compile the package's sources again (0.17 s CPU measured); pip writes the bytecode
    # of an installed package, so the bench does the same first
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(ROOT / "src" / "mavigc")],
                   check=False, capture_output=True)
    scenario, label = scenario_for_bench(args.fmus.resolve(), args.out.parent / "work")
    have_lc = importlib.util.find_spec("libcosimpy") is not None
    have_js = importlib.util.find_spec("jsbsim") is not None
    native, native_label = native_scenario_for_bench(scenario, args.native_fmus.resolve())
    n_design = 0 if args.skip_design else 1 + max(1, min(args.repeat, 3))
    ui.begin(f"bench: rectangle with {label}; {args.repeat} interleaved rounds, one core",
             stages=2 + (n_design > 0) + (not args.skip_campaign),
             note=f"{EXPECTED} (measured {EXPECTED_WHEN}); native: {native_label}")
    with ui.stage("missions: FMU master, direct loop, profile"
                  + (", libcosim" if have_lc else "")
                  + (", native FMUs" if native is not None else ""), total=args.repeat,
                  unit="round") as st:
        m = bench_missions(scenario, args.repeat, with_libcosim=have_lc, stage=st,
                           native=native, jsbsim=have_js)
        st.finish(f"real-time factor {m['realtime_factor']:.0f}, FMU / direct "
                  f"{m['overhead_ratio']:.2f}"
                  + (f"; native {m['native']['native_realtime_factor']:.0f}"
                     if "native" in m else ""))
    skipped = {}
    lc = m.pop("libcosim", None)
    nat = m.pop("native", None)
    if nat is None:
        skipped["native_realtime_factor"] = skipped["native_overhead_ratio"] = native_label
    if not have_js:
        skipped["native_over_jsbsim_loop"] = skipped["native_over_jsbsim_process"] = (
            "JSBSim is not installed (pip install jsbsim, or the bench extra: "
            "pip install -e '.[bench]'); the peer rows are skipped")
        ui.say("bench: " + skipped["native_over_jsbsim_loop"])
    if not have_lc:
        skipped["libcosim_ratio"] = "libcosimpy is not installed (pip install libcosimpy)"
    elif lc is not None and not lc["both_complete"]:
        skipped["libcosim_ratio"] = ("not the same work: our run ended "
                                     f"{m['status']!r}, libcosim's final state "
                                     f"{lc['libcosim_final']}")
    if args.skip_design:
        ds, why = None, "--skip-design"
    else:
        with ui.stage("mav-igc design once, then --quick", total=n_design,
                      unit="run") as st:
            ds, why = bench_design(max(1, min(args.repeat, 3)), stage=st)
            if ds:
                st.finish(f"design {ds['design_s']:.0f} s, --quick {ds['design_quick_s']:.0f} s")
    if why:
        skipped["design_s"] = skipped["design_quick_s"] = why
    n_mem = max(1, min(args.repeat, 3))
    with ui.stage("peak RSS of mav-igc run", total=n_mem + 1, unit="run") as st:
        mem = bench_memory(scenario, n_mem, stage=st)
        st.finish(f"{mem['peak_rss_mb']:.0f} MB")
    camp = None
    if args.skip_campaign:
        skipped["campaign"] = "--skip-campaign"
    else:
        from benchmarks.campaign import bench_campaign

        n_rounds = max(1, min(args.repeat, 3))
        with ui.stage("campaign throughput (1 worker, 2, Dask, native 2; native 1000 runs)",
                      total=4 * n_rounds + 2 + bool(args.campaign_big), unit="campaign") as st:
            camp = bench_campaign(n_rounds, big=args.campaign_big, stage=st)
            st.finish(f"{camp['campaign_runs_per_s']['2']:.2f} runs/s with 2 workers")
    big = (camp or {}).get("campaign_1000")
    if big is None:
        skipped["campaign_1000_s"] = "not asked for (--campaign-big 1000)"
    res = {
        "realtime_factor": m["realtime_factor"],
        "overhead_ratio": m["overhead_ratio"],
        "native_realtime_factor": nat["native_realtime_factor"] if nat else None,
        "native_overhead_ratio": nat["native_overhead_ratio"] if nat else None,
        "libcosim_ratio": lc["libcosim_ratio"] if lc else None,
        "design_s": ds["design_s"] if ds else None,
        "design_quick_s": ds["design_quick_s"] if ds else None,
        "per_step_us": m["per_step_us"],
        "peak_rss_mb": mem["peak_rss_mb"],
        "campaign_runs_per_s": camp["campaign_runs_per_s"] if camp else None,
        "campaign_scaling": camp["campaign_scaling"] if camp else None,
        "campaign_dask_overhead_per_run_s": (camp["campaign_dask_overhead_per_run_s"]
                                             if camp else None),
        "campaign_1000_s": big["wall_s"] if big and big["runs"] == 1000 else None,
        "cpu": m["cpu"],
        "native_over_jsbsim_loop": m["cpu"].get("native_over_jsbsim_loop"),
        "native_over_jsbsim_process": m["cpu"].get("native_over_jsbsim_process"),
        "overhead_over_floor": m["cpu"]["overhead_over_floor"],
        "native_process_cpu_s": m["cpu"].get("native_process_cpu_s"),
        "native_step_cpu_us": m["cpu"].get("native_step_cpu_us"),
        "native_fixed_cpu_ms": (m["cpu"]["native_fixed_cpu_s"] * 1e3
                                if "native_fixed_cpu_s" in m["cpu"] else None),
        "libcosim_ratio_cpu": m["cpu"].get("libcosim_ratio_cpu"),
        "libcosim_native_ratio_cpu": m["cpu"].get("libcosim_native_ratio_cpu"),
        "campaign_native_runs_per_s": (camp or {}).get("campaign_native_runs_per_s"),
        "campaign_native_1000_s": ((camp or {}).get("campaign_native_big") or {}).get("wall_s"),
        "load_1min": [load0, os.getloadavg()[0]],
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "date": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "machine": f"{_cpu_model()}, {os.cpu_count()} cores, {platform.system()} "
                   f"{platform.release()}",
        "controller": label,
        "native": native_label,
        "repeats": args.repeat,
        "targets": {k: f"{op} {v:g}" for k, (op, v) in TARGETS.items()},
        "skipped": skipped,
        "details": {"mission": {k: v for k, v in m.items() if k != "runs"},
                    "libcosim": {k: v for k, v in (lc or {}).items() if k != "runs"},
                    "native": {k: v for k, v in (nat or {}).items() if k != "runs"},
                    "design": ds or {}, "memory": mem, "bench_wall_s": None,
                    "campaign": {k: v for k, v in (camp or {}).items()
                                 if k != "measurements"}},
        "runs": {"mission": m["runs"], "libcosim": (lc or {}).get("runs"),
                 "native": (nat or {}).get("runs"),
                 "campaign": (camp or {}).get("measurements")},
    }
    res["details"]["bench_wall_s"] = time.perf_counter() - t_all
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(res, indent=1) + "\n")
    tmp.replace(args.out)
    print(format_table(res))
    print(f"\nwritten {args.out}")
    ui.say(f"bench: done in {duration(res['details']['bench_wall_s'])}")
    return 0


def _design_note(ds: dict, key: str) -> str:
    codes = ds.get(key + "_exit_codes", [])
    if any(codes):
        return f"exit codes {codes}: {ds.get(key + '_error', '')[:70]}"
    if key == "design_s":
        return "exit 0: reproduces the packaged gains bit for bit"
    return f"exit 0, {len(codes)} run(s)"


def format_table(res: dict) -> str:
    d = res["details"]
    mi, lc, mem, nat = d["mission"], d["libcosim"], d["memory"], d.get("native") or {}
    ps = res["per_step_us"]

    def f(v, fmt="{:.2f}"):
        return "-" if v is None else fmt.format(v)

    rows = [
        ("realtime_factor", "1 mission speed, FMU master (sim s / wall s)", res["realtime_factor"],
         f"{mi['sim_s']:.2f} s simulated in {mi['fmu_wall_s']:.3f} s; steady "
         f"{mi['realtime_factor_steady']:.0f}; rounds "
         + " ".join(f"{r:.0f}" for r in mi["realtime_factor_rounds"])),
        ("overhead_ratio", "2 FMU master / direct loop", res["overhead_ratio"],
         f"direct {mi['direct_wall_s']:.3f} s, RTF {mi['direct_realtime_factor']:.0f}; "
         f"floor {mi['overhead_ratio_floor']:.2f} ({mi['fmi_calls_per_tick']} FMI calls/tick "
         f"x {mi['fmi_call_floor_us']:.2f} us)"),
        ("native_realtime_factor", "1n mission speed, native FMUs, FMU master",
         res["native_realtime_factor"],
         f"{res['native']}; {nat['native_wall_s']:.3f} s; steady step "
         f"{nat['native_step_us']:.1f} us (RTF {nat['native_realtime_factor_steady']:.0f}; "
         f"fixed {nat['native_fixed_s'] * 1e3:.0f} ms); "
         f"{nat['native_vs_pythonfmu_speedup']:.1f}x the "
         f"pythonfmu FMUs; on CPU time {nat['native_realtime_factor_cpu']:.0f} (pythonfmu "
         f"{nat['realtime_factor_cpu']:.0f}); same mission: {nat['same_mission']}" if nat else
         res["skipped"].get("native_realtime_factor", "")),
        ("native_overhead_ratio", "2n native FMU master / direct loop",
         res["native_overhead_ratio"], "paired per round with the direct loop" if nat else
         res["skipped"].get("native_overhead_ratio", "")),
        ("libcosim_ratio", "4 libcosim / ours", res["libcosim_ratio"],
         f"libcosim {f(lc.get('libcosim_wall_s'), '{:.3f}')} s" if lc else
         res["skipped"].get("libcosim_ratio", "")),
        ("design_s", "5 mav-igc design --check [s]", res["design_s"],
         res["skipped"].get("design_s", "") or _design_note(d["design"], "design_s")),
        ("design_quick_s", "5 mav-igc design --quick [s]", res["design_quick_s"],
         res["skipped"].get("design_quick_s", "") or _design_note(d["design"],
                                                                  "design_quick_s")),
        ("peak_rss_mb", "6 mav-igc run peak RSS [MB]", res["peak_rss_mb"],
         f"no plots {mem['peak_rss_mb_no_plots']:.0f}, plots {mem['peak_rss_mb_with_plots']:.0f}"
         f", cvxpy imported: {mem['cvxpy_imported_by_cli']}"),
    ]
    out = [f"mav-igc benchmarks  {res['date']}  {res['machine']}  Python {res['python']}",
           f"rectangle, controller: {res['controller']}; {mi['ticks']} ticks "
           f"({mi['reason']}); median of {res['repeats']} interleaved rounds of "
           f"{mi['per_round']} missions, one core; machine-speed probe spread "
           f"{mi['probe_spread']:.2f}x over the rounds",
           "",
           f"{'figure':<48} {'value':>10}  {'target':>9}  {'':<7} note"]
    for key, name, val, note in rows:
        out.append(f"{name:<48} {f(val):>10}  {res['targets'][key]:>9}  "
                   f"{_verdict(key, val):<7} {note}")
    out += ["", f"3 where the time goes, per macro step [us] ({mi['sim_s'] / mi['ticks']:g} s):",
            f"  plant {ps['plant']:.1f}   controller {ps['controller']:.1f}   supervisor "
            f"{ps['supervisor']:.1f}   master (FMI calls, pythonfmu bridge, recording) "
            f"{ps['master']:.1f}   = FMU step {mi['fmu_loop_step_us']:.1f} (+ fixed load/"
            f"instantiate/free {mi['fmu_fixed_s'] * 1e3:.0f} ms per mission)",
            f"  direct loop step {mi['direct_step_us']:.1f} (its own bookkeeping "
            f"{mi['direct_loop_own_us']:.1f})"]
    out += ["", format_cpu(res)]
    if d.get("campaign"):
        from benchmarks.campaign import format_campaign

        out += ["", "7 " + format_campaign(d["campaign"])]
    return "\n".join(out)


def format_cpu(res: dict) -> str:
    """The figures of issue 24, on CPU time, each with its rounds' spread (max / min)."""
    c, t = res["cpu"], res["targets"]
    rounds = res["repeats"]

    def f(v, fmt="{:.2f}"):
        return "-" if v is None else fmt.format(v)

    def sp(key):
        v = c.get(key)
        return "" if v is None else f"spread {v:.2f}x"

    rows = [
        ("native_over_jsbsim_loop", "native loop RTF / JSBSim c172x loop RTF",
         res.get("native_over_jsbsim_loop"),
         f"ours {f(c.get('native_loop_realtime_factor_cpu'), '{:.0f}')} "
         f"({f(c.get('native_step_cpu_us'), '{:.2f}')} us/tick), JSBSim "
         f"{f(c.get('jsbsim_loop_realtime_factor_cpu'), '{:.0f}')}; "
         f"{sp('native_over_jsbsim_loop_spread')}"),
        ("native_over_jsbsim_process", "native whole process / JSBSim whole process",
         res.get("native_over_jsbsim_process"),
         f"mav-igc run --no-plots {f(c.get('native_process_cpu_s'), '{:.3f}')} s CPU (RTF "
         f"{f(c.get('native_process_realtime_factor_cpu'), '{:.0f}')}), JSBSim process "
         f"{f(c.get('jsbsim_process_cpu_s'), '{:.3f}')} s (RTF "
         f"{f(c.get('jsbsim_process_realtime_factor_cpu'), '{:.0f}')}); "
         f"{sp('native_over_jsbsim_process_spread')}"),
        ("native_process_cpu_s", "native mav-igc run --no-plots, CPU [s]",
         res.get("native_process_cpu_s"), sp("native_process_cpu_spread")),
        ("native_step_cpu_us", "native master tick, CPU [us]", res.get("native_step_cpu_us"),
         f"mission minus a 1-tick mission; {sp('native_loop_rtf_cpu_spread')}"),
        ("native_fixed_cpu_ms", "native fixed cost per mission, CPU [ms]",
         res.get("native_fixed_cpu_ms"), "FMUs extracted once per process (fmu_cache)"),
        ("overhead_over_floor", "pythonfmu FMU/direct over its floor - 1",
         res.get("overhead_over_floor"),
         f"FMU/direct {f(c.get('overhead_ratio_cpu'))} ({sp('overhead_ratio_cpu_spread')}),"
         f" floor {f(c.get('overhead_floor_cpu'))}"),
        ("libcosim_ratio_cpu", "libcosim / ours, pythonfmu set (whole mission)",
         res.get("libcosim_ratio_cpu"), sp("libcosim_ratio_cpu_spread")),
        ("libcosim_native_ratio_cpu", "libcosim / ours, native set (loop)",
         res.get("libcosim_native_ratio_cpu"),
         f"whole mission {f(c.get('libcosim_native_whole_ratio_cpu'))}; "
         f"{sp('libcosim_native_ratio_cpu_spread')}"),
    ]
    out = [f"issue 24 figures on CPU time (process_time in each worker; whole processes: "
           f"getrusage), {rounds} rounds paired; probe spread {f(c.get('probe_cpu_spread'))}x "
           f"on CPU, {f(res['details']['mission'].get('probe_spread'))}x on wall time; load "
           + " -> ".join(f"{x:.1f}" for x in res.get("load_1min", [])),
           f"  {'figure':<46} {'value':>9}  {'target':>9}  {'':<7} note"]
    for key, name, val, note in rows:
        out.append(f"  {name:<46} {f(val):>9}  {t.get(key, '-'):>9}  "
                   f"{_verdict(key, val) if key in TARGETS else '':<7} {note}")
    return "\n".join(out)


if __name__ == "__main__":
    sys.exit(main())
