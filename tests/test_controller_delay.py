"""Delay margin of the packaged gains: the loops must stay Schur stable with one extra sample
(0.02 s) of computational delay, i.e. the command computed from y_k applied at t_(k+1).

Why: a real autopilot always has compute/transport delay, and a co-simulation master that
steps the FMUs Jacobi-style (libcosim) adds exactly one sample between the controller's
inputs and the plant. The first packaged gains had none (spectral radius 1.235 at level
flight with one sample of delay; the straight mission diverged under libcosim within 2 s).

Checked independently of the synthesis code: the delay-augmented loop
    [x_{k+1}; u_k] = [[Ad, Bd], [F C, 0]] [x_k; u_{k-1}]
is built here with numpy, from the discrete model stored in the gain file (level operating
point) and from the plant linearisation at the other trims; eigenvalues by numpy.
"""

from __future__ import annotations

import functools
import json

import numpy as np
import pytest

from controller.designer import PAPER_TRIM, rollhold_model
from controller.gains import default_gain_path
from controller.plantmodel import design_model
from controller.synthesis import SAMPLE_PERIOD, discretize


def _rho_delayed(Ad, Bd, C, F):
    m = Bd.shape[1]
    A1 = np.block([[Ad, Bd], [F @ C, np.zeros((m, m))]])
    return float(np.max(np.abs(np.linalg.eigvals(A1))))


def _rho(Ad, Bd, C, F):
    return float(np.max(np.abs(np.linalg.eigvals(Ad + Bd @ F @ C))))


@functools.cache
def _doc(kind):
    return json.loads(default_gain_path(kind).read_text())


@functools.cache
def _mats(point, rollhold=False):
    m = design_model(None, *point)
    if rollhold:
        m = rollhold_model(m)
    Ad, Bd = discretize(m.A, m.B, SAMPLE_PERIOD)
    return Ad, Bd, m.C


def _F(kind):
    return np.asarray(_doc(kind)["F"], float)


@pytest.mark.parametrize("kind", ["igc", "rh"])
def test_stored_design_model_is_stable_with_one_sample_delay(kind):
    """Operating point (level 8 m/s): the discrete model stored in the gain file itself."""
    dm = _doc(kind)["design_model"]
    Ad, Bd, C = (np.asarray(dm[k], float) for k in ("Ad", "Bd", "C"))
    F = _F(kind)
    assert _rho(Ad, Bd, C, F) < 1.0
    assert _rho_delayed(Ad, Bd, C, F) < 1.0


@pytest.mark.parametrize("kind", ["igc", "rh"])
@pytest.mark.parametrize("point", [(8.0, 0.0, 0.0), PAPER_TRIM])
def test_level_and_paper_trim_with_and_without_delay(kind, point):
    """Level flight and the paper's trim (8 m/s, 0.8 rad/s, 1 m/s climb): 0 and 1 extra sample."""
    mats = _mats(point, rollhold=(kind == "rh"))
    F = _F(kind)
    assert _rho(*mats, F) < 1.0
    assert _rho_delayed(*mats, F) < 1.0


@pytest.mark.parametrize("va", [7.0, 8.0, 9.0])
@pytest.mark.parametrize("tr", [0.0, 0.2, 0.4, 0.6, 0.8])
def test_igc_gain_robustness_grid_with_one_sample_delay(va, tr):
    """Robustness grid airspeed 7-9 m/s x turn rate 0-0.8 rad/s (level climb)."""
    mats = _mats((va, tr, 0.0))
    F = _F("igc")
    assert _rho(*mats, F) < 1.0
    assert _rho_delayed(*mats, F) < 1.0


@pytest.mark.parametrize("kind", ["igc", "rh"])
def test_recorded_delay_margin_matches(kind):
    """The gain file's delay_margin entry is what numpy measures here."""
    dm = _doc(kind)["delay_margin"]
    F = _F(kind)
    keys = ("design_trim", "operating_point") + (("paper_trim",) if kind == "rh" else ())
    for key in keys:
        point = tuple(dm[key]["trim"])
        mats = _mats(point, rollhold=(kind == "rh"))
        assert dm[key]["extra_samples_0"] == pytest.approx(_rho(*mats, F), abs=1e-6)
        assert dm[key]["extra_samples_1"] == pytest.approx(_rho_delayed(*mats, F), abs=1e-6)
        assert dm[key]["extra_samples_1"] < 1.0
