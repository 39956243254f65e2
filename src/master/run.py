"""Run one scenario end to end: validate, build the system, run, summarise, write.

`run_scenario(path, out=None, progress=None)` is the API behind `mav-igc run`.
Everything that can be checked before the run is checked first (scenario keys,
FMU files and interfaces, connections, start values); a failure there is an
`InputError` and no output folder is created.
"""

from __future__ import annotations

import logging
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from master.engine import RunResult, run_system
from master.errors import ParameterRejectedError
from master.results import check_out_dir, summarize, write_results
from master.scenario import Scenario, build_system, load_scenario

__all__ = ["MissionRun", "run_scenario", "default_out_dir"]

log = logging.getLogger(__name__)


@dataclass
class MissionRun:
    scenario: Scenario
    result: RunResult
    summary: dict[str, Any]
    out_dir: Path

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
        self.logger = logging.getLogger("master")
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


def _rejection(path, result: RunResult) -> ParameterRejectedError | None:
    """A component that fails its initialization rejected a parameter the scenario set:
    that is bad input (exit 2, no result folder), not a failed mission."""
    if result.status != "failed" or result.failed_role is None or len(result.time) > 1:
        return None
    if "Initialization" not in (result.reason or "") and "instantiate" not in (
            result.reason or ""):
        return None
    why = next((m.message.splitlines()[0] for m in result.messages
                if m.role == result.failed_role and m.status >= 3 and m.message
                and "failed:" in m.message), result.reason.splitlines()[0])
    why = why.split("failed: ", 1)[-1]
    return ParameterRejectedError(
        f"{path}: component '{result.failed_role}' rejected its parameters: {why}")


def default_out_dir(scenario: Scenario) -> Path:
    return scenario.output.dir or Path("results") / scenario.name


def run_scenario(path: Path | str, out: Path | str | None = None,
                 progress: bool | None = None, plots: bool | None = None) -> MissionRun:
    """Validate and run a scenario; write its result folder; return the run.

    progress=None shows a bar only when stderr is a terminal.
    """
    scenario = load_scenario(path)
    system, options, interfaces = build_system(scenario)
    out_dir = Path(out) if out is not None else default_out_dir(scenario)
    check_out_dir(out_dir)  # before the run: a bad --out must not cost a mission
    if progress is None:
        progress = sys.stderr.isatty()
    from dataclasses import replace

    options = replace(options, progress=progress)
    log.info("scenario %s: %d components, tick %g s, %d ticks", scenario.name,
             len(system.components), system.tick, system.n_ticks(scenario.duration))
    with _held_logs() as held:
        result = run_system(system, options, interfaces)
        rejected = _rejection(path, result)
        if rejected is None:
            held.replay()  # the FMU and engine log lines, in order, after the run
    if rejected is not None:
        raise rejected  # bad input: one line, exit 2; the FMU's log text is in the message
    summary = summarize(result, scenario.name, scenario.waypoints)
    r_t = scenario.r_t
    if r_t is None:
        start = interfaces["supervisor"].variables.get("r_t")
        r_t = float(start.start) if start is not None and start.start is not None else None
    write_results(out_dir, result, summary,
                  plots=scenario.output.plots if plots is None else plots,
                  waypoints=scenario.waypoints, r_t=r_t)
    return MissionRun(scenario, result, summary, out_dir)
