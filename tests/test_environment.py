"""Environment: reproducible noise, MIL-F-8785C Dryden turbulence, gusts, shear, stepping.

References: MIL-F-8785C 3.7.2 (Dryden forms, low-altitude intensities and scale lengths);
the Dryden correlation functions R_u = sigma^2 e^{-V tau / L}, R_v,w = sigma^2 (1 - V tau /
(2 L)) e^{-V tau / L}; scipy (ndtri, quad, solve_continuous_lyapunov) as independent
solvers; Bartlett's large-sample variances for the statistical tolerances (4 sigma).
The long runs (20000 s per sample period) are `test_long_run_statistics`, run with
MAV_IGC_SLOW=1 (or `python -m environment.report`).
"""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

from mavigc.components.environment.dryden import (
    FOOT,
    Intensity,
    discretize,
    forming_filters,
    mil_low_altitude,
    stationary_covariance,
)
from mavigc.components.environment.interface import DECLARATION
from mavigc.components.environment.params import W20_PRESETS
from mavigc.components.environment.report import turbulence_statistics
from mavigc.components.environment.stepper import STEPPER, parse_gusts
from mavigc.fmi import noise
from mavigc.fmi.component import ParameterError


def slow(f):
    """A long statistics run (minutes): marked slow (not in make test-fast) and skipped in
    make test too unless MAV_IGC_SLOW=1."""
    return pytest.mark.slow(pytest.mark.skipif(
        not os.environ.get("MAV_IGC_SLOW"), reason="long statistics run; MAV_IGC_SLOW=1")(f))


KT = 1852.0 / 3600.0
LIGHT = {"w20": W20_PRESETS["light"], "altitude": 20.0, "airspeed": 8.0}


def run(parameters: dict, steps: list[float], h=20.0, t0=0.0):
    """Outputs after each of the given steps [s], from t0."""
    cfg = STEPPER.configure(STEPPER.parameter_values(parameters))
    u = DECLARATION.Inputs(h)
    x = STEPPER.initial(t0, u, cfg)
    t, ys = t0, []
    for dt in steps:
        x, y = STEPPER.step(t, dt, x, u, cfg)
        t += dt
        ys.append(y)
    return ys, x, cfg


# ----------------------------------------------------------------------------- noise
def test_host_exact_maths_agree_with_libm():
    rng = np.random.default_rng(3)
    for x in rng.uniform(-40.0, 40.0, 2000):
        s, c = noise.sin_cos(float(x))
        assert abs(s - math.sin(x)) < 4e-15 and abs(c - math.cos(x)) < 4e-15
        e = noise.exp(float(x))
        assert abs(e - math.exp(x)) <= 4e-16 * math.exp(x)
    xs = np.exp(rng.uniform(-700.0, 700.0, 20000))
    assert np.max(np.abs(noise.log_array(xs) - np.log(xs))
                  / np.maximum(1.0, np.abs(np.log(xs)))) < 4e-16
    assert noise.pow_(0.231, 0.4) == pytest.approx(0.231 ** 0.4, rel=1e-15)


def test_uniforms_are_exact_odd_multiples_of_2_to_minus_53():
    u = noise.uniforms(5, 6, 7, 8)
    k = u * 2.0**53
    assert np.all(k == np.round(k)) and np.all(k % 2 == 1)
    assert np.all((u > 0) & (u < 1)) and np.all(1.0 - u == (2.0**53 - k) * 2.0**-53)


def test_inverse_normal_cdf_matches_scipy():
    from scipy.special import ndtri

    p = np.concatenate([np.random.default_rng(1).uniform(0, 1, 200000),
                        [2.0**-53, 1 - 2.0**-53, 0.5, 0.075, 0.925, 1e-300, 1e-10, 1 - 1e-10]])
    z = noise.ppnd16(p)
    assert np.max(np.abs(z - ndtri(p)) / np.maximum(1.0, np.abs(ndtri(p)))) < 5e-15


