"""The robustness matrix: missions x stepping schemes x perturbed plants, flown in process.

Issue 10's acceptance: a controller is judged on whole missions, under Gauss-Seidel and
Jacobi stepping, on dispersed plants, never on one trajectory. Each case is one
`mission.run.run_direct` flight of a scenario (the same steppers, connections and stop
conditions as the FMUs, `cosim.direct`), with

- the plant's parameters scaled as a campaign scales them (`mission.campaign.plantscale`:
  mass, inertia, second moments, each control's effectiveness on its deviation from trim),
- or extra samples of command delay: a FIFO of n controller samples between the law and
  the plant (`delayed_stepper`), on top of what the scheme adds (Jacobi: one sample).

`PERTURBATIONS` is the matrix of issue 10 (nominal + 18). `SCREEN_MISSIONS` are the
design's acceptance missions (built in memory from the paper's numbers, so the screen does
not depend on files outside the package); `screen` flies them for `mav-igc design`, which
never writes a gain pair that fails. `mav-igc robustness` prints the table
(`mission.robustnesscli`); docs/robustness.md has the measured one.
"""

from __future__ import annotations

import copy
import os
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from mavigc.components.plant.paper import INITIAL_ALTITUDE, REACH_RADIUS
from mavigc.fmi.component import Stepper

__all__ = ["Perturbation", "PERTURBATIONS", "SCHEMES", "Case", "Flight", "delayed_stepper",
           "fly", "run_matrix", "SCREEN_MISSIONS", "SCREEN_PERTURBATIONS", "screen",
           "mission_doc"]

#: the stepping schemes of the matrix (`cosim.system.SCHEMES` names)
SCHEMES = ("gauss-seidel", "jacobi")


@dataclass(frozen=True)
class Perturbation:
    """A perturbed plant: campaign plant scalings (name -> factor) and extra delay."""

    name: str = "nominal"
    factors: tuple = ()  # ((scaling name, factor), ...), `plantscale.scale_names()`
    delay: int = 0  # extra controller samples between the law and the plant


def _matrix() -> tuple[Perturbation, ...]:
    out = [Perturbation()]
    for s in (0.9, 1.1):
        out.append(Perturbation(f"mass x{s:g}", (("mass", s),)))
    for s in (0.8, 1.2):
        out.append(Perturbation(f"inertia x{s:g}", (("inertia", s),)))
    for axis in ("s_xx", "s_yy", "s_zz"):  # second moments: every factor is realisable
        for s in (0.8, 1.2):
            out.append(Perturbation(f"{axis} x{s:g}", ((axis, s),)))
    for c in ("elevator", "rudder", "thrust"):
        for s in (0.8, 1.2):
            out.append(Perturbation(f"{c} x{s:g}", ((f"{c}_effectiveness", s),)))
    for d in (1, 2):
        out.append(Perturbation(f"delay +{d}", delay=d))
    return tuple(out)


#: nominal + 18: mass +-10 %, all inertias +-20 %, each second moment of mass +-20 % (each
#: moves two principal moments), each control's effectiveness +-20 % on its deviation from
#: trim, 1 or 2 extra samples of command delay
PERTURBATIONS = _matrix()


def delayed_stepper(base: Stepper, samples: int) -> Stepper:
    """`base` (a controller stepping once per sample) with its output delayed by
    `samples` of its steps: the state keeps the last `samples` outputs (oldest first) and
    the one applied; each step applies the oldest and queues the new one, so the output
    after step k is the base's output after step k - samples (before: its initial one)."""
    if samples <= 0:
        return base
    Outputs = base.declaration.Outputs

    def initial(t0, u, cfg):
        x = base.initial(t0, u, cfg)
        y0 = base.output(t0, x, u, cfg)
        return (x, (y0,) * samples, y0)

    def output(t, s, u, cfg):
        return s[2]

    def step(t, dt, s, u, cfg):
        x, y = base.step(t, dt, s[0], u, cfg)
        fifo = s[1]
        return (x, fifo[1:] + (y,), fifo[0]), fifo[0]

    def save(s):
        return {"x": base.save(s[0]), "fifo": [list(y) for y in s[1]], "y": list(s[2])}

    def restore(d, cfg):
        return (base.restore(d["x"], cfg), tuple(Outputs._make(y) for y in d["fifo"]),
                Outputs._make(d["y"]))

    return replace(base, initial=initial, output=output, step=step, save=save,
                   restore=restore)


