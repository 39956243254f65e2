"""`mav-igc compare`: fly controllers on the same missions and campaigns, paired; a report.

    mav-igc compare [SCENARIO ...] [--controller SPEC ...] [--campaign FILE ...]
                    [--runs N] [--schemes gauss-seidel,jacobi] [--no-suite]
                    [--workers N] [--scheduler ADDRESS] [--out DIR] [--resume] [--no-plots]

Without scenarios: every `*.toml` of the repository's scenarios/ and scenarios/suite/.
Without --controller: igc, baseline-pn, baseline-l1 (`mission.controllers`); the first is
the reference of the paired differences. Exit 0 when the report is written (whatever the
outcomes), 2 on bad input, 130/143 interrupted (--resume completes it).
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import shlex
import sys
from pathlib import Path

from mavigc.fmi.errors import InputError

__all__ = ["add_arguments_compare", "run_compare"]


def add_arguments_compare(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenarios", nargs="*", metavar="SCENARIO",
                   help="mission files (default: scenarios/*.toml and scenarios/suite/*.toml)")
    p.add_argument("--controller", action="append", default=None, metavar="SPEC",
                   help="a controller to fly: igc, baseline, LABEL=baseline:guidance=l1, "
                        "or an .fmu file; give it twice or more (default: igc, baseline-pn, "
                        "baseline-l1)")
    p.add_argument("--campaign", action="append", default=[], metavar="FILE",
                   help="a campaign file to fly with every controller (paired seeds)")
    p.add_argument("--runs", type=int, default=None, metavar="N",
                   help="only the first N runs of each campaign (a multiple of its grid)")
    p.add_argument("--schemes", default="gauss-seidel,jacobi",
                   help="stepping schemes of the mission suite (default: both)")
    p.add_argument("--no-suite", action="store_true", help="fly the campaigns only")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: the usable cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a Dask distributed scheduler, e.g. tcp://host:8786")
    p.add_argument("--out", default="results/compare", help="output folder "
                   "(default: results/compare)")
    p.add_argument("--resume", action="store_true",
                   help="complete an interrupted comparison in --out")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")


def _choices(specs: list[str] | None):
    from mavigc.mission.controllers import DEFAULT_CHOICES, parse_choice

    choices = [parse_choice(s) for s in (specs or DEFAULT_CHOICES)]
    if len(choices) < 2:
        raise InputError("--controller: a comparison needs two controllers or more "
                         f"(got {len(choices)})")
    labels = [c.label for c in choices]
    dup = sorted({lab for lab in labels if labels.count(lab) > 1})
    if dup:
        raise InputError(f"--controller: the label {dup[0]!r} is given twice; name them "
                         "LABEL=SPEC")
    return tuple(choices)


def _out(args) -> Path:
    from mavigc.fmi.paths import check_dir_out

    out = check_dir_out(Path(args.out))
    if out.exists() and any(out.iterdir()) and not args.resume:
        raise InputError(f"--out {out}: holds files already; --resume completes a "
                         "comparison there, or choose another --out")
    return out


def run_compare(args: argparse.Namespace) -> int:
    from mavigc.mission.robustnesscli import _scenarios, _schemes

    choices = _choices(args.controller)
    schemes = _schemes(args.schemes)
    paths = [] if args.no_suite else _scenarios(args.scenarios)
    campaigns = [Path(c) for c in args.campaign]
    if not paths and not campaigns:
        raise InputError("nothing to fly: --no-suite and no --campaign")
    from mavigc.mission.campaign.spec import load_campaign

    names = ["suite"] if paths else []
    for c in campaigns:  # a bad campaign file: one line, before anything flies
        name = load_campaign(c, check_runs=False).name
        if name in names:
            raise InputError(f"--campaign {c}: its name {name!r} is taken (by the mission "
                             "suite or another campaign of this comparison)")
        names.append(name)
    out = _out(args)
    from mavigc.mission.outlock import hold

    with hold(out):  # one writer per folder: a second compare on --out is refused
        return _compare(args, out, choices, schemes, paths, campaigns)


def _compare(args, out: Path, choices, schemes, paths, campaigns) -> int:
    from mavigc.components.plant.paper import STALL_SPEED
    from mavigc.mission import compare as cmp
    from mavigc.mission.campaign.store import write_atomic
    from mavigc.mission.progress import Console

    files = ([cmp.suite_campaign(paths, schemes, out)] if paths else []) + campaigns
    comparison = cmp.Comparison(choices, tuple(files), out, args.runs)
    ui = Console()
    ui.say(f"mav-igc compare: {len(choices)} controllers ({', '.join(c.label for c in choices)})"
           f" x {len(files)} campaign(s); results in {out}/")
    runs = cmp.run_comparison(comparison, workers=args.workers, scheduler=args.scheduler,
                              resume=args.resume, console=ui)
    labels = [c.label for c in choices]
    rows = cmp.table_rows(runs, STALL_SPEED)
    doc = {"command": "mav-igc compare " + " ".join(map(shlex.quote, sys.argv[2:])),
           "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
           "machine": f"{platform.machine()}, {os.cpu_count()} cores, load "
                      + " ".join(f"{x:.1f}" for x in os.getloadavg()),
           "controllers": labels,
           "choices": [{"label": c.label, "component": c.component,
                        "fmu": str(c.fmu) if c.fmu else None, "parameters": c.parameters}
                       for c in choices],
           "stall_speed": STALL_SPEED,
           "campaigns": cmp.summarize(runs, STALL_SPEED, labels),
           "margins": {c.label: _margins(c) for c in choices}}
    write_atomic(out / "table.csv", cmp.table_csv(rows))
    cmp.write_json(out / "summary.json", doc)
    plots = []
    if not args.no_plots:
        from mavigc.mission.comparereport import make_plots

        ui.say("writing plots")
        plots = make_plots(out, runs, rows, labels, cmp.suite_waypoints(paths))
    from mavigc.mission.comparereport import summary_md

    write_atomic(out / "summary.md", summary_md(doc, plots, rows))
    for camp, s in doc["campaigns"].items():
        line = ", ".join(f"{lab} {c['complete']['k']}/{c['complete']['n']}"
                         for lab, c in s["controllers"].items())
        print(f"{camp}: complete {line}")
    print(f"report: {out}/summary.md (summary.json, table.csv)")
    return 0


def _margins(choice):
    """The controller's margins (its component's `margins` hook), or None."""
    from mavigc.fmi.unit import resolve_ref
    from mavigc.registry import component

    if choice.component is None or component(choice.component).margins is None:
        return None
    return resolve_ref(component(choice.component).margins)(choice.parameters)
