"""The baseline's gains by successive loop closure (Beard and McLain ch. 6), host side.

    python -m mavigc.components.baseline.design [--spec FILE] [--out FILE] [--check]

From the design spec (`data/baseline_design.toml`) and the plant's own trim and numerical
linearisation at the spec's airspeed (`baseline.linear.plant_loop`: the 15-state model of
the IGC's design, discretised at 0.02 s), one loop at a time, inner to outer, each on the
whole coupled linear loop with the loops before it closed and the ones after it open:

1. thrust-to-elevator mix k_mix = -M_T / M_de (the pitching moment of thrust, cancelled
   statically by the elevator: the linearisation's q rows);
2. pitch damper k_q: root locus of the short period, the least gain reaching the damping
   target, else the gain of the most damping on the search range (0 when none adds any);
3. pitch loop: for each elevator roll-off bandwidth of a log grid, k_theta puts the pitch
   loop's crossover at pitch_bandwidth; the roll-off with the largest disk margin of that
   loop (balanced, alpha = 1 / max |S - 1/2|) among those adding no unstable pole wins;
4. yaw damper k_yaw: root locus of the Dutch roll, as step 2;
5. bank loop: PI through the rudder, crossover bank_bandwidth, zero a factor
   integral_ratio below it;
6. speed loop: PI on the pitch command, crossover pitch_bandwidth / speed_separation;
7. energy loop: PI through the throttle, crossover (speed crossover) / energy_separation;
8. L1: natural frequency bank_bandwidth / guidance_separation, T = 2 pi / that (the L1
   law is a PD on the cross-track error with that frequency and zeta; README).
The longitudinal inner loops come first: the open plant's divergence (0.43 1/s)
participates in theta and u most, and the pitch loop removes it. Each closure records its
spectral radius and unstable poles and its crossover's phase margin; a loop of the wrong
sign, or a pole outside the unit circle once the energy loop (and the loop with L1 or PN)
is closed, raises `DesignError`. Then it writes the law file (`data/baseline.toml`): the
same spec and code give the same file, byte for byte (--check compares).
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from mavigc.components.baseline.linear import (
    closed_loop,
    linear_law,
    plant_loop,
    return_ratio,
)
from mavigc.components.baseline.params import (
    G0,
    PARAM_FILE,
    SAMPLE_PERIOD,
    BaselineParams,
    DesignSpec,
    load_design_spec,
    packaged_path,
)

__all__ = ["DesignError", "Design", "design", "law_file_text", "main"]

DT = SAMPLE_PERIOD


class DesignError(RuntimeError):
    """A loop of the successive loop closure cannot be closed as specified."""


@dataclass(frozen=True)
class Design:
    """The law's values (BaselineParams fields, SI), their sources, the steps' record."""

    values: dict
    sources: dict
    steps: dict


def _omega(n: int = 600) -> np.ndarray:
    from mavigc.components.igc.margins import frequency_grid

    return frequency_grid(DT, n)


def _poles(loop, law: dict) -> np.ndarray:
    """Continuous equivalents ln(z) / dt of the closed loop's poles [1/s]."""
    _, _, Acl, _ = closed_loop(loop, linear_law(loop, law))
    z = np.linalg.eigvals(Acl).astype(complex)
    return np.log(np.where(np.abs(z) < 1e-300, 1e-300, z)) / DT


def _stable(loop, law: dict) -> float:
    _, _, Acl, _ = closed_loop(loop, linear_law(loop, law))
    return float(np.max(np.abs(np.linalg.eigvals(Acl))))


def _zeta(s: complex) -> float:
    return float(-s.real / abs(s)) if abs(s) > 0 else 1.0


def _open_mode(loop, label: str) -> complex:
    """The plant's open-loop pole of `label` (upper half plane), by participation."""
    from mavigc.components.igc.modes import label_modes

    lab, ev, _ = label_modes(loop.A)
    pair = ev[lab[label]]
    return complex(pair[np.argmax(pair.imag)])


