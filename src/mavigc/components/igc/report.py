"""IGC mode tables for `mav-igc modes --igc` / `--closed-loop` (called by mission.plantcli)."""

from __future__ import annotations

import json

from mavigc.components.igc.gains import load_gain_file
from mavigc.components.igc.modes import mode_summary
from mavigc.components.igc.synthesis import SAMPLE_PERIOD, discretize
from mavigc.components.plant.paper import DESIGN_POINT

_VA, _TR, _CR = DESIGN_POINT  # the paper's design point [m/s, rad/s, m/s]

__all__ = ["igc_open_loop_modes", "closed_loop_modes_at", "run_modes", "PAPER_CLOSED_LOOP",
           "PAPER_OPEN_LOOP_IGC", "margins_report"]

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
        if k not in ms:  # guidance in a roll-hold loop (x1 is a placeholder there)
            continue
        v = ms[k]
        out[k] = {f: v[f] for f in ("wn", "zeta", "pole", "lateral_share", "coupled", "poles")
                  if f in v}
    for k in ("spectral_radius", "max_real_part", "min_zeta", "other_poles"):
        if k in ms:
            out[k] = ms[k]
    return out


_VA, _TR, _CR = DESIGN_POINT  # the paper's design point [m/s, rad/s, m/s]


def igc_open_loop_modes(params=None, airspeed=_VA, turn_rate=_TR, climb_rate=_CR,
                        nav_constant=3.0) -> dict:
    """Open-loop modes of the continuous 15-state IGC model at a plant trim."""
    from mavigc.components.igc.plantmodel import design_model

    m = design_model(params, airspeed, turn_rate, climb_rate, nav_constant)
    return _clean(mode_summary(m.A))


def closed_loop_modes_at(gain_file, params=None, airspeed=_VA, turn_rate=_TR, climb_rate=_CR):
    """Closed-loop modes of a gain file's F on a freshly trimmed plant model."""
    g = load_gain_file(gain_file)
    from mavigc.components.igc.designer import gain_model

    m, kin = gain_model(g, params, airspeed, turn_rate, climb_rate)
    Ad, Bd = discretize(m.A, m.B, SAMPLE_PERIOD)
    return _clean(mode_summary(Ad + Bd @ g.F @ m.C, dt=SAMPLE_PERIOD, kinematic=kin,
                               rollhold=g.kind == "rollhold"))


def margins_report(gain_file, params=None, airspeed=_VA, turn_rate=_TR, climb_rate=_CR
                   ) -> dict:
    """Disk margins at the plant input (each channel, all at once) and the delay margin of
    a gain file's loop at the given point ("design") and in level flight at its airspeed
    ("level"): {"level": {"elevator": {"gain_db", "phase_deg"}, "rudder", "thrust", "all",
    "delay_samples"}, "design": {...}} (gain_db the symmetric disk margin)."""
    from mavigc.components.igc.designer import gain_model
    from mavigc.components.igc.margins import loop_margins

    g = load_gain_file(gain_file)
    out = {}
    for name, pt in (("level", (airspeed, 0.0, 0.0)), ("design", (airspeed, turn_rate,
                                                                   climb_rate))):
        m, _ = gain_model(g, params, *pt)
        Ad, Bd = discretize(m.A, m.B, SAMPLE_PERIOD)
        r = loop_margins(Ad, Bd, m.C, g.F, SAMPLE_PERIOD)
        out[name] = {ch: {"gain_db": r[ch]["gain_db"], "phase_deg": r[ch]["phase_deg"],
                          "alpha": r[ch]["alpha"], "omega": r[ch]["omega"]}
                     for ch in ("elevator", "rudder", "thrust", "all")}
        out[name]["delay_samples"] = r["delay_samples"]
        out[name]["trim"] = list(pt)
    return out


def _fmt(v):
    import math

    if v is None:
        return "-"
    if v.get("coupled") and not v.get("poles", True):
        return "(in another mode)"
    wn, zeta = v.get("wn"), v.get("zeta")
    if wn is not None and abs(wn) < 1e-9:  # a double pole at the origin (open-loop x1, x2)
        return "0, 0 (origin)"
    if wn is not None and zeta is not None and math.isfinite(zeta):
        return f"{wn:7.2f} rad/s, {zeta:6.3f}"
    if v.get("pole") is not None:
        return f"{v['pole']:+8.3f} 1/s"
    return "-"


def run_modes(args) -> int:
    params = None
    if getattr(args, "params", None):
        from mavigc.components.plant.params import load_params

        params = load_params(args.params)
    if args.closed_loop:
        rep = closed_loop_modes_at(args.gain_file, params, args.airspeed, args.turn_rate,
                                   args.climb_rate)
        if getattr(args, "margins", False):
            rep["margins"] = margins_report(args.gain_file, params, args.airspeed,
                                            args.turn_rate, args.climb_rate)
        title = f"Closed-loop IGC modes (gain {args.gain_file or 'packaged'})"
        paper = PAPER_CLOSED_LOOP
    else:
        rep = igc_open_loop_modes(params, args.airspeed, args.turn_rate, args.climb_rate)
        title = "Open-loop modes of the 15-state IGC model"
        paper = PAPER_OPEN_LOOP_IGC
    robust = None
    if getattr(args, "robustness", False):
        if not args.closed_loop:
            from mavigc.fmi.errors import InputError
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
        if k in rep:
            print(f"{k:16s} {_fmt(rep[k]):>24s} {_fmt(paper.get(k)):>24s}")
    if "spectral_radius" in rep:
        print(f"discrete spectral radius {rep['spectral_radius']:.5f}")
    if "margins" in rep:
        print("\nDisk margins at the plant input (balanced; symmetric gain, phase) and delay "
              "margin; targets +-6 dB/+-35 deg per channel, +-3 dB/+-18 deg all at once, "
              ">= 2 samples")
        for name, mg in rep["margins"].items():
            print(f"{name:7s} " + ", ".join(
                f"{ch} +-{mg[ch]['gain_db']:.2f} dB/+-{mg[ch]['phase_deg']:.1f} deg"
                for ch in ("elevator", "rudder", "thrust", "all"))
                + f"; delay {mg['delay_samples']:.2f} samples")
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
    from mavigc.components.igc.designer import robustness_table

    g = load_gain_file(gain_file)
    return robustness_table(g, params, airspeeds, turn_rates)


def component_margins(parameters: dict) -> dict:
    """`margins_report` of the gain file the FMU parameters fly (gain_file; '' = the
    packaged one): the registry's `margins` hook (`mav-igc compare`)."""
    from mavigc.components.igc.gains import default_gain_path

    return margins_report(parameters.get("gain_file") or default_gain_path("igc"))
