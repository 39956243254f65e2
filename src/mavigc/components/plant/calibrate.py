"""Reproducible calibration of the plant to the numbers the paper publishes.

    python -m plant.calibrate [--priors FILE] [--spec FILE] [--out FILE] [--check]

Reads the physically estimated priors (data/mav150_priors.toml) and the targets and free
parameter bounds (data/calibration.toml), runs a bounded, regularised least-squares fit
(scipy.optimize.least_squares, trust-region reflective) and writes data/mav150.toml, each
fitted entry's source naming the calibration and its prior.

Residuals (each divided by its tolerance):
- straight level trim at 8 m/s: the body accelerations at the paper's initial conditions
  (its table of initial conditions) must vanish (equation-error form: fast and smooth);
- the climbing turn (8 m/s, 0.8 rad/s, 1 m/s climb): its trim, solved without limits, must
  keep the controls within their limits; its modes must match the paper's open-loop table
  (short period, phugoid, spiral, roll subsidence); the Dutch roll must be a damped lateral
  oscillation (its frequency is not fitted, see the README); the decoupled lateral block
  A22 should not show the unstable spiral (the paper's coupling claim);
- priors: (parameter - prior) / (half its bound width) x prior_weight.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from mavigc.components.plant.dynamics import airframe_derivatives
from mavigc.components.plant.linearize import open_loop_modes
from mavigc.components.plant.paper import DESIGN_POINT, PAPER_OPEN_LOOP, PAPER_TRIM
from mavigc.components.plant.params import PlantParams, dump_params_toml, load_params
from mavigc.components.plant.state import S
from mavigc.components.plant.trim import TrimError, trim, trim_state

__all__ = ["CalibrationSpec", "load_spec", "residuals", "calibrate", "main"]

_DATA = Path(__file__).resolve().parent / "data"


@dataclass(frozen=True)
class CalibrationSpec:
    straight: dict
    turn: dict
    free: dict[str, tuple[float, float]]
    prior_weight: float
    max_nfev: int


def load_spec(path: Path | None = None) -> CalibrationSpec:
    """The calibration: the paper's numbers (plant.paper) with the tolerances, requirements,
    free parameters and settings of `path` (default data/calibration.toml)."""
    path = path or _DATA / "calibration.toml"
    doc = tomllib.loads(path.read_text(encoding="utf-8"))
    free = {k: (float(v[0]), float(v[1])) for k, v in doc["free"].items()}
    tol = doc["targets"]["turn"]
    ol = PAPER_OPEN_LOOP
    turn = dict(zip(("airspeed", "turn_rate", "climb_rate"), DESIGN_POINT, strict=True))
    turn.update(
        short_period_wn=[ol["short_period"]["wn"], tol["short_period_wn_tol"]],
        short_period_zeta=[ol["short_period"]["zeta"], tol["short_period_zeta_tol"]],
        phugoid_wn=[ol["phugoid"]["wn"], tol["phugoid_wn_tol"]],
        phugoid_zeta=[ol["phugoid"]["zeta"], tol["phugoid_zeta_tol"]],
        spiral=[ol["spiral"]["pole"], tol["spiral_tol"]],
        roll_subsidence=[ol["roll_subsidence"]["pole"], tol["roll_subsidence_tol"]],
        **{k: v for k, v in tol.items() if not k.endswith("_tol")})
    return CalibrationSpec(straight=dict(PAPER_TRIM), turn=turn,
                           free=free, prior_weight=float(doc["settings"]["prior_weight"]),
                           max_nfev=int(doc["settings"]["max_nfev"]))


class _Problem:
    def __init__(self, prior: PlantParams, spec: CalibrationSpec):
        self.prior, self.spec = prior, spec
        self.names = list(spec.free)
        self.lo = np.array([spec.free[n][0] for n in self.names])
        self.hi = np.array([spec.free[n][1] for n in self.names])
        self.x0 = np.clip(np.array([getattr(prior, n) for n in self.names]), self.lo, self.hi)
        self.half = 0.5 * (self.hi - self.lo)
        self.guess = None

    def params(self, theta) -> PlantParams:
        return self.prior.with_values(**dict(zip(self.names, map(float, theta), strict=True)))

    def __call__(self, theta) -> np.ndarray:
        return residuals(self.params(theta), self.spec, self, theta)


def _turn_analysis(p: PlantParams, tgt: dict, guess=None):
    t = trim(p, tgt["airspeed"], tgt["turn_rate"], tgt["climb_rate"], enforce_limits=False,
             guess=guess)
    return (t, *open_loop_modes(p, t))


#: residuals of the climbing-turn section: trim 1, control margins 3, modes 9 (checked below)
_N_TURN = 13


def residuals(p: PlantParams, spec: CalibrationSpec, prob: _Problem | None = None,
              theta=None) -> np.ndarray:
    st, tu = spec.straight, spec.turn
    r: list[float] = []
    # 1. straight level trim, equation error at the paper's initial conditions
    z = [st["alpha"], st["beta"], st["phi"], st["theta"], st["elevator"], st["rudder"],
         st["thrust"]]
    x = trim_state(z, st["airspeed"], 0.0)
    d = airframe_derivatives(x, z[4], z[5], z[6], (0.0, 0.0, 0.0), p)
    r += [d[S.U] / 0.01, d[S.V] / 0.01, d[S.W] / 0.01,
          d[S.P] / 0.1, d[S.Q] / 0.1, d[S.R] / 0.1]
    # 2. the climbing turn of the paper's open-loop table
    with_prior = prob is not None and theta is not None
    n_straight = len(r)
    try:
        t, lm, named, dec = _turn_analysis(p, tu)
    except (TrimError, np.linalg.LinAlgError):
        return np.full(n_straight + _N_TURN + (len(theta) if with_prior else 0), 1e3)
    r.append(t.residual / 1e-4)
    m = tu["control_margin"]
    for v, lo, hi in ((t.elevator, p.elevator_min, p.elevator_max),
                      (t.rudder, p.rudder_min, p.rudder_max),
                      (t.thrust, p.thrust_min, p.thrust_max)):
        r.append(max(0.0, v - (hi - m), (lo + m) - v) / 0.01)

    def osc(name, key_wn, key_z):
        mode = named.get(name)
        if mode is None:
            return [30.0, 30.0]
        return [(mode.wn - tu[key_wn][0]) / tu[key_wn][1],
                (mode.zeta - tu[key_z][0]) / tu[key_z][1]]

    r += osc("short_period", "short_period_wn", "short_period_zeta")
    r += osc("phugoid", "phugoid_wn", "phugoid_zeta")
    sp = named.get("short_period")
    r.append(max(0.0, (sp.lateral_share if sp else 1.0) - tu["short_period_max_lateral_share"])
             / 0.05)
    spiral = named.get("spiral")
    r.append(((spiral.eig.real if spiral else -5.0) - tu["spiral"][0]) / tu["spiral"][1])
    roll = named.get("roll_subsidence")
    r.append(((roll.eig.real if roll else 0.0) - tu["roll_subsidence"][0])
             / tu["roll_subsidence"][1])
    dr = named.get("dutch_roll")
    r.append(max(0.0, tu["dutch_roll_min_zeta"] - (dr.zeta if dr else -1.0)) / 0.02)
    dspiral = dec.get("spiral")
    r.append(max(0.0, (dspiral.eig.real if dspiral else 0.0) - tu["decoupled_spiral_max"]) / 0.05)
    assert len(r) == n_straight + _N_TURN  # the failure branch above returns as many
    if with_prior:
        r += list(spec.prior_weight * (np.asarray(theta) - prob.x0) / prob.half)
    return np.asarray(r, dtype=float)


def calibrate(prior: PlantParams, spec: CalibrationSpec, verbose: bool = True):
    prob = _Problem(prior, spec)
    t0 = time.perf_counter()
    x = prob.x0
    for _ in range(4):  # restarts: the trust region collapses on the kinks of the penalties
        sol = least_squares(prob, x, bounds=(prob.lo, prob.hi), x_scale=prob.half,
                            diff_step=1e-4, max_nfev=spec.max_nfev, verbose=0)
        if verbose:
            print(f"  pass: cost {sol.cost:.5g} after {sol.nfev} evaluations", file=sys.stderr)
        if np.allclose(sol.x, x, rtol=0, atol=1e-9 * np.max(prob.half)):
            break
        x = sol.x
    if verbose:
        print(f"calibration: cost {sol.cost:.4g}, {sol.nfev} evaluations, "
              f"{time.perf_counter() - t0:.1f} s, status {sol.status} ({sol.message})",
              file=sys.stderr)
    return prob.params(sol.x), sol, prob


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m plant.calibrate", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--priors", type=Path, default=_DATA / "mav150_priors.toml")
    ap.add_argument("--spec", type=Path, default=_DATA / "calibration.toml")
    ap.add_argument("--out", type=Path, default=_DATA / "mav150.toml")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    prior = load_params(args.priors)
    spec = load_spec(args.spec)
    fitted, sol, prob = calibrate(prior, spec, verbose=not args.quiet)
    prior_doc = tomllib.loads(args.priors.read_text(encoding="utf-8"))
    sources, priors = {}, {}
    for sec in prior_doc.values():
        for k, e in sec.items():
            sources[k] = e["source"]
    for k in prob.names:
        lo, hi = spec.free[k]
        priors[k] = getattr(prior, k)
        sources[k] = (f"calibrated by plant.calibrate within [{lo:.4g}, {hi:.4g}] from the prior "
                      f"{getattr(prior, k):.4g} ({sources[k]})")
    header = ("# Plant parameters of the 150 mm MAV (paper: Harikumar et al.), CALIBRATED.\n"
              "# Written by `python -m plant.calibrate` from mav150_priors.toml and "
              "calibration.toml; do not edit by hand.\n"
              "# The authors' wind-tunnel tables are not public: this is a first-principles\n"
              "# model calibrated to the trim and open-loop modes the paper publishes.\n"
              f"# Fit: cost {sol.cost:.6g}, {sol.nfev} evaluations, status {sol.status}.\n")
    args.out.write_text(dump_params_toml(fitted, sources, header, priors), encoding="utf-8")
    print(f"wrote {args.out}", file=sys.stderr)
    # report
    t, lm, named, dec = _turn_analysis(fitted, spec.turn)
    for k, mode in named.items():
        if k != "other":
            print(f"  {k:16s} eig {mode.eig.real:+8.3f}{mode.eig.imag:+8.3f}j  wn {mode.wn:6.2f}"
                  f"  zeta {mode.zeta:6.3f}  lateral share {mode.lateral_share:4.2f}")
    print(f"  decoupled spiral {dec['spiral'].eig.real if 'spiral' in dec else math.nan:+.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
