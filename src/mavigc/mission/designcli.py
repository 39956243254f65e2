"""`mav-igc design`: synthesise the IGC gain and the roll-hold gain, screen them, write them.

The design is the robust synthesis on the loop that flies (src/mavigc/components/igc/README.md,
"Robust design"): the robust index search, the paper's LMI stage, then the acceptance
screen: the exact linear checks (`designer.linear_acceptance`) and the missions of
`mission.robustness.screen` under Gauss-Seidel and Jacobi stepping, nominal and
perturbed. A pair that fails is never written; the next search candidate is tried (at most
`--attempts`), deterministically. cvxpy and scipy.optimize are imported lazily inside
`run_design`, so `mav-igc run` never loads them.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import math
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

from mavigc.components.plant.paper import DESIGN_POINT
from mavigc.fmi.errors import InputError
from mavigc.mission.cliargs import finite_arg, seed_arg

__all__ = ["add_arguments_design", "run_design"]

log = logging.getLogger(__name__)


#: the synthesis methods of `--method`
METHODS = ("robust", "paper", "paper-flyable")


def add_arguments_design(p: argparse.ArgumentParser) -> None:
    p.add_argument("--method", choices=METHODS, default="robust",
                   help="synthesis: 'robust' (default: the robust design on the loop that "
                        "flies), 'paper' (the paper's Theorem-I model, free d column, LMI + "
                        "GA-chosen slack, as written; reported, not screened for acceptance), "
                        "'paper-flyable' (the smallest change of it that flies)")
    p.add_argument("--quick", action="store_true",
                   help="reduced case set, no LMI refinement, short mission screen (for tests)")
    p.add_argument("--seed", type=seed_arg("--seed"), default=1,
                   help="search seed (default 1; deterministic)")
    p.add_argument("--out", default=None, metavar="FILE",
                   help="IGC gain file (default: results/design/igc_gain.json; the packaged "
                        "gains are src/mavigc/components/igc/data/igc_gain.json, overwrite "
                        "them on purpose)")
    p.add_argument("--rollhold-out", default=None, metavar="FILE",
                   help="roll-hold gain file (default: next to --out, rollhold_gain.json)")
    p.add_argument("--airspeed", type=finite_arg("--airspeed"), default=DESIGN_POINT[0],
                   metavar="V",
                   help="design-point airspeed [m/s] (default 8, the paper's)")
    p.add_argument("--turn-rate", type=finite_arg("--turn-rate"), default=DESIGN_POINT[1],
                   metavar="R",
                   help="design-point turn rate [rad/s] (default 0.8, the paper's)")
    p.add_argument("--climb-rate", type=finite_arg("--climb-rate"), default=DESIGN_POINT[2],
                   metavar="C",
                   help="design-point climb rate [m/s] (default 1, the paper's)")
    p.add_argument("--nav-constant", type=finite_arg("--nav-constant"), default=3.0, metavar="N",
                   help="PPN navigation constant N (default 3, the paper's)")
    p.add_argument("--outputs", choices=("va", "paper"), default=None,
                   help="measured outputs: 'va' the paper's seven plus the airspeed (default, "
                        "a documented departure), 'paper' the paper's seven")
    p.add_argument("--reference-range", type=finite_arg("--reference-range"), default=40.0,
                   metavar="R0", help="r0 of the law's range scaling of d [m] (default 40)")
    p.add_argument("--chi-source", choices=("course", "heading"), default="course",
                   help="the supervisor's course the guidance row is built for (default "
                        "course over ground; 'heading' is the paper's chi ~ psi)")
    p.add_argument("--attempts", type=int, default=3,
                   help="search candidates tried before giving up (default 3)")
    p.add_argument("--params", default=None, metavar="FILE",
                   help="plant data file (default: the packaged mav150.toml)")
    p.add_argument("--quiet", action="store_true",
                   help="no progress on stderr (the result lines only)")
    p.add_argument("--check", action="store_true",
                   help="re-run the design and compare it, bit for bit, with the gain files "
                        "named by --out / --rollhold-out (default: the packaged pair of these "
                        "options); writes nothing; exit 1 on a difference")


#: how long one candidate took, with the conditions (issue 22: a bare "about 40 s" took
#: 171 s at load 6-18). No estimate is scaled from them: a single-thread speed probe was
#: tried and measured 1.2x slower where the design took 3.6x longer (its solvers share
#: the cores), so the figures are given as measured, beside the load now.
_MEASURED = {"quick": "measured 28 s on this project's 2-core VM at load 1.9-2.4, 2026-12-25 "
                      "(the code before the design merge: 17 s idle, 59 s at load 4-5)",
             "full": "measured 41 s on this project's 2-core VM at load 2.4-2.7, 2026-12-25"}

#: default output: a results folder, never the packaged gains (regenerate those on purpose
#: with --out src/mavigc/components/igc/data/igc_gain.json, then re-run the missions and make test)
_DEFAULT_OUT = Path("results") / "design" / "igc_gain.json"


def packaged_pair(args) -> tuple[Path, Path]:
    """The packaged gain files a design with these options is stored as (the check's
    default reference)."""
    from mavigc.components.igc.gains import default_gain_path

    data = default_gain_path("igc").parent
    method = getattr(args, "method", "robust")
    if method != "robust":
        tag = "_" + method.replace("-", "_")
        return data / f"igc_gain{tag}.json", data / f"rollhold_gain{tag}.json"
    tag = "" if args.outputs in (None, "va") else "_paper_outputs"
    return data / f"igc_gain{tag}.json", data / f"rollhold_gain{tag}.json"


def run_design(args) -> int:
    from mavigc.mission.extras import require

    require("design", "mav-igc design")  # before any work: cvxpy and clarabel are an extra
    if not getattr(args, "check", False):
        return _locked(args, _run_design)
    import json

    from mavigc.mission.designenv import VOLATILE, compare_docs

    stored = packaged_pair(args)
    if args.out:
        stored = (Path(args.out), Path(args.rollhold_out) if args.rollhold_out
                  else Path(args.out).with_name("rollhold_gain.json"))
    for f in stored:
        if not f.is_file():
            raise InputError(f"--check: no gain file {f} to compare with")
    with tempfile.TemporaryDirectory() as tmp:
        new = (Path(tmp) / "igc_gain.json", Path(tmp) / "rollhold_gain.json")
        code = _run_design(argparse.Namespace(**{**vars(args), "out": str(new[0]),
                                                 "rollhold_out": str(new[1])}))
        if code != 0 and not all(f.is_file() for f in new):
            print(f"mav-igc design --check: the design failed (exit {code}); nothing to "
                  "compare", file=sys.stderr)
            return code  # (--method paper writes what it found even when it does not fly)
        docs = [(json.loads(a.read_text()), json.loads(b.read_text()))
                for a, b in zip(stored, new, strict=True)]
    return _report_check(stored, docs, VOLATILE, compare_docs)


def _locked(args, design) -> int:
    """`design(args)` holding the locks of its two gain files (mission.outlock: a second
    design writing them is refused)."""
    import contextlib

    from mavigc.fmi.paths import check_file_out
    from mavigc.mission.outlock import hold

    out = check_file_out(Path(args.out) if args.out else _DEFAULT_OUT)
    rh_out = check_file_out(Path(args.rollhold_out) if args.rollhold_out
                            else out.with_name("rollhold_gain.json"), "--rollhold-out")
    with contextlib.ExitStack() as locks:
        locks.enter_context(hold(out))
        if rh_out.resolve() != out.resolve():
            locks.enter_context(hold(rh_out, "--rollhold-out"))
        return design(args)


def _report_check(stored, docs, volatile, compare) -> int:
    diffs = []
    for path, (a, b) in zip(stored, docs, strict=True):
        d = compare(a, b)
        diffs += [f"{path.name}: {x}" for x in d]
        pa, pb = a.get("provenance", {}), b.get("provenance", {})
        notes = []
        if pa.get("design_code", {}).get("sha256") != pb.get("design_code", {}).get("sha256"):
            notes.append("design code digest differs (the code changed since the stored "
                         "file was made)")
        na, nb = pa.get("numerics"), pb.get("numerics")
        if na != nb:
            keys = sorted(k for k in set(na or {}) | set(nb or {})
                          if (na or {}).get(k) != (nb or {}).get(k))
            notes.append(f"numerical environment differs in {', '.join(keys) or 'all'}")
        verdict = "reproduced bit for bit" if not d else f"{len(d)} differences"
        print(f"{path}: {verdict}" + (f" ({'; '.join(notes)})" if notes else ""))
    for x in diffs[:20]:
        print(f"  {x}")
    if len(diffs) > 20:
        print(f"  ... {len(diffs) - 20} more")
    print("check: " + ("the design reproduces the stored gains (every key but "
                       f"{', '.join(volatile)})" if not diffs else
                       "the design does NOT reproduce the stored gains"))
    return 0 if not diffs else 1


def _run_design(args) -> int:
    from mavigc.components.igc import designer  # heavy: scipy.optimize, cvxpy (lazily in synthesis)
    from mavigc.components.igc.gains import save_gain_file
    from mavigc.components.igc.synthesis import DesignError
    from mavigc.components.plant.trim import TrimError
    from mavigc.fmi.paths import check_file_out
    from mavigc.mission.progress import Console
    from mavigc.mission.robustness import screen_cases

    if args.nav_constant < 2:
        raise InputError(f"--nav-constant must be >= 2 (PPN), got {args.nav_constant}")
    if args.seed < 0:
        raise InputError(f"--seed must be a non-negative integer, got {args.seed}")
    if args.attempts < 1:
        raise InputError(f"--attempts must be >= 1, got {args.attempts}")
    if not args.reference_range > 0:
        raise InputError(f"--reference-range must be > 0 m, got {args.reference_range}")
    params = None
    if args.params:
        from mavigc.components.plant.params import load_params

        params = load_params(args.params)
    out = check_file_out(Path(args.out) if args.out else _DEFAULT_OUT)
    rh_out = check_file_out(Path(args.rollhold_out) if args.rollhold_out
                            else out.with_name("rollhold_gain.json"), "--rollhold-out")
    point = (args.airspeed, args.turn_rate, args.climb_rate)
    try:  # a point that cannot be trimmed is bad input: say so before any work
        from mavigc.components.plant.params import load_params as _load
        from mavigc.components.plant.trim import trim as _trim

        _trim(params if params is not None else _load(), *point)
    except TrimError as exc:
        raise InputError(f"design point {point}: {exc}") from None
    if getattr(args, "method", "robust") != "robust":
        return _run_paper(args, params, out, rh_out, point)
    spec = designer.DesignSpec(outputs=args.outputs or "va",
                               reference_range=args.reference_range,
                               chi_source=args.chi_source, nav_constant=args.nav_constant)
    t0 = time.perf_counter()
    reasons = []
    previous = None
    ui = Console(quiet=getattr(args, "quiet", False))
    n_screen = len(screen_cases((), args.quick))
    from mavigc.mission.progress import load_now

    ui.begin("design" + (" --quick" if args.quick else ""), stages=None,
             note=f"per candidate: IGC gain, roll-hold gain, {n_screen} screening flights; "
                  f"{_MEASURED['quick' if args.quick else 'full']}; here now: {load_now()}")
    for attempt in range(args.attempts):
        try:
            with ui.stage(f"candidate {attempt}: IGC gain (robust search, LMI)", None,
                          "start") as st:
                doc, _ = designer.design_igc_robust(
                    params, spec, args.seed, args.quick, point, candidate=attempt,
                    on_start=lambda k, J, st=st: st.advance(index=f"{J:.2e}"))
            with ui.stage(f"candidate {attempt}: roll-hold gain", None, "start") as st:
                rdoc, _ = designer.design_rollhold_robust(
                    params, spec, args.seed, args.quick, candidate=attempt,
                    on_start=lambda k, J, st=st: st.advance(index=f"{J:.2e}"))
        except TrimError as exc:
            raise InputError(f"design point {point}: {exc}") from None
        except DesignError as exc:
            reasons.append(str(exc))
            break  # no further candidates exist
        pair = (doc["F"].tobytes() if hasattr(doc["F"], "tobytes") else str(doc["F"]),
                rdoc["F"].tobytes() if hasattr(rdoc["F"], "tobytes") else str(rdoc["F"]))
        if pair == previous:
            reasons.append(f"candidate {attempt}: no further candidates (the search found "
                           "no other gain pair meeting its targets)")
            break
        previous = pair
        fails = designer.linear_acceptance(doc) + designer.linear_acceptance(rdoc)
        with _pair_files(doc, rdoc) as (gi, gr, load_error):
            if load_error:
                fails.append(f"gain-file check: {load_error}")
            sc = {"passed": False, "flights": 0, "failures": []}
            if not fails:
                sc = _screen(ui, f"candidate {attempt}: mission screen", n_screen, gi, gr,
                             args)
                fails += sc["failures"]
            if not fails:
                from mavigc.mission.designenv import provenance

                prov = provenance(args, (args.params,) if args.params else ())
                for d in (doc, rdoc):
                    d["acceptance"] = {"linear": "passed", "missions": {
                        "flights": sc["flights"], "failures": 0, "quick": args.quick,
                        "note": "mavigc.mission.robustness.screen: SCREEN_MISSIONS x "
                                "{Gauss-Seidel, Jacobi} x {nominal, SCREEN_PERTURBATIONS}"},
                        "attempt": attempt}
                    d["design_time_total_s"] = time.perf_counter() - t0
                    d["provenance"] = prov
                save_gain_file(out, doc)
                save_gain_file(rh_out, rdoc)
                _print(doc, rdoc, out, rh_out, point, attempt, time.perf_counter() - t0, sc)
                return 0
        reasons.append(f"candidate {attempt}: " + "; ".join(fails[:3])
                       + (f" (+{len(fails) - 3} more)" if len(fails) > 3 else ""))
        print(f"mav-igc design: candidate {attempt} rejected: {reasons[-1]}", file=sys.stderr)
    print(f"mav-igc design: failed (seed {args.seed}): {' | '.join(reasons)}; nothing "
          f"written to {out}; try another --seed", file=sys.stderr)
    return 1


@contextlib.contextmanager
def _pair_files(doc: dict, rdoc: dict) -> Iterator[tuple[Path, Path, str | None]]:
    """The gain pair written to a temporary folder and loaded back as the controller FMU
    loads it: yields (IGC file, roll-hold file, why it does not load or None)."""
    from mavigc.components.igc.gains import GainFileError, load_gain_file, save_gain_file

    with tempfile.TemporaryDirectory() as tmp:
        gi, gr = Path(tmp) / "igc_gain.json", Path(tmp) / "rollhold_gain.json"
        save_gain_file(gi, doc)
        save_gain_file(gr, rdoc)
        try:
            load_gain_file(gi, "igc")
            load_gain_file(gr, "rollhold")
            error = None
        except GainFileError as exc:
            error = str(exc).split(": ", 1)[-1]
        yield gi, gr, error


def _screen(ui, label: str, n_screen: int, gi: Path, gr: Path, args) -> dict:
    """The screening missions on the pair, as one progress stage."""
    from mavigc.mission.robustness import screen

    with ui.stage(label, n_screen, "flight") as st:
        sc = screen(gi, gr, quick=args.quick, param_file=args.params or "",
                    chi_source=args.chi_source,
                    progress=lambda done, total, flight, st=st: st.advance())
        st.finish(f"{sc['flights'] - len(sc['failures'])} of {sc['flights']} complete")
    return sc


def _mode(m: dict) -> str:
    """'36.6 rad/s zeta 0.475' for an oscillatory mode; an over-damped one (one real pole
    of the pair: no oscillation, so no zeta) and real poles said as such."""
    zeta = m.get("zeta")
    if m.get("wn") is not None and math.isfinite(m["wn"]) and zeta is not None \
            and math.isfinite(zeta):
        return f"{m['wn']:.1f} rad/s zeta {zeta:.3f}"
    pole = m.get("pole")
    if m.get("wn") is not None and math.isfinite(m["wn"]) and pole is not None \
            and math.isfinite(pole):
        return (f"over-damped: real pole {pole:.2f} 1/s (the pair split into real poles: "
                "no oscillation, no zeta)")
    poles = [p for p in (m.get("poles") or ([[m["pole"], 0.0]] if m.get("pole") is not None
                                            else [])) if math.isfinite(p[0])]
    return ("real pole(s) " + ", ".join(f"{p[0]:.2f} 1/s" for p in poles)) if poles \
        else "not identified"


def _print(doc, rdoc, out, rh_out, point, attempt, wall, sc) -> None:
    for d, path, what in ((doc, out, "IGC"), (rdoc, rh_out, "roll-hold")):
        m = d["modes"]
        mg = d["margins"]
        print(f"{what} gain -> {path}  (outputs {len(d['outputs'])}, gamma {d['gamma']:.4f}, "
              f"sweep {d['gamma_sweep']:.4f}, {d['status']}, robust index "
              f"{d['robust']['index']:.2e})")
        print(f"  short period {_mode(m['short_period'])}; Dutch roll "
              f"{_mode(m['dutch_roll'])}")
        for pt, v in mg.items():
            print(f"  margins at {pt}: " + ", ".join(
                f"{c} +-{v[c]['gain_db']:.1f} dB/+-{v[c]['phase_deg']:.0f} deg"
                for c in ("elevator", "rudder", "thrust", "all"))
                + f"; delay {v['delay_samples']:.2f} samples")
    print(f"accepted: candidate {attempt}, {sc['flights']} screening flights (Gauss-Seidel and "
          f"Jacobi, nominal and perturbed) all complete; design point {point}; "
          f"{wall:.0f} s")
    print("fly them: put these lines in a scenario (e.g. a copy of scenarios/rectangle.toml),"
          " then mav-igc run it:")
    print(f"  [controller]\n  gain_file = \"{Path(out).resolve()}\"")
    print(f"  [controller.parameters]\n  rollhold_gain_file = \"{Path(rh_out).resolve()}\"")


def _run_paper(args, params, out: Path, rh_out: Path, point) -> int:
    """`--method paper` / `paper-flyable`: the paper's synthesis (controller.paperdesign),
    then what it gives on our plant: gamma, spectral radius, disk margins, the loop that
    flies, the exact linear checks and the screening missions. Reported and written, not
    gated (a reproduction of a method, not a gain we fly by default); exit 0 when the pair
    passes the linear checks and every screening flight, 1 otherwise, and when the
    synthesis finds no gain at all (nothing written)."""
    from dataclasses import replace

    from mavigc.components.igc import designer, paperdesign
    from mavigc.components.igc.gains import save_gain_file
    from mavigc.components.igc.synthesis import DesignError
    from mavigc.mission.designenv import provenance
    from mavigc.mission.progress import Console
    from mavigc.mission.robustness import screen_cases

    if args.outputs == "va":
        raise InputError(f"--method {args.method} designs on the paper's seven outputs: "
                         "--outputs va does not apply")
    spec = paperdesign.FLYABLE if args.method == "paper-flyable" else paperdesign.PaperSpec()
    spec = replace(spec, nav_constant=args.nav_constant)
    t0 = time.perf_counter()
    ui = Console(quiet=getattr(args, "quiet", False))
    n_screen = len(screen_cases((), args.quick))
    ui.begin(f"design --method {args.method}" + (" --quick" if args.quick else ""),
             stages=None, expected_s=120.0 if args.quick else 400.0,
             note=f"IGC gain, roll-hold gain (GA over the LMI's slack), {n_screen} screening "
                  "flights")
    try:
        with ui.stage("IGC gain (GA: slack N_d, LMI: F_d)", None, "start") as st:
            doc = paperdesign.design_paper_igc(
                params, spec, args.seed, args.quick, point,
                on_start=lambda k, J, st=st: st.advance(index=f"{J:.3g}"))
        with ui.stage("roll-hold gain (GA: slack N_d, LMI: F_d)", None, "start") as st:
            rdoc = paperdesign.design_paper_rollhold(
                params, spec, args.seed, args.quick,
                on_start=lambda k, J, st=st: st.advance(index=f"{J:.3g}"))
    except DesignError as exc:
        print(f"mav-igc design --method {args.method}: failed (seed {args.seed}): {exc}; "
              f"nothing written to {out}", file=sys.stderr)
        return 1
    linear = designer.linear_acceptance(doc) + designer.linear_acceptance(rdoc)
    with _pair_files(doc, rdoc) as (gi, gr, load_error):
        if load_error:
            print(f"mav-igc design --method {args.method}: the pair does not load: "
                  f"{load_error}; nothing written", file=sys.stderr)
            return 1
        sc = _screen(ui, "mission screen", n_screen, gi, gr, args)
    prov = provenance(args, (args.params,) if args.params else ())
    for d in (doc, rdoc):
        d["acceptance"] = {"gated": False, "linear": linear or "passed",
                           "missions": {"flights": sc["flights"],
                                        "failures": sc["failures"], "quick": args.quick},
                           "note": "--method paper: the design is reported, not gated"}
        d["design_time_total_s"] = time.perf_counter() - t0
        d["provenance"] = prov
    save_gain_file(out, doc)
    save_gain_file(rh_out, rdoc)
    _print_paper(doc, rdoc, out, rh_out, linear, sc, args.method, time.perf_counter() - t0)
    return 0 if not linear and not sc["failures"] else 1


def _print_paper(doc, rdoc, out, rh_out, linear, sc, method, wall) -> None:
    for d, path, what in ((doc, out, "IGC"), (rdoc, rh_out, "roll-hold")):
        dm = d["delay_margin"]
        print(f"{what} gain -> {path}  (paper's synthesis, {d['guidance']} model, gamma "
              f"{d['gamma']:.4g}, sweep {d['gamma_sweep']:.4g}, paper index "
              f"{d['paper_index']:.3g})")
        print("  spectral radius, 0/1/2 extra samples: design trim "
              + " / ".join(f"{dm['design_trim'][f'extra_samples_{k}']:.5f}" for k in range(3))
              + "; level " + " / ".join(f"{dm['operating_point'][f'extra_samples_{k}']:.5f}"
                                        for k in range(3)))
        fl = {k: v for k, v in d["flying_loop"].items() if k != "note"}
        scaled = "scaled d" if d.get("reference_range") else "unscaled d"
        print(f"  loop that flies (level, {scaled}), radius: " + ", ".join(
            f"{k} {v[0]:.4f}" for k, v in fl.items()))
        for pt, v in d["margins"].items():
            if "error" in v:
                print(f"  margins at {pt}: {v['error']}")
                continue
            print(f"  margins at {pt}: " + ", ".join(
                f"{c} +-{v[c]['gain_db']:.1f} dB/+-{v[c]['phase_deg']:.0f} deg"
                for c in ("elevator", "rudder", "thrust", "all"))
                + f"; delay {v['delay_samples']:.2f} samples")
    print(f"linear checks: {'passed' if not linear else f'{len(linear)} failed'}"
          + "".join(f"\n  {x}" for x in linear[:8]))
    print(f"mission screen: {sc['flights'] - len(sc['failures'])} of {sc['flights']} complete"
          + "".join(f"\n  {x}" for x in sc["failures"][:12])
          + (f"\n  ... {len(sc['failures']) - 12} more" if len(sc["failures"]) > 12 else ""))
    print(f"--method {method}: written (reported, not gated); {wall:.0f} s")