@dataclass(frozen=True)
class Case:
    """One flight of the matrix: a scenario (a file, or a document with a label)."""

    mission: str  # label
    scheme: str
    perturbation: Perturbation
    path: str  # the scenario file (anchors relative names; named in messages)
    doc: dict | None = None  # the scenario document (None: read `path`)
    gains: tuple = ()  # (igc gain file, roll-hold gain file) to fly instead of the packaged
    controller: dict | None = None  # the [controller] section to fly instead (a packaged
    # component: `mission.controllers.Choice.section`); None: the scenario's own
    runner: str = "native"  # "native": the native FMUs where they fly the case (no extra
    # delay, no effectiveness, every role native: `mission.native.fly`), else in process;
    # "direct": in process always. The flights are the same to the bit.


@dataclass
class Flight:
    """What one case gave."""

    mission: str
    scheme: str
    perturbation: str
    status: str  # the summary's: complete | failed | incomplete | error
    reason: str
    t_end: float
    waypoints: list = field(default_factory=list)  # statuses
    metrics: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == "complete"

    def line(self) -> str:
        return (f"{self.mission} / {self.scheme} / {self.perturbation}: {self.status} at "
                f"t = {self.t_end:.1f} s ({self.reason})")


def _steppers(case: Case, controller: str) -> dict[str, Stepper]:
    from mavigc.mission.campaign.plantscale import scaled_stepper
    from mavigc.mission.roles import ROLES
    from mavigc.registry import component

    pert, out = case.perturbation, {}
    gain = case.gains[0] if case.gains else ""
    if pert.factors:
        out["plant"] = scaled_stepper(ROLES["plant"].stepper(), dict(pert.factors), gain)
    if pert.delay:
        out["controller"] = delayed_stepper(component(controller).stepper, pert.delay)
    return out


def fly(case: Case) -> Flight:
    """Fly one case in process; a fault of the run (an InputError, a non-finite state) is
    its result, never an exception."""
    from mavigc.fmi.errors import InputError
    from mavigc.mission.run import run_direct
    from mavigc.mission.scenario import load_scenario

    doc = case.doc
    if case.gains or case.controller is not None:
        doc = copy.deepcopy(doc) if doc is not None else _read(case.path)
    if case.controller is not None:
        doc["controller"] = copy.deepcopy(case.controller)
    if case.gains:
        ctl = doc.setdefault("controller", {})
        ctl["gain_file"] = str(case.gains[0])
        ctl.setdefault("parameters", {})["rollhold_gain_file"] = str(case.gains[1])
    try:
        scenario = load_scenario(case.path, check_fmus=False, data=doc)
        run = None
        if case.runner == "native" and not case.perturbation.delay:
            from mavigc.mission.native import fly as fly_native

            run = fly_native(replace(scenario, scheme=case.scheme),
                             dict(case.perturbation.factors))
        if run is None:
            steppers = _steppers(case, scenario.component("controller").component)
            run = run_direct(scenario, steppers=steppers or None, scheme=case.scheme,
                             record=True)
    except (InputError, FloatingPointError) as exc:
        return Flight(case.mission, case.scheme, case.perturbation.name, "error", str(exc),
                      0.0)
    s = run.summary
    return Flight(case.mission, case.scheme, case.perturbation.name, s["status"],
                  s["reason"], float(s["sim_time_s"]),
                  [w["status"] for w in s["waypoints"]], s.get("metrics", {}))


def _read(path: str) -> dict:
    from mavigc.fmi.datafile import read_toml

    return read_toml(Path(path), "scenario file")


def run_matrix(cases: Sequence[Case], workers: int | None = None, progress=None
               ) -> list[Flight]:
    """Fly `cases` (in order) on `workers` processes (default: the cores; 1: here).
    progress(done, total, flight) is called after each flight."""
    workers = workers or os.cpu_count() or 1
    out: list[Flight] = []
    if workers == 1 or len(cases) < 2:
        for case in cases:
            out.append(fly(case))
            if progress:
                progress(len(out), len(cases), out[-1])
        return out
    import multiprocessing as mp

    with mp.get_context("spawn").Pool(min(workers, len(cases))) as pool:
        for flight in pool.imap(fly, cases):
            out.append(flight)
            if progress:
                progress(len(out), len(cases), flight)
    return out


