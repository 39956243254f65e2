"""Run one scenario end to end: validate, build the system, run, summarise, write.

`run_scenario(path, out=None, progress=None)` is the API behind `mav-igc run`.
Everything that can be checked before the run is checked first (scenario keys,
FMU files and interfaces, connections, start values, the output folder: writable, a
name the file system takes); a failure there is an `InputError` and no output folder is
created.

Ctrl-C and SIGTERM are deferred (`cosim.interrupt.deferred`) from the start of the run
to the end of writing: the run stops at the next step boundary, its partial result is
written with status "interrupted", the executor removes its temporary folders, and
`MissionRun.interrupt_signal` says which signal came (the CLI exits 128 + it).
"""

from __future__ import annotations

import errno
import logging
import re
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from mavigc.components.igc.interface import DECLARATION as CONTROLLER
from mavigc.components.plant.paper import PAPER_TRIM
from mavigc.cosim.direct import run_direct as run_direct_system
from mavigc.cosim.engine import run_system
from mavigc.cosim.interrupt import deferred
from mavigc.cosim.result import RunResult, SpooledRunResult
from mavigc.fmi.component import Stepper
from mavigc.fmi.errors import InputError, OutputPathError
from mavigc.mission.errors import ParameterRejectedError, ScenarioError
from mavigc.mission.outlock import hold
from mavigc.mission.plots import PlotContext
from mavigc.mission.results import ResultWriter, check_out_dir, summarize
from mavigc.mission.scenario import Scenario, build_system, load_scenario, supervisor_r_t

__all__ = ["MissionRun", "DirectRun", "TRIM_HOLD", "run_scenario", "run_direct",
           "default_out_dir"]

log = logging.getLogger(__name__)


@dataclass
class MissionRun:
    scenario: Scenario
    result: RunResult
    summary: dict[str, Any]
    out_dir: Path
    #: SIGINT (2) or SIGTERM (15) received during the run or while writing it (0: none)
    interrupt_signal: int = 0

    @property
    def ok(self) -> bool:
        """True when every waypoint was reached or declared infeasible."""
        return self.summary["status"] == "complete"


class _Held(logging.Handler):
    def __init__(self):
        super().__init__(logging.DEBUG)
        self.records: list[logging.LogRecord] = []

    def emit(self, record):
        self.records.append(record)

    def replay(self):
        for rec in self.records:
            if (rec.name == "mavigc.cosim.engine" and rec.msg == "run %s: %s"
                    and logging.getLogger().level > logging.DEBUG):
                continue  # the run's outcome: the mission summary says it, once (-v: kept)
            logger = logging.getLogger(rec.name)
            if logger.isEnabledFor(rec.levelno):
                for h in logging.getLogger().handlers:
                    if rec.levelno >= h.level:
                        h.handle(rec)
        self.records.clear()


class _held_logs:  # noqa: N801 - used as a context manager
    """Hold the master's log records during a run, so a parameter rejected at
    initialization gives one error line, not the FMU's log on top of it."""

    def __enter__(self) -> _Held:
        self.logger = logging.getLogger("mavigc.cosim")
        self.handler = _Held()
        self.propagate = self.logger.propagate
        self.logger.addHandler(self.handler)
        self.logger.propagate = False
        return self.handler

    def __exit__(self, *exc):
        self.logger.removeHandler(self.handler)
        self.logger.propagate = self.propagate
        if exc[0] is not None:
            self.handler.replay()
        return False


def _rejection(path, result: RunResult, scenario=None) -> ParameterRejectedError | None:
    """A component that fails its initialization rejected a parameter the scenario set:
    that is bad input (exit 2, no result folder), not a failed mission. The line names
    the scenario key of the parameter the FMU's message names (`precheck` catches our
    components' refusals before this; an FMU that is not ours lands here)."""
    if result.status != "failed" or result.failed_role is None or len(result.time) > 1:
        return None
    if "Initialization" not in (result.reason or "") and "instantiate" not in (
            result.reason or ""):
        return None
    why = next((m.message.splitlines()[0] for m in result.messages
                if m.role == result.failed_role and m.status >= 3 and m.message
                and "failed:" in m.message), result.reason.splitlines()[0])
    why = why.split("failed: ", 1)[-1]
    why = re.sub(r"^[A-Z]\w*(Error|Exception): ", "", why)  # the text, not the class name
    if scenario is not None:
        from mavigc.mission.precheck import key_of_message

        key = key_of_message(scenario.component(result.failed_role), why)
        if key:
            return ParameterRejectedError(f"{path}: key '{key}': component "
                                          f"'{result.failed_role}' refused it: {why}")
    return ParameterRejectedError(
        f"{path}: component '{result.failed_role}' rejected its parameters: {why}")


