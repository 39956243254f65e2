"""The law's switches back to the paper's form (issue 21): `range_scaling` (y_d = d, the
paper's F acting on the miss distance itself) and `rollhold_feedforward` (the roll
reference on phi alone, no steady-turn feed-forward). References: the paper's law eq.
(igclaw), U = U_trim + F (Y - Y_trim - R), evaluated here with numpy on the gain file's
numbers, and `controller.law.command`, the memoryless law."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from mavigc.components.igc import law
from mavigc.components.igc.law import N_INPUTS, LawInput, command, initial, load_law_params
from mavigc.components.igc.stepper import STEPPER
from mavigc.fmi.component import ParameterError

P = load_law_params()
PAPER = dataclasses.replace(P, range_scaling=False, rollhold_feedforward=False,
                            climb_rate_max=0.0, h_error_max=0.0, transfer_time=0.0)


def _u(mode=0, d=0.0, r=200.0, h=20.0, h_ref=20.0, phi_ref=0.0, dphi=0.0, wp=0):
    y = P.igc.y_trim
    u = np.zeros(N_INPUTS)
    u[LawInput.Q], u[LawInput.THETA], u[LawInput.P] = y[0], y[1], y[3]
    u[LawInput.R], u[LawInput.PHI] = y[4], y[5] + dphi
    u[LawInput.H], u[LawInput.H_REF] = h, h_ref
    u[LawInput.MISS_DISTANCE], u[LawInput.MODE], u[LawInput.PHI_REF] = d, mode, phi_ref
    u[LawInput.RANGE], u[LawInput.AIRSPEED], u[LawInput.WAYPOINT_INDEX] = r, y[7], wp
    return tuple(u.tolist())


def test_range_scaling_off_feeds_the_miss_distance_itself():
    """At r_a = 200 m = 5 r0 the default feeds y_d = d / 25; off, d (eq. igclaw on Y_I)."""
    g = P.igc
    for params, scale in ((P, (P.reference_range / 200.0) ** 2),
                          (dataclasses.replace(P, range_scaling=False), 1.0)):
        x = law.step(0.0, initial(params), _u(d=4.0), dataclasses.replace(
            params, transfer_time=0.0))
        want = np.clip(g.u_trim + g.F[:, 6] * 4.0 * scale, g.u_min, g.u_max)
        assert np.allclose(x[:3], want, rtol=1e-12, atol=1e-15)


def test_rollhold_feedforward_off_puts_the_roll_reference_on_phi_alone():
    """Roll-hold, bank at the trim, phi_ref = 10 deg: off, U = U_trim + F_rh (Y - Y_trim -
    R) with R = dphi on phi only (the paper's roll-angle hold); on, the steady banked turn
    (u_ff, y_ff) is added."""
    g = P.rollhold
    dphi = math.radians(10.0) - 0.0  # phi_ref - 0; y_trim's phi enters through R
    phi_ref = g.y_trim[5] + dphi
    u = _u(mode=1, phi_ref=phi_ref)
    off = dataclasses.replace(P, rollhold_feedforward=False, transfer_time=0.0)
    on = dataclasses.replace(P, transfer_time=0.0)
    r = np.zeros(g.F.shape[1])
    r[5] = dphi
    assert np.allclose(law.step(0.0, initial(off), u, off)[:3],
                       np.clip(g.u_trim - g.F @ r, g.u_min, g.u_max), rtol=1e-12, atol=1e-15)
    dy = -g.ff_y * dphi
    dy[6] = 0.0
    assert np.allclose(law.step(0.0, initial(on), u, on)[:3],
                       np.clip(g.u_trim + g.ff_u * dphi + g.F @ dy, g.u_min, g.u_max),
                       rtol=1e-12, atol=1e-15)


def test_every_switch_off_is_the_memoryless_law_bit_for_bit():
    """Shaping, transfer, range scaling and the roll-hold feed-forward off: the stateful law
    is `command` (the paper's eq. igclaw) at every sample, to the last bit."""
    rng = np.random.default_rng(7)
    x = initial(PAPER)
    for k in range(300):
        u = _u(mode=int(rng.integers(0, 2)), d=float(rng.normal(0, 8)),
               r=float(rng.uniform(5, 300)), h=20.0 + float(rng.normal(0, 3)),
               h_ref=float(rng.choice([20.0, 30.0])), phi_ref=float(rng.normal(0, 0.2)),
               dphi=float(rng.normal(0, 0.1)), wp=int(rng.integers(0, 4)))
        x = law.step(0.02 * k, x, u, PAPER)
        assert list(x[:3]) == command(u, PAPER).tolist()


def test_switches_are_fmu_parameters_checked_as_booleans():
    values = STEPPER.parameter_values({"range_scaling": False, "rollhold_feedforward": False})
    cfg = STEPPER.configure(values)
    assert cfg.law.range_scaling is False and cfg.law.rollhold_feedforward is False
    assert math.isnan(cfg.law.scaling_range)
    assert STEPPER.configure(STEPPER.parameter_values({})).law.scaling_range == P.reference_range
    with pytest.raises(ParameterError, match="'range_scaling' must be true or false"):
        STEPPER.configure(dict(values, range_scaling=1.0))
