"""The baseline's design (components/baseline/design.py), its linear model and its
margins.

References: the law itself (baseline.law.step, differentiated numerically: the linear
model the design and the margins use must be the law that flies); the plant's nonlinear
moments (plant.dynamics.forces_moments) for the thrust-to-elevator mix; Beard and McLain
ch. 6 (successive loop closure: each loop's crossover at its target, the outer loops
slower); Seiler, Packard, Gahinet (IEEE CSM 2020) for the disk margins, computed by the
IGC's igc.margins; the floors below are the figures of README "Measured" with a
margin of about 5 % (a redesign that loses more fails here).
"""

from __future__ import annotations

import math
from dataclasses import asdict, replace

import numpy as np
import pytest

from mavigc.components.baseline.design import DT, design, law_file_text
from mavigc.components.baseline.interface import DECLARATION
from mavigc.components.baseline.law import LawState, make_law, step
from mavigc.components.baseline.linear import MEAS, N_PLANT, linear_law, plant_loop
from mavigc.components.baseline.params import (
    SAMPLE_PERIOD,
    load_design_spec,
    load_params,
    packaged_path,
)

P = load_params()


@pytest.fixture(scope="module")
def designed():
    spec, sources = load_design_spec()
    return design(spec, sources)


def test_the_design_writes_the_packaged_law_file_bit_for_bit(designed):
    """python -m mavigc.components.baseline.design reproduces data/baseline.toml byte for
    byte (the same spec, the same plant, the same code), and the file loads as the law's
    parameters."""
    assert law_file_text(designed) == packaged_path("baseline.toml").read_text()
    assert asdict(P) == designed.values


def test_every_gain_is_positive_and_the_loops_are_separated(designed):
    """The law's signs are the physical ones (README "Law"): every designed gain > 0
    except the pitch damper, which the root locus leaves at 0 (no rate gain through the
    48.7 rad/s servo adds short-period damping); crossovers inner to outer."""
    for k in ("k_yaw", "k_theta", "k_phi", "k_phi_i", "k_speed", "k_speed_i", "k_energy",
              "k_energy_i", "k_mix"):
        assert getattr(P, k) > 0.0, k
    s = designed.steps
    assert s["pitch_damper"]["k_q"] == 0.0 and s["pitch_damper"]["zeta"] < 0.3
    assert s["yaw_damper"]["zeta"] == pytest.approx(0.4, abs=1e-9)
    w = [s[n]["crossover_rad_s"] for n in ("pitch_loop", "speed_loop", "energy_loop")]
    assert w[0] / w[1] == pytest.approx(4.0) and w[1] / w[2] == pytest.approx(3.0)
    assert 2 * math.pi / P.l1_period == pytest.approx(s["bank_loop"]["crossover_rad_s"] / 4)
    for n in ("pitch_loop", "bank_loop", "speed_loop", "energy_loop"):
        assert 45.0 < s[n]["phase_margin_deg"] < 120.0, n
    assert s["energy_loop"]["unstable_poles"] == 0 and s["l1_closed"]["radius"] < 1.0


def test_the_mix_cancels_the_pitching_moment_of_thrust():
    """k_mix = -(dM/dT) / (dM/d elevator) of the nonlinear plant at the trim (central
    differences of plant.dynamics.forces_moments), to 1e-6."""
    from mavigc.components.plant.dynamics import forces_moments
    from mavigc.components.plant.params import load_params as plant_params
    from mavigc.components.plant.trim import trim

    p = plant_params()
    t = trim(p, 8.0, 0.0, 0.0)

    def m(de, th):
        return forces_moments(t.airspeed, t.alpha, t.beta, t.p, t.q, t.r, de, t.rudder, th,
                              p)[4]
    h = 1e-6
    dm_dt = (m(t.elevator, t.thrust + h) - m(t.elevator, t.thrust - h)) / (2 * h)
    dm_de = (m(t.elevator + h, t.thrust) - m(t.elevator - h, t.thrust)) / (2 * h)
    assert P.k_mix == pytest.approx(-dm_dt / dm_de, rel=1e-6)


_TO_MEAS = {"q": "q", "theta": "theta", "h": "h", "r": "r", "phi": "phi",
            "airspeed": "va"}