def default_out_dir(scenario: Scenario) -> Path:
    return scenario.output.dir or Path("results") / scenario.name


def run_scenario(path: Path | str, out: Path | str | None = None,
                 progress: bool | None = None, plots: bool | None = None,
                 direct: bool = False, scheme: str | None = None,
                 console=None, keep_rows: bool = True) -> MissionRun:
    """Validate and run a scenario; write its result folder; return the run.

    progress=None shows a bar only when stderr is a terminal. direct=True runs the
    components' steppers in process (`cosim.direct`) instead of the FMUs. scheme
    overrides the scenario's `[system] scheme`. console: a `mission.progress.Console`
    for what a person sees (the run's line before it starts, "writing ..." on a terminal).
    The rows stream to a spool in the result's temporary folder while it flies and are
    written from there (memory bounded whatever the duration); keep_rows=True reads them
    into `MissionRun.result` before the spool goes (for a caller that uses them: 8 bytes
    per output and tick); `mav-igc run` passes False and its result then holds no rows.
    """
    scenario = load_scenario(path, check_fmus=not direct)
    if scheme is not None:
        scenario = replace(scenario, scheme=scheme)
    system, options = build_system(scenario, direct=direct)
    out_dir = Path(out) if out is not None else default_out_dir(scenario)
    try:
        check_out_dir(out_dir)  # before the run: a bad --out must not cost a mission
    except OutputPathError as exc:
        raise OutputPathError(f"{exc}; {_whose(scenario, out)}") from None
    with hold(out_dir):  # one writer per folder: a second run --out here is refused
        return _run(path, scenario, system, options, out_dir, progress, plots, direct,
                    console, keep_rows)


def _run(path, scenario, system, options, out_dir, progress, plots, direct,
         console, keep_rows=True) -> MissionRun:
    if progress is None:
        progress = sys.stderr.isatty()
    intro = (f"{scenario.name}: {len(system.components)} "
             + ("components in process" if direct else "FMUs")
             + f" ({', '.join(c.role for c in system.components)}), tick {system.tick:g} s, "
             f"up to {scenario.duration:g} s simulated "
             f"({system.n_ticks(scenario.duration)} ticks), {system.scheme}")
    log.debug("%s", intro)
    for line in close_waypoints(scenario, system):
        log.warning("%s", line)
    if console is not None:
        console.say(intro)
    try:  # the folder's temporary sibling, now: the run streams its rows into it
        writer = ResultWriter(out_dir)
    except OSError as exc:
        raise _cannot_write(exc, scenario, out_dir) from None
    try:
        return _fly_and_write(path, scenario, system,
                              replace(options, progress=progress, spool=writer.spool),
                              writer, plots, direct, console, keep_rows)
    except OSError as exc:  # the disk filled up, the folder went away: nothing written
        writer.abort()
        raise _cannot_write(exc, scenario, out_dir) from None
    except BaseException:
        writer.abort()
        raise


def close_waypoints(scenario: Scenario, system, most: int = 3) -> list[str]:
    """Warnings for waypoints within r_t of the one before (the first: of the start):
    both are "reached" at the same instant, which a mission rarely means."""
    import math

    r_t = supervisor_r_t(system)
    wps = scenario.waypoints
    if not r_t or not wps:
        return []
    plant = system.component("plant")
    start = []
    for a in ("north", "east"):
        var = plant.interface.variables.get(f"init_{a}")
        start.append(plant.parameters.get(f"init_{a}", var.start if var is not None else 0.0))
    lines, prev, prev_name = [], tuple(float(v or 0.0) for v in start), "the start"
    for i, (n, e) in enumerate(wps):
        d = math.hypot(n - prev[0], e - prev[1])
        if d < r_t:
            lines.append(f"{scenario.path}: waypoint {i} ({n:g}, {e:g}) is {d:.1f} m from "
                         f"{prev_name}, within r_t = {r_t:g} m: it counts as reached the "
                         f"moment {'the flight starts' if i == 0 else f'waypoint {i - 1} is'}"
                         f" (key 'supervisor.waypoints[{i}]')")
        prev, prev_name = (n, e), f"waypoint {i}"
    if len(lines) > most:
        lines = lines[:most] + [f"{scenario.path}: and {len(lines) - most} more waypoint(s) "
                                f"within r_t of the one before"]
    return lines


