"""`mav-igc robustness`: the mission suite x stepping schemes x perturbed plants, a table.

    mav-igc robustness [SCENARIO ...] [--schemes gauss-seidel,jacobi]
                       [--perturbations all|nominal|NAME,...] [--gains IGC ROLLHOLD]
                       [--controller SPEC]
                       [--workers N]
                       [--json FILE] [--markdown FILE]

Without scenarios: every `*.toml` in the repository's scenarios/ and scenarios/suite/.
Each flight is `mission.robustness.fly` (in process, the FMUs' steppers). Exit 0 when
every flight completes, 1 otherwise (the table says which), 2 on bad input.
"""

from __future__ import annotations

import json
import sys
import time
from collections import Counter
from pathlib import Path

from mavigc.fmi.errors import InputError

__all__ = ["add_arguments_robustness", "run_robustness", "table"]


def add_arguments_robustness(p) -> None:
    p.add_argument("scenarios", nargs="*", metavar="SCENARIO",
                   help="scenario files (default: scenarios/*.toml and scenarios/suite/*.toml)")
    p.add_argument("--schemes", default="gauss-seidel,jacobi",
                   help="comma-separated stepping schemes (default: gauss-seidel,jacobi)")
    p.add_argument("--perturbations", default="all",
                   help="'all' (nominal + 18), 'nominal', or comma-separated names")
    p.add_argument("--gains", nargs=2, default=None, metavar=("IGC", "ROLLHOLD"),
                   help="fly these two gain files instead of the packaged ones")
    p.add_argument("--controller", default=None, metavar="SPEC",
                   help="fly this packaged controller instead of each scenario's, e.g. "
                        "baseline or baseline:guidance=l1 (mission.controllers)")
    p.add_argument("--workers", type=int, default=None, help="processes (default: the cores)")
    p.add_argument("--json", default=None, metavar="FILE", help="every flight as JSON")
    p.add_argument("--markdown", default=None, metavar="FILE", help="the tables as markdown")


def _scenarios(given: list[str]) -> list[Path]:
    from mavigc.mission.scenario import repo_root

    if given:
        paths = [Path(g) for g in given]
    else:
        root = repo_root(Path.cwd())
        paths = sorted((root / "scenarios").glob("*.toml")) + sorted(
            (root / "scenarios" / "suite").glob("*.toml"))
        if not paths:
            raise InputError(f"no scenario files in {root / 'scenarios'}; name some")
    from mavigc.mission.scenario import load_scenario

    for p in paths:  # every file checked before anything flies (one line, exit 2)
        load_scenario(p, check_fmus=False)
    return paths


def _perturbations(text: str):
    from mavigc.mission.robustness import PERTURBATIONS

    if text == "all":
        return PERTURBATIONS
    if text == "nominal":
        return PERTURBATIONS[:1]
    by_name = {p.name: p for p in PERTURBATIONS}
    names = [n.strip() for n in text.split(",") if n.strip()]
    bad = [n for n in names if n not in by_name]
    if bad or not names:
        raise InputError(f"--perturbations: unknown {bad or text!r} (names: "
                         f"{', '.join(by_name)}, or all, nominal)")
    return tuple(by_name[n] for n in names)


def _schemes(text: str) -> tuple[str, ...]:
    from mavigc.cosim.system import SCHEMES

    out = tuple(s.strip() for s in text.split(",") if s.strip())
    bad = [s for s in out if s not in SCHEMES]
    if bad or not out:
        raise InputError(f"--schemes: unknown {bad or text!r} (schemes: {', '.join(SCHEMES)})")
    return out


