"""Gain files, the sampled law (eq. igclaw, saturation of paper sec. V) and the controller FMU.

The packaged gains (data/igc_gain.json, rollhold_gain.json: eight outputs) are flown by the
stateful law `initial`/`step`; `command` is the paper's memoryless law it extends (here).
The stateful law's own tests are in tests/test_controller_flight_law.py."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mavigc.components.igc.gains import GainFileError, default_gain_path, load_gain_file
from mavigc.components.igc.law import (
    LawInput,
    command,
    initial,
    load_law_params,
    output,
    step,
)

PACKAGED = default_gain_path("igc")
ROLLHOLD = default_gain_path("rollhold")


def _params():
    """The packaged pair (what the controller FMU loads by default)."""
    return load_law_params()


def _u(**kw):
    u = np.zeros(len(LawInput))
    u[LawInput.H] = u[LawInput.H_REF] = 20.0
    u[LawInput.AIRSPEED] = load_gain_file(PACKAGED).y_trim[7]
    u[LawInput.RANGE] = 100.0
    for k, v in kw.items():
        u[LawInput[k.upper()]] = v
    return u


def test_packaged_gains_meet_the_closed_loop_targets():
    """Packaged (robust) gains, recomputed from F and today's plant (not the file's record):
    3x8, stable; at the paper's trim and in level flight short-period and Dutch-roll
    damping >= 0.4 (paper Table igcclose1: 0.404, 0.429), spiral, altitude and guidance in
    the LHP; disk margins at the plant input +-6 dB/+-35 deg per channel and +-3 dB/+-18 deg
    all at once, delay margin >= 2 samples (issue 10's targets); gamma >= its sweep."""
    from mavigc.components.igc.report import closed_loop_modes_at, margins_report

    g = load_gain_file(PACKAGED)
    assert g.F.shape == (3, 8) and g.doc["outputs"][-1] == "va"
    assert g.doc["gamma_sweep"] <= g.doc["gamma"] * 1.001
    for point in ((8.0, 0.8, 1.0), (8.0, 0.0, 0.0)):
        rep = closed_loop_modes_at(PACKAGED, None, *point)
        assert rep["spectral_radius"] < 1
        assert rep["short_period"]["zeta"] >= 0.4 and rep["dutch_roll"]["zeta"] >= 0.4
        for k in ("spiral", "altitude", "roll_subsidence"):  # own poles, or coupled into
            v = rep[k]                                       # another label's mode
            assert (v.get("coupled") and not v["poles"]) or all(p[0] < 0 for p in v["poles"])
        assert sum(bool(rep[k]["poles"]) for k in ("spiral", "roll_subsidence")) >= 1
        g = rep["guidance"]  # the x1 mode: a real pole, or a pair coupled with the phugoid
        assert g["pole"] < 0 and (not g.get("coupled") or g["zeta"] >= 0.3)
    for path in (PACKAGED, ROLLHOLD):
        mg = margins_report(path)
        for point in ("level", "design"):
            for ch in ("elevator", "rudder", "thrust"):
                assert mg[point][ch]["gain_db"] >= 6.0 and mg[point][ch]["phase_deg"] >= 35.0
            assert mg[point]["all"]["gain_db"] >= 3.0 and mg[point]["all"]["phase_deg"] >= 18.0
            assert mg[point]["delay_samples"] >= 2.0
    assert load_gain_file(ROLLHOLD).spectral_radius < 1


def _write(tmp_path, mutate):
    doc = json.loads(PACKAGED.read_text())
    mutate(doc)
    p = tmp_path / "bad_gain.json"
    p.write_text(json.dumps(doc))
    return p


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d.__setitem__("F", d["F"][:2]), "shape"),
    (lambda d: d["F"][0].__setitem__(0, float("nan")), "non-finite"),
    (lambda d: d.__setitem__("F", (np.zeros((3, 8))).tolist()), "does not stabilise"),
    (lambda d: d.__setitem__("outputs", d["outputs"][:7]), "shape"),
    (lambda d: d.__setitem__("reference_range", -1.0), "reference_range"),
    (lambda d: d.pop("trim"), "trim"),
    (lambda d: d.__setitem__("format", "x"), "format"),
])
def test_bad_gain_files_fail_naming_file_and_problem(tmp_path, mutate, message):
    p = _write(tmp_path, mutate)
    with pytest.raises(GainFileError) as exc:
        load_gain_file(p)
    assert str(p) in str(exc.value) and message in str(exc.value)