def _whose(scenario: Scenario, out) -> str:
    """Which scenario an output folder is for (its name makes the default folder)."""
    name = scenario.name if len(scenario.name) <= 40 else scenario.name[:37] + "..."
    if out is None and scenario.output.dir is None:
        return (f"the folder of scenario {name!r} ({scenario.path}, key 'name'); give --out "
                "or [output] dir")
    return f"the result of scenario {name!r} ({scenario.path})"


def _cannot_write(exc: OSError, scenario: Scenario, out_dir: Path) -> Exception:
    """One line for a result that could not be written: the file and why; a name too
    long names the scenario (its name makes the default folder) and is bad input."""
    if exc.errno == errno.ENAMETOOLONG:
        return OutputPathError(f"--out {out_dir}: the name is too long for the file system; "
                               f"{_whose(scenario, None)}")
    where = exc.filename if exc.filename and not str(exc.filename).endswith(".f64") else (
        f"{out_dir}/ (the run's rows)")
    return OSError(exc.errno, f"cannot write the result ({exc.strerror or exc}); nothing was "
                   f"written to --out {out_dir}: make room and run it again", str(where))


def _fly_and_write(path, scenario, system, options, writer, plots, direct,
                   console, keep_rows=True) -> MissionRun:
    from mavigc.cosim.interrupt import PENDING

    out_dir = writer.out_dir
    with deferred() as interrupt:  # SIGINT / SIGTERM: stop between two steps, keep the rows
        if direct:
            result = _direct(path, system, options)
        else:
            with _held_logs() as held:
                try:
                    result = run_system(system, options)
                except InputError as exc:  # an FMU that changed after it was checked
                    raise ScenarioError(f"{path}: {exc}") from None
                rejected = _rejection(path, result, scenario)
                if rejected is None:
                    held.replay()  # the FMU and engine log lines, in order, after the run
            if rejected is not None:
                raise rejected  # bad input: one line, exit 2; the FMU's log text is in it
        summary = summarize(result, scenario.name, scenario.waypoints)
        with_plots = scenario.output.plots if plots is None else plots
        stopped = bool(result.interrupt_signal or PENDING[0])
        if with_plots and stopped:  # the data first; a person who pressed Ctrl-C waits
            with_plots = False
            if console is not None:
                console.warn(f"{scenario.name}: interrupted: writing {out_dir}/ without its "
                             "plots (Ctrl-C again to stop now; nothing is then written)")
        elif console is not None:
            console.say(f"{scenario.name}: writing {out_dir}/ (timeseries.csv, summary"
                        + (", then the plots; Ctrl-C stops them, the data kept)"
                           if with_plots else ")"))
        if keep_rows and isinstance(result, SpooledRunResult):
            result = result.in_memory()  # the caller keeps the rows; the spool goes
        made = writer.finish(result, summary, plots=with_plots,
                             context=plot_context(scenario, system) if with_plots else None,
                             console=console, stop_plots=lambda: bool(PENDING[0]))
        if writer.plots_stopped and console is not None:
            console.warn(f"{scenario.name}: interrupted while plotting: {len(made)} plot(s) "
                         f"written, the others skipped; the data whole in {out_dir}/")
    return MissionRun(scenario, result, summary, out_dir,
                      result.interrupt_signal or interrupt.signum)


def _status(console, text: str):
    import contextlib

    return console.status(text) if console is not None else contextlib.nullcontext()


def plot_context(scenario: Scenario, system) -> PlotContext:
    """What the plots draw from this mission: waypoints, r_t, the limits of the plant data
    file it flew, the stall speed, the supervisor's rho_switch, h_ref."""
    from mavigc.components.plant.params import load_params

    plant = system.component("plant")
    param_file = plant.parameters.get("param_file") or None
    try:
        p = load_params(param_file)
        limits = {"elevator": (p.elevator_min, p.elevator_max),
                  "rudder": (p.rudder_min, p.rudder_max), "thrust": (p.thrust_min, p.thrust_max)}
    except InputError:  # another plant's data file: no limits drawn
        limits = {}
    sup = system.component("supervisor")
    var = sup.interface.variables.get("rho_switch")
    rho = sup.parameters.get("rho_switch", var.start if var is not None else None)
    return PlotContext(waypoints=scenario.waypoints, r_t=supervisor_r_t(system), limits=limits,
                       stall_speed=scenario.stop.stall_speed,
                       rho_switch=None if rho is None else float(rho), h_ref=scenario.h_ref,
                       min_altitude=scenario.stop.min_altitude, wind=_steady_wind(system),
                       trim=_trim(system))