def test_draws_are_a_pure_function_of_seed_stream_and_index():
    a = noise.CounterNormal(11, 99)
    b = noise.CounterNormal(11, 99)
    idx = [5000, 3, 1023, 1024, 0, 77777, 2, 5000]
    forward = [a.z(s % 3, k) for s, k in enumerate(idx)]
    backward = [b.z(s % 3, k) for s, k in reversed(list(enumerate(idx)))][::-1]
    assert forward == backward
    assert b.many(1, 1000, 50).tolist() == [b.z(1, k) for k in range(1000, 1050)]
    assert a.row((0, 2), 4097) == [a.z(0, 4097), a.z(2, 4097)]
    others = [noise.CounterNormal(12, 99).z(0, 5), noise.CounterNormal(11, 98).z(0, 5),
              a.z(1, 5), a.z(0, 6)]
    assert a.z(0, 5) not in others
    with pytest.raises(ValueError):
        noise.CounterNormal(-1, 0)
    with pytest.raises(ValueError):
        noise.CounterNormal(2**31, 0)


def test_known_answers_pin_the_sequence_definition():
    # Philox4x64-10 key (1, domain), counter (0, block, stream, 0), AS 241: recorded from
    # this implementation; a change of numpy's Philox or of BLOCK would show here.
    from mavigc.components.environment.stepper import DOMAIN

    g = noise.CounterNormal(1, DOMAIN)
    got = [g.z(0, 0), g.z(0, 1), g.z(7, 1023), g.z(3, 1024)]
    assert got == KNOWN


KNOWN = [-0.381096021751703, -1.3118315762559734, 0.05718555282707443, 0.495300623117154]


def test_normal_moments():
    z = noise.CounterNormal(2, 3).many(0, 0, 400000)
    n = len(z)
    assert abs(z.mean()) < 4 / math.sqrt(n)
    assert abs(z.var() - 1) < 4 * math.sqrt(2 / n)
    assert abs(np.mean(z**4) - 3) < 4 * math.sqrt(96 / n)
    assert abs(np.mean(np.abs(z) > 3) - 0.0026998) < 4 * math.sqrt(0.0027 / n)


# ----------------------------------------------------------------------------- Dryden
def test_mil_low_altitude_intensities_and_scales():
    h = 20.0
    base = 0.177 + 0.000823 * (h / 0.3048)
    it = mil_low_altitude(h, 15 * KT)
    assert it.sigma_w == pytest.approx(0.1 * 15 * KT, rel=1e-15)
    assert it.sigma_u == it.sigma_v == pytest.approx(it.sigma_w / base**0.4, rel=1e-14)
    assert it.L_w == h and it.L_u == it.L_v == pytest.approx(h / base**1.2, rel=1e-14)
    # the note's order of magnitude: L_u = 116 m, sigma_w 0.77 m/s, sigma_u 1.39 m/s
    assert (round(it.L_u), round(it.sigma_w, 2), round(it.sigma_u, 2)) == (116, 0.77, 1.39)
    assert W20_PRESETS["moderate"] == pytest.approx(30 * KT) and W20_PRESETS["severe"] == \
        pytest.approx(45 * KT)
    for bad in (10 * FOOT * 0.99, 1000 * FOOT * 1.01):
        with pytest.raises(ValueError, match="low-altitude range"):
            mil_low_altitude(bad, 5.0)


