"""Sensors: zero errors = truth exactly, GPS and channel error statistics, latency, holds,
step groupings and save/restore.

References: the error model of `sensors.stepper` (white noise; first-order Gauss-Markov
b_{k+1} = a b_k + sigma sqrt(1 - a^2) z, a = e^{-T / tau}: stationary variance sigma^2,
autocorrelation e^{-|lag| T / tau}); the 3-2-1 rotation of body velocity to NED written
independently here; Bartlett's large-sample variances for the tolerances (4 sigma).
"""

from __future__ import annotations

import json
import math
import struct

import numpy as np
import pytest

from mavigc.components.sensors.interface import DECLARATION, TRUTH
from mavigc.components.sensors.params import CHANNELS, DEFAULTS, ERROR_PARAMETERS
from mavigc.components.sensors.report import cases, error_statistics
from mavigc.components.sensors.stepper import STEPPER
from mavigc.fmi.component import ParameterError

ZERO = {k: 0.0 for k in ERROR_PARAMETERS}
OUT = {name: i for i, name in enumerate(DECLARATION.outputs)}


def truth(t: float) -> dict:
    """A MAV turning at 8 m/s with wiggling attitude (values at t)."""
    return {"north": 8.0 * t, "east": 3.0 * math.sin(0.2 * t), "h": 20.0 + 0.5 * math.sin(t),
            "u": 7.8 + 0.2 * math.sin(0.7 * t), "v": -0.4 + 0.1 * math.sin(1.1 * t),
            "w": 1.8 + 0.1 * math.cos(0.9 * t), "p": 0.1 * math.sin(2 * t),
            "q": -0.0 if t == 0 else 0.05 * math.sin(3 * t), "r": 0.1 * math.sin(0.5 * t),
            "phi": -0.03 + 0.2 * math.sin(0.4 * t), "theta": 0.23 + 0.02 * math.sin(1.3 * t),
            "psi": 0.05 * t, "airspeed": 8.1 + 0.3 * math.sin(0.6 * t)}


def run(parameters: dict, steps: list[float], inputs=truth, restore_at=None):
    """Outputs: the initial ones, then after each step (inputs at the step's start
    t_i = i * dt for equal steps). Also returns the final state."""
    cfg = STEPPER.configure(STEPPER.parameter_values(parameters))
    x = STEPPER.initial(0.0, DECLARATION.Inputs(**inputs(0.0)), cfg)
    ys = [x.y]
    for i, dt in enumerate(steps):
        if i == restore_at:  # through JSON and a fresh configuration (and cache)
            blob = json.loads(json.dumps(STEPPER.save(x)))
            cfg = STEPPER.configure(STEPPER.parameter_values(parameters))
            x = STEPPER.restore(blob, cfg)
        t = i * dt
        x, y = STEPPER.step(t, dt, x, DECLARATION.Inputs(**inputs(t)), cfg)
        ys.append(y)
    return ys, x


def bits(v: float) -> bytes:
    return struct.pack("<d", v)