def test_law_trim_reference_saturation_and_modes():
    """U = U_trim + F (Y - Y_trim - R) (eq. igclaw), clipped to [-35, 15] deg, [-25, 25] deg,
    [0, 0.45] N; roll-hold uses phi - phi_ref and ignores d."""
    P = _params()
    g = P.igc
    y = g.y_trim.copy()
    u = _u(q=y[0], theta=y[1], p=y[3], r=y[4], phi=y[5])
    assert np.allclose(command(u, P), np.clip(g.u_trim, g.u_min, g.u_max))
    u2 = u.copy()
    u2[LawInput.MISS_DISTANCE] = 2.0
    assert np.allclose(command(u2, P) - command(u, P), g.F[:, 6] * 2.0, atol=1e-12)
    u3 = u.copy()
    u3[LawInput.H_REF] = 21.0  # reference 1 m above: same as flying 1 m low
    assert np.allclose(command(u3, P) - command(u, P), -g.F[:, 2], atol=1e-12)
    big = u.copy()
    big[LawInput.MISS_DISTANCE] = 1e6
    c = command(big, P)
    assert np.all(c >= g.u_min - 1e-15) and np.all(c <= g.u_max + 1e-15)
    assert np.allclose(g.u_min, [np.deg2rad(-35), np.deg2rad(-25), 0.0])
    assert np.allclose(g.u_max, [np.deg2rad(15), np.deg2rad(25), 0.45])
    rh = P.rollhold
    phi_ref = 0.1
    dphi = phi_ref - rh.y_trim[5]
    ys = rh.y_trim + rh.ff_y * dphi  # the linear steady banked turn at phi_ref
    ur = _u(q=ys[0], theta=ys[1], p=ys[3], r=ys[4], phi=ys[5], mode=1, phi_ref=phi_ref,
            miss_distance=50.0)
    assert ys[5] == pytest.approx(phi_ref)
    assert np.allclose(command(ur, P), np.clip(rh.u_trim + rh.ff_u * dphi, rh.u_min, rh.u_max))
    assert rh.ff_y[4] > 0  # a right bank is a right (positive r) turn
    x1 = step(0.0, initial(P), u2, P)
    assert np.array_equal(output(0.01, x1, u, P), x1[:3])  # held between samples


@pytest.mark.parametrize("path", [PACKAGED])  # the roll-hold gain has no d column
def test_miss_distance_to_the_right_banks_right(path):
    """Sign check on the linear closed loop at the operating point: d > 0 (waypoint to the
    right, supervisor convention) makes the aircraft bank and turn right (phi, r > 0)."""
    g = load_gain_file(path)
    dm = g.doc["design_model"]
    Acl = np.asarray(dm["Ad"]) + np.asarray(dm["Bd"]) @ g.F @ np.asarray(dm["C"])
    x = np.zeros(15)
    x[9] = 1.0
    phis = []
    for _ in range(100):
        x = Acl @ x
        phis.append(x[8])
    assert np.mean(phis[:50]) > 0


def test_fmu_class_steps_and_fails_on_bad_gain(tmp_path):
    """IgcControllerSlave: command at do_step(t_k) from the inputs at t_k, held; a bad gain
    file fails initialisation with the file name in the message."""
    from mavigc.components.igc.fmu import IgcControllerSlave

    s = IgcControllerSlave(instance_name="c", resources=str(tmp_path), visible=False)
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    s.exit_initialization_mode()
    P = _params()
    s.miss_distance = 3.0
    assert s.do_step(0.0, 0.02)
    u = _u(miss_distance=3.0)
    u[LawInput.RANGE] = s.range  # the input's start value
    u[LawInput.AIRSPEED] = s.airspeed
    assert np.allclose([s.elevator_cmd, s.rudder_cmd, s.thrust_cmd],
                       step(0.0, initial(P), u, P)[:3])
    bad = _write(tmp_path, lambda d: d["F"][1].__setitem__(2, float("inf")))
    s2 = IgcControllerSlave(instance_name="c2", resources=str(tmp_path), visible=False)
    s2.gain_file = str(bad)
    with pytest.raises(GainFileError, match="bad_gain.json"):
        s2.exit_initialization()


def test_fmu_runtime_imports_only_numpy():
    """Mission memory target: the FMU class never imports cvxpy or scipy.optimize."""
    code = (
        "import sys\n"
        "from mavigc.components.igc.fmu import IgcControllerSlave\n"
        "s = IgcControllerSlave(instance_name='c', resources='.', visible=False)\n"
        "s.setup_experiment(0.0); s.enter_initialization_mode(); s.exit_initialization_mode()\n"
        "s.do_step(0.0, 0.02)\n"
        "bad = [m for m in ('cvxpy', 'scipy.optimize', 'control') if m in sys.modules]\n"
        "print(bad)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=Path(__file__).parent, check=True)
    assert out.stdout.strip() == "[]"


def test_invalid_mode_is_rejected_not_flown_as_igc():
    """The mode input is 0 (IGC) or 1 (roll-hold); anything else is a wiring error that must
    surface (it used to be flown silently as IGC)."""
    from mavigc.components.igc.law import ModeError

    params = _params()
    u = np.zeros(len(LawInput))
    u[LawInput.H_REF] = 20.0
    for bad in (2.0, -1.0, 0.5):
        u[LawInput.MODE] = bad
        with pytest.raises(ModeError, match="input 'mode' must be 0"):
            command(u, params)
    u[LawInput.MODE] = 1.0
    assert np.all(np.isfinite(command(u, params)))
