"""Error statistics of the Sensors stepper against its parameters (host tool).

    python -m sensors.report [--fixes 40000] [--seed 1]

runs the stepper (`sensors.stepper.STEPPER`, the code the FMU runs) on a still truth and
prints, for the GPS position (white noise + first-order Gauss-Markov bias), the GPS
velocity and one measured channel (theta), the measured variance, the autocorrelation at
one time constant and the time constant estimated from it (tau = -lag T / ln rho), against
the parameters: var = noise^2 + bias_sigma^2, rho(lag) = bias_sigma^2 e^{-lag T / tau} /
var. `error_statistics` is what the tests call. Not vendored into the FMU (host only).
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from mavigc.components.sensors.params import ERROR_PARAMETERS
from mavigc.components.sensors.stepper import STEPPER

__all__ = ["errors", "error_statistics", "bartlett", "main"]


def errors(parameters: dict, n: int, step: float | None = None) -> dict[str, np.ndarray]:
    """Measurement minus truth of n steps on a still truth (all inputs 0, h = 20 m),
    every error parameter 0 unless given. Columns by output name."""
    values = STEPPER.parameter_values({**{k: 0.0 for k in ERROR_PARAMETERS}, **parameters})
    cfg = STEPPER.configure(values)
    dt = values["sample_period"] if step is None else step
    u = STEPPER.declaration.Inputs(*(20.0 if k == "h" else 0.0
                                     for k in STEPPER.declaration.inputs))
    x = STEPPER.initial(0.0, u, cfg)
    rows = np.empty((n, len(STEPPER.declaration.outputs)))
    rows[0] = x.y
    for k in range(1, n):
        x, y = STEPPER.step((k - 1) * dt, dt, x, u, cfg)
        rows[k] = y
    out = {name: rows[:, i] for i, name in enumerate(STEPPER.declaration.outputs)}
    out["h_meas"] = out["h_meas"] - 20.0
    return out


def bartlett(n: int, white: float, sigma: float, a: float, lag: int) -> tuple[float, float]:
    """1-sigma errors from n samples of white (variance `white`) plus Gauss-Markov
    (variance sigma^2, one-sample factor a): (relative error of the variance, absolute
    error of the autocorrelation at `lag`), Bartlett's formulas (see environment.report)."""
    from mavigc.fmi.noise import standard_errors

    total = white + sigma**2
    M = max(int(20.0 / max(1.0 - a, 1e-9)), lag + 1) if sigma > 0 else lag + 1
    m = np.arange(M + 1)
    rho = (sigma**2 * a ** m) / total
    rho[0] = 1.0
    return standard_errors(rho, lag, n)


def error_statistics(parameters: dict, n: int, name: str, white: float, sigma: float,
                     tau: float, period: float) -> dict:
    """Measured vs expected statistics of the error of output `name` over n samples of
    `period` [s]: variance, autocorrelation at lag = tau / period (>= 1), tau estimate."""
    e = errors(parameters, n, period)[name]
    total = white + sigma**2
    a = math.exp(-period / tau) if sigma > 0 else 0.0
    lag = max(int(round(tau / period)), 1) if sigma > 0 else 1
    x = e - e.mean()
    r = float(np.dot(x[:-lag], x[lag:]) / np.dot(x, x))
    rho_expected = sigma**2 * a**lag / total
    se_var, se_rho = bartlett(n, white, sigma, a, lag)
    out = {"var": float(np.var(e)), "var_expected": total, "se_var": se_var, "lag": lag,
           "rho": r, "rho_expected": rho_expected, "se_rho": se_rho,
           "mean": float(e.mean())}
    if sigma > 0 and r > 0:
        # rho(lag) = s e^{-lag T / tau}, s = sigma^2 / total: tau = -lag T / ln(rho / s)
        ratio = r * total / sigma**2
        out["tau"] = -lag * period / math.log(ratio) if 0 < ratio < 1 else math.inf
        out["tau_expected"] = tau
    return out


def cases(seed: int, fixes: int, samples: int) -> list[tuple[str, dict, int, str, float, float,
                                                            float, float]]:
    """(label, parameters, n, output, white variance, GM sigma, tau, period) of the report."""
    return [
        ("GPS north: white 0.7 m only", {"seed": seed, "gps_noise": 0.7, "sample_period": 1.0},
         fixes, "gps_north", 0.49, 0.0, 1.0, 1.0),
        ("GPS north: GM 2 m, tau 20 s only", {"seed": seed, "gps_bias_sigma": 2.0,
                                               "gps_bias_tau": 20.0, "sample_period": 1.0},
         fixes, "gps_north", 0.0, 2.0, 20.0, 1.0),
        ("GPS east: white 0.7 m + GM 2 m, tau 20 s",
         {"seed": seed, "gps_noise": 0.7, "gps_bias_sigma": 2.0, "gps_bias_tau": 20.0,
          "sample_period": 1.0}, fixes, "gps_east", 0.49, 2.0, 20.0, 1.0),
        ("GPS v_north: white 0.05 m/s", {"seed": seed, "gps_vel_noise": 0.05,
                                          "sample_period": 1.0},
         fixes, "gps_v_north", 0.0025, 0.0, 1.0, 1.0),
        ("theta at 50 Hz: white 0.1 deg + GM 0.5 deg, tau 2 s",
         {"seed": seed, "noise_theta": math.radians(0.1),
          "bias_sigma_theta": math.radians(0.5), "bias_tau_theta": 2.0},
         samples, "theta_meas", math.radians(0.1) ** 2, math.radians(0.5), 2.0, 0.02),
    ]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sensors.report", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fixes", type=int, default=40000, help="GPS fixes per case")
    ap.add_argument("--samples", type=int, default=200000, help="50 Hz samples (theta)")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    for label, params, n, name, white, sigma, tau, period in cases(args.seed, args.fixes,
                                                                   args.samples):
        st = error_statistics(params, n, name, white, sigma, tau, period)
        line = (f"{label} ({n} samples): variance {st['var']:.6g} vs {st['var_expected']:.6g} "
                f"({100 * (st['var'] / st['var_expected'] - 1):+.1f} %, 1-sigma "
                f"{100 * st['se_var']:.1f} %); rho(lag {st['lag']}) {st['rho']:.4f} vs "
                f"{st['rho_expected']:.4f} (1-sigma {st['se_rho']:.4f})")
        if "tau" in st:
            line += f"; tau {st['tau']:.2f} s vs {st['tau_expected']:.2f} s"
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