def _root_locus(loop, law: dict, key: str, pole: complex, target: float, k_max: float,
                n: int = 400) -> tuple[float, float, complex]:
    """(gain, damping, pole): the least gain on [0, k_max] whose tracked pole (nearest to
    the last one, from `pole`) reaches damping `target` (bisection between grid points),
    else the grid gain of the most damping (0 when none adds any)."""
    best = (0.0, _zeta(pole), pole)
    last, k_last = pole, 0.0
    for k in np.linspace(0.0, k_max, n + 1)[1:]:
        s = _track(loop, law, key, float(k), last)
        if _zeta(s) >= target:
            lo, hi, s_lo = k_last, float(k), last
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                sm = _track(loop, law, key, mid, s_lo)
                if _zeta(sm) >= target:
                    hi = mid
                else:
                    lo, s_lo = mid, sm
            s = _track(loop, law, key, hi, s_lo)
            return hi, _zeta(s), s
        if _zeta(s) > best[1]:
            best = (float(k), _zeta(s), s)
        last, k_last = s, float(k)
    return best


def _track(loop, law: dict, key: str, k: float, near: complex) -> complex:
    s = _poles(loop, {**law, key: k})
    s = s[s.imag >= 0.0]
    return complex(s[np.argmin(np.abs(s - near))])


def _shape(wc: float, ratio: float | None, z: complex) -> complex:
    """The unit-gain compensator at z: 1 (P) or 1 + (wc / ratio) T / (z - 1) (PI)."""
    return 1.0 if ratio is None else 1.0 + (wc / ratio) * DT / (z - 1.0)


def _crossover(loop, law: dict, gains: tuple, inject: str, signal: str, sign: float,
               wc: float, ratio: float | None) -> tuple[float, dict]:
    """The gain putting the loop's crossover at wc [rad/s], and a record (phase margin,
    SISO disk margin, the loop closed). The loop's output sign * C(z) s enters at
    `inject`; its return ratio is L = -sign * C(z) H(z)."""
    zero = {g: 0.0 for g in gains}
    z = np.exp(1j * wc * DT)
    h = return_ratio(loop, law, zero, inject, signal, np.array([wc]))[0]
    k = 1.0 / abs(_shape(wc, ratio, z) * h)
    omega = _omega()
    H = return_ratio(loop, law, zero, inject, signal, omega)
    L = np.array([-sign * k * _shape(wc, ratio, np.exp(1j * w * DT)) * hh
                  for w, hh in zip(omega, H, strict=True)])
    lc = -sign * k * _shape(wc, ratio, z) * h
    pm = 180.0 + math.degrees(math.atan2(lc.imag, lc.real))
    alpha = 1.0 / float(np.max(np.abs(1.0 / (1.0 + L) - 0.5)))
    return k, {"crossover_rad_s": wc, "phase_margin_deg": pm, "disk_alpha": alpha}


def _unstable(loop, law: dict) -> int:
    """The closed loop's poles outside the unit circle (the integrators of loops not yet
    closed sit on it: a tolerance of 1e-7)."""
    _, _, Acl, _ = closed_loop(loop, linear_law(loop, law))
    return int(np.sum(np.abs(np.linalg.eigvals(Acl)) > 1.0 + 1e-7))


def _check(loop, law: dict, step: str, final: bool = False) -> dict:
    """The closure's record: spectral radius and unstable poles (the inner loops need not
    stabilise the modes an outer loop is for); `final`, an unstable pole raises
    DesignError."""
    n, radius = _unstable(loop, law), _stable(loop, law)
    if final and not radius < 1.0:
        raise DesignError(f"step '{step}': the closed loop has {n} unstable pole(s) "
                          f"(spectral radius {radius:.6f})")
    return {"radius": radius, "unstable_poles": n}


def _sign(steps: dict, name: str) -> None:
    pm = steps[name]["phase_margin_deg"]
    if not 0.0 < pm < 180.0:
        raise DesignError(f"step '{name}': phase margin {pm:.1f} deg at the crossover: the "
                          "loop has the wrong sign")


def _base(spec: DesignSpec, loop) -> dict:
    """The law's values before any loop is closed: trim, limits, the spec's constants."""
    t = loop.trim
    values = {f.name: 0.0 for f in fields(BaselineParams)}
    values.update(airspeed=float(t.airspeed), theta_trim=float(t.theta),
                  phi_trim=float(t.phi), elevator_trim=float(t.elevator),
                  rudder_trim=float(t.rudder), thrust_trim=float(t.thrust),
                  yaw_damper_trim=float(t.r - G0 / t.airspeed * math.sin(t.phi)
                                        * math.cos(t.theta)),
                  elevator_filter=spec.filter_max, pn_airspeed=spec.airspeed,
                  l1_period=1.0)
    for name in ("elevator_min", "elevator_max", "rudder_min", "rudder_max", "thrust_min",
                 "thrust_max", "nav_constant", "reference_range", "l1_damping", "l1_min",
                 "l1_capture", "l1_past_time", "ground_speed_min", "phi_max",
                 "bank_rate_max", "climb_rate_max", "h_error_max", "theta_c_max",
                 "airspeed_min"):
        values[name] = getattr(spec, name)
    return values


