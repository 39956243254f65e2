"""Delay margin of the packaged gains: the loops must stay Schur stable with one and two
extra samples (0.02 s each) of computational delay, i.e. the command computed from y_k
applied at t_(k+1) or t_(k+2).

Why: a real autopilot always has compute/transport delay, and a co-simulation master that
steps the FMUs Jacobi-style (libcosim) adds one sample between the controller's inputs and
the plant; the perturbation matrix adds one or two more. The first packaged gains had none
(spectral radius 1.235 at level flight with one sample); the second
(the first reproduction's, since removed) one sample, not two (radius 1.039 / 1.090).

Checked independently of the synthesis code: the delay-augmented loop
    [x_{k+1}; u_k] = [[Ad, Bd], [F C, 0]] [x_k; u_{k-1}]   (and its two-sample version)
is built here with numpy, from the discrete model stored in the gain file (level operating
point) and from the plant linearisation (the loop that flies: kinematic guidance, airspeed
output, `igc.designer.gain_model`) at the other trims; eigenvalues by numpy.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from mavigc.components.igc.designer import PAPER_TRIM, gain_model
from mavigc.components.igc.gains import load_gain_file
from mavigc.components.igc.synthesis import SAMPLE_PERIOD, discretize

KINDS = {"igc": "igc", "rh": "rollhold"}


def _rho_delayed(Ad, Bd, C, F, n=1):
    """Spectral radius with n extra samples, the shift register built by hand."""
    m = Bd.shape[1]
    N = Ad.shape[0] + n * m
    A = np.zeros((N, N))
    A[:Ad.shape[0], :Ad.shape[0]] = Ad
    A[:Ad.shape[0], Ad.shape[0]:Ad.shape[0] + m] = Bd
    for i in range(n - 1):
        r = Ad.shape[0] + i * m
        A[r:r + m, r + m:r + 2 * m] = np.eye(m)
    A[N - m:, :Ad.shape[0]] = F @ C
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def _rho(Ad, Bd, C, F):
    return float(np.max(np.abs(np.linalg.eigvals(Ad + Bd @ F @ C))))


@functools.cache
def _gain(kind):
    return load_gain_file(None, KINDS[kind])


@functools.cache
def _mats(point, kind):
    m, _ = gain_model(_gain(kind), None, *point)
    Ad, Bd = discretize(m.A, m.B, SAMPLE_PERIOD)
    return Ad, Bd, m.C


@pytest.mark.parametrize("kind", ["igc", "rh"])
def test_stored_design_model_is_stable_with_one_and_two_samples_delay(kind):
    """Operating point (level 8 m/s): the discrete model stored in the gain file itself."""
    g = _gain(kind)
    dm = g.doc["design_model"]
    Ad, Bd, C = (np.asarray(dm[k], float) for k in ("Ad", "Bd", "C"))
    assert _rho(Ad, Bd, C, g.F) < 1.0
    assert _rho_delayed(Ad, Bd, C, g.F, 1) < 1.0
    assert _rho_delayed(Ad, Bd, C, g.F, 2) < 1.0


@pytest.mark.parametrize("kind", ["igc", "rh"])
@pytest.mark.parametrize("point", [(8.0, 0.0, 0.0), PAPER_TRIM])
def test_level_and_paper_trim_with_0_1_2_extra_samples(kind, point):
    """Level flight and the paper's trim (8 m/s, 0.8 rad/s, 1 m/s climb)."""
    mats = _mats(point, kind)
    F = _gain(kind).F
    assert _rho(*mats, F) < 1.0
    assert _rho_delayed(*mats, F, 1) < 1.0
    assert _rho_delayed(*mats, F, 2) < 1.0


@pytest.mark.parametrize("va", [7.0, 8.0, 9.0])
@pytest.mark.parametrize("tr", [-0.8, -0.4, 0.0, 0.2, 0.4, 0.6, 0.8])
def test_igc_gain_robustness_grid_with_two_samples_delay(va, tr):
    """Robustness grid airspeed 7-9 m/s x turn rate -0.8..0.8 rad/s (both ways: the
    propeller makes left and right turns differ), level: 0, 1 and 2 extra samples."""
    mats = _mats((va, tr, 0.0), "igc")
    F = _gain("igc").F
    assert _rho(*mats, F) < 1.0
    assert _rho_delayed(*mats, F, 1) < 1.0
    assert _rho_delayed(*mats, F, 2) < 1.0


@pytest.mark.parametrize("kind", ["igc", "rh"])
def test_recorded_delay_margin_matches(kind):
    """The gain file's delay_margin entry is what numpy measures here."""
    g = _gain(kind)
    for entry in g.doc["delay_margin"].values():
        mats = _mats(tuple(entry["trim"]), kind)
        assert entry["extra_samples_0"] == pytest.approx(_rho(*mats, g.F), abs=1e-6)
        assert entry["extra_samples_1"] == pytest.approx(_rho_delayed(*mats, g.F, 1), abs=1e-6)
        assert entry["extra_samples_2"] == pytest.approx(_rho_delayed(*mats, g.F, 2), abs=1e-6)
        assert entry["extra_samples_2"] < 1.0
