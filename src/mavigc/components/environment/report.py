"""Turbulence statistics of the Environment stepper against the Dryden spectra (host tool).

    python -m environment.report [--seconds 20000] [--periods 0.01 0.02 0.05] [--seed 1]

runs the stepper (`environment.stepper.STEPPER`, the code the FMU runs) in MIL-F-8785C
light turbulence at 20 m and 8 m/s and prints, per sample period, the measured variance
of u_g, v_g, w_g, p_g, q_g, r_g against the filters' stationary variance, the measured
autocorrelation at one time constant against the Dryden correlation functions

    R_u(tau) / sigma_u^2 = exp(-V tau / L_u),
    R_v(tau) / sigma_v^2 = (1 - V tau / (2 L_v)) exp(-V tau / L_v)   (w likewise),

and the correlation (integral) length measured as V * integral of the autocorrelation
over [0, 5 L / V] (Dryden: L_u (1 - e^-5) for u, (L / 2)(1 + 4 e^-5) for v and w).
`turbulence_statistics` is what the tests call (a short slice in the default run, the
long run as a slow test).
Not vendored into the FMU (host only, like every */report.py).
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from mavigc.components.environment.params import W20_PRESETS
from mavigc.components.environment.stepper import STEPPER
from mavigc.fmi.noise import standard_errors

__all__ = ["simulate", "turbulence_statistics", "model_acf", "main"]

NAMES = ("u_g", "v_g", "w_g", "p_g", "q_g", "r_g")


def simulate(parameters: dict, n: int, step: float | None = None) -> tuple[np.ndarray, dict]:
    """Outputs of n steps of the stepper (rows: samples, columns: the outputs) and the
    calculated parameters. step: the communication step [s] (default: sample_period)."""
    values = STEPPER.parameter_values(parameters)
    cfg = STEPPER.configure(values)
    dt = values["sample_period"] if step is None else step
    u = STEPPER.declaration.Inputs(20.0)
    x = STEPPER.initial(0.0, u, cfg)
    rows = np.empty((n, len(STEPPER.declaration.outputs)))
    rows[0] = x.y
    step_fn = STEPPER.step
    for k in range(1, n):
        x, y = step_fn((k - 1) * dt, dt, x, u, cfg)
        rows[k] = y
    return rows, STEPPER.calculated(cfg)


def _autocorr(x: np.ndarray, lag: int) -> float:
    x = x - x.mean()
    return float(np.dot(x[:-lag], x[lag:]) / np.dot(x, x)) if lag else 1.0


def _integral_length(x: np.ndarray, max_lag: int, V: float, Ts: float) -> float:
    """V * trapezoid integral of the autocorrelation from 0 to max_lag samples (FFT)."""
    x = x - x.mean()
    n = len(x)
    f = np.fft.rfft(x, 2 * n)
    acf = np.fft.irfft(f * np.conj(f))[:max_lag + 1] / np.dot(x, x)
    return float(V * Ts * (acf.sum() - 0.5 * (acf[0] + acf[-1])))


def model_acf(cfg, name: str, max_lag: int) -> np.ndarray:
    """Autocorrelation rho(m), m = 0..max_lag, of output `name` of the discrete model
    (C Phi^m P C^T / C P C^T): used only to size the tolerances (standard errors)."""
    for Phi, _Lq, Lp, C, _off, names in cfg.blocks:
        if name in names:
            Phi, Lp = np.array(Phi), np.array(Lp)
            c = np.array(C[names.index(name)])
            v = Lp @ Lp.T @ c  # P c
            out = np.empty(max_lag + 1)
            for m in range(max_lag + 1):
                out[m] = c @ v
                v = Phi @ v
            return out / out[0]
    raise KeyError(name)


def turbulence_statistics(parameters: dict, seconds: float) -> dict:
    """Measured vs expected statistics of one long run (see the module docstring), with
    Bartlett 1-sigma errors (`se_var_*` relative, `se_rho_*` absolute) and a rough one
    for the integral length (`se_length_*`, relative: sqrt(20 L / (V * seconds)))."""
    values = STEPPER.parameter_values(parameters)
    Ts, V = values["sample_period"], values["airspeed"]
    n = int(round(seconds / Ts))
    rows, calc = simulate(parameters, n)
    cfg = STEPPER.configure(values)
    col = {name: STEPPER.declaration.outputs.index(name) for name in NAMES}
    out = {"sample_period": Ts, "seconds": n * Ts, "samples": n}
    for a in "uvwpqr":
        x = rows[:, col[f"{a}_g"]]
        out[f"var_{a}"] = float(np.var(x))
        out[f"var_{a}_expected"] = calc[f"turb_sigma_{a}"] ** 2
    for a in "uvw":
        L = calc[f"turb_scale_{a}"]
        T = L / V
        lag = max(int(round(T / Ts)), 1)
        tau = lag * Ts
        x = rows[:, col[f"{a}_g"]]
        expected = math.exp(-tau / T) if a == "u" else (1.0 - tau / (2.0 * T)) * math.exp(
            -tau / T)
        out[f"rho_{a}"] = _autocorr(x, lag)
        out[f"rho_{a}_expected"] = expected
        out[f"rho_{a}_tau"] = tau
        max_lag = int(round(5.0 * T / Ts))
        out[f"length_{a}"] = _integral_length(x, max_lag, V, Ts)
        # Dryden: V int_0^5T rho = L (1 - e^-5) for u, (L / 2)(1 + 4 e^-5) for v and w
        out[f"length_{a}_expected"] = L * (1.0 - math.exp(-5.0)) if a == "u" else \
            0.5 * L * (1.0 + 4.0 * math.exp(-5.0))
        rho = model_acf(cfg, f"{a}_g", int(round(10.0 * T / Ts)))
        out[f"se_var_{a}"], out[f"se_rho_{a}"] = standard_errors(rho, lag, n)
        out[f"se_length_{a}"] = math.sqrt(20.0 * T / (n * Ts))
    for a in "pqr":
        T = 4.0 * values["wingspan"] / (math.pi * V)
        rho = model_acf(cfg, f"{a}_g", int(round(40.0 * max(T, calc["turb_scale_w"] / V)
                                                 / Ts)))
        out[f"se_var_{a}"] = standard_errors(rho, 1, n)[0]
    return out


def _light(period: float, seed: int) -> dict:
    return {"w20": W20_PRESETS["light"], "altitude": 20.0, "airspeed": 8.0,
            "sample_period": period, "seed": seed}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m environment.report", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=20000.0, help="run length [s]")
    ap.add_argument("--periods", type=float, nargs="+", default=[0.01, 0.02, 0.05],
                    help="sample periods [s]")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    for Ts in args.periods:
        st = turbulence_statistics(_light(Ts, args.seed), args.seconds)
        print(f"sample period {Ts} s, {st['samples']} samples ({st['seconds']:.0f} s), "
              f"MIL-F-8785C light at 20 m, V = 8 m/s, seed {args.seed}")
        for a in "uvwpqr":
            m, e = st[f"var_{a}"], st[f"var_{a}_expected"]
            line = (f"  {a}_g variance {m:.4f} vs {e:.4f} ({100 * (m / e - 1):+.1f} %, "
                    f"1-sigma {100 * st[f'se_var_{a}']:.1f} %)")
            if a in "uvw":
                line += (f"  rho({st[f'rho_{a}_tau']:.2f} s) {st[f'rho_{a}']:.3f} vs "
                         f"{st[f'rho_{a}_expected']:.3f} (1-sigma {st[f'se_rho_{a}']:.3f})"
                         f"  length {st[f'length_{a}']:.1f} vs "
                         f"{st[f'length_{a}_expected']:.1f} m (1-sigma "
                         f"{100 * st[f'se_length_{a}']:.0f} %)")
            print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