def _spectra(it: Intensity, V: float, b: float):
    """The MIL-F-8785C forming filters as functions of s, written from the formulas."""
    def Hu(s):
        return it.sigma_u * math.sqrt(2 * it.L_u / (math.pi * V)) / (1 + it.L_u / V * s)

    def Hvw(s, sig, L):
        T = L / V
        return sig * math.sqrt(L / (math.pi * V)) * (1 + math.sqrt(3) * T * s) / (1 + T * s)**2

    def Hp(s):
        return (it.sigma_w * math.sqrt(0.8 / V) * (math.pi / (4 * b))**(1 / 6)
                / (it.L_w**(1 / 3) * (1 + 4 * b / (math.pi * V) * s)))

    return {"u_g": Hu, "v_g": lambda s: Hvw(s, it.sigma_v, it.L_v),
            "w_g": lambda s: Hvw(s, it.sigma_w, it.L_w), "p_g": Hp,
            "q_g": lambda s: (-s / V) / (1 + 4 * b / (math.pi * V) * s) * Hvw(s, it.sigma_w,
                                                                            it.L_w),
            "r_g": lambda s: (s / V) / (1 + 3 * b / (math.pi * V) * s) * Hvw(s, it.sigma_v,
                                                                           it.L_v)}


@pytest.mark.parametrize("Ts", [0.005, 0.02, 0.05])
def test_discrete_variance_equals_the_spectrum_integral_at_every_sample_period(Ts):
    from scipy.integrate import quad

    it = mil_low_altitude(20.0, 15 * KT)
    V, b = 8.0, 0.15
    H = _spectra(it, V, b)
    for blk in forming_filters(it, V, b).blocks:
        Phi, Qd = discretize(blk, Ts)
        P = np.array(stationary_covariance(Phi, Qd))
        for name, row in zip(blk.names, blk.C, strict=True):
            c = np.array(row)
            var = c @ P @ c
            ref = quad(lambda w, f=H[name]: abs(f(1j * w))**2, 0, np.inf, limit=500)[0]
            assert var == pytest.approx(ref, rel=1e-9), name
    assert it.sigma_u**2 == pytest.approx(quad(lambda w: abs(H["u_g"](1j * w))**2, 0,
                                               np.inf)[0], rel=1e-9)


def test_discrete_steady_state_is_the_continuous_lyapunov_solution():
    from scipy.linalg import solve_continuous_lyapunov

    it = Intensity(0.9, 0.8, 0.7, 50.0, 40.0, 15.0)
    for blk in forming_filters(it, 8.0, 0.15).blocks:
        A, B = np.array(blk.A), np.array(blk.B).reshape(-1, 1)
        Pc = solve_continuous_lyapunov(A, -math.pi * B @ B.T)
        for Ts in (0.01, 0.05):
            Pd = np.array(stationary_covariance(*discretize(blk, Ts)))
            assert np.allclose(Pd, Pc, rtol=1e-9, atol=1e-12 * np.abs(Pc).max())


# ----------------------------------------------------------------------------- statistics
SHORT = {"sigma_u": 1.0, "sigma_v": 0.8, "sigma_w": 0.6, "scale_u": 10.0, "scale_v": 10.0,
         "scale_w": 5.0, "airspeed": 8.0}


@pytest.mark.parametrize("Ts,seconds", [(0.02, 2000.0), (0.05, 3000.0)])
def test_turbulence_statistics_short_slice(Ts, seconds):
    """Short scale lengths (T_u = 1.25 s) so 2000-3000 s give tight estimates: variance,
    autocorrelation at one time constant and integral length against Dryden, 4 sigma."""
    st = turbulence_statistics({**SHORT, "sample_period": Ts, "seed": 4}, seconds)
    for a in "uvwpqr":
        rel = st[f"var_{a}"] / st[f"var_{a}_expected"] - 1
        assert abs(rel) < 4 * st[f"se_var_{a}"], (a, rel, st[f"se_var_{a}"])
    assert st["var_u_expected"] == pytest.approx(1.0) and st["var_w_expected"] == \
        pytest.approx(0.36)
    for a in "uvw":
        assert abs(st[f"rho_{a}"] - st[f"rho_{a}_expected"]) < 4 * st[f"se_rho_{a}"], a
        rel = st[f"length_{a}"] / st[f"length_{a}_expected"] - 1
        assert abs(rel) < 4 * st[f"se_length_{a}"], (a, rel)