@pytest.mark.parametrize("guidance", ["l1", "pn"])
def test_the_linear_law_is_the_stepper_linearised(guidance):
    """Every row of baseline.linear.linear_law (u and the controller's next state over the
    measurements and the controller state) equals central differences of baseline.law.step
    at the trim: abs 2e-8 (the step 1e-6 on a law that is linear there up to the trig)."""
    loop = plant_loop(guidance, P.airspeed, DT)
    fake = replace(loop, C=np.eye(len(MEAS), N_PLANT))  # plant slot i = measurement i
    lin = linear_law(fake, asdict(P))
    law = make_law(P, guidance, SAMPLE_PERIOD)
    meas = dict(_TO_MEAS, **({"cross_track": "g1", "track_angle_error": "g2"}
                             if guidance == "l1" else {"miss_distance": "g1"}))
    u0 = DECLARATION.Inputs()._asdict()
    u0.update(h=20.0, h_ref=20.0, range=P.reference_range, gps_v_north=P.airspeed)
    x0 = list(make_x0(law))
    ctl = (LawState.INT_PHI, LawState.INT_SPEED, LawState.INT_ENERGY, LawState.ELEVATOR_LPF)
    outs = (LawState.ELEVATOR, LawState.RUDDER, LawState.THRUST) + ctl
    trim = (P.elevator_trim, P.rudder_trim, P.thrust_trim, 0.0, 0.0, 0.0, 0.0)
    rows = np.vstack([lin.Ku, lin.Zx])
    h = 1e-6
    for name, col in meas.items():
        d = []
        for sgn in (1.0, -1.0):
            u = dict(u0)
            u[name] += sgn * h
            d.append(np.array(step(0.0, tuple(x0), DECLARATION.Inputs(**u), law))[list(outs)])
        fd = (d[0] - d[1]) / (2 * h)
        assert np.allclose(fd, rows[:, MEAS.index(col)], atol=2e-8, rtol=0), name
    for i, slot in enumerate(ctl):
        d = []
        for sgn in (1.0, -1.0):
            x = list(x0)
            x[slot] += sgn * h
            d.append(np.array(step(0.0, tuple(x), DECLARATION.Inputs(**u0), law))[list(outs)])
        assert np.allclose((d[0] - d[1]) / (2 * h), rows[:, N_PLANT + i], atol=2e-8), slot
    y = np.array(step(0.0, tuple(x0), DECLARATION.Inputs(**u0), law))[list(outs)]
    assert np.allclose(y, trim, atol=1e-15)


def make_x0(law):
    """The law's state in steady flight at the trim: shaped reference at h_ref, the last
    bank command the trim bank (so the rate limit is inactive), nothing integrated."""
    from mavigc.components.baseline.law import initial

    x = list(initial(law))
    x[LawState.H_CMD], x[LawState.PHI_CMD] = 20.0, P.phi_trim
    return x


#: floors of the margins at the plant input, level flight at 8 m/s (README "Measured"
#: minus about 5 %): per channel gain [dB], all at once [dB], delay margin [samples]
FLOORS = {"open": {"elevator": 5.45, "rudder": 8.15, "thrust": 16.6, "all": 4.8,
                   "delay": 2.7},
          "l1": {"elevator": 5.45, "rudder": 8.15, "thrust": 16.6, "all": 4.75, "delay": 2.7},
          "pn": {"elevator": 5.45, "rudder": 8.15, "thrust": 16.6, "all": 4.75, "delay": 2.7}}


@pytest.mark.parametrize("guidance", sorted(FLOORS))
def test_margins_at_the_plant_input_stay_above_their_floors(guidance):
    """Disk margins loop-at-a-time and all at once, and the delay margin, of the loop as
    deployed (igc.margins, the IGC's machinery), level flight; the loop stays stable
    with 1 and 2 extra samples of delay."""
    from mavigc.components.baseline.report import loop_report

    r = loop_report(P, guidance)
    f = FLOORS[guidance]
    for ch in ("elevator", "rudder", "thrust", "all"):
        assert r["margins"][ch]["gain_db"] > f[ch], (ch, r["margins"][ch])
        assert r["margins"][ch]["phase_deg"] > (30.0 if ch != "all" else 25.0), ch
    assert r["delay_samples"] > f["delay"]
    assert max(r["spectral_radius_delay"]) < 1.0
