"""IGC mode tables for `mav-igc modes --igc` / `--closed-loop` (called by plant.cli)."""

from __future__ import annotations

import json

from controller.gains import load_gain_file
from controller.modes import mode_summary
from controller.synthesis import SAMPLE_PERIOD, discretize

__all__ = ["igc_open_loop_modes", "closed_loop_modes_at", "run_modes", "PAPER_CLOSED_LOOP",
           "PAPER_OPEN_LOOP_IGC"]

#: paper, table "Poles of closed loop IGC linear state space model"
PAPER_CLOSED_LOOP = {
    "short_period": {"wn": 36.8, "zeta": 0.404}, "phugoid": {"wn": 2.25, "zeta": 0.323},
    "dutch_roll": {"wn": 30.0, "zeta": 0.429}, "roll_subsidence": {"pole": -15.5},
    "spiral": {"pole": -3.24}, "altitude": {"pole": -1.50},
    "guidance": {"wn": 0.1, "zeta": 0.343}, "elevator_servo": {"wn": 44.4, "zeta": 0.671},
    "rudder_servo": {"wn": 49.5, "zeta": 0.603},
}
#: paper, table "Poles of linear state space model - IGC framework" (open loop; the poles
#: of h, x1 and x2 are at the origin)
PAPER_OPEN_LOOP_IGC = {
    "short_period": {"wn": 35.6, "zeta": 0.285}, "phugoid": {"wn": 1.15, "zeta": 0.219},
    "dutch_roll": {"wn": 43.8, "zeta": 0.337}, "roll_subsidence": {"pole": -2.44},
    "spiral": {"pole": 1.51}, "altitude": {"pole": 0.0}, "guidance": {"wn": 0.0, "zeta": None},
    "elevator_servo": {"wn": 48.7, "zeta": 0.742}, "rudder_servo": {"wn": 48.7, "zeta": 0.742},
}
KEYS = ("short_period", "phugoid", "dutch_roll", "roll_subsidence", "spiral", "altitude",
        "guidance", "elevator_servo", "rudder_servo")


def _clean(ms: dict) -> dict:
    out = {}
    for k in KEYS:
        v = ms[k]
        if k in ("short_period", "phugoid", "dutch_roll"):
            out[k] = {"wn": v["wn"], "zeta": v["zeta"], "lateral_share": v.get("lateral_share")}
        elif k in ("roll_subsidence", "spiral"):
            out[k] = {"pole": v["pole"], "lateral_share": v.get("lateral_share")}
        elif k == "altitude":
            out[k] = {"pole": v["pole"]}
        else:
            out[k] = {"wn": v["wn"], "zeta": v["zeta"]}
    for k in ("spectral_radius", "max_real_part", "min_zeta"):
        if k in ms:
            out[k] = ms[k]
    return out


def igc_open_loop_modes(params=None, airspeed=8.0, turn_rate=0.8, climb_rate=1.0,
                        nav_constant=3.0) -> dict:
    """Open-loop modes of the continuous 15-state IGC model at a plant trim."""
    from controller.plantmodel import design_model

    m = design_model(params, airspeed, turn_rate, climb_rate, nav_constant)
    return _clean(mode_summary(m.A))


def closed_loop_modes_at(gain_file, params=None, airspeed=8.0, turn_rate=0.8, climb_rate=1.0):
    """Closed-loop modes of a gain file's F on a freshly trimmed plant model."""
    from controller.plantmodel import design_model

    g = load_gain_file(gain_file)
    m = design_model(params, airspeed, turn_rate, climb_rate, g.doc.get("nav_constant", 3.0))
    Ad, Bd = discretize(m.A, m.B, SAMPLE_PERIOD)
    return _clean(mode_summary(Ad + Bd @ g.F @ m.C, dt=SAMPLE_PERIOD))


def _fmt(v):
    if v is None:
        return "-"
    if "wn" in v:
        if abs(v["wn"]) < 1e-9:  # a double pole at the origin (open-loop guidance states)
            return "0, 0 (origin)"
        return f"{v['wn']:7.2f} rad/s, {v['zeta']:6.3f}"
    return f"{v['pole']:+8.3f} 1/s"


def run_modes(args) -> int:
    params = None
    if getattr(args, "params", None):
        from plant.params import load_params

        params = load_params(args.params)
    if args.closed_loop:
        rep = closed_loop_modes_at(args.gain_file, params, args.airspeed, args.turn_rate,
                                   args.climb_rate)
        title = f"Closed-loop IGC modes (gain {args.gain_file or 'packaged'})"
        paper = PAPER_CLOSED_LOOP
    else:
        rep = igc_open_loop_modes(params, args.airspeed, args.turn_rate, args.climb_rate)
        title = "Open-loop modes of the 15-state IGC model"
        paper = PAPER_OPEN_LOOP_IGC
    robust = None
    if getattr(args, "robustness", False):
        if not args.closed_loop:
            from fmikit.errors import InputError
            raise InputError("--robustness needs --closed-loop")
        robust = robustness_rows(args.gain_file, params)
        rep["robustness"] = robust
    if args.json:
        print(json.dumps(rep))
        return 0
    print(f"{title} at {args.airspeed:.2f} m/s, {args.turn_rate:.3f} rad/s, "
          f"{args.climb_rate:.2f} m/s")
    print(f"{'mode':16s} {'model':>24s} {'paper':>24s}")
    for k in KEYS:
        print(f"{k:16s} {_fmt(rep[k]):>24s} {_fmt(paper.get(k)):>24s}")
    if "spectral_radius" in rep:
        print(f"discrete spectral radius {rep['spectral_radius']:.5f}")
    if robust is not None:
        print("\nRobustness: the same gain on plant trims (discrete spectral radius; "
              "< 1 is stable)")
        print(f"{'airspeed [m/s]':>15s} {'turn [rad/s]':>13s} {'no delay':>9s} "
              f"{'+1 sample':>10s} {'zeta sp':>8s} {'zeta dr':>8s}")
        for r in robust:
            if "error" in r:
                print(f"{r['airspeed']:15.1f} {r['turn_rate']:13.2f}  trim failed: {r['error']}")
                continue
            print(f"{r['airspeed']:15.1f} {r['turn_rate']:13.2f} {r['spectral_radius']:9.5f} "
                  f"{r['spectral_radius_delayed']:10.5f} {r['zeta_sp']:8.3f} {r['zeta_dr']:8.3f}")
    return 0


def robustness_rows(gain_file=None, params=None, airspeeds=(7.0, 8.0, 9.0),
                    turn_rates=(0.0, 0.4, 0.8)) -> list[dict]:
    """The gain's closed loop over a trim grid, without and with one sample of delay."""
    from controller.designer import robustness_table

    g = load_gain_file(gain_file)
    return robustness_table(g.F, params, airspeeds, turn_rates,
                            nav_constant=g.doc.get("nav_constant", 3.0))
