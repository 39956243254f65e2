"""Fly the baseline controller in the IGC's place, in process, and measure it (issue 19).

    .venv/bin/python tools/baseline_flights.py missions [--guidance pn,l1] [--json FILE]
    .venv/bin/python tools/baseline_flights.py matrix [--guidance pn,l1] [--controller
        baseline|igc] [--workers N] [--json FILE]

A driver, not a mission-layer feature: the role check of `mission.roles` (being redesigned
on main) demands every IGC input and its gain_file from a controller, so this script builds
each scenario's System as `mission.scenario.build_system` does (every file and key checked,
the IGC in the controller slot), then swaps the controller component for the baseline's
stepper (`baseline.stepper.STEPPER`, its own parameters: guidance, param_file) and rewires
its inputs by name: an input the IGC also has keeps the IGC's source (the plant or, with
[sensors], the sensors' measurement), the others come from the component that publishes
that name (the supervisor's cross_track, track_angle_error, rho; the plant's or the
sensors' gps_v_north, gps_v_east). `master.system.resolve` checks every connection (names,
output -> input, types, units). The run is `master.direct.run_direct`, the summary
`mission.results.summarize`, as `mav-igc run --direct` does.

`missions`: every scenario of scenarios/ and scenarios/suite/ x {Gauss-Seidel, Jacobi} x
guidance, one table line each: outcome (waypoints reached / infeasible / missed / pending),
cross-track RMS and max against the leg lines, closest approach per waypoint, time, effort
(integral of |u - u_trim| per channel), saturation time, airspeed envelope.
`matrix`: `mission.robustness.PERTURBATIONS` (nominal + 18) x schemes x the 16 missions,
as `mav-igc robustness`, with the baseline (or the IGC, for the same-machine comparison).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
SCHEMES = ("gauss-seidel", "jacobi")


def scenario_paths() -> list[Path]:
    """Every scenario file of scenarios/ and scenarios/suite/ (mav-igc robustness's set)."""
    return sorted((REPO / "scenarios").glob("*.toml")) + sorted(
        (REPO / "scenarios" / "suite").glob("*.toml"))


def _source(name: str, system, old: dict):
    """(role, output) feeding the baseline input `name`: the IGC's source of the same
    input, else the supervisor's, the sensors' (measured) or the plant's output `name`."""
    from mavigc.cosim.system import Connection
    from mavigc.mission.roles import SENSED

    if name in old:
        return old[name]
    roles = {c.role: c for c in system.components}
    for role in ("supervisor", "sensors", "plant"):
        c = roles.get(role)
        if c is None:
            continue
        var = SENSED.get(name, name) if role == "sensors" else name
        v = c.interface.variables.get(var)
        if v is not None and v.causality == "output":
            return Connection(role, var, "controller", name)
    raise KeyError(f"no component publishes '{name}' for the baseline")


def swap_controller(system, parameters: dict, stepper=None, fmu=None):
    """`system` with its controller replaced by the baseline (in process: `stepper`, by
    default the baseline's; or the FMU file `fmu`), parameters its own, its inputs wired by
    name; resolved (every connection checked)."""
    from mavigc.components.baseline.interface import DECLARATION
    from mavigc.cosim.system import Component, resolve

    if stepper is None and fmu is None:
        from mavigc.components.baseline.stepper import STEPPER as stepper
    decl = stepper.declaration if stepper is not None else DECLARATION
    old = {c.to_var: c for c in system.connections if c.to_role == "controller"}
    keep = [c for c in system.connections if c.to_role != "controller"]
    new = [replace(_source(n, system, old), to_var=n) for n in decl.inputs]
    ctl = Component("controller", None if fmu is None else Path(fmu), parameters, decl.step,
                    stepper=stepper)
    comps = tuple(ctl if c.role == "controller" else c for c in system.components)
    return resolve(replace(system, components=comps, connections=tuple(keep + new)))


def build(path, scheme: str | None = None, controller: str = "baseline",
          guidance: str = "pn", perturbation=None, param_file: str = ""):
    """(System, RunOptions, Scenario) of a scenario file flown by `controller` ("baseline"
    or "igc") under `scheme` (None: the file's), on the plant of `perturbation` (a
    `mission.robustness.Perturbation`; None: nominal)."""
    from mavigc.mission.campaign.plantscale import scaled_stepper
    from mavigc.mission.robustness import delayed_stepper
    from mavigc.mission.roles import ROLES
    from mavigc.mission.scenario import build_system, load_scenario

    scenario = load_scenario(path, check_fmus=False)
    if scheme is not None:
        scenario = replace(scenario, scheme=scheme)
    steppers = {}
    if perturbation is not None and perturbation.factors:
        steppers["plant"] = scaled_stepper(ROLES["plant"].stepper(),
                                           dict(perturbation.factors), "")
    delay = perturbation.delay if perturbation is not None else 0
    if controller == "igc":
        if delay:
            steppers["controller"] = delayed_stepper(ROLES["controller"].stepper(), delay)
        system, options = build_system(scenario, direct=True, steppers=steppers or None)
        return system, options, scenario
    from mavigc.components.baseline.stepper import STEPPER

    system, options = build_system(scenario, direct=True, steppers=steppers or None)
    stepper = delayed_stepper(STEPPER, delay) if delay else STEPPER
    return swap_controller(system, parameters(guidance, param_file), stepper), options, \
        scenario


def parameters(guidance: str = "pn", param_file: str = "") -> dict:
    """The baseline's FMU parameters of a flight."""
    return {"guidance": guidance, **({"param_file": param_file} if param_file else {})}


def fly(path, scheme: str | None = None, controller: str = "baseline", guidance: str = "pn",
        perturbation=None, param_file: str = "", record: bool = True):
    """Fly one scenario: (RunResult, summary dict) (`mission.results.summarize`)."""
    from mavigc.cosim.direct import run_direct
    from mavigc.mission.results import summarize

    system, options, scenario = build(path, scheme, controller, guidance, perturbation,
                                      param_file)
    result = run_direct(system, replace(options, record=record))
    return result, summarize(result, scenario.name, scenario.waypoints), scenario


# ------------------------------------------------------------------ per-mission metrics
def leg_errors(result, waypoints) -> np.ndarray:
    """|distance| [m] of the true position from the active leg's line (start -> first
    waypoint, then waypoint to waypoint), as mission.results' cross-track RMS."""
    north, east = result.signal("plant.north"), result.signal("plant.east")
    idx = np.clip(result.signal("supervisor.waypoint_index").astype(int), 0,
                  len(waypoints) - 1)
    wp = np.asarray(waypoints, float)[:, :2]
    a = np.where((idx > 0)[:, None], wp[np.maximum(idx - 1, 0)],
                 np.array([north[0], east[0]]))
    b = wp[idx]
    ab = b - a
    length = np.hypot(ab[:, 0], ab[:, 1])
    cross = np.abs(ab[:, 0] * (east - a[:, 1]) - ab[:, 1] * (north - a[:, 0]))
    return np.where(length > 1e-9, cross / np.maximum(length, 1e-9),
                    np.hypot(north - b[:, 0], east - b[:, 1]))


def metrics(result, summary: dict, scenario) -> dict:
    """The issue's per-mission figures from the time series (true plant signals)."""
    from mavigc.components.baseline.params import load_params

    t = result.time
    dt = np.diff(t)
    p = load_params()
    trim = {"elevator": p.elevator_trim, "rudder": p.rudder_trim, "thrust": p.thrust_trim}
    effort = {}
    for ch, u0 in trim.items():
        u = result.signal(f"controller.{ch}_cmd")
        effort[ch] = float(np.sum(np.abs(u[:-1] - u0) * dt)) if len(t) > 1 else 0.0
    e = leg_errors(result, scenario.waypoints)
    wps = summary["waypoints"]
    count = {s: sum(w["status"] == s for w in wps)
             for s in ("reached", "infeasible", "missed", "pending")}
    return {"status": summary["status"], "reason": summary["reason"],
            "time_s": float(summary["sim_time_s"]), **count,
            "cross_track_rms_m": float(np.sqrt(np.mean(e ** 2))),
            "cross_track_max_m": float(np.max(e)),
            "closest_approach_m": [w["closest_approach_m"] for w in wps],
            "effort": effort,
            "saturation_s": {ch: float(result.signal(f"plant.sat_time_{ch}")[-1])
                             for ch in trim},
            "airspeed_min": float(np.min(result.signal("plant.airspeed"))),
            "airspeed_max": float(np.max(result.signal("plant.airspeed")))}


def _mission_case(args):
    path, scheme, controller, guidance = args
    result, summary, scenario = fly(path, scheme, controller, guidance)
    return {"mission": Path(path).stem, "scheme": scheme, "controller": controller,
            "guidance": guidance if controller == "baseline" else "-",
            **metrics(result, summary, scenario)}


def _pool_map(fn, cases, workers: int):
    if workers <= 1:
        return [fn(c) for c in cases]
    import multiprocessing as mp

    with mp.get_context("spawn").Pool(min(workers, len(cases))) as pool:
        return pool.map(fn, cases, chunksize=1)


def run_missions(guidances, controllers, workers: int) -> list[dict]:
    cases = [(str(p), s, c, g) for p in scenario_paths() for s in SCHEMES for c in controllers
             for g in (guidances if c == "baseline" else ("-",))]
    return _pool_map(_mission_case, cases, workers)


def missions_table(rows: list[dict]) -> str:
    head = ("| mission | scheme | controller | outcome (reached/skipped/missed/pending) | "
            "time [s] | cross-track RMS / max [m] | closest approach per waypoint [m] | "
            "effort e/r/t [rad s, rad s, N s] | saturation e/r/t [s] | airspeed [m/s] |")
    out = [head, "|" + "---|" * 10]
    for r in rows:
        who = r["controller"] if r["controller"] == "igc" else f"baseline {r['guidance']}"
        ca = ", ".join("-" if c is None else f"{c:.1f}" for c in r["closest_approach_m"])
        ef, sa = r["effort"], r["saturation_s"]
        out.append(
            f"| {r['mission']} | {r['scheme']} | {who} | {r['status']} ({r['reached']}/"
            f"{r['infeasible']}/{r['missed']}/{r['pending']}) | {r['time_s']:.1f} | "
            f"{r['cross_track_rms_m']:.1f} / {r['cross_track_max_m']:.1f} | {ca} | "
            f"{ef['elevator']:.2f}, {ef['rudder']:.2f}, {ef['thrust']:.2f} | "
            f"{sa['elevator']:.1f}, {sa['rudder']:.1f}, {sa['thrust']:.1f} | "
            f"{r['airspeed_min']:.2f}-{r['airspeed_max']:.2f} |")
    return "\n".join(out)


# ------------------------------------------------------------------ the robustness matrix
def _matrix_case(args):
    path, scheme, pert, controller, guidance = args
    from mavigc.fmi.errors import InputError

    try:
        _, summary, _ = fly(path, scheme, controller, guidance, pert, record=True)
    except (InputError, FloatingPointError) as exc:
        return {"mission": Path(path).stem, "scheme": scheme, "perturbation": pert.name,
                "status": "error", "reason": str(exc), "t_end": 0.0, "waypoints": []}
    return {"mission": Path(path).stem, "scheme": scheme, "perturbation": pert.name,
            "status": summary["status"], "reason": summary["reason"],
            "t_end": float(summary["sim_time_s"]),
            "waypoints": [w["status"] for w in summary["waypoints"]]}


def run_matrix(controller: str, guidance: str, workers: int) -> list[dict]:
    from mavigc.mission.robustness import PERTURBATIONS

    cases = [(str(p), s, pert, controller, guidance) for p in scenario_paths()
             for s in SCHEMES for pert in PERTURBATIONS]
    return _pool_map(_matrix_case, cases, workers)


def matrix_table(flights: list[dict]) -> str:
    """As `mav-igc robustness`: missions x schemes, perturbations x schemes, the total
    with its Wilson 95 % interval, and how many complete flights skipped a waypoint."""
    from mavigc.mission.campaign.report import wilson
    from mavigc.mission.robustness import PERTURBATIONS

    def cell(sel):
        return f"{sum(f['status'] == 'complete' for f in sel)}/{len(sel)}"

    lines = ["| mission | gauss-seidel | jacobi |", "|---|---|---|"]
    for m in dict.fromkeys(f["mission"] for f in flights):
        lines.append(f"| {m} | " + " | ".join(cell([f for f in flights if f["mission"] == m
                                                    and f["scheme"] == s])
                                               for s in SCHEMES) + " |")
    lines += ["", "| perturbation | gauss-seidel | jacobi |", "|---|---|---|"]
    for p in PERTURBATIONS:
        lines.append(f"| {p.name} | " + " | ".join(
            cell([f for f in flights if f["perturbation"] == p.name and f["scheme"] == s])
            for s in SCHEMES) + " |")
    ok = [f for f in flights if f["status"] == "complete"]
    lo, hi = wilson(len(ok), len(flights))
    skipped = sum("infeasible" in f["waypoints"] for f in ok)
    lines += ["", f"complete: {len(ok)} of {len(flights)} = "
                  f"{100 * len(ok) / max(len(flights), 1):.1f} % (Wilson 95 %: "
                  f"{100 * (lo or 0):.1f}-{100 * (hi or 0):.1f} %); of them {skipped} declared "
                  "a waypoint infeasible"]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("what", choices=("missions", "matrix"))
    ap.add_argument("--guidance", default="pn,l1", help="baseline guidance variants")
    ap.add_argument("--controller", default="baseline", help="baseline, igc or both (,)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--json", default=None, help="write every row as JSON")
    args = ap.parse_args(argv)
    guidances = tuple(g for g in args.guidance.split(",") if g)
    controllers = tuple(c for c in args.controller.split(",") if c)
    t0 = time.perf_counter()
    if args.what == "missions":
        rows = run_missions(guidances, controllers, args.workers)
        print(missions_table(rows))
        ok = sum(r["status"] == "complete" for r in rows)
        print(f"\ncomplete: {ok} of {len(rows)}")
    else:
        rows = []
        for c in controllers:
            for g in (guidances if c == "baseline" else ("-",)):
                flights = run_matrix(c, g, args.workers)
                for f in flights:
                    f.update(controller=c, guidance=g)
                rows += flights
                print(f"\n### {c}{'' if c == 'igc' else ' ' + g}\n")
                print(matrix_table(flights))
                for f in flights:
                    if f["status"] != "complete":
                        print(f"  {f['mission']} / {f['scheme']} / {f['perturbation']}: "
                              f"{f['status']} at t = {f['t_end']:.1f} s ({f['reason']})")
    print(f"{len(rows)} flights in {time.perf_counter() - t0:.0f} s wall", file=sys.stderr)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1, default=str) + "\n")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(REPO / "src"))
    sys.exit(main())
