"""`mav-igc trim` and `mav-igc modes`: the plant report beside the paper's numbers
(the reports themselves: `plant.linearize.open_loop_report`, `igc.report`)."""

from __future__ import annotations

import argparse
import json

from mavigc.components.plant.linearize import open_loop_report
from mavigc.components.plant.paper import DESIGN_POINT, PAPER_OPEN_LOOP, PAPER_TRIM
from mavigc.fmi.errors import InputError
from mavigc.mission.cliargs import finite_arg

_PAPER_TRIM_SOURCE = ("table 'Initial conditions used for the non-linear simulation' "
                      "(straight level flight at 8 m/s)")

__all__ = ["add_arguments_trim", "run_trim", "add_arguments_modes", "run_modes"]


def _condition_args(p: argparse.ArgumentParser, turn_default: float, climb_default: float):
    p.add_argument("--airspeed", type=finite_arg("--airspeed"), default=DESIGN_POINT[0],
                   metavar="V",
                   help="airspeed [m/s] (default 8)")
    p.add_argument("--turn-rate", type=finite_arg("--turn-rate"), default=turn_default,
                   metavar="R", help=f"turn rate psi_dot [rad/s] (default {turn_default})")
    p.add_argument("--climb-rate", type=finite_arg("--climb-rate"), default=climb_default,
                   metavar="C", help=f"climb rate [m/s] (default {climb_default})")
    p.add_argument("--params", default=None, metavar="FILE",
                   help="plant data file (default: the packaged mav150.toml)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def add_arguments_trim(p: argparse.ArgumentParser) -> None:
    _condition_args(p, 0.0, 0.0)


def _trim(args):
    from mavigc.components.plant.params import load_params
    from mavigc.components.plant.trim import TrimError, trim
    params = load_params(args.params)
    try:
        return params, trim(params, args.airspeed, args.turn_rate, args.climb_rate)
    except TrimError as exc:
        raise InputError(f"trim: {exc}") from None


def run_trim(args) -> int:
    _, t = _trim(args)
    keys = ("airspeed", "alpha", "beta", "theta", "phi", "elevator", "rudder", "thrust",
            "u", "v", "w")
    straight = args.turn_rate == 0 and args.climb_rate == 0 and args.airspeed == DESIGN_POINT[0]
    if args.json:
        d = {k: getattr(t, k) for k in keys}
        d.update(p=t.p, q=t.q, r=t.r, turn_rate=t.turn_rate, climb_rate=t.climb_rate,
                 residual=t.residual, feasible=t.feasible, on_limits=list(t.on_limits))
        # the paper's trim, where it gives one (straight level flight at 8 m/s)
        d["paper"] = {k: PAPER_TRIM[k] for k in keys} if straight else None
        d["paper_source"] = _PAPER_TRIM_SOURCE if straight else None
        print(json.dumps(d))
        return 0 if t.feasible else 1
    units = {"airspeed": "m/s", "thrust": "N", "u": "m/s", "v": "m/s", "w": "m/s"}
    print(f"Trim at {t.airspeed:.2f} m/s, turn rate {t.turn_rate:.3f} rad/s, "
          f"climb rate {t.climb_rate:.2f} m/s (NED, FRD body axes, 3-2-1 Euler)")
    print(f"paper: {_PAPER_TRIM_SOURCE}" if straight else
          "paper: no trim published at this condition (it gives straight level flight "
          "at 8 m/s only)")
    print(f"{'':10s} {'model':>10s} {'paper':>10s}  unit")
    for k in keys:
        paper = f"{PAPER_TRIM[k]:10.4f}" if straight else f"{'-':>10s}"
        unit = units.get(k, "rad")
        print(f"{k:10s} {getattr(t, k):10.4f} {paper}  {unit}")
    print(f"residual {t.residual:.2e}; "
          + ("on limits: " + ", ".join(t.on_limits) if t.on_limits else "no control on a limit")
          + ("" if t.feasible else "  ** NOT TRIMMABLE within the limits **"))
    return 0 if t.feasible else 1


def add_arguments_modes(p: argparse.ArgumentParser) -> None:
    _condition_args(p, 0.8, 1.0)
    g = p.add_mutually_exclusive_group()
    g.add_argument("--igc", action="store_true",
                   help="the 15-state IGC model's open-loop poles (servos, h, x1, x2 included)")
    g.add_argument("--closed-loop", action="store_true",
                   help="closed-loop modes with the designed gain (continuous equivalents)")
    p.add_argument("--gain-file", default=None, metavar="FILE",
                   help="gain file for --closed-loop (default: the packaged design)")
    p.add_argument("--margins", action="store_true",
                   help="with --closed-loop: disk margins at the plant input (each channel, "
                        "all at once) and the delay margin, at the given point and in level "
                        "flight")
    p.add_argument("--robustness", action="store_true",
                   help="with --closed-loop: the same gain's spectral radius over airspeed "
                        "7-9 m/s and turn rate 0-0.8 rad/s (with and without one sample of "
                        "computation delay)")


def _fmt(mode, paper):
    if mode is None:
        return f"{'not found':>24s}"
    if "wn" in mode:
        s = f"{mode['wn']:7.2f} rad/s, {mode['zeta']:6.3f}"
    else:
        s = f"{mode['pole']:+8.3f} 1/s"
    return f"{s:>24s}"


def run_modes(args) -> int:
    if getattr(args, "robustness", False) and not args.closed_loop:
        raise InputError("--robustness needs --closed-loop")
    if getattr(args, "margins", False) and not args.closed_loop:
        raise InputError("--margins needs --closed-loop")
    if args.igc or args.closed_loop:
        from mavigc.components.igc import (
            report,  # the controller package owns the IGC tables
        )

        _, t = _trim(args)  # as `trim` and the plant's modes: exit 1 if it cannot be trimmed
        code = report.run_modes(args)
        if not t.feasible:
            import sys

            print(f"mav-igc modes: the trim at {t.airspeed:g} m/s, {t.turn_rate:g} rad/s, "
                  f"{t.climb_rate:g} m/s is NOT feasible within the limits (on limits: "
                  f"{', '.join(t.on_limits) or '-'}); these modes are of no flight",
                  file=sys.stderr)
            return code or 1
        return code
    params, t = _trim(args)
    rep = open_loop_report(params, t)
    design = (args.airspeed, args.turn_rate, args.climb_rate) == DESIGN_POINT
    code = 0 if t.feasible else 1  # as `trim`: the modes of a point that cannot be trimmed
    if args.json:
        rep["design_point"] = design  # the paper's, where its table of poles holds
        rep["paper"] = dict(PAPER_OPEN_LOOP) if design else None
        print(json.dumps(rep))
        return code
    print(f"Open-loop modes of the coupled model A_c at {t.airspeed:.2f} m/s, "
          f"{t.turn_rate:.3f} rad/s turn, {t.climb_rate:.2f} m/s climb"
          + ("" if t.feasible else " (trim NOT feasible within limits)"))
    if design:
        print("This is the paper's design point (section IV-A): a steady climbing turn, not "
              "level flight;\nthe paper column is its table 'Poles of linear state space "
              "model - IGC framework'.")
    else:
        print("Not the paper's design point (8 m/s, 0.8 rad/s turn, 1 m/s climb): the paper "
              "gives no poles here.")
    print(f"{'mode':18s} {'model':>24s} {'paper':>24s} {'lateral share':>14s}")
    for k, paper in PAPER_OPEN_LOOP.items():
        m = rep[k]
        ps = ((f"{paper['wn']:7.2f} rad/s, {paper['zeta']:6.3f}" if "wn" in paper
               else f"{paper['pole']:+8.3f} 1/s") if design else "-")
        share = f"{m['lateral_share']:14.2f}" if m else ""
        print(f"{k:18s} {_fmt(m, paper)} {ps:>24s}{share}")
    ds = rep["decoupled_spiral"]
    print(f"{'spiral of A22 only':18s} {_fmt(ds, None)} "
          f"{'stable (paper)' if design else '-':>24s}")
    return code
