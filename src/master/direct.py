"""The mission loop in process, without FMI: `run_direct(scenario_path) -> DirectRun`.

Same scenario file, same model code, same schedule as `mav-igc run`, but the plant,
supervisor and controller are called as Python functions instead of through three FMUs:

- plant: `plant.integrate.advance_sampled` with ceil(dt / substep) equal substeps, GPS fix at
  the first substep end at or after each k * gps_period, saturation timers,
  `plant.dynamics.air_data` for the air data (exactly what `plant.fmu.MavPlantSlave.step` does);
- supervisor: `supervisor.algorithm.update` at every sample instant, then `output`
  (what `supervisor.fmu.WaypointSupervisorSlave.step` does);
- controller: `controller.law.update` on the sampled inputs (what the IgcController FMU
  does), or any object with the `DirectController` protocol (e.g. `TrimHold`, the
  open-loop stand-in used while a controller is not available).

Stepping is the master's default: integer ticks t_k = k * tick (tick = 0.02 s), in the
scenario's Gauss-Seidel order (default supervisor, controller, plant), each component
reading the latest outputs of the others. The stop conditions are the scenario's (mission
complete, ground contact, stall held for `stall_time`, non-finite values), evaluated after
initialisation and after every tick like `master.engine.run_system`.

What it is for: many runs of one scenario (Monte Carlo, tuning, regression) where the FMI
boundary is not what is being studied; it is 2.7x faster than the FMU master on the
rectangle (docs/benchmarks.md, 2026-12-14). What it is *not*: a check of the FMUs
themselves.
`tests/test_direct.py` runs both on the same scenario and requires the same rows to
round-off, which is also why the overhead figure of the benchmarks compares like with like.

The result is a `master.engine.RunResult` with the same column names ("role.variable") as
the FMU master records, so `master.results.summarize` / `write_results` work on it.

Limits: one rate for all three components (the default 0.02 s; a scenario with other
steps raises `DirectLoopError`); custom `system.connections` are not supported (the
default wiring of `master.roles.DEFAULT_CONNECTIONS` is used and checked for).
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from fmikit.errors import InputError
from master.engine import RunResult
from master.roles import DEFAULT_CONNECTIONS, ROLES
from master.scenario import Scenario, load_scenario
from master.system import NS_PER_S

__all__ = ["DirectController", "DirectLoopError", "DirectRun", "LawController", "TrimHold",
           "default_controller", "run_direct", "PLANT_OUTPUTS", "SUPERVISOR_OUTPUTS",
           "CONTROLLER_OUTPUTS"]

#: plant outputs in MavPlant's modelDescription order
PLANT_OUTPUTS = ("north", "east", "h", "u", "v", "w", "p", "q", "r", "phi", "theta", "psi",
                 "elevator", "rudder", "airspeed", "alpha", "beta", "thrust", "gps_north",
                 "gps_east", "sat_time_elevator", "sat_time_rudder", "sat_time_thrust")
#: supervisor outputs in WaypointSupervisor's modelDescription order
SUPERVISOR_OUTPUTS = ("miss_distance", "rho", "range", "mode", "phi_ref", "waypoint_index",
                      "mission_complete", "n_reached", "n_infeasible", "n_missed",
                      "last_event")
CONTROLLER_OUTPUTS = ("elevator_cmd", "rudder_cmd", "thrust_cmd")


class DirectLoopError(InputError):
    """A scenario the direct loop cannot run (names the file and the key)."""


class DirectController(Protocol):
    """What the direct loop needs from a controller.

    `initial()` -> (elevator_cmd, rudder_cmd, thrust_cmd) before the first sample;
    `step(t, y)` -> the command held from t, for
    y = (q, theta, h, p, r, phi, miss_distance, mode, phi_ref, h_ref) at t (the
    IgcController FMU's inputs, in `controller.law.LawInput` order).
    """

    def initial(self) -> tuple[float, float, float]: ...

    def step(self, t: float, y: tuple) -> tuple[float, float, float]: ...


class TrimHold:
    """Open-loop stand-in: holds the paper's trim commands (like tests/master_toys/
    standin_igc.py): elevator -0.2592 rad, rudder 0.1255 rad, thrust 0.231 N."""

    def __init__(self, command: tuple[float, float, float] = (-0.2592, 0.1255, 0.231)):
        self.command = tuple(float(c) for c in command)

    def initial(self):
        return self.command

    def step(self, t, y):
        return self.command


class LawController:
    """`controller.law` with the gain files the IgcController FMU would load.

    gain_file, rollhold_gain_file: "" = the packaged gains (the FMU's parameters of the
    same names and defaults).
    """

    def __init__(self, gain_file: str = "", rollhold_gain_file: str = ""):
        from controller import law

        self._law = law
        self.params = law.load_law_params(gain_file, rollhold_gain_file)
        self._x = law.initial_state(self.params)

    def initial(self):
        self._x = self._law.initial_state(self.params)
        return tuple(self._law.output(0.0, self._x, None, self.params).tolist())

    def step(self, t, y):
        law = self._law
        self._x = law.update(t, self._x, y, self.params)
        return tuple(law.output(t, self._x, y, self.params).tolist())


def default_controller(gain_file: str = "", rollhold_gain_file: str = "") -> DirectController:
    """The real control law (`LawController`); `DirectLoopError` when it is not available."""
    try:
        return LawController(gain_file, rollhold_gain_file)
    except (ImportError, InputError) as exc:
        raise DirectLoopError(f"controller law not available ({exc}); pass "
                              f"controller=TrimHold() for an open-loop run") from None


@dataclass
class DirectRun:
    """A direct run: the rows (`result`, a RunResult) and the mission summary."""

    scenario: Scenario
    result: RunResult
    summary: dict[str, Any]
    #: with profile=True: accumulated wall time per part [s]
    #: {"plant", "controller", "supervisor", "loop"} ("loop": recording, stops, copying)
    profile: dict[str, float] = field(default_factory=dict)
    ticks: int = 0

    @property
    def ok(self) -> bool:
        return self.summary["status"] == "complete"


def _plant_setup(scenario: Scenario):
    from plant.fmu import _SLOT, DEFAULT_GPS_PERIOD, DEFAULT_SUBSTEP, PAPER_INITIAL
    from plant.params import load_params
    from plant.state import N_STATES

    given = dict(scenario.component("plant").parameters)
    known = {f"init_{k}" for k in PAPER_INITIAL} | {"gps_period", "substep", "param_file",
                                                    "wind_north", "wind_east", "wind_down"}
    for k in given:
        if k not in known:
            raise DirectLoopError(f"{scenario.path}: key 'plant.parameters.{k}': not a "
                                  f"parameter of the plant (known: {', '.join(sorted(known))})")
    x = [0.0] * N_STATES
    for key, slot in _SLOT.items():
        x[slot] = float(given.get(f"init_{key}", PAPER_INITIAL[key]))
    substep = float(given.get("substep", DEFAULT_SUBSTEP))
    gps_period = float(given.get("gps_period", DEFAULT_GPS_PERIOD))
    for name, value in (("substep", substep), ("gps_period", gps_period)):
        if not (math.isfinite(value) and value > 0):
            raise DirectLoopError(f"{scenario.path}: key 'plant.parameters.{name}': must be "
                                  f"a positive number of s, got {value!r}")
    wind = tuple(float(given.get(k, 0.0)) for k in ("wind_north", "wind_east", "wind_down"))
    return load_params(given.get("param_file") or None), x, substep, gps_period, wind


def _supervisor_params(scenario: Scenario):
    from dataclasses import fields

    from supervisor.fmu import _DEFAULTS
    from supervisor.params import SupervisorParams, parse_waypoints

    given = dict(scenario.component("supervisor").parameters)
    values = {f.name: getattr(_DEFAULTS, f.name) for f in fields(SupervisorParams)
              if f.name != "waypoints"}
    for k, v in given.items():
        if k == "waypoints":
            continue
        if k not in values:
            raise DirectLoopError(f"{scenario.path}: key 'supervisor.parameters.{k}': not a "
                                  f"parameter of the supervisor")
        values[k] = v
    wps = parse_waypoints(str(given["waypoints"]), source="parameter 'waypoints'")
    return SupervisorParams(waypoints=wps, **values)


def _check_layout(scenario: Scenario) -> float:
    if tuple(scenario.connections) != tuple(DEFAULT_CONNECTIONS):
        raise DirectLoopError(f"{scenario.path}: key 'system.connections': the direct loop "
                              "runs the default wiring only")
    steps = {c.role: (c.step if c.step is not None else 0.02) for c in scenario.components}
    if len(set(steps.values())) != 1:
        raise DirectLoopError(f"{scenario.path}: the direct loop needs one step for all "
                              f"components, got {steps}")
    return next(iter(steps.values()))


def run_direct(scenario_path: str | Path | Scenario, *, controller: DirectController | None = None,
               duration: float | None = None, stop: bool = True, record: bool = True,
               profile: bool = False) -> DirectRun:
    """Run a scenario in process (no FMI); return the rows and the mission summary.

    controller: None = the real `controller.law` with the scenario's gain file.
    duration: override the scenario's duration [s] (a multiple of the tick).
    stop: evaluate the scenario's stop conditions (else run the whole duration).
    record: keep every row (else only the last row is returned: the cheapest
        Monte Carlo setting; the summary is then computed on that one row).
    profile: time the plant, controller and supervisor calls (six perf_counter calls per
        tick).
    """
    from master.results import summarize
    from plant.dynamics import air_data, at_limits, saturate_inputs
    from plant.integrate import advance_sampled
    from plant.state import S
    from supervisor.algorithm import SupervisorInputs, initial_state, output, update

    scenario = (scenario_path if isinstance(scenario_path, Scenario)
                else load_scenario(scenario_path, check_fmus=False))
    step = _check_layout(scenario)
    tick_ns = int(round(step * NS_PER_S))
    dur = scenario.duration if duration is None else float(duration)
    n_ticks = int(round(dur * NS_PER_S)) // tick_ns
    if n_ticks * tick_ns != int(round(dur * NS_PER_S)):
        raise DirectLoopError(f"{scenario.path}: duration {dur} s is not a multiple of the "
                              f"step {step} s")
    h_macro = tick_ns / NS_PER_S
    p, x, substep, gps_period, wind = _plant_setup(scenario)
    sp = _supervisor_params(scenario)
    cparams = scenario.component("controller").parameters
    ctl = controller if controller is not None else default_controller(
        str(cparams.get("gain_file", "")), str(cparams.get("rollhold_gain_file", "")))
    h_ref = float(scenario.h_ref)
    order = tuple(scenario.order)
    # SampleClock of the supervisor FMU: sample instants k * period in [t, t + dt)
    from fmikit.base import SampleClock

    clock = SampleClock(sp.sample_period)

    # ---- initial outputs (what the FMUs publish after exitInitializationMode)
    gps_k = 1  # index of the next GPS instant gps_k * gps_period (as MavPlantSlave)
    gps_n, gps_e = x[S.NORTH], x[S.EAST]
    sat_e = sat_r = sat_t = 0.0
    cmd = tuple(ctl.initial())
    u_applied = (cmd[0], cmd[1], cmd[2], *wind)  # plant inputs after the init pass
    sin = SupervisorInputs(gps_north=float(gps_n), gps_east=float(gps_e), psi=float(x[S.PSI]))
    sstate = initial_state(sp, sin)
    sout = output(0.0, sstate, sin, sp)

    n_cols = len(PLANT_OUTPUTS) + len(CONTROLLER_OUTPUTS) + len(SUPERVISOR_OUTPUTS)
    rows = np.full((n_ticks + 1 if record else 1, n_cols), np.nan)
    ip_u, ip_v, ip_w, ip_phi, ip_th, ip_psi = S.U, S.V, S.W, S.PHI, S.THETA, S.PSI
    slots = (S.NORTH, S.EAST, S.H, S.U, S.V, S.W, S.P, S.Q, S.R, S.PHI, S.THETA, S.PSI,
             S.DE, S.DR)

    def plant_row(x, u):
        _, _, _, va, alpha, beta = air_data(x[ip_u], x[ip_v], x[ip_w], x[ip_phi], x[ip_th],
                                            x[ip_psi], u[3], u[4], u[5])
        return (*[x[s] for s in slots], va, alpha, beta, saturate_inputs(u, p)[2], gps_n,
                gps_e, sat_e, sat_r, sat_t)

    def sup_row(o):
        return (o.miss_distance, o.rho, o.range, int(o.mode), o.phi_ref, int(o.waypoint_index),
                int(bool(o.mission_complete)), int(o.n_reached), int(o.n_infeasible),
                int(o.n_missed), int(o.last_event))

    prow = plant_row(x, u_applied)
    srow = sup_row(sout)
    rows[0] = (*prow, *cmd, *srow)

    # ---- stop conditions as in master.scenario.build_system / engine._check_stops
    st = scenario.stop
    ih, iva = PLANT_OUTPUTS.index("h"), PLANT_OUTPUTS.index("airspeed")
    stall_hold = int(round(st.stall_time * NS_PER_S)) // tick_ns
    held_stall = 0

    def check():
        nonlocal held_stall
        if srow[6]:
            return "complete", "all waypoints done (supervisor mission_complete)", \
                "supervisor.mission_complete", srow[6]
        if prow[ih] <= st.min_altitude:
            return "failed", f"ground contact (h <= {st.min_altitude:g} m)", "plant.h", prow[ih]
        if prow[iva] < st.stall_speed:
            held_stall += 1
            if held_stall > stall_hold:
                return "failed", (f"stall (airspeed < {st.stall_speed:g} m/s for more than "
                                  f"{st.stall_time:g} s)"), "plant.airspeed", prow[iva]
        else:
            held_stall = 0
        return None

    status, reason, stop_signal = "complete", "", None
    hit = check() if stop else None
    failure = None
    timing = {"plant": 0.0, "controller": 0.0, "supervisor": 0.0}
    perf = _time.perf_counter
    t_start = perf()
    k = 0
    while hit is None and failure is None and k < n_ticks:
        t = k * tick_ns / NS_PER_S
        for role in order:
            t0 = perf() if profile else 0.0
            if role == "supervisor":
                sin = SupervisorInputs(gps_north=float(prow[18]), gps_east=float(prow[19]),
                                       psi=float(prow[11]))
                ticks = clock.ticks(t, h_macro)
                if len(ticks):
                    for j in ticks:
                        sstate = update(j * clock.period, sstate, sin, sp)
                    sout = output(t, sstate, sin, sp)
                    srow = sup_row(sout)
            elif role == "controller":
                # inputs (q, theta, h, p, r, phi, miss_distance, mode, phi_ref, h_ref)
                cmd = tuple(ctl.step(t, (prow[7], prow[10], prow[2], prow[6], prow[8],
                                         prow[9], srow[0], srow[3], srow[4], h_ref)))
            else:
                u = (cmd[0], cmd[1], cmd[2], *wind)
                x, gps_k, fix = advance_sampled(x, u, t, h_macro, substep, gps_period,
                                                gps_k, p)
                if fix is not None:
                    gps_n, gps_e = fix[S.NORTH], fix[S.EAST]
                if not math.isfinite(sum(x)) and not all(math.isfinite(v) for v in x):
                    failure = (f"plant state became non-finite at t = {t + h_macro:.4f} s; "
                               f"results up to t={t:g} s are partial")
                    break
                at_e, at_r, at_t = at_limits(u, p)
                if at_e:
                    sat_e += h_macro
                if at_r:
                    sat_r += h_macro
                if at_t:
                    sat_t += h_macro
                prow = plant_row(x, u)
            if profile:
                timing[role] += perf() - t0
        if failure is not None:
            break
        k += 1
        rows[k if record else 0] = (*prow, *cmd, *srow)
        if stop:
            hit = check()
    wall = perf() - t_start
    if failure is not None:
        status, reason = "failed", failure
    elif hit is not None:
        status, stop_signal = hit[0], hit[2]
        reason = f"{hit[1]} at t={k * tick_ns / NS_PER_S:g} s ({hit[2]} = {hit[3]:g})"
    else:
        reason = f"duration {dur} s reached"

    n = k + 1 if record else 1
    times = (np.arange(n, dtype=np.int64) * tick_ns / NS_PER_S if record
             else np.array([k * tick_ns / NS_PER_S]))
    columns = ([f"plant.{c}" for c in PLANT_OUTPUTS]
               + [f"controller.{c}" for c in CONTROLLER_OUTPUTS]
               + [f"supervisor.{c}" for c in SUPERVISOR_OUTPUTS])
    units = [ROLES[c.split(".", 1)[0]].variables[c.split(".", 1)[1]].unit for c in columns]
    result = RunResult(status=status, reason=reason, stop_signal=stop_signal, time=times,
                       columns=columns, units=units, data=rows[:n].copy(), wall_time_s=wall)
    summary = summarize(result, scenario.name, scenario.waypoints)
    prof = {}
    if profile:
        prof = dict(timing)
        prof["loop"] = wall - sum(timing.values())
    return DirectRun(scenario, result, summary, prof, k)

