"""The IGC model and design on the real plant model (plant.trim + plant.linearize)."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from mavigc.components.igc.designer import PAPER_FD, paper_fd_verdict
from mavigc.components.igc.gains import load_gain_file
from mavigc.components.igc.plantmodel import design_model
from mavigc.components.igc.report import igc_open_loop_modes


def test_open_loop_igc_modes_beside_the_paper():
    """Paper Table igcopen1 (8 m/s, 0.8 rad/s, 1 m/s): short period 35.6 rad/s / 0.285,
    phugoid 1.15 / 0.219, spiral unstable, servos 48.7 / 0.742, poles of h, x1, x2 at 0."""
    m = igc_open_loop_modes()
    assert m["short_period"]["wn"] == pytest.approx(35.6, rel=0.05)
    assert m["short_period"]["zeta"] == pytest.approx(0.285, abs=0.03)
    assert m["phugoid"]["wn"] == pytest.approx(1.15, rel=0.1)
    assert m["spiral"]["pole"] > 0
    assert m["altitude"]["pole"] == pytest.approx(0.0, abs=1e-6)
    assert m["elevator_servo"]["wn"] == pytest.approx(48.65, abs=0.05)
    assert m["rudder_servo"]["zeta"] == pytest.approx(0.742, abs=1e-3)


def test_paper_published_gain_does_not_stabilise_our_model():
    """The paper's F_d (eqs. kgain2D1-2) on our IGC model: spectral radius > 1 (reported
    verdict; its thrust row asks tens of newtons per radian of a 0.45 N motor)."""
    v = paper_fd_verdict(design_model())
    assert v["as_printed"]["spectral_radius"] > 1.0
    assert abs(PAPER_FD[2, 1]) * np.deg2rad(1.0) > 0.45  # 1 deg of theta saturates thrust


def test_packaged_gain_guidance_loop_stable_at_every_range():
    """Packaged IGC gain on the loop that flies (the kinematic guidance row with the law's
    range scaling, course over ground): stable from 10 m to 3 km, with and without two
    extra samples of delay; the file records PN's k1 = N Va^2 / r0^2 of its d column."""
    from mavigc.components.igc.igc_model import kinematic_guidance, with_airspeed_output
    from mavigc.components.igc.synthesis import delayed_radius

    g = load_gain_file()
    r0 = g.doc["reference_range"]
    assert g.doc["static_guidance"]["k1"] == pytest.approx(3 * 8.0**2 / r0**2)
    op = design_model(None, 8.0, 0.0, 0.0)
    for ra in (10.0, 25.0, 40.0, 80.0, 200.0, 1000.0, 3000.0):
        m = with_airspeed_output(kinematic_guidance(op, ra, r0))
        assert delayed_radius(m, g.F, delay=0) < 1.0
        assert delayed_radius(m, g.F, delay=2) < 1.0


def test_kinematic_row_is_the_nonlinear_course_rate():
    """The guidance row's course rate chi' (igc.igc_model.course_rows) against the
    nonlinear equations: finite differences of psi + crab along the state derivative of
    plant.dynamics, for each state and input perturbation."""
    from mavigc.components.igc.igc_model import XI, course_rows, horizontal_crab
    from mavigc.components.igc.plantmodel import trim_and_model
    from mavigc.components.plant.dynamics import airframe_derivatives
    from mavigc.components.plant.params import load_params
    from mavigc.components.plant.state import S

    m, t = trim_and_model(None, 8.0, 0.3, 0.0)
    p = load_params()
    chi_x, chi_u, _, _ = course_rows(m.A, m.B, m.trim)
    x0 = np.array(t.x, float)

    def chidot(x, de, dr, th):
        d = np.array(airframe_derivatives(list(x), de, dr, th, (0, 0, 0), p) + [0.0] * 4)

        def c(z):
            return z[S.PSI] + horizontal_crab(z[S.U], z[S.V], z[S.W], z[S.PHI], z[S.THETA])
        return (c(x + 1e-6 * d) - c(x - 1e-6 * d)) / 2e-6

    base = chidot(x0, t.elevator, t.rudder, t.thrust)
    slots = {XI.U: S.U, XI.W: S.W, XI.Q: S.Q, XI.THETA: S.THETA, XI.V: S.V, XI.P: S.P,
             XI.R: S.R, XI.PHI: S.PHI}
    for xi, s_ in slots.items():
        x = x0.copy()
        x[s_] += 1e-4
        fd = (chidot(x, t.elevator, t.rudder, t.thrust) - base) / 1e-4
        assert fd == pytest.approx(chi_x[xi], rel=1e-3, abs=1e-5), xi.name
    fd = (chidot(x0, t.elevator, t.rudder + 1e-4, t.thrust) - base) / 1e-4
    assert fd == pytest.approx(chi_x[XI.DR], rel=1e-3)
    fd = (chidot(x0, t.elevator, t.rudder, t.thrust + 1e-4) - base) / 1e-4
    assert fd == pytest.approx(chi_u[2], rel=1e-3)


def test_side_force_row_at_the_trims_alpha():
    """Theorem-I row (kept for the legacy model): the side force is evaluated at the trim's
    alpha, q and elevator, so its v derivative (through the drag's side component) is the
    plant's own Y_v (issue 10: -0.38 at alpha = 0 instead of -0.72 1/s)."""
    from mavigc.components.igc.igc_model import X9, XI
    from mavigc.components.igc.plantmodel import plant_side_accel, trim_and_model
    from mavigc.components.plant.params import load_params

    m, t = trim_and_model(None, 8.0, 0.0, 0.0)
    f = plant_side_accel(load_params(), t.thrust, t.elevator)
    x = m.trim.x9()
    h = 1e-5
    xp, xm = x.copy(), x.copy()
    xp[X9.V] += h
    xm[X9.V] -= h
    yv = (f(xp, t.rudder) - f(xm, t.rudder)) / (2 * h)
    # the v row of the plant's linearisation holds the same side force (minus -r u, g terms)
    assert yv == pytest.approx(m.A[XI.V, XI.V], rel=1e-4)
    assert yv < -0.6


@pytest.mark.slow
def test_design_cli_quick(tmp_path):
    """`mav-igc design --quick --out FILE` writes a loadable, stable pair that passed its
    screen (linear checks + missions under Gauss-Seidel and Jacobi)."""
    from mavigc.mission.designcli import add_arguments_design, run_design

    p = argparse.ArgumentParser()
    add_arguments_design(p)
    out = tmp_path / "g.json"
    args = p.parse_args(["--quick", "--seed", "2", "--out", str(out)])
    assert run_design(args) == 0
    g = load_gain_file(out)
    doc = json.loads(out.read_text())
    assert g.F.shape == (3, 8) and g.spectral_radius < 1
    assert doc["design_trim"]["turn_rate"] == 0.8 and doc["trim"]["turn_rate"] == 0.0
    assert doc["seed"] == 2 and doc["quick"] is True and doc["nav_constant"] == 3.0
    assert doc["acceptance"]["linear"] == "passed"
    assert doc["acceptance"]["missions"]["failures"] == 0
    assert load_gain_file(tmp_path / "rollhold_gain.json", "rollhold").spectral_radius < 1