def test_zero_errors_pass_the_truth_through_bit_for_bit():
    ys, _ = run({**ZERO, "seed": 5}, [0.02] * 200)
    for k, y in enumerate(ys):
        i = max(k - 1, 0)  # the outputs after step i are the sample at its start i * 0.02
        tr = truth(i * 0.02)
        for c in CHANNELS:
            assert bits(y[OUT[f"{c}_meas"]]) == bits(tr[c]), (k, c)  # -0.0 stays -0.0
        fix = truth((i // 50) * 50 * 0.02)  # 1 Hz fixes, no latency, held
        assert bits(y.gps_north) == bits(fix["north"]) and y.gps_east == fix["east"]
    assert ys[1].q_meas == 0.0 and math.copysign(1.0, ys[1].q_meas) == -1.0


def test_gps_velocity_is_the_body_velocity_rotated_to_ned():
    ys, _ = run({**ZERO}, [0.02] * 60)
    tr = truth(50 * 0.02)
    cf, sf = math.cos(tr["phi"]), math.sin(tr["phi"])
    ct, st = math.cos(tr["theta"]), math.sin(tr["theta"])
    cp, sp = math.cos(tr["psi"]), math.sin(tr["psi"])
    C = np.array([[ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp],
                  [ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp],
                  [-st, sf * ct, cf * ct]])  # body -> NED, 3-2-1
    v = C @ np.array([tr["u"], tr["v"], tr["w"]])
    y = ys[55]  # after the fix at 1.0 s
    assert (y.gps_v_north, y.gps_v_east) == pytest.approx((v[0], v[1]), abs=1e-14)
    assert y.gps_course == pytest.approx(math.atan2(v[1], v[0]), abs=1e-14)
    assert y.gps_fixes == 2


def test_latency_and_hold():
    params = {**ZERO, "gps_latency": 0.11}  # published at the first sample >= 0.11 s
    cfg = STEPPER.configure(STEPPER.parameter_values(params))
    assert STEPPER.calculated(cfg)["gps_latency_used"] == pytest.approx(0.12)
    ys, _ = run(params, [0.02] * 120)
    north = [y.gps_north for y in ys]
    # fix 1 taken at 1.00 s (sample 50), published at sample 56 = the step from 1.12 s
    fix1, fix2 = truth(50 * 0.02)["north"], truth(100 * 0.02)["north"]
    assert north[56] == 0.0 and north[57] == fix1
    assert north[106] == fix1 and north[107] == fix2
    assert [y.gps_fixes for y in ys][56:58] == [1, 2]


def test_step_grouping_and_save_restore_give_the_same_errors():
    params = {"seed": 3}  # typical errors, 0.12 s latency
    fine, xf = run(params, [0.02] * 300)

    def every_004(t):  # the truth held over each 0.04 s (what a 0.04 s step holds)
        return truth(math.floor(t / 0.04 + 1e-6) * 0.04)

    coarse, xc = run(params, [0.04] * 150, inputs=every_004)
    held, xh = run(params, [0.02] * 300, inputs=every_004)
    assert coarse[1:] == held[2::2] and xc == xh  # the same samples given the same truth
    restored, xr = run(params, [0.02] * 300, restore_at=171)
    assert restored == fine and xr == xf
    other, _ = run({"seed": 4}, [0.02] * 10)
    assert other[5].theta_meas != fine[5].theta_meas


@pytest.mark.parametrize("index", range(5))
def test_error_statistics_against_parameters(index):
    """GPS white noise variance, Gauss-Markov variance and time constant, velocity noise,
    a 50 Hz channel (theta) with white + Gauss-Markov: within 4 Bartlett sigma."""
    label, params, n, name, white, sigma, tau, period = cases(seed=2, fixes=20000,
                                                              samples=60000)[index]
    st = error_statistics(params, n, name, white, sigma, tau, period)
    rel = st["var"] / st["var_expected"] - 1
    assert abs(rel) < 4 * st["se_var"], (label, st)
    assert abs(st["rho"] - st["rho_expected"]) < 4 * st["se_rho"], (label, st)
    a = math.exp(-period / tau) if sigma else 0.0
    se_mean = math.sqrt(white / n + sigma**2 * (1 + a) / ((1 - a) * n))  # mean of white + GM
    assert abs(st["mean"]) < 4 * se_mean, (label, st["mean"], se_mean)


def test_defaults_are_the_data_file_and_cite_a_2_5_m_cep():
    assert STEPPER.parameter_values()["gps_noise"] == DEFAULTS["gps_noise"] == 0.7
    per_axis = math.hypot(DEFAULTS["gps_noise"], DEFAULTS["gps_bias_sigma"])
    assert 1.1774 * per_axis == pytest.approx(2.5, abs=0.01)  # CEP of a circular Gaussian
    assert DEFAULTS["noise_theta"] == pytest.approx(math.radians(0.1))
    assert set(TRUTH) == set(DECLARATION.inputs)


@pytest.mark.parametrize("given,match", [
    ({"seed": -1}, "seed"), ({"gps_period": 0.03}, "gps_period"),
    ({"gps_latency": -0.1}, "gps_latency"), ({"noise_q": -1.0}, "noise_q"),
    ({"bias_tau_h": 0.0}, "bias_tau_h"), ({"sample_period": 0.0}, "sample_period"),
])
def test_bad_parameters_name_the_parameter(given, match):
    with pytest.raises(ParameterError, match=match):
        STEPPER.configure(STEPPER.parameter_values(given))


def test_noise_streams_never_move():
    """A seed keeps its errors when a channel is added: p .. h draw the streams they drew
    before the airspeed channel (2i, 2i+1), the GPS 14 .. 19, the airspeed 20 and 21; no
    two draws share a stream."""
    from mavigc.components.sensors.stepper import GPS_STREAMS, channel_streams

    streams = {c: channel_streams(i) for i, c in enumerate(CHANNELS)}
    assert [streams[c] for c in ("p", "q", "r", "phi", "theta", "psi", "h")] == [
        (2 * i, 2 * i + 1) for i in range(7)]
    assert GPS_STREAMS == (14, 15, 16, 17, 18, 19) and streams["airspeed"] == (20, 21)
    every = [s for pair in streams.values() for s in pair] + list(GPS_STREAMS)
    assert len(every) == len(set(every))