@slow
@pytest.mark.parametrize("Ts", [0.01, 0.02, 0.05])
def test_long_run_statistics(Ts):
    """MIL-F-8785C light turbulence at 20 m, 20000 s per sample period (4 sigma)."""
    st = turbulence_statistics({**LIGHT, "sample_period": Ts, "seed": 1}, 20000.0)
    for a in "uvwpqr":
        rel = st[f"var_{a}"] / st[f"var_{a}_expected"] - 1
        assert abs(rel) < 4 * st[f"se_var_{a}"], (a, rel)
    for a in "uvw":
        assert abs(st[f"rho_{a}"] - st[f"rho_{a}_expected"]) < 4 * st[f"se_rho_{a}"], a
        assert abs(st[f"length_{a}"] / st[f"length_{a}_expected"] - 1) < 4 * st[
            f"se_length_{a}"], a


# ----------------------------------------------------------------------------- stepping
def test_step_grouping_gives_the_same_samples_bit_for_bit():
    params = {**LIGHT, "seed": 9, "gusts": "1.0,2.0,0.5,-1,2", "mean_wind_east": 2.0}
    fine, xf, _ = run(params, [0.02] * 300)
    coarse, xc, _ = run(params, [0.04] * 150)
    assert coarse == fine[1::2]  # the last instant of [t, t + 0.04) is t + 0.02
    assert xc == xf
    mixed, xm, _ = run(params, [0.02, 0.06, 0.1, 0.02, 0.3, 0.01, 0.01] + [0.02] * 274)
    assert mixed[-1] == fine[-1] and xm == xf
    # steps shorter than the sample period hold the outputs between sample instants
    halves, _, _ = run(params, [0.01] * 600)
    assert halves[0::2] == fine


def test_save_restore_continues_the_same_sequence():
    params = {**LIGHT, "seed": 3, "sample_period": 0.02}
    ys, _, cfg = run(params, [0.02] * 400)
    cfg2 = STEPPER.configure(STEPPER.parameter_values(params))
    u = DECLARATION.Inputs(20.0)
    x = STEPPER.initial(0.0, u, cfg2)
    t = 0.0
    for _ in range(137):
        x, _y = STEPPER.step(t, 0.02, x, u, cfg2)
        t += 0.02
    blob = json.loads(json.dumps(STEPPER.save(x)))  # what the FMU state serialises
    cfg3 = STEPPER.configure(STEPPER.parameter_values(params))  # a fresh cache
    x = STEPPER.restore(blob, cfg3)
    rest = []
    for _ in range(400 - 137):
        x, y = STEPPER.step(t, 0.02, x, u, cfg3)
        t += 0.02
        rest.append(y)
    assert rest == ys[137:]


def test_seed_changes_the_turbulence_and_calm_air_is_exactly_zero():
    a, _, _ = run({**LIGHT, "seed": 1}, [0.02] * 50)
    b, _, _ = run({**LIGHT, "seed": 2}, [0.02] * 50)
    assert all(x.wind_north != y.wind_north for x, y in zip(a, b, strict=True))
    calm, _, _ = run({}, [0.02] * 50)
    assert all(v == 0.0 and math.copysign(1.0, v) == 1.0 for y in calm for v in y)


def test_turbulence_axes_rotation_and_mean_wind():
    base = {**LIGHT, "seed": 5}
    north, _, _ = run({**base, "turbulence_axis": 0.0}, [0.02] * 20)
    east, _, _ = run({**base, "turbulence_axis": math.pi / 2, "mean_wind_down": 0.5},
                     [0.02] * 20)
    for a, b in zip(north, east, strict=True):
        assert (a.u_g, a.v_g, a.w_g) == (b.u_g, b.v_g, b.w_g)  # same field, other axes
        assert (a.wind_north, a.wind_east) == (a.u_g, a.v_g)
        assert b.wind_east == pytest.approx(b.u_g, abs=1e-15)
        assert b.wind_north == pytest.approx(-b.v_g, abs=1e-15)
        assert b.wind_down == b.w_g + 0.5


