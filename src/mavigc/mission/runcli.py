"""`mav-igc run SCENARIO [--out DIR] [--quiet]`.

Exit codes: 0 every waypoint reached or declared infeasible by the algorithm;
1 the mission failed (crash, stall, divergence, timeout with waypoints pending,
missed waypoint, FMU error), or its result could not be written (a full disk: one line
naming the file; nothing written); 2 bad input (raised as InputError, printed by the CLI;
also another mav-igc writing the same --out); 130 / 143 interrupted by SIGINT / SIGTERM
(the partial result is written without its plots, status "interrupted").
"""

from __future__ import annotations

import sys
from pathlib import Path

__all__ = ["add_arguments_run", "run_run", "format_summary"]


def add_arguments_run(parser) -> None:
    parser.add_argument("scenario", type=Path, help="scenario TOML file (see scenarios/README.md)")
    parser.add_argument("--out", type=Path, default=None,
                        help="result folder (default: results/<scenario name>/)")
    parser.add_argument("--quiet", action="store_true",
                        help="print nothing but warnings and, when the mission fails, one line "
                             "on stderr (the result folder is written all the same)")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    parser.add_argument("--scheme", choices=("gauss-seidel", "jacobi"), default=None,
                        help="stepping scheme (default: the scenario's [system] scheme)")
    parser.add_argument("--direct", action="store_true",
                        help="run the components in process (no FMUs, no FMI)")


def _f(x, fmt="{:.2f}") -> str:
    return "-" if x is None else fmt.format(x)


def _pct(x) -> str:
    return "-" if x is None else f"{100 * x:.1f} %"


def format_summary(summary: dict, out_dir: Path, command_s: float | None = None,
                   files: list[str] | None = None, direct: bool = False) -> str:
    """The summary a person reads after a run (stdout): the outcome with the stop reason
    once, the wall times (which is which), where the results are, the waypoint table and
    the metrics with their units.

    command_s: wall time of the whole command [s] (None: not said). files: the files
    written (None: the usual ones). direct: the run was in process (no FMUs).
    """
    from mavigc.cosim.result import short_reason
    from mavigc.mission.results import never_active, waypoint_count

    wps = summary["waypoints"]
    wall = (f"wall time {summary['wall_time_s']:.2f} s for the "
            + ("in-process loop" if direct else
               "co-simulation (FMU loading, initialisation, steps)"))
    if command_s is not None:
        wall += f", {command_s:.1f} s for the whole command"
    plots = files is None or any(f.endswith(".png") for f in files)
    lines = [f"{summary['scenario']}: {summary['status'].upper()} - "
             f"{short_reason(summary['reason'])}; {waypoint_count(wps)}",
             f"  simulated {summary['sim_time_s']:.2f} s; {wall}",
             f"  results in {out_dir}/ (summary.md, summary.json, timeseries.csv"
             + (", plots" if plots else "") + ")",
             "  wp   north [m]   east [m]  status       time [s]  closest [m]"]
    skip = never_active(wps)
    for w in wps:
        closest = "not flown to" if w["index"] in skip else _f(w["closest_approach_m"])
        lines.append(f"  {w['index']:>2}  {w['north']:>10.1f} {w['east']:>10.1f}  "
                     f"{w['status']:<11} {_f(w['time_s']):>9} {closest:>12}")
    m = summary["metrics"]
    sat = m["saturation_fraction"]
    lines += [
        f"  elevator {_f(m['elevator_min_deg'])} .. {_f(m['elevator_max_deg'])} deg   "
        f"rudder {_f(m['rudder_min_deg'])} .. {_f(m['rudder_max_deg'])} deg   "
        f"thrust max {_f(m['thrust_max_n'], '{:.3f}')} N",
        f"  airspeed {_f(m['airspeed_min'])} .. {_f(m['airspeed_max'])} m/s   "
        f"altitude {_f(m['altitude_min'])} .. {_f(m['altitude_max'])} m",
        f"  cross-track error (from the active leg) RMS {_f(m['cross_track_rms_m'])} m   "
        f"roll-hold mode {_f(m['roll_hold_time_s'])} s of {summary['sim_time_s']:.2f} s",
        f"  time at a limit: elevator {_pct(sat.get('elevator'))}, rudder "
        f"{_pct(sat.get('rudder'))}, thrust {_pct(sat.get('thrust'))} of the flight",
    ]
    return "\n".join(lines)


def run_run(args) -> int:
    from mavigc.cosim.result import short_reason
    from mavigc.mission.progress import Console
    from mavigc.mission.run import run_scenario

    ui = Console(quiet=args.quiet)
    mission = run_scenario(args.scenario, out=args.out, progress=ui.bars,
                           plots=False if args.no_plots else None, direct=args.direct,
                           scheme=args.scheme, console=ui, keep_rows=False)
    files = sorted(p.name for p in mission.out_dir.iterdir())
    ui.result(format_summary(mission.summary, mission.out_dir, ui.elapsed, files,
                             direct=args.direct))
    sig = mission.interrupt_signal
    if sig:
        from mavigc.cosim.interrupt import exit_code, signal_name

        what = (mission.summary["reason"] if mission.summary["status"] == "interrupted" else
                f"{signal_name(sig)} after the run ended ({mission.summary['status']})")
        print(f"mav-igc run: {what}; written to {mission.out_dir}", file=sys.stderr)
        return exit_code(sig)
    if args.quiet and not mission.ok:
        print(f"{mission.summary['scenario']}: {mission.summary['status']} - "
              f"{short_reason(mission.summary['reason'])}", file=sys.stderr)
    return 0 if mission.ok else 1