def table(flights, schemes, perturbations) -> str:
    """Markdown: missions x schemes (complete of the perturbations), perturbations x
    schemes (complete of the missions), the total with its Wilson 95 % interval."""
    from mavigc.mission.stats import wilson

    def cell(sel):
        return f"{sum(f.ok for f in sel)}/{len(sel)}"

    missions = list(dict.fromkeys(f.mission for f in flights))
    lines = ["| mission | " + " | ".join(schemes) + " |",
             "|---|" + "---|" * len(schemes)]
    for m in missions:
        lines.append(f"| {m} | " + " | ".join(
            cell([f for f in flights if f.mission == m and f.scheme == s]) for s in schemes)
            + " |")
    lines += ["", "| perturbation | " + " | ".join(schemes) + " |",
              "|---|" + "---|" * len(schemes)]
    for p in perturbations:
        lines.append(f"| {p.name} | " + " | ".join(
            cell([f for f in flights if f.perturbation == p.name and f.scheme == s])
            for s in schemes) + " |")
    k, n = sum(f.ok for f in flights), len(flights)
    lo, hi = wilson(k, n)
    skipped = Counter(f.mission for f in flights if f.ok and "infeasible" in f.waypoints)
    by = ", ".join(f"{m} {c}" for m, c in sorted(skipped.items()))
    whole = k - sum(skipped.values())
    wlo, whi = wilson(whole, n)
    lines += ["", f"complete: {k} of {n} = {100 * k / max(n, 1):.1f} % (Wilson 95 %: "
              f"{100 * (lo or 0):.1f}-{100 * (hi or 0):.1f} %); complete with every waypoint "
              f"reached: {whole} of {n} = {100 * whole / max(n, 1):.1f} % (Wilson 95 %: "
              f"{100 * (wlo or 0):.1f}-{100 * (whi or 0):.1f} %); the other "
              f"{sum(skipped.values())} complete flights skipped a waypoint as infeasible "
              f"(Algorithm I, eq. rcons4)" + (f": {by}" if by else "")]
    return "\n".join(lines)


def run_robustness(args) -> int:
    from mavigc.mission.robustness import Case, run_matrix

    paths = _scenarios(args.scenarios)
    schemes = _schemes(args.schemes)
    perts = _perturbations(args.perturbations)
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be >= 1, got {args.workers}")
    from mavigc.fmi.paths import check_file_out

    for option in ("markdown", "json"):
        if getattr(args, option):
            check_file_out(getattr(args, option), f"--{option}")
    gains = ()
    if args.gains:
        from mavigc.components.igc.law import load_law_params

        gains = tuple(str(Path(g).resolve()) for g in args.gains)
        load_law_params(*gains)  # a bad pair: one line, before anything flies
    section = None
    if args.controller:
        from mavigc.mission.controllers import parse_choice

        choice = parse_choice(args.controller)
        if not choice.direct:
            raise InputError(f"--controller {args.controller!r}: the matrix flies in process; "
                             "name a packaged controller component (an FMU: mav-igc compare)")
        if gains and choice.component != "igc":
            raise InputError("--gains are the IGC's gain files: not with --controller "
                             f"{args.controller!r}")
        section = choice.section
    cases = [Case(p.stem, s, pert, str(p), gains=gains, controller=section) for p in paths
             for s in schemes for pert in perts]
    print(f"mav-igc robustness: {len(paths)} missions x {len(schemes)} schemes x "
          f"{len(perts)} plants = {len(cases)} flights", file=sys.stderr)
    t0 = time.perf_counter()
    tty = sys.stderr.isatty()

    def progress(done, total, flight):
        if not flight.ok:
            print(f"  {flight.line()}", file=sys.stderr)
        elif tty:
            print(f"\r  {done}/{total} flights", end="", file=sys.stderr, flush=True)

    flights = run_matrix(cases, args.workers, progress)
    wall = time.perf_counter() - t0
    if tty:
        print(file=sys.stderr)
    text = table(flights, schemes, perts)
    print(text)
    print(f"{len(flights)} flights in {wall:.0f} s wall")
    if args.markdown:
        Path(args.markdown).write_text(text + "\n", encoding="utf-8")
    if args.json:
        Path(args.json).write_text(json.dumps([vars(f) for f in flights], indent=1,
                                              default=str) + "\n", encoding="utf-8")
    return 0 if all(f.ok for f in flights) else 1
