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
from master.results import summarize, write_results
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
    if progress is None:
        progress = sys.stderr.isatty()
    from dataclasses import replace

    options = replace(options, progress=progress)
    log.info("scenario %s: %d components, tick %g s, %d ticks", scenario.name,
             len(system.components), system.tick, system.n_ticks(scenario.duration))
    result = run_system(system, options, interfaces)
    summary = summarize(result, scenario.name, scenario.waypoints)
    r_t = scenario.r_t
    if r_t is None:
        start = interfaces["supervisor"].variables.get("r_t")
        r_t = float(start.start) if start is not None and start.start is not None else None
    write_results(out_dir, result, summary,
                  plots=scenario.output.plots if plots is None else plots,
                  waypoints=scenario.waypoints, r_t=r_t)
    return MissionRun(scenario, result, summary, out_dir)