# ---------------------------------------------------------------- the design's screen

def _rectangle() -> tuple:
    from mavigc.components.supervisor.params import DEFAULT_WAYPOINTS, parse_waypoints

    return tuple((w.north, w.east) for w in parse_waypoints(DEFAULT_WAYPOINTS))


_RECT = _rectangle()  # the paper's rectangle, the supervisor's default waypoints


def mission_doc(name: str, waypoints, duration: float, h_ref: float = INITIAL_ALTITUDE,
                h0: float = INITIAL_ALTITUDE, wind=(0.0, 0.0, 0.0)) -> dict:
    """A scenario document from the paper's initial conditions (relative to the air),
    heading north from home, r_t = 10 m, the packaged parameters otherwise."""
    plant = {"init_h": float(h0)}
    plant.update({f"wind_{a}": float(w) for a, w in zip(("north", "east", "down"), wind,
                                                      strict=True) if w})
    return {"name": name, "duration": float(duration), "h_ref": float(h_ref),
            "plant": {"parameters": plant},
            "supervisor": {"waypoints": [[float(n), float(e)] for n, e in waypoints],
                           "r_t": REACH_RADIUS}}


#: the acceptance missions: the paper's two, and the classes that crashed (issue 10)
SCREEN_MISSIONS = (
    mission_doc("straight", ((100, 60), (200, 120), (300, 180), (400, 240)), 90.0),
    mission_doc("rectangle", _RECT, 160.0),
    mission_doc("zigzag_40m", ((100, 40), (200, -40), (300, 40), (400, -40)), 160.0),
    mission_doc("climb_20m", ((150, 0), (300, 0), (450, 0)), 120.0, h_ref=40.0),
    mission_doc("descent_20m", ((150, 0), (300, 0), (450, 0)), 120.0, h0=40.0),
    mission_doc("crosswind_3ms", _RECT, 280.0, wind=(0.0, 3.0, 0.0)),
    mission_doc("waypoint_astern", ((-150, 0),), 100.0),
)

#: the perturbations the screen flies besides the nominal plant: the mass extremes, the
#: weaker controls and the longest delay
SCREEN_PERTURBATIONS = tuple(p for p in PERTURBATIONS if p.name in (
    "mass x0.9", "mass x1.1", "elevator x0.8", "rudder x0.8", "thrust x0.8", "delay +2"))


def screen_cases(gains: tuple = (), quick: bool = False, param_file: str = "",
                 chi_source: str | None = None) -> list[Case]:
    """The screen's cases: every mission x {Gauss-Seidel, Jacobi} x {nominal, the screen's
    perturbations} (quick: nominal and 'delay +2' only), flying the plant data file and
    the supervisor's chi source the gains were designed for."""
    perts = (Perturbation(),) + tuple(p for p in SCREEN_PERTURBATIONS
                                      if not quick or p.name == "delay +2")
    here = str(Path(__file__).resolve())  # anchors nothing: the documents name no files
    docs = []
    for m in SCREEN_MISSIONS:
        m = copy.deepcopy(m)
        if param_file:
            m["plant"]["parameters"]["param_file"] = str(Path(param_file).resolve())
        if chi_source:
            m["supervisor"].setdefault("parameters", {})["chi_source"] = chi_source
        docs.append(m)
    return [Case(m["name"], sc, p, here, m, tuple(str(g) for g in gains))
            for m in docs for sc in SCHEMES for p in perts]


def screen(gain_file, rollhold_gain_file, quick: bool = False, workers: int | None = None,
           progress=None, param_file: str = "", chi_source: str | None = None
           ) -> dict[str, Any]:
    """Fly the screen with a pair of gain files (on `param_file`, "" the packaged plant, and
    with the supervisor's `chi_source`, None its default): {"passed", "flights",
    "failures": [lines]}."""
    flights = run_matrix(screen_cases((gain_file, rollhold_gain_file), quick, param_file,
                                      chi_source), workers, progress)
    failures = [f.line() for f in flights if not f.ok]
    return {"passed": not failures, "flights": len(flights), "failures": failures}