def _mix(loop) -> float:
    """k_mix = -M_T / M_de: the elevator that cancels thrust's pitching moment (q rows of
    the continuous model: thrust enters q' directly, the elevator through its servo)."""
    from mavigc.components.igc.igc_model import XI

    return float(-loop.B[XI.Q, 2] / loop.A[XI.Q, XI.DE])


def _pitch_loop(spec: DesignSpec, loop, law: dict) -> tuple[dict, dict]:
    """k_theta at the pitch crossover for each roll-off on a log grid; the best disk
    margin of the pitch loop wins (ties: the lower bandwidth, the first on the grid)."""
    best = None
    for wf in np.geomspace(spec.filter_min, spec.filter_max, 25):
        trial = {**law, "elevator_filter": float(wf)}
        k, rec = _crossover(loop, trial, ("k_theta",), "elevator", "theta_error", 1.0,
                            spec.pitch_bandwidth, None)
        trial["k_theta"] = k
        if _unstable(loop, trial) <= _unstable(loop, law) and (
                best is None or rec["disk_alpha"] > best[1]["disk_alpha"]):
            best = (trial, {**rec, "elevator_filter_rad_s": float(wf), "k_theta": k})
    if best is None:
        raise DesignError("step 'pitch loop': no elevator roll-off on the grid gives a "
                          "stable pitch loop")
    return best


def design(spec: DesignSpec, sources: dict, params=None) -> Design:
    """Every gain of the law from `spec` (sources: the spec's, by key) and the plant
    (`params`: plant.params.PlantParams, None: the packaged plant)."""
    loop = plant_loop("open", spec.airspeed, DT, params)
    law = _base(spec, loop)
    steps: dict = {}
    law["k_mix"] = _mix(loop)
    steps["mix"] = {"k_mix": law["k_mix"]}
    sp = _open_mode(loop, "short_period")
    k, zeta, s = _root_locus(loop, law, "k_q", sp, spec.zeta_short_period,
                             spec.pitch_damper_max)
    law = {**law, "k_q": k}
    steps["pitch_damper"] = {"k_q": k, "open": [sp.real, sp.imag], "zeta": zeta,
                             "pole": [s.real, s.imag], **_check(loop, law, "pitch")}
    law, steps["pitch_loop"] = _pitch_loop(spec, loop, law)
    steps["pitch_loop"].update(_check(loop, law, "pitch loop"))
    dr = _open_mode(loop, "dutch_roll")
    k, zeta, s = _root_locus(loop, law, "k_yaw", dr, spec.zeta_dutch_roll, spec.yaw_damper_max)
    law = {**law, "k_yaw": k}
    steps["yaw_damper"] = {"k_yaw": k, "open": [dr.real, dr.imag], "zeta": zeta,
                           "pole": [s.real, s.imag], **_check(loop, law, "yaw")}
    r = spec.integral_ratio
    loops = (("bank_loop", ("k_phi", "k_phi_i"), "rudder", "bank_error", 1.0,
              spec.bank_bandwidth),
             ("speed_loop", ("k_speed", "k_speed_i"), "theta_c", "speed_error", -1.0,
              spec.pitch_bandwidth / spec.speed_separation),
             ("energy_loop", ("k_energy", "k_energy_i"), "thrust", "energy_error", 1.0,
              spec.pitch_bandwidth / spec.speed_separation / spec.energy_separation))
    for name, (kp, ki), inject, signal, sign, wc in loops:
        k, rec = _crossover(loop, law, (kp, ki), inject, signal, sign, wc, r)
        law = {**law, kp: k, ki: k * wc / r}
        steps[name] = {**rec, kp: law[kp], ki: law[ki],
                       **_check(loop, law, name, final=name == "energy_loop")}
        _sign(steps, name)
    w_g = spec.bank_bandwidth / spec.guidance_separation
    law["l1_period"] = 2.0 * math.pi / w_g
    steps["l1"] = {"natural_frequency_rad_s": w_g, "l1_period_s": law["l1_period"],
                   "l1_distance_m": max(spec.l1_damping * law["l1_period"] * spec.airspeed
                                        / math.pi, spec.l1_min)}
    for g in ("l1", "pn"):
        gl = plant_loop(g, spec.airspeed, DT, params, spec.reference_range,
                        spec.reference_range)
        steps[f"{g}_closed"] = _check(gl, law, f"{g} guidance", final=True)
    return Design(law, _sources(spec, sources, steps), steps)


