"""Closed-loop modes and margins of the baseline, with the IGC's machinery (host side).

    python -m mavigc.components.baseline.report [--param-file FILE] [--json]

The loop is the one the law flies, linearised (`baseline.linear`): broken at the plant
input (the three commands), `igc.margins.loop_margins` gives the balanced disk
margins loop-at-a-time at each actuator and all channels at once (D-scaled mu bound) and
the delay margin in samples, exactly as `mav-igc modes --closed-loop --margins` does for
the IGC; `igc.modes.mode_summary` names the closed-loop modes by participation.
Points: level flight at the law's airspeed with the guidance open (the bank command
held), with L1 on a straight leg, with PN at r0; the IGC's design point (8 m/s, 0.8 rad/s,
1 m/s climb) with the guidance open and with PN at r0. Extra samples of delay (0, 1, 2):
the spectral radius.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict

import numpy as np

from mavigc.components.baseline.linear import N_PLANT, closed_loop, linear_law, plant_loop
from mavigc.components.baseline.params import SAMPLE_PERIOD, BaselineParams, load_params

__all__ = ["POINTS", "STATE_NAMES", "loop_report", "pole_table", "report", "main"]

#: the augmented state's slots: the IGC model's 15 (x1, x2: the guidance kinematics of
#: baseline.linear) and the law's 4
STATE_NAMES = ("u", "w", "q", "theta", "h", "v", "p", "r", "phi", "x1", "x2", "de", "de_dot",
               "dr", "dr_dot", "int_phi", "int_speed", "int_energy", "lpf")

#: (name, guidance kinematics, turn rate [rad/s], climb rate [m/s])
POINTS = (("level, guidance open", "open", 0.0, 0.0), ("level, L1", "l1", 0.0, 0.0),
          ("level, PN at r0", "pn", 0.0, 0.0),
          ("design point, guidance open", "open", 0.8, 1.0),
          ("design point, PN at r0", "pn", 0.8, 1.0))


def loop_report(p: BaselineParams, guidance: str, turn_rate: float = 0.0,
                climb_rate: float = 0.0, plant=None) -> dict:
    """Modes, margins and delayed spectral radii of the law `p` on the plant trimmed at
    (p.airspeed, turn_rate, climb_rate) with the guidance kinematics `guidance`."""
    from mavigc.components.igc.margins import loop_margins
    from mavigc.components.igc.modes import mode_summary
    from mavigc.components.igc.synthesis import delay_augment

    loop = plant_loop(guidance, p.airspeed, SAMPLE_PERIOD, plant, p.reference_range,
                      p.reference_range, turn_rate, climb_rate)
    lin = linear_law(loop, asdict(p))
    A_open, B_open, Acl, _ = closed_loop(loop, lin)
    eye = np.eye(A_open.shape[0])
    m = loop_margins(A_open, B_open, eye, lin.Ku, SAMPLE_PERIOD)
    modes = mode_summary(Acl, dt=SAMPLE_PERIOD, n_states=N_PLANT,
                         kinematic=guidance != "l1", rollhold=guidance == "open")
    radii = []
    for d in (0, 1, 2):
        A, B, C = delay_augment(A_open, B_open, eye, d)
        radii.append(float(np.max(np.abs(np.linalg.eigvals(A + B @ lin.Ku @ C)))))
    out = {"poles": pole_table(Acl),
           "margins": {ch: {k: m[ch][k] for k in ("gain_db", "phase_deg", "alpha", "omega")}
                       for ch in ("elevator", "rudder", "thrust", "all")},
           "delay_samples": m["delay_samples"], "spectral_radius_delay": radii,
           "modes": modes}
    return out


def pole_table(Acl: np.ndarray, dt: float = SAMPLE_PERIOD) -> list[dict]:
    """Every closed-loop pole (continuous equivalent ln(z)/dt; one of each conjugate
    pair), slowest first, with wn [rad/s], zeta and its three most participating states
    (igc.modes.participation)."""
    from mavigc.components.igc.modes import continuous_poles, participation

    ev, P = participation(Acl)
    s = continuous_poles(ev, dt)
    out = []
    for i in np.argsort(np.abs(s), kind="stable"):
        if s[i].imag < -1e-9:
            continue
        top = np.argsort(-P[:, i], kind="stable")[:3]
        wn = float(abs(s[i]))
        out.append({"pole": [float(s[i].real), float(s[i].imag)], "wn": wn,
                    "zeta": float(-s[i].real / wn) if wn > 0 else 1.0,
                    "states": [[STATE_NAMES[j], float(P[j, i])] for j in top]})
    return out


def report(p: BaselineParams, plant=None) -> dict:
    """`loop_report` at every point of POINTS, by name."""
    return {name: {"guidance": g, "turn_rate": tr, "climb_rate": cr,
                   **loop_report(p, g, tr, cr, plant)} for name, g, tr, cr in POINTS}


def _modes_line(modes: dict) -> str:
    parts = []
    for k in ("short_period", "phugoid", "dutch_roll", "roll_subsidence", "spiral",
              "altitude", "guidance", "elevator_servo", "rudder_servo"):
        v = modes.get(k)
        if not v or v.get("coupled") and not v.get("poles"):
            continue
        if v.get("zeta") is not None and np.isfinite(v.get("zeta", np.nan)):
            parts.append(f"{k} {v['wn']:.2f} rad/s, {v['zeta']:.3f}")
        elif v.get("pole") is not None:
            parts.append(f"{k} {v['pole']:+.3f} 1/s")
    return "; ".join(parts)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mavigc.components.baseline.report",
                                 description="closed-loop modes and margins of the baseline")
    ap.add_argument("--param-file", default=None, help="law file (default: the packaged)")
    ap.add_argument("--json", action="store_true", help="print JSON")
    args = ap.parse_args(argv)
    rep = report(load_params(args.param_file))
    if args.json:
        print(json.dumps(rep))
        return 0
    print("Disk margins at the plant input (balanced; symmetric gain, phase) and delay "
          "margin; targets +-6 dB/+-35 deg per channel, +-3 dB/+-18 deg all at once, "
          ">= 2 samples")
    for name, r in rep.items():
        mg = r["margins"]
        print(f"{name:28s} " + ", ".join(
            f"{ch} +-{mg[ch]['gain_db']:.2f} dB/+-{mg[ch]['phase_deg']:.1f} deg"
            for ch in ("elevator", "rudder", "thrust", "all"))
            + f"; delay {r['delay_samples']:.2f} samples; spectral radius 0/1/2 extra "
              "samples " + "/".join(f"{x:.5f}" for x in r["spectral_radius_delay"]))
    print("\nClosed-loop modes (continuous equivalents; labels by participation, "
          "controller.modes)")
    for name, r in rep.items():
        print(f"{name:28s} {_modes_line(r['modes'])}")
    print("\nClosed-loop poles, level flight with L1 (wn rad/s, zeta; the three states "
          "participating most)")
    for row in rep["level, L1"]["poles"]:
        states = ", ".join(f"{n} {v:.2f}" for n, v in row["states"])
        print(f"  {row['pole'][0]:+9.3f} {row['pole'][1]:+8.3f}j  wn {row['wn']:7.3f}  "
              f"zeta {row['zeta']:6.3f}  {states}")
    return 0


if __name__ == "__main__":
    sys.exit(main())


def component_margins(parameters: dict) -> dict:
    """The law the FMU parameters fly (guidance, param_file), in level flight and at the
    IGC's design point (0.8 rad/s turn, 1 m/s climb): the disk margins at the plant input
    and the delay margin [samples] (the registry's `margins` hook: `mav-igc compare`)."""
    p = load_params(parameters.get("param_file") or None)
    guidance = parameters.get("guidance", "pn")
    out = {}
    for name, tr, cr in (("level", 0.0, 0.0), ("design", 0.8, 1.0)):
        r = loop_report(p, guidance, tr, cr)
        out[name] = {**{ch: {k: r["margins"][ch][k] for k in ("gain_db", "phase_deg")}
                        for ch in ("elevator", "rudder", "thrust", "all")},
                     "delay_samples": r["delay_samples"]}
    return out
