"""The native runner: a scenario flown through the native C FMUs of its components, by the
FMI executor's C tick loop (`cosim.engine`, `cosim.cloop`), the way campaigns and the
robustness matrix fly many runs (issue 24).

The components are the same, and so are the results to the last bit: the native C does
the Python steppers' operations in the same order (docs/benchmarks.md; the native FMUs'
tests), the master makes the same calls as `cosim.direct` makes in process
(tests/test_direct.py), so a campaign's table is the direct runner's byte for byte
(tests/test_campaign_native.py).

`native_fmu(model_name)` builds a component's native FMU once into the user cache
(`$MAV_IGC_CACHE`, else `~/.cache/mav-igc`), under the GUID of its sources (a digest of
the generated C, the modelDescription and the flags: an edit of the Python or the C gives
a new GUID, so a stale build is never flown), and returns it; the first call in a process
costs the staging (about 0.1 s), a build the compile (about 1 s per FMU).

`plan(scenario)` says how a run of the scenario flies: `Plan.fmus` (role -> native FMU) when
every role has a native build that takes its parameters; else `Plan.fmus` is None and
`Plan.why` says which role keeps the run in process (the environment and the sensors
have no native C; the native IgcController flies its compiled-in gains only). Such runs
fly `cosim.direct`, which gives the same rows.
"""

from __future__ import annotations

import functools
import logging
import os
import shutil
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

__all__ = ["Plan", "available", "native_fmu", "plan", "native_scenario", "cache_dir"]

log = logging.getLogger(__name__)

_BUILT: dict[str, Path | None] = {}


def cache_dir() -> Path:
    env = os.environ.get("MAV_IGC_CACHE")
    if env:
        return Path(env)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "mav-igc"


@functools.cache
def available() -> bool:
    """A C compiler to build the native FMUs (and the engine's C loop) with."""
    return bool(os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
                or shutil.which("clang"))


def native_fmu(model_name: str) -> Path | None:
    """The native FMU of `model_name`, built into the cache under its sources' GUID
    (once per process and source), or None when the component has no native build.
    Raises FmuBuildError when the build fails (no compiler: see `available`)."""
    if model_name in _BUILT:
        return _BUILT[model_name]
    from mavigc.fmi.native.build import build_native_fmu, stage_native_fmu
    from mavigc.mission.buildcli import NATIVE

    spec = NATIVE.get(model_name)
    if spec is None:
        _BUILT[model_name] = None
        return None
    with tempfile.TemporaryDirectory(prefix="mav-igc-native-") as tmp:
        _src, guid = stage_native_fmu(spec, Path(tmp) / "stage")
    folder = cache_dir() / "native-fmus" / guid
    target = folder / f"{model_name}.fmu"
    if not target.is_file():
        log.info("building the native %s into %s", model_name, folder)
        build_native_fmu(spec, folder)  # written under a temporary name, then renamed
    _BUILT[model_name] = target
    return target


@dataclass(frozen=True)
class Plan:
    fmus: dict[str, Path] | None  # role -> native FMU, or None: the run flies in process
    why: str = ""  # why not native (None fmus)


def plan(scenario) -> Plan:
    """How `scenario` (a loaded `mission.scenario.Scenario`) flies on the native runner."""
    from mavigc.registry import component

    if not available():
        return Plan(None, "no C compiler for the native FMUs")
    fmus: dict[str, Path] = {}
    for spec in scenario.components:
        unit = component(spec.component)
        if unit.native is None:
            return Plan(None, f"the {spec.role} ({unit.name}) has no native build")
        name = unit.model_name
        fixed = [p for p in unit.native.compiled_in if spec.parameters.get(p, "")]
        if fixed:
            return Plan(None, f"the native {name} flies its compiled-in {fixed[0]} only")
        fmus[spec.role] = native_fmu(name)
    return Plan(fmus)


def native_scenario(scenario, fmus: dict[str, Path]):
    """`scenario` with each role's FMU the native one of `fmus`."""
    comps = tuple(replace(c, fmu=fmus[c.role], fmu_given=True) if c.role in fmus else c
                  for c in scenario.components)
    return replace(scenario, components=comps)


@dataclass
class NativeRun:
    """A run flown on the native runner: the rows and the mission summary (as
    `mission.run.DirectRun` has them)."""

    scenario: object
    result: object
    summary: dict


def fly(scenario, factors: dict[str, float] | None = None) -> NativeRun | None:
    """Fly a loaded scenario through its native FMUs (plant scalings through a scaled
    data file of the run's own, as the fmu runner does); None when it cannot fly native
    (`plan`, or a control-effectiveness scaling): fly it in process instead."""
    from mavigc.cosim.engine import fmu_cache, run_system
    from mavigc.mission.campaign.plantscale import EFFECTIVENESS, dump_doc, scaled_doc
    from mavigc.mission.results import summarize
    from mavigc.mission.scenario import build_system

    factors = dict(factors or {})
    if set(factors) & set(EFFECTIVENESS):
        return None
    p = plan(scenario)
    if p.fmus is None:
        return None
    with tempfile.TemporaryDirectory(prefix="mav-igc-run-") as tmp, fmu_cache():
        sc = native_scenario(scenario, p.fmus)
        if factors:
            plant = sc.component("plant")
            pf = str(plant.parameters.get("param_file", ""))
            target = Path(tmp) / "plant.toml"
            target.write_text(dump_doc(scaled_doc(pf, factors)), encoding="utf-8")
            params = dict(plant.parameters, param_file=str(target))
            sc = replace(sc, components=tuple(
                replace(c, parameters=params) if c.role == "plant" else c
                for c in sc.components))
        system, options = build_system(sc)
        result = run_system(system, options)
    return NativeRun(scenario, result, summarize(result, scenario.name, scenario.waypoints))
