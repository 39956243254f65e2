"""Disk and delay margins (igc.margins) and the robust index (igc.robust):
checked against python-control, the integer-delay eigenvalues and finite differences."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from mavigc.components.igc.designer import gain_model
from mavigc.components.igc.gains import load_gain_file
from mavigc.components.igc.margins import (
    alpha_to_gain_phase,
    disk_margin_mimo,
    disk_margin_siso,
    frequency_grid,
    input_loop,
    input_sensitivity,
    loop_margins,
)
from mavigc.components.igc.synthesis import SAMPLE_PERIOD, delayed_radius, discretize

DT = SAMPLE_PERIOD


@functools.cache
def _loop(kind="igc", point=(8.0, 0.0, 0.0)):
    g = load_gain_file(None, kind)
    m, _ = gain_model(g, None, *point)
    Ad, Bd = discretize(m.A, m.B, DT)
    return Ad, Bd, m.C, g.F, m


def test_balanced_disk_to_gain_and_phase():
    """Seiler et al. 2020: alpha = 2/3 is +-6.02 dB and +-36.87 deg; the intercepts
    (1 -+ alpha/2)/(1 +- alpha/2) are reciprocal."""
    g, p = alpha_to_gain_phase(2.0 / 3.0)
    assert g == pytest.approx(20 * math.log10(2.0)) and p == pytest.approx(
        math.degrees(2 * math.atan(1 / 3)))
    assert alpha_to_gain_phase(0.0) == (0.0, 0.0)


def test_loop_at_a_time_equals_python_control():
    """The channel margin from S_ii of the MIMO input sensitivity equals python-control's
    SISO disk margin of the scalar loop broken at that channel with the others closed."""
    control = pytest.importorskip("control")
    Ad, Bd, C, F, _ = _loop()
    A, B, K = input_loop(Ad, Bd, C, F)
    om = frequency_grid(DT, 300)
    S = input_sensitivity(A, B, K, om, DT)
    for i in range(3):
        E = np.eye(3)
        E[i, i] = 0.0
        li = control.ss(A + B @ E @ K, B[:, [i]], -K[[i], :], 0, DT)
        dm, _, _ = control.disk_margins(li, om)
        assert disk_margin_siso(S[:, i, i])[0] == pytest.approx(float(dm), rel=1e-9)


def test_all_channel_margin_bounds():
    """All channels at once: at most the smallest loop-at-a-time margin (one channel is a
    special case of the diagonal perturbation), at least the unstructured bound."""
    Ad, Bd, C, F, _ = _loop()
    A, B, K = input_loop(Ad, Bd, C, F)
    om = frequency_grid(DT, 300)
    S = input_sensitivity(A, B, K, om, DT)
    a_all, _ = disk_margin_mimo(S)
    a_ch = min(disk_margin_siso(S[:, i, i])[0] for i in range(3))
    a_unstr = 1.0 / max(np.linalg.norm(Sk - 0.5 * np.eye(3), 2) for Sk in S)
    assert a_unstr <= a_all + 1e-9 and a_all <= a_ch + 1e-9


@pytest.mark.parametrize("kind", ["igc", "rollhold"])
@pytest.mark.parametrize("point", [(8.0, 0.0, 0.0), (8.0, 0.8, 1.0)])
def test_delay_margin_agrees_with_integer_delays(kind, point):
    """The eigen-locus delay margin tau (samples): the loops with 0..floor(tau) extra
    samples are Schur stable, the one with floor(tau) + 1 is not."""
    Ad, Bd, C, F, m = _loop(kind, point)
    tau = loop_margins(Ad, Bd, C, F, DT)["delay_samples"]
    assert 2.0 <= tau < 20.0
    for k in range(int(tau) + 1):
        assert delayed_radius(m, F, delay=k) < 1.0
    assert delayed_radius(m, F, delay=int(tau) + 1) > 1.0


def _fd(fun, F, h=1e-7):
    G = np.zeros_like(F)
    for i in range(F.shape[0]):
        for j in range(F.shape[1]):
            Fp, Fm = F.copy(), F.copy()
            Fp[i, j] += h
            Fm[i, j] -= h
            G[i, j] = (fun(Fp) - fun(Fm)) / (2 * h)
    return G


def test_robust_index_gradients_match_finite_differences():
    """Analytic gradients of the pole, margin and static penalties (targets set so that
    every term is active) against central differences."""
    from mavigc.components.igc.robust import (
        MarginCase,
        PoleCase,
        StaticCase,
        margin_penalty,
        pole_penalty,
        static_penalty,
    )
    from mavigc.components.igc.synthesis import delay_augment

    Ad, Bd, C, F, m = _loop()
    F = 0.7 * F
    pc = PoleCase("p", *delay_augment(Ad, Bd, C, 1), zeta_fast=0.95, zeta_slow=0.95,
                  sigma_max=-2.0, radius_max=0.5)
    mc = MarginCase("m", Ad, Bd, C, alpha_channel=1.8, alpha_all=1.5)
    rows = np.zeros((2, 15))
    rows[0, 4] = rows[1, 8] = 1.0
    sc = StaticCase("s", m.A, m.B, m.C, np.r_[0.1, 0.2, np.zeros(13)], rows, np.zeros(2),
                    np.array([1e-4, 1e-4]), r=np.r_[np.zeros(5), 0.1, 0, 0], u0=np.r_[0, 0.01, 0])
    for case, fun in ((pc, pole_penalty), (mc, margin_penalty), (sc, static_penalty)):
        J, G, _ = fun(case, F)
        assert J > 0
        Gn = _fd(lambda X, c=case, f=fun: f(c, X, False)[0], F)
        assert np.max(np.abs(G - Gn)) <= 1e-5 * np.max(np.abs(Gn)), case.name