_DESIGNED = {
    "k_mix": "mix", "k_yaw": "yaw_damper", "k_q": "pitch_damper", "k_theta": "pitch_loop",
    "elevator_filter": "pitch_loop", "k_phi": "bank_loop", "k_phi_i": "bank_loop",
    "k_speed": "speed_loop", "k_speed_i": "speed_loop", "k_energy": "energy_loop",
    "k_energy_i": "energy_loop", "l1_period": "l1"}


def _sources(spec: DesignSpec, sources: dict, steps: dict) -> dict:
    out = {}
    trim = (f"plant.trim at {spec.airspeed:g} m/s straight and level (the packaged plant "
            "data file), baseline.design")
    for f in fields(BaselineParams):
        n = f.name
        if n in _DESIGNED:
            out[n] = f"baseline.design step '{_DESIGNED[n]}' ({_step_text(steps, n)})"
        elif n in sources:
            out[n] = sources[n]
        elif n == "pn_airspeed":
            out[n] = "the design airspeed: the IGC's k1 = N Va^2 / r0^2 uses the cruise 8 m/s"
        else:
            out[n] = trim
    return out


def _step_text(steps: dict, name: str) -> str:
    s = steps[_DESIGNED[name]]
    if "phase_margin_deg" in s:
        return (f"crossover {s['crossover_rad_s']:.4g} rad/s, phase margin "
                f"{s['phase_margin_deg']:.1f} deg, loop disk margin alpha "
                f"{s['disk_alpha']:.3f}")
    if "zeta" in s:
        return f"root locus: damping {s['zeta']:.3f}"
    if "l1_period_s" in s:
        return f"L1 natural frequency {s['natural_frequency_rad_s']:.4g} rad/s"
    return "-M_T / M_de of the linearisation"


def law_file_text(d: Design) -> str:
    """The law file: one {value, unit, source} table per BaselineParams field (SI values
    at full precision, repr)."""
    lines = ["# The baseline law's parameters, written by",
             "# `python -m mavigc.components.baseline.design` from baseline_design.toml and",
             "# the plant's linearisation (do not edit: re-run the design). Every entry is a",
             "# {value, unit, source} table, SI units and radians.",
             ""]
    for f in fields(BaselineParams):
        lines += [f"[{f.name}]", f"value = {float(d.values[f.name])!r}",
                  f"unit = \"{f.metadata['unit']}\"",
                  "source = " + _toml_string(d.sources[f.name]), ""]
    return "\n".join(lines)


def _toml_string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mavigc.components.baseline.design",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--spec", default=None, help="design spec (default: the packaged one)")
    ap.add_argument("--out", default=None,
                    help=f"law file to write (default: the packaged {PARAM_FILE})")
    ap.add_argument("--check", action="store_true",
                    help="write nothing; exit 1 when the design differs from --out's file")
    args = ap.parse_args(argv)
    spec, sources = load_design_spec(args.spec)
    d = design(spec, sources)
    text = law_file_text(d)
    out = Path(args.out) if args.out else packaged_path(PARAM_FILE)
    for name, s in d.steps.items():
        print(f"{name:13s} " + ", ".join(f"{k} {_fmt(v)}" for k, v in s.items()))
    if args.check:
        same = out.is_file() and out.read_text(encoding="utf-8") == text
        print(f"{out}: {'identical' if same else 'DIFFERS'}")
        return 0 if same else 1
    out.write_text(text, encoding="utf-8")
    print(f"wrote {out}")
    return 0


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list):
        return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"
    return str(v)


if __name__ == "__main__":
    sys.exit(main())