def test_one_minus_cosine_gust():
    ys, _, _ = run({"gusts": "1.0,2.0,0.0,3.0,-4.0;2.5,1.0,1.0,0.0,0.0",
                    "sample_period": 0.01}, [0.01] * 400)
    t = np.arange(1, 401) * 0.01 - 0.01  # outputs after step k are the sample at k * 0.01
    east = np.array([y.wind_east for y in ys])
    down = np.array([y.wind_down for y in ys])
    north = np.array([y.wind_north for y in ys])
    s = np.clip((t - 1.0) / 2.0, 0, 1)
    expect = np.where((t >= 1.0) & (t <= 3.0), 0.5 * (1 - np.cos(2 * np.pi * s)), 0.0)
    assert np.allclose(east, 3.0 * expect, atol=1e-14)
    assert np.allclose(down, -4.0 * expect, atol=1e-14)
    assert east.max() == pytest.approx(3.0) and t[east.argmax()] == pytest.approx(2.0)
    s2 = np.clip((t - 2.5) / 1.0, 0, 1)
    assert np.allclose(north, np.where((t >= 2.5) & (t <= 3.5),
                                       0.5 * (1 - np.cos(2 * np.pi * s2)), 0.0), atol=1e-14)


def test_linear_shear_reads_the_altitude_input():
    params = {"mean_wind_north": 2.0, "shear_north": 0.1, "shear_east": -0.05,
              "shear_altitude": 20.0}
    ys, _, _ = run(params, [0.02], h=30.0)
    assert (ys[0].wind_north, ys[0].wind_east) == pytest.approx((3.0, -0.5))


def test_calculated_parameters_and_explicit_intensities():
    cfg = STEPPER.configure(STEPPER.parameter_values({**LIGHT}))
    calc = STEPPER.calculated(cfg)
    it = mil_low_altitude(20.0, W20_PRESETS["light"])
    assert (calc["turb_sigma_u"], calc["turb_scale_w"]) == (it.sigma_u, it.L_w)
    assert calc["turb_sigma_p"] > 0
    cfg = STEPPER.configure(STEPPER.parameter_values({"sigma_u": 0.5, "sigma_v": 0.0,
                                                      "sigma_w": 0.0, "altitude": 5000.0,
                                                      "scale_u": 50.0, "scale_v": 50.0,
                                                      "scale_w": 50.0}))
    calc = STEPPER.calculated(cfg)
    assert (calc["turb_sigma_u"], calc["turb_sigma_v"], calc["turb_scale_u"]) == (0.5, 0.0,
                                                                                 50.0)


@pytest.mark.parametrize("given,match", [
    ({"seed": -1}, "seed"), ({"seed": 2**31}, "seed"), ({"sample_period": 0.0},
                                                        "sample_period"),
    ({"w20": -1.0}, "w20"), ({"w20": 5.0, "altitude": 1.0}, "altitude"),
    ({"scale_u": 0.0}, "scale_u"), ({"airspeed": float("nan")}, "airspeed"),
    ({"gusts": "1,2,3"}, "gusts' entry 1"), ({"gusts": "1,0,0,0,1"}, "duration"),
    ({"gusts": "0,1,0,0,1;x,1,0,0,1"}, "entry 2"),
])
def test_bad_parameters_name_the_parameter(given, match):
    with pytest.raises(ParameterError, match=match):
        STEPPER.configure(STEPPER.parameter_values(given))


def test_gust_text_round_trip():
    from mavigc.components.environment.stepper import format_gusts

    g = parse_gusts("0.1,2,3,4,5;6,7,8,9,10;")
    assert parse_gusts(format_gusts(g)) == g and len(g) == 2

