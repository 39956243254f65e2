"""The native IgcController against its reference, the Python law (igc.law) and
the pythonfmu IgcController: bit for bit.

The law (igc.law: stateful, `step` around `_raw`) is IEEE double arithmetic on
Python floats with every sum in the order written (F (Y - Y_trim) summed column by column
from zero), the C's order; the C is built without contraction (-ffp-contract=off). So the
native controller, the Python stepper and the pythonfmu FMU agree bit for bit, and so do
whole missions flown by the three native FMUs and by the three pythonfmu ones.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import test_conformance as tc
from native_support import (
    PAPER_MISSIONS,
    REPO,
    SUITE_MISSIONS,
    max_difference,
    mission_fmus,
    native_fixture,
    native_fmu,
    pythonfmu_run,
    run_mission,
    stepper_trajectory,
)

pytestmark = pytest.mark.integration

ctl = native_fixture("IgcController")


def _python_trajectory(steps: int, drive: dict, dt: float = tc.STEP, start=None,
                       states: list | None = None) -> list[list[float]]:
    return stepper_trajectory("igc", steps, drive, dt, start, states)


def test_law_is_the_python_law_bit_for_bit(ctl):
    drive = tc.DRIVES["IgcController"]  # perturbed trim, mode switching
    ref = _python_trajectory(500, drive)
    got = tc.trajectory(ctl, "IgcController", 500)
    assert got == ref
    modes = {round(0.5 + 0.6 * math.sin(3.0 * k * tc.STEP)) for k in range(500)}
    assert modes == {0, 1}  # both gains were flown


# A drive of every input of the stateful law: the range falls from 150 m through r0 = 40 m,
# the airspeed varies, the waypoint index steps, h_ref ramps and wiggles (rate limit,
# error clip, climb feed-forward), the mode switches (transfers) with a constant roll
# reference; "phi_ref_wiggle" moves the roll reference every sample instead.
FLIGHT = dict(tc.DRIVES["IgcController"], **{
    "miss_distance": [5.0, -1.0, 0.0, 0.0], "range": [150.0, -14.0, 5.0, 1.3],
    "airspeed": [8.0, 0.0, 0.5, 0.9], "waypoint_index": [0.0, 0.35, 0.0, 0.0],
    "h_ref": [20.0, 1.5, 4.0, 0.3], "mode": [0.5, 0.0, 0.6, 1.1]})
LAW_CASES = {
    "flight": (FLIGHT, {}, tc.STEP),
    "flight_no_transfer": (FLIGHT, {"transfer_time": 0.0}, tc.STEP),
    "flight_no_shaping": (FLIGHT, {"climb_rate_max": 0.0, "h_error_max": 0.0}, tc.STEP),
    "flight_slow_shaping": (FLIGHT, {"climb_rate_max": 0.4, "h_error_max": 1.5,
                                     "transfer_time": 2.5}, tc.STEP),
    "flight_two_samples_a_step": (FLIGHT, {}, 2 * tc.STEP),
    "phi_ref_wiggle": (dict(FLIGHT, phi_ref=[0.0, 0.0, 0.2, 1.0]), {}, tc.STEP),
    # the paper's forms (issue 21): d unscaled, phi_ref on phi alone, and the pure law
    "flight_paper_switches": (dict(FLIGHT, phi_ref=[0.0, 0.0, 0.2, 1.0]),
                              {"range_scaling": False, "rollhold_feedforward": False},
                              tc.STEP),
    "flight_paper_pure": (FLIGHT, {"range_scaling": False, "rollhold_feedforward": False,
                                   "climb_rate_max": 0.0, "h_error_max": 0.0,
                                   "transfer_time": 0.0}, tc.STEP),
}


@pytest.mark.parametrize("case", sorted(LAW_CASES))
def test_stateful_law_is_the_python_law_and_the_pythonfmus_bit_for_bit(
        ctl, built_fmus, case, monkeypatch):
    """Every input and option of the stateful law (igc.law.step): bit for bit the
    Python stepper and the pythonfmu controller."""
    from mavigc.components.igc.law import LawState as S

    drive, start, dt = LAW_CASES[case]
    steps = 500 if dt == tc.STEP else 250
    states: list = []
    ref = _python_trajectory(steps, drive, dt, start, states)
    monkeypatch.setitem(tc.DRIVES, "IgcController", drive)
    got = tc.trajectory(ctl, "IgcController", steps, start, dt=dt)
    tc.assert_rows_equal(ref, got, f"controller {case}")
    py = tc.trajectory(built_fmus("IgcController"), "IgcController", steps, start, dt=dt)
    tc.assert_rows_equal(py, got, f"pythonfmu controller {case}")
    x = np.array(states)
    t_switch = x[:, S.T_SWITCH]
    transfers = len(set(t_switch[np.isfinite(t_switch)].tolist()))
    print(f"{case}: {transfers} transfers, |h_rate| max {np.abs(x[:, S.H_RATE]).max():.3g} "
          "m/s")
    if start.get("transfer_time", 1.0) > 0.0:
        assert transfers >= 5, transfers  # mode and waypoint changes (phi_ref: every one)
    else:
        assert transfers == 0
    if start.get("climb_rate_max", 1.0) > 0.0:
        assert 0.0 < np.abs(x[:, S.H_RATE]).max() <= start.get("climb_rate_max", 1.0) + 1e-12
    assert set(x[:, S.LAST_WP].tolist()) >= {0.0, 1.0, 2.0, 3.0}


@pytest.mark.parametrize("start", [{"climb_rate_max": -1.0}, {"h_error_max": -1e-300},
                                   {"transfer_time": -0.5}, {"climb_rate_max": -0.0}],
                         ids=lambda s: repr(s)[:40])
def test_law_options_are_checked_with_pythons_messages(ctl, start):
    from mavigc.components.igc.stepper import STEPPER

    try:
        STEPPER.configure(STEPPER.parameter_values(start))
        want = None
    except Exception as exc:  # noqa: BLE001 - the message is what is compared
        want = (f"IgcController 'c' fmi2ExitInitializationMode failed: "
                f"{type(exc).__name__}: {exc}")
    if want is None:  # -0.0 >= 0: accepted by both
        f = tc.Fmu(ctl)
        try:
            tc.Instance(f, "c", start, None).close()
        finally:
            f.close()
        return
    assert _init_error(ctl, start) == want


def test_fmu_state_carries_the_law_state_through_a_transfer(ctl):
    """getFMUstate inside a transfer and a climb, serialised into a fresh instance: the
    same commands as the original instance (the 12 LawState slots travel)."""
    f = tc.Fmu(ctl)
    try:
        a = tc.Instance(f, "a", None, FLIGHT)
        k1, k2 = 37, 120  # t = 0.74 s: after the first mode switches, the ramp climbing
        for k in range(k1):
            a.step(k * tc.STEP, tc.STEP)
        blob = a.slave.serializeFMUstate(a.slave.getFMUstate())
        first = []
        for k in range(k1, k2):
            a.step(k * tc.STEP, tc.STEP)
            first.append(a.outputs())
        b = tc.Instance(f, "b", None, FLIGHT)
        b.slave.setFMUstate(b.slave.deSerializeFMUstate(blob))
        again = []
        for k in range(k1, k2):
            b.step(k * tc.STEP, tc.STEP)
            again.append(b.outputs())
        tc.assert_rows_equal(first, again, "controller after deSerializeFMUstate")
        fresh = tc.Instance(f, "c", None, dict(FLIGHT, h_ref=[20.0, 0.0, 0.0, 0.0]))
        other = []
        for k in range(k2):  # another past (no climb), the same inputs from k1 on
            fresh.drive = FLIGHT if k >= k1 else fresh.drive
            fresh.step(k * tc.STEP, tc.STEP)
            if k >= k1:
                other.append(fresh.outputs())
        assert other != first  # the state, not only the inputs, makes the commands
    finally:
        f.close()


def test_outputs_are_the_pythonfmu_controllers_bit_for_bit(ctl, built_fmus):
    ref = tc.trajectory(built_fmus("IgcController"), "IgcController", 500)
    got = tc.trajectory(ctl, "IgcController", 500)
    tc.assert_rows_equal(ref, got, "native vs pythonfmu controller, 500 steps")


@pytest.mark.parametrize("scenario", PAPER_MISSIONS + SUITE_MISSIONS)
def test_missions_all_native(built_fmus, scenario):
    """All three native FMUs through our master, on the paper's missions and the mission
    suite (scenarios/suite): bit for bit the in-process loop (mission.run.run_direct, the
    Python steppers: the same arithmetic) and the three pythonfmu FMUs, every signal."""
    from mavigc.mission.run import run_direct

    path = REPO / "scenarios" / f"{scenario}.toml"
    nat = mission_fmus(native_fmu)
    _py, ref = pythonfmu_run(scenario, built_fmus)
    got = run_mission(path, nat)
    direct = run_direct(path).result
    assert got.status == ref.status == direct.status == "complete", (got.reason, ref.reason)
    assert max_difference(got, direct) == 0.0
    assert max_difference(got, ref) == 0.0
    print(f"{scenario}: native = pythonfmu = in-process over {got.data.shape[0]} rows x "
          f"{got.data.shape[1]} signals")


def _init_error(ctl: Path, start: dict) -> str:
    f = tc.Fmu(ctl)
    try:
        inst = tc.Instance(f, "c", start, None, init=False)
        with pytest.raises(tc.FMICallException) as info:
            inst.initialize()
        assert info.value.status == 3
    finally:
        f.close()
    (line,) = [m[2] for m in inst.messages if m[0] == 3]
    return line


@pytest.mark.parametrize("name", ["gain_file", "rollhold_gain_file"])
def test_another_gain_file_is_refused_with_a_message(ctl, name):
    line = _init_error(ctl, {name: "/tmp/other_gain.json"})
    assert line == (f"IgcController 'c' fmi2ExitInitializationMode failed: ParameterError: "
                    f"parameter '{name}' = '/tmp/other_gain.json': the native IgcController "
                    "flies the gains compiled into it (the packaged igc_gain.json and "
                    "rollhold_gain.json); for another gain file use the pythonfmu "
                    "IgcController")


def test_a_mode_that_is_neither_igc_nor_roll_hold_fails_the_step(ctl):
    f = tc.Fmu(ctl)
    try:
        inst = tc.Instance(f, "m", None, None)
        inst.set("mode", 2)
        with pytest.raises(tc.FMICallException) as info:
            inst.slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=tc.STEP)
        assert info.value.status == 3
        (line,) = [m[2] for m in inst.messages if m[0] == 3]
        assert line == ("IgcController 'm' fmi2DoStep(t=0.0 s, dt=0.02 s) failed: ModeError: "
                        "input 'mode' must be 0 (IGC) or 1 (roll-hold), got 2")
    finally:
        f.close()


def test_fixed_step_rules(ctl):
    """canHandleVariableCommunicationStepSize = false: a whole number of 0.02 s periods,
    constant over the run (mavigc.fmi.base's rule, fmi2Error here)."""
    from fmikit_toys.host import hosted
    from test_native_guard import ERROR, OK, Case, ready, refusal

    with hosted(ctl) as host:
        a, b = Case(host, "a"), Case(host, "b")
        ready(a.fmu)
        ready(b.fmu)
        st, msgs = a.run(a.fmu.doStep, currentCommunicationPoint=0.0,
                         communicationStepSize=0.03)
        assert st == ERROR
        refusal(msgs, "whole number of the component's 0.02 s period")
        for k in range(3):
            assert b.run(b.fmu.doStep, currentCommunicationPoint=k * 0.04,
                         communicationStepSize=0.04)[0] == OK
        st, msgs = b.run(b.fmu.doStep, currentCommunicationPoint=0.12,
                         communicationStepSize=0.02)
        assert st == ERROR
        refusal(msgs, "must stay 0.04 s")
        c = Case(host, "c")
        st, msgs = c.run(c.fmu.setReal, [c.vr("sample_period")], [0.04])
        assert st == ERROR
        refusal(msgs, "'sample_period'", "a constant", "can never be set")


# The inputs of the rectangle mission's controller sample at t = 68.06 s in a steady wind
# (wind_north, wind_east below): y_d = d (r0 / r_a)^2 with r0 / r_a = 40 / 102.2179...,
# whose square is one ulp apart as CPython's ** (the C library's pow) and as x * x (what
# GCC and Clang fold pow(x, 2.0) into, even without fast-math).
WIND = {"plant.parameters.wind_north": -0.12358866539273623,
        "plant.parameters.wind_east": -0.7592235181637504}
WIND_TICK = {"q": -0.0026349798136766278, "theta": 0.2314936685302004,
             "h": 19.94104843297848, "p": -0.0069915692459894315, "r": 0.018487109483107295,
             "phi": -0.0202187654997362, "miss_distance": -39.74605998834615,
             "phi_ref": 0.0, "h_ref": 20.0, "mode": 0, "range": 102.21797116016499,
             "airspeed": 8.006648575611733, "waypoint_index": 5}


@pytest.mark.parametrize("transfer_time", [0.0, 1.0])
def test_range_scaling_squares_with_the_c_librarys_pow(ctl, monkeypatch, transfer_time):
    """y_d = d (r0 / max(r_a, r0)) ** 2: the C squares with the library's pow, as CPython's
    float ** does, not with the x * x a compiler substitutes for pow(x, 2.0) (one ulp
    apart here: the rectangle mission in the wind WIND flew a different rudder command
    at t = 68.08 s native than in process)."""
    from mavigc.components.igc.law import scaled_miss_distance

    q = 40.0 / WIND_TICK["range"]
    assert math.pow(q, 2.0) != q * q  # the inputs still tell the two apart
    assert scaled_miss_distance(WIND_TICK["miss_distance"], WIND_TICK["range"], 40.0) \
        != WIND_TICK["miss_distance"] * (q * q)
    drive = {name: [float(v), 0.0, 0.0, 0.0] for name, v in WIND_TICK.items()}
    start = {"transfer_time": transfer_time}
    ref = _python_trajectory(20, drive, start=start)
    monkeypatch.setitem(tc.DRIVES, "IgcController", drive)
    got = tc.trajectory(ctl, "IgcController", 20, start)
    tc.assert_rows_equal(ref, got, "controller on the wind case's inputs")


def test_rectangle_in_a_steady_wind_native_is_in_process_bit_for_bit():
    """The wind case that found the pow(x, 2.0) substitution (WIND), flown to just past its
    first difference (t = 68.08 s): all three native FMUs = mission.run.run_direct, every
    signal."""
    import tomllib

    from mavigc.mission.campaign.spec import set_key
    from mavigc.mission.run import run_direct
    from mavigc.mission.scenario import load_scenario

    path = REPO / "scenarios" / "rectangle.toml"
    case = dict(WIND, duration=68.2)
    got = run_mission(path, mission_fmus(native_fmu), **case)
    doc = tomllib.loads(path.read_text(encoding="utf-8"))
    for key, value in case.items():
        set_key(doc, key, value)
    direct = run_direct(load_scenario(path, data=doc, check_fmus=False)).result
    assert got.data.shape == direct.data.shape and got.time[-1] >= 68.08, got.time[-1]
    assert max_difference(got, direct) == 0.0
