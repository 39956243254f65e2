"""SOF H-infinity synthesis (paper sec. IV-A, eqs. cplant1-cplant5, igclaw, lmi1), verified
independently of the LMI solver: closed-loop eigenvalues from numpy, the H-infinity norm from
python-control's frequency response on the unit circle."""

from __future__ import annotations

import functools

import control
import numpy as np
import pytest

from mavigc.components.igc.igc_model import XI, build_igc_model
from mavigc.components.igc.synthesis import (
    SAMPLE_PERIOD,
    closed_loop,
    design,
    discretize,
    generalised_plant,
    hinf_norm_discrete,
    plant_closed_loop_discrete,
)
from mavigc.components.igc.weights import Weights
from test_controller_surrogate import surrogate_model


@functools.lru_cache(maxsize=1)
def _quick():
    A, B, trim = surrogate_model()
    model = build_igc_model(A, B, trim)
    return model, design(model, quick=True, seed=3)


def _control_hinf(Acl, Bcl, Ccl, Dcl, dt):
    """H-infinity norm by python-control (hinfnorm if slycot is there, else its frequency
    response on a dense grid of the unit circle)."""
    sys = control.ss(Acl, Bcl, Ccl, Dcl, dt)
    try:
        return float(control.hinfnorm(sys)[0])
    except Exception:  # no slycot: sweep
        w = np.logspace(-4, np.log10(np.pi / dt), 6000)
        # up to and including Nyquist, where a discrete system's peak may sit; logspace's
        # last point rounds 2e-15 rad above pi/dt and python-control then warns
        # "evaluation above Nyquist frequency": end the grid on pi/dt exactly
        w[-1] = np.pi / dt
        resp = control.frequency_response(sys, w)
        G = np.asarray(resp.complex).reshape(Ccl.shape[0], Bcl.shape[1], -1)
        return float(max(np.linalg.svd(G[:, :, k], compute_uv=False)[0] for k in range(len(w))))


@pytest.mark.slow
def test_zoh_discretisation_matches_python_control():
    """ZOH at 0.02 s (paper: controller sampling time) agrees with control.c2d."""
    model, _ = _quick()
    Ad, Bd = discretize(model.A, model.B, SAMPLE_PERIOD)
    sysd = control.c2d(control.ss(model.A, model.B, model.C, 0), SAMPLE_PERIOD, "zoh")
    assert np.allclose(Ad, sysd.A, atol=1e-10) and np.allclose(Bd, sysd.B, atol=1e-10)


@pytest.mark.slow  # a synthesis (about 10 s)
def test_quick_design_is_stable_and_meets_damping_targets():
    """Discrete spectral radius < 1 (numpy); short-period and Dutch-roll damping >= 0.4, spiral,
    altitude and guidance poles in the LHP (paper Table igcclose1 targets)."""
    model, res = _quick()
    assert res.F.shape == (3, 7) and np.all(np.isfinite(res.F))
    z = np.linalg.eigvals(plant_closed_loop_discrete(model, res.F))
    assert np.max(np.abs(z)) < 1.0
    m = res.modes
    assert m["short_period"]["zeta"] >= 0.4 - 1e-6
    assert m["dutch_roll"]["zeta"] >= 0.4 - 1e-6
    assert m["spiral"]["pole"] < 0 and m["altitude"]["pole"] < 0
    assert max(p[0] for p in m["guidance"]["poles"]) < 0


def test_claimed_gamma_bounds_the_python_control_hinf_norm():
    """||T_zw||_inf (python-control) <= gamma claimed by the LMI, within 0.1 %."""
    model, res = _quick()
    g = generalised_plant(model, Weights())
    Acl, Bcl, Ccl, Dcl = closed_loop(g, res.F)
    assert np.max(np.abs(np.linalg.eigvals(Acl))) < 1.0
    hinf = _control_hinf(Acl, Bcl, Ccl, Dcl, SAMPLE_PERIOD)
    assert hinf <= res.gamma * 1.001
    assert hinf == pytest.approx(res.gamma_sweep, rel=2e-3)  # our own sweep agrees
    assert res.gamma < 1.05 * hinf  # and the bound is nearly tight


@pytest.mark.slow
def test_design_is_deterministic_for_a_seed():
    """Same seed -> same gain (GA and LMI deterministic)."""
    model, res = _quick()
    res2 = design(model, quick=True, seed=3)
    assert np.allclose(res.F, res2.F, rtol=1e-6, atol=1e-9)


def test_generalised_plant_channels():
    """Y_d = Y_I - S_r Y_r: references enter the h and x1 feedback entries with sign -1;
    W3 acts on U only; W1 is driven by E = Y_r - Y1 (DC gain = w1_gain)."""
    model, _ = _quick()
    w = Weights()
    g = generalised_plant(model, w)
    assert g.Dyw[2, 0] == -1.0 and g.Dyw[6, 1] == -1.0 and np.count_nonzero(g.Dyw) == 2
    assert np.allclose(g.Dzu[4:], np.diag(w.w3_gain)) and not np.any(g.Dzu[:4])
    n = g.n_plant
    # W1 DC gain from the reference on h to Z1[0] with the plant frozen
    a, b = g.A[n, n], g.Bw[n, 0]
    assert g.Cz[0, n] * b / (1 - a) == pytest.approx(w.w1_gain[0], rel=1e-9)
    # swept norm of a trivially stable first-order system: |k/(1 - a)| at DC
    val, _ = hinf_norm_discrete(np.array([[0.5]]), np.array([[1.0]]), np.array([[2.0]]),
                                np.zeros((1, 1)), 0.02)
    assert val == pytest.approx(4.0, rel=1e-6)
    assert XI.X1 == 9