def _start(component, name: str):
    """A component's parameter or input as the scenario sets it, else its start value."""
    if name in component.parameters:
        return component.parameters[name]
    var = component.interface.variables.get(name)
    return None if var is None else var.start


def _steady_wind(system) -> tuple[float, float] | None:
    """(north, east) [m/s] of the steady wind the mission flies in: the environment's mean
    wind when there is one (turbulence and shear come on top), else the plant's wind
    inputs as set; None when there is no such variable."""
    roles = {c.role for c in system.components}
    comp = system.component("environment") if "environment" in roles else system.component(
        "plant")
    prefix = "mean_wind_" if comp.role == "environment" else "wind_"
    try:
        north, east = (float(_start(comp, prefix + a)) for a in ("north", "east"))
    except (TypeError, ValueError):
        return None
    return (north, east)


def _trim(system) -> dict | None:
    """The controller's trim commands (its gain file), for the inputs plot."""
    from mavigc.mission.campaign.plantscale import controller_trim

    ctrl = system.component("controller")
    try:
        e, r, th = controller_trim(str(ctrl.parameters.get("gain_file") or ""))
    except (InputError, ValueError):
        return None
    return {"elevator": e, "rudder": r, "thrust": th}


def _direct(path, system, options, profile=None) -> RunResult:
    try:
        return run_direct_system(system, options, profile)
    except InputError as exc:  # a parameter a stepper's configure rejects
        raise ParameterRejectedError(f"{path}: {exc}") from None


@dataclass
class DirectRun:
    """An in-process run: the rows (`result`) and the mission summary."""

    scenario: Scenario
    result: RunResult
    summary: dict[str, Any]
    #: with profile=True: accumulated wall time per role and "loop" [s]
    profile: dict[str, float] = field(default_factory=dict)
    ticks: int = 0  # ticks run

    @property
    def ok(self) -> bool:
        return self.summary["status"] == "complete"


def run_direct(scenario: Path | str | Scenario, *, steppers: dict | None = None,
               duration: float | None = None, stop: bool = True, record: bool = True,
               profile: bool = False, scheme: str | None = None) -> DirectRun:
    """Run a scenario in process (`cosim.direct`, no FMI, no result folder).

    steppers: role -> Stepper to run instead of ours (e.g. `TRIM_HOLD` for the controller).
    duration: override the scenario's duration [s]; stop=False runs it whole.
    record=False keeps only the last row (the summary is then computed on it).
    scheme: override the scenario's `[system] scheme`.
    """
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario, check_fmus=False)
    if scheme is not None:
        scenario = replace(scenario, scheme=scheme)
    system, options = build_system(scenario, direct=True, steppers=steppers)
    options = replace(options, duration=scenario.duration if duration is None else duration,
                      stop=options.stop if stop else (), record=record)
    prof: dict[str, float] | None = {} if profile else None
    result = _direct(scenario.path, system, options, prof)
    return DirectRun(scenario, result, summarize(result, scenario.name, scenario.waypoints),
                     prof or {}, int(round(result.sim_time_s / system.tick)))


def _trim_hold() -> Stepper:
    """An open-loop stand-in for the controller: the paper's trim commands, held."""
    decl = CONTROLLER
    y = decl.Outputs(PAPER_TRIM["elevator"], PAPER_TRIM["rudder"], PAPER_TRIM["thrust"])
    return Stepper(declaration=decl, configure=lambda values: None,
                   initial=lambda t0, u, p: y, output=lambda t, x, u, p: x,
                   step=lambda t, dt, x, u, p: (x, x))


#: the open-loop controller stand-in (like tests/master_toys/standin_igc.py): elevator
#: -0.2592 rad, rudder 0.1255 rad, thrust 0.231 N (the paper's trim, plant.paper)
TRIM_HOLD = _trim_hold()
