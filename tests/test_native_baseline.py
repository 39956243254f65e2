"""The native BaselineController against its reference, the Python law (baseline.law) and
the pythonfmu BaselineController: bit for bit.

The law (baseline.law.step: the separated loops, PN or L1 guidance) is IEEE double
arithmetic on Python floats in the order written, and math.sin / cos / asin / atan, which
are the C library's; the C (src/mavigc/components/baseline/c/baseline_model.c) does the
same operations in the same order, built without contraction (-ffp-contract=off), with
CPython's math.hypot reproduced. So a sample of the native law, the Python law, the
pythonfmu FMU and whole missions (the native FMUs, the pythonfmu FMUs and the in-process
loop) agree on every bit.
"""

from __future__ import annotations

import math
import random
import subprocess
import tomllib
from pathlib import Path

import pytest

import test_conformance as tc
from native_support import (
    HERE,
    REPO,
    compile_probe,
    max_difference,
    native_fixture,
    native_fmu,
    run_mission,
    staged_sources,
    stepper_trajectory,
)

pytestmark = pytest.mark.integration

NAME = "BaselineController"
bl = native_fixture(NAME)


def _hex(x: float) -> str:
    return float(x).hex()  # 'nan', 'inf', '-inf' for the others: strtod reads them


def _unhex(text: str) -> float:
    return math.nan if text.lstrip("-") == "nan" else float.fromhex(text)


def _same(a: float, b: float) -> bool:
    """The same double (bits; every NaN the same)."""
    return (math.isnan(a) and math.isnan(b)) or a.hex() == b.hex()


@pytest.fixture(scope="module")
def probe(tmp_path_factory) -> Path:
    exe = tmp_path_factory.mktemp("bprobe") / "baseline_probe"
    return compile_probe(HERE / "native" / "baseline_probe.c", staged_sources(NAME), exe)


def _lines(exe: Path, mode: str, lines: list[str], tmp_path: Path) -> list[str]:
    f = tmp_path / f"{mode}.txt"
    f.write_text("\n".join(lines) + "\n")
    proc = subprocess.run([str(exe), mode, str(f)], capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.splitlines()


# ------------------------------------------------------------------ one sample of the law
def _sample_cases(l1: bool, n: int, seed: int) -> list[tuple[list, list]]:
    """(state, inputs) of one sample each: near the trim (the linear region) and far from
    it (every clip, saturation and held integral), the first sample (NaN references), the
    range not finite (PN's r0), slow ground and air speeds, the L1 geometry past the
    waypoint and turning past +-pi (the indecision rule), modes other than 0 and 1."""
    from mavigc.components.baseline.interface import DEFAULTS as p
    from mavigc.components.baseline.law import LawInput as In
    from mavigc.components.baseline.law import LawState as S

    rng = random.Random(seed)
    cases = []
    for k in range(n):
        s = rng.choice((0.01, 0.1, 0.3, 1.0, 3.0))  # how far from the trim
        u = rng.uniform
        x = [p.elevator_trim + s * u(-0.3, 0.3), p.rudder_trim + s * u(-0.3, 0.3),
             p.thrust_trim + s * u(-0.1, 0.1), s * u(-2.0, 2.0), s * u(-20.0, 20.0),
             s * u(-100.0, 100.0), s * u(-0.3, 0.3), 20.0 + s * u(-3.0, 3.0),
             p.phi_trim + s * u(-0.3, 0.3),
             rng.choice((0.0, u(-3.3, 3.3), rng.choice((-1, 1)) * u(2.85, 3.3)))]
        if rng.random() < 0.1:  # the bank command of before near its clip
            x[S.PHI_CMD] = p.phi_trim + rng.choice((-1, 1)) * p.phi_max + u(-0.005, 0.005)
        for slot in (S.H_CMD, S.PHI_CMD):
            if rng.random() < 0.1:
                x[slot] = math.nan
        v = [s * u(-1.0, 1.0), p.theta_trim + s * u(-0.2, 0.2), 20.0 + s * u(-3.0, 3.0),
             s * u(-0.5, 0.5), p.phi_trim + s * u(-0.3, 0.3), 8.0 + s * u(-2.0, 2.0),
             8.0 + s * u(-4.0, 4.0), s * u(-4.0, 4.0), s * u(-20.0, 20.0), u(-math.pi, math.pi),
             u(0.0, 250.0), rng.choice((0, 0, 0, 1, 1, 2, -1) if k % 50 == 0 else (0, 1)),
             p.phi_trim + u(-0.4, 0.4), 20.0 + s * u(-5.0, 5.0), s * u(-30.0, 30.0),
             u(-math.pi, math.pi) if rng.random() < 0.5 else s * u(-0.5, 0.5)]
        r = rng.random()
        if r < 0.03:
            v[In.RANGE] = rng.choice((math.nan, math.inf, -math.inf, -5.0))
        elif r < 0.06:
            v[In.GPS_V_NORTH], v[In.GPS_V_EAST] = u(-0.6, 0.6), u(-0.6, 0.6)
        elif r < 0.09:
            v[In.AIRSPEED] = u(0.5, 4.0)
        elif r < 0.1 and l1:  # math.cos(inf): Python raises ValueError
            v[In.RHO], v[In.TRACK_ANGLE_ERROR] = 1.7e308, 1.7e308
        cases.append((x, v))
    return cases


@pytest.mark.parametrize("guidance", ["pn", "l1"])
def test_one_sample_is_the_python_laws_bit_for_bit(probe, tmp_path, guidance):
    """bl_step (called directly) against baseline.law.step on 30000 samples: every slot of
    the next state bit for bit, or the same error (ModeError, ValueError) with the same
    text. Each branch of the law is taken (the counts say how often)."""
    from mavigc.components.baseline.interface import DEFAULTS as p
    from mavigc.components.baseline.interface import SAMPLE_PERIOD
    from mavigc.components.baseline.law import LawInput as In
    from mavigc.components.baseline.law import LawState as S
    from mavigc.components.baseline.law import make_law, step

    law = make_law(p, guidance, SAMPLE_PERIOD)
    cases = _sample_cases(law.l1, 30000, 3 if law.l1 else 4)
    got = _lines(probe, "step", [" ".join([str(int(law.l1)), *map(_hex, x + v)])
                                 for x, v in cases], tmp_path)
    assert len(got) == len(cases)
    counts = dict.fromkeys(("elevator_saturated", "rudder_saturated", "thrust_saturated",
                            "phi_integral_held", "energy_integral_held", "speed_integral_held",
                            "bank_rate_limited", "bank_clipped", "first_sample",
                            "past_waypoint", "indecision", "errors"), 0)
    for (x, v), line in zip(cases, got, strict=True):
        try:
            want = step(0.0, tuple(x), v, law)
        except Exception as exc:  # noqa: BLE001 - the message is what is compared
            assert line == f"err {type(exc).__name__}: {exc}", (x, v, line)
            counts["errors"] += 1
            continue
        word, *values = line.split()
        assert word == "ok", (x, v, line)
        y = [_unhex(t) for t in values]
        bad = [i for i in range(len(S)) if not _same(y[i], want[i])]
        assert not bad, (x, v, [(S(i).name, want[i], y[i]) for i in bad])
        counts["elevator_saturated"] += want[S.ELEVATOR] in (p.elevator_min, p.elevator_max)
        counts["rudder_saturated"] += want[S.RUDDER] in (p.rudder_min, p.rudder_max)
        counts["thrust_saturated"] += want[S.THRUST] in (p.thrust_min, p.thrust_max)
        counts["phi_integral_held"] += want[S.INT_PHI] == x[S.INT_PHI]
        counts["energy_integral_held"] += want[S.INT_ENERGY] == x[S.INT_ENERGY]
        counts["speed_integral_held"] += want[S.INT_SPEED] == x[S.INT_SPEED]
        last = v[In.PHI] if math.isnan(x[S.PHI_CMD]) else x[S.PHI_CMD]
        counts["bank_rate_limited"] += abs(abs(want[S.PHI_CMD] - last)
                                           - p.bank_rate_max * SAMPLE_PERIOD) < 1e-12
        counts["bank_clipped"] += want[S.PHI_CMD] in (p.phi_trim - p.phi_max,
                                                      p.phi_trim + p.phi_max)
        counts["first_sample"] += math.isnan(x[S.H_CMD]) or math.isnan(x[S.PHI_CMD])
        if law.l1:
            counts["past_waypoint"] += want[S.LAST_ETA] == v[In.RHO]
            counts["indecision"] += want[S.LAST_ETA] == x[S.LAST_ETA] != 0.0
    print(guidance, counts)
    for name, n in counts.items():
        if law.l1 or name not in ("past_waypoint", "indecision"):
            assert n >= 50, (name, n)


def test_hypot_is_math_hypot(probe, tmp_path):
    """L1's ground speed, math.hypot(gps_v_north, gps_v_east): CPython's algorithm (the
    C library's hypot differs from it in the last bit), reproduced as the supervisor's."""
    rng = random.Random(11)
    pairs = [(rng.uniform(-15, 15), rng.uniform(-15, 15)) for _ in range(100000)]
    pairs += [(rng.uniform(-1, 1) * 10 ** rng.randint(-300, 300),
               rng.uniform(-1, 1) * 10 ** rng.randint(-300, 300)) for _ in range(20000)]
    pairs += [(0.0, 0.0), (3.0, 4.0), (-0.0, 5.0), (1e308, 1e308), (math.inf, math.nan),
              (math.nan, 1.0), (5e-324, 0.0)]
    got = _lines(probe, "hypot", [f"{a.hex()} {b.hex()}" for a, b in pairs], tmp_path)
    bad = [(a, b) for (a, b), out in zip(pairs, got, strict=True)
           if not _same(_unhex(out), math.hypot(a, b))]
    # CPython's algorithm, reproduced: equal but for subnormal results (< 2.2e-308)
    assert all(abs(math.hypot(a, b)) < 2.2250738585072014e-308 for a, b in bad), bad[:5]
    assert len(bad) < 10


# ------------------------------------------------------------------ the FMU, driven
def _python_trajectory(steps: int, drive: dict, dt: float = tc.STEP, start=None,
                       states: list | None = None) -> list[list[float]]:
    return stepper_trajectory("baseline", steps, drive, dt, start, states)


DRIVE = tc.DRIVES[NAME]  # a perturbed trim, a mode switch, the range through r0, ...
# L1 past the waypoint and turning through +-pi: the track-angle error ramps over 2 pi,
# the along-leg distance to go turns negative
TURNING = dict(DRIVE, track_angle_error=[-3.0, 0.6, 0.3, 2.0], rho=[0.5, 0.3, 1.0, 0.9],
               range=[60.0, 0.0, 40.0, 0.4])
CASES = {
    "pn": (DRIVE, {}, tc.STEP),
    "l1": (DRIVE, {"guidance": "l1"}, tc.STEP),
    "pn_two_samples_a_step": (DRIVE, {}, 2 * tc.STEP),
    "l1_two_samples_a_step": (DRIVE, {"guidance": "l1"}, 2 * tc.STEP),
    "l1_turning": (TURNING, {"guidance": "l1"}, tc.STEP),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_outputs_are_the_python_stepper_and_the_pythonfmu_bit_for_bit(bl, built_fmus, case,
                                                                      monkeypatch):
    from mavigc.components.baseline.law import LawState as S

    drive, start, dt = CASES[case]
    steps = 500 if dt == tc.STEP else 250
    states: list = []
    ref = _python_trajectory(steps, drive, dt, start, states)
    monkeypatch.setitem(tc.DRIVES, NAME, drive)
    got = tc.trajectory(bl, NAME, steps, start, dt=dt)
    tc.assert_rows_equal(ref, got, f"baseline {case}")
    py = tc.trajectory(built_fmus(NAME), NAME, steps, start, dt=dt)
    tc.assert_rows_equal(py, got, f"pythonfmu baseline {case}")
    assert len({tuple(r) for r in got}) > steps // 2  # the commands move
    if case == "l1_turning":  # eta = rho once past the waypoint; |eta| beyond 0.9 pi
        a, b, c, w = drive["rho"]
        ts = [k * dt for k in range(steps)]  # the drive's t (test_conformance.Instance)
        past = sum(x[S.LAST_ETA] == a + b * t + c * math.sin(w * t)
                   for t, x in zip(ts, states, strict=True))
        wide = sum(abs(x[S.LAST_ETA]) > 0.9 * math.pi for x in states)
        print(f"{case}: {past} samples past the waypoint, {wide} with |eta| > 0.9 pi")
        assert past >= 20 and wide >= 20, (past, wide)
    if case == "pn":
        modes = {round(0.5 + 0.6 * math.sin(3.0 * k * tc.STEP)) for k in range(steps)}
        assert modes == {0, 1}  # IGC mode and roll-hold both flown


def test_pn_and_l1_fly_differently(bl):
    pn = tc.trajectory(bl, NAME, 200)
    l1 = tc.trajectory(bl, NAME, 200, {"guidance": "l1"})
    assert [r[1] for r in pn] != [r[1] for r in l1]  # the rudder
    assert [r[2] for r in pn] == [r[2] for r in l1]  # the thrust: the energy loop only


def test_fmu_state_carries_the_law_state(bl):
    """getFMUstate mid-run, serialised into a fresh instance: the same commands as the
    original instance (the 10 LawState slots and the guidance travel)."""
    f = tc.Fmu(bl)
    try:
        a = tc.Instance(f, "a", {"guidance": "l1"}, TURNING)
        k1, k2 = 137, 260
        for k in range(k1):
            a.step(k * tc.STEP, tc.STEP)
        blob = a.slave.serializeFMUstate(a.slave.getFMUstate())
        first = []
        for k in range(k1, k2):
            a.step(k * tc.STEP, tc.STEP)
            first.append(a.outputs())
        b = tc.Instance(f, "b", None, TURNING)  # PN: the state brings L1 back
        b.slave.setFMUstate(b.slave.deSerializeFMUstate(blob))
        again = []
        for k in range(k1, k2):
            b.step(k * tc.STEP, tc.STEP)
            again.append(b.outputs())
        tc.assert_rows_equal(first, again, "baseline after deSerializeFMUstate")
        fresh = tc.Instance(f, "c", {"guidance": "l1"}, dict(TURNING, h_ref=[20, 0, 0, 0]))
        other = []
        for k in range(k2):  # another past (no altitude steps), the same inputs from k1 on
            fresh.drive = TURNING if k >= k1 else fresh.drive
            fresh.step(k * tc.STEP, tc.STEP)
            if k >= k1:
                other.append(fresh.outputs())
        assert other != first  # the state, not only the inputs, makes the commands
    finally:
        f.close()


# ------------------------------------------------------------------ refusals
def _init_error(path: Path, start: dict) -> str:
    f = tc.Fmu(path)
    try:
        inst = tc.Instance(f, "c", start, None, init=False)
        with pytest.raises(tc.FMICallException) as info:
            inst.initialize()
        assert info.value.status == 3
    finally:
        f.close()
    (line,) = [m[2] for m in inst.messages if m[0] == 3]
    return line


@pytest.mark.parametrize("start", [{"guidance": "L1"}, {"guidance": ""},
                                   {"guidance": "it's", "param_file": "x.toml"}],
                         ids=lambda s: repr(s)[:40])
def test_a_bad_guidance_is_refused_with_pythons_message(bl, start):
    from mavigc.components.baseline.stepper import STEPPER

    with pytest.raises(Exception) as info:  # noqa: PT011 - the message is what is compared
        STEPPER.configure(STEPPER.parameter_values(start))
    want = (f"{NAME} 'c' fmi2ExitInitializationMode failed: {type(info.value).__name__}: "
            f"{info.value}")
    assert _init_error(bl, start) == want


@pytest.mark.parametrize("path", ["/tmp/other_baseline.toml", "baseline.toml"])
def test_another_parameter_file_is_refused_with_a_message(bl, path):
    assert _init_error(bl, {"param_file": path, "guidance": "l1"}) == (
        f"{NAME} 'c' fmi2ExitInitializationMode failed: ParameterError: parameter "
        f"'param_file' = '{path}': the native {NAME} flies the law parameters compiled into "
        "it (the packaged baseline.toml); for another parameter file use the pythonfmu "
        f"{NAME}")


def _step_error(path: Path, start: dict, inputs: dict) -> tuple[str, list, list]:
    """(the error line of a failed first step, the outputs before, the outputs after)."""
    f = tc.Fmu(path)
    try:
        inst = tc.Instance(f, "m", start, None)
        for k, v in inputs.items():
            inst.set(k, v)
        before = inst.outputs()
        with pytest.raises(tc.FMICallException) as info:
            inst.slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=tc.STEP)
        assert info.value.status == 3
        lines = [m[2] for m in inst.messages if m[0] == 3]
        after = inst.outputs()
    finally:
        f.close()
    return lines[0], before, after


@pytest.mark.parametrize("start, inputs", [
    ({}, {"mode": 2}), ({}, {"mode": -1}),
    ({"guidance": "l1"}, {"rho": 1.7e308, "track_angle_error": 1.7e308})],
    ids=["pn_mode_2", "pn_mode_-1", "l1_cos_of_inf"])
def test_a_sample_python_refuses_fails_the_step_with_its_message(bl, start, inputs):
    """The law raises (ModeError for a mode neither 0 nor 1 under PN; math.cos's
    ValueError for an infinite angle under L1): fmi2Error with the Python's type and text,
    the outputs of before kept."""
    from mavigc.components.baseline.interface import DECLARATION as d
    from mavigc.components.baseline.law import initial, step
    from mavigc.components.baseline.stepper import STEPPER

    law = STEPPER.configure(STEPPER.parameter_values(start)).law
    u = d.start_values("input")
    u.update(inputs)
    with pytest.raises(Exception) as info:  # noqa: PT011 - the message is what is compared
        step(0.0, initial(law), d.Inputs(**u), law)
    want = (f"{NAME} 'm' fmi2DoStep(t=0.0 s, dt=0.02 s) failed: "
            f"{type(info.value).__name__}: {info.value}")
    line, before, after = _step_error(bl, start, inputs)
    assert line == want
    assert after == before


def test_l1_reads_no_mode(bl, built_fmus, monkeypatch):
    """Under L1 the supervisor's mode is not read: mode 2 flies, as in the Python."""
    monkeypatch.setitem(tc.DRIVES, NAME, dict(DRIVE, mode=[2.0, 0.0, 0.0, 0.0]))
    got = tc.trajectory(bl, NAME, 50, {"guidance": "l1"})
    assert got == tc.trajectory(built_fmus(NAME), NAME, 50, {"guidance": "l1"})
    assert got == _python_trajectory(50, tc.DRIVES[NAME], start={"guidance": "l1"})


def test_fixed_step_and_nonfinite_input_rules_of_the_shell(bl):
    """The shared shell's rules for a fixed-step component: a whole number of 0.02 s
    periods, constant over the run; the constant sample_period never set; a non-finite
    input refused naming it, the outputs kept (fmi2Error each)."""
    from fmikit_toys.host import hosted
    from test_native_guard import ERROR, OK, Case, ready, refusal

    with hosted(bl) as host:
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
        d = Case(host, "d")
        ready(d.fmu)
        assert d.step(0.0)[0] == OK
        outputs = [d.vr(n) for n in ("elevator_cmd", "rudder_cmd", "thrust_cmd")]
        before = d.fmu.getReal(outputs)
        d.fmu.setReal([d.vr("cross_track")], [math.inf])
        st, msgs = d.step(0.02)
        assert st == ERROR
        refusal(msgs, "input 'cross_track' = inf is not finite")
        assert d.fmu.getReal(outputs) == before


# ------------------------------------------------------------------ the build
def test_the_generated_c_is_the_packaged_law(bl):
    """BaselineController_gen.c: every parameter of baseline.toml (load_params), make_law's
    derived constants and law.initial as exact literals; the sources ship it."""
    from dataclasses import fields

    from mavigc.components.baseline.interface import SAMPLE_PERIOD
    from mavigc.components.baseline.law import initial, make_law
    from mavigc.components.baseline.native import sources
    from mavigc.components.baseline.params import load_params

    ((name, text),) = sources()
    assert (staged_sources(NAME) / name).read_text() == text
    p = load_params()
    body = text.split("static const BlParams BL_P = {", 1)[1].split("};", 1)[0]
    values = {line.split("/* ")[-1].rstrip(" */"): float.fromhex(line.split()[0])
              for line in body.strip().splitlines()}
    assert values == {f.name: getattr(p, f.name) for f in fields(p)}
    law = make_law(p, "l1", SAMPLE_PERIOD)
    for macro, value in (("BL_ALPHA", law.alpha), ("BL_K_L1", law.k_l1),
                         ("BL_SIN_CAPTURE", law.sin_capture), ("BL_PN_GAIN", law.pn_gain),
                         ("BL_DT", law.dt), ("BL_PERIOD", SAMPLE_PERIOD)):
        assert f"#define {macro} ({value.hex()} /* {value!r} */)" in text, macro
    x0 = ", ".join("NAN" if math.isnan(v) else f"{v.hex()} /* {v!r} */" for v in initial(law))
    assert f"BL_X0[BL_NS] = {{{x0}}};" in text


@pytest.mark.parametrize("change, words", [
    ("state", "LawState"), ("signature", "law._bank_command"),
    ("choices", "GUIDANCE_CHOICES"), ("parameter", "BaselineParams fields")])
def test_a_changed_python_fails_the_build_naming_it(monkeypatch, tmp_path, change, words):
    """check_contract: the C's assumptions about the Python, each a build error naming
    what changed and the files to update."""
    import dataclasses
    from enum import IntEnum

    from mavigc.components.baseline import law, params
    from mavigc.components.baseline.native import check_contract
    from mavigc.fmi.errors import FmuBuildError
    from mavigc.fmi.native.build import NativeContractError, build_native_fmu
    from mavigc.mission.buildcli import NATIVE

    check_contract()  # as it is: no complaint
    if change == "state":
        monkeypatch.setattr(law, "LawState", IntEnum("LawState", {"ELEVATOR": 0}))
    elif change == "signature":
        monkeypatch.setattr(law, "_bank_command", lambda u, x, law, extra=None: None)
    elif change == "choices":
        monkeypatch.setattr(params, "GUIDANCE_CHOICES", ("pn", "l1", "lqr"))
    else:
        extra = dataclasses.make_dataclass("BaselineParams", [("k_new", float)],
                                           bases=(params.BaselineParams,), frozen=True)
        monkeypatch.setattr(params, "BaselineParams", extra)
    with pytest.raises(NativeContractError, match=words) as info:
        check_contract()
    assert "update src/mavigc/components/baseline/c/baseline_model.c" in str(info.value)
    with pytest.raises(FmuBuildError, match=words):
        build_native_fmu(NATIVE[NAME], tmp_path)


# ------------------------------------------------------------------ missions
MISSIONS = ("rectangle", "rectangle_turbulence_light")


def _roles(scenario: str) -> tuple[str, ...]:
    doc = tomllib.loads((REPO / "scenarios" / f"{scenario}.toml").read_text())
    return ("plant", "supervisor", "controller",
            *[r for r in ("environment", "sensors") if r in doc])


_NATIVE = {"plant": "MavPlant", "supervisor": "WaypointSupervisor", "controller": NAME}
_PYTHON = dict(_NATIVE, environment="MavEnvironment", sensors="MavSensors")


@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("guidance", ["pn", "l1"])
@pytest.mark.parametrize("scenario", MISSIONS)
def test_missions_native_equal_pythonfmu_and_in_process(built_fmus, scenario, guidance,
                                                        scheme):
    """`[controller] component = "baseline"` with the native FMUs (plant, supervisor,
    baseline; environment and sensors have no native build: their pythonfmu FMUs), with the
    pythonfmu FMUs, and in process (mission.run.run_direct: the Python steppers): every
    signal of every tick equal."""
    from dataclasses import replace

    from mavigc.mission.campaign.spec import set_key
    from mavigc.mission.run import run_direct
    from mavigc.mission.scenario import load_scenario

    path = REPO / "scenarios" / f"{scenario}.toml"
    over = {"controller.component": "baseline", "controller.parameters.guidance": guidance}
    roles = _roles(scenario)
    nat = {r: native_fmu(_NATIVE[r]) if r in _NATIVE else built_fmus(_PYTHON[r])
           for r in roles}
    py = {r: built_fmus(_PYTHON[r]) for r in roles}
    got = run_mission(path, nat, scheme, **over)
    ref = run_mission(path, py, scheme, **over)
    doc = tomllib.loads(path.read_text())
    for key, value in over.items():
        set_key(doc, key, value)
    direct = run_direct(replace(load_scenario(path, data=doc, check_fmus=False),
                                scheme=scheme)).result
    assert got.status == ref.status == direct.status == "complete", (got.reason, ref.reason)
    assert got.columns == ref.columns == direct.columns
    assert max_difference(got, ref) == 0.0
    assert max_difference(got, direct) == 0.0
    assert any(c.startswith("controller.") for c in got.columns)
    print(f"{scenario} {guidance} {scheme}: native = pythonfmu = in-process over "
          f"{got.data.shape[0]} rows x {got.data.shape[1]} signals")


def test_the_fmi3_baseline_flies_the_fmi2_flight(built_fmus):
    """The FMI 3.0 native baseline (L1) among the FMI 2.0 native plant and supervisor:
    the FMI 2.0 flight bit for bit."""
    from test_native_fmi3 import native3_fmu

    path = REPO / "scenarios" / "rectangle.toml"
    over = {"controller.component": "baseline", "controller.parameters.guidance": "l1"}
    fmus = {r: native_fmu(n) for r, n in _NATIVE.items()}
    a = run_mission(path, fmus, **over)
    b = run_mission(path, dict(fmus, controller=native3_fmu(NAME)), **over)
    assert a.status == b.status == "complete" and a.reason == b.reason
    assert max_difference(a, b) == 0.0


def test_the_built_fmu_carries_the_pythonfmus_description_but_the_intended(bl, built_fmus):
    """The native FMU's modelDescription against the pythonfmu build's: only
    native.modeldesc.INTENDED_DIFFERENCES (GUID, tool, SourceFiles, ...), the variables,
    value references, units and starts the same."""
    from mavigc.components.baseline.interface import DECLARATION
    from mavigc.fmi.native.modeldesc import INTENDED_DIFFERENCES
    from test_native_modeldesc import _differences, _xml_of_fmu

    nat = _xml_of_fmu(bl)
    diff = _differences(_xml_of_fmu(built_fmus(NAME)), nat, DECLARATION)
    assert "unexpected" not in diff, diff["unexpected"]
    assert {"guid", "SourceFiles", "LogCategories", "needsExecutionTool"} <= set(diff) <= \
        set(INTENDED_DIFFERENCES)
    # the start of theta (the trim pitch) is a double that the pythonfmu build's %.16g
    # does not round-trip; the native build writes it exactly (as the supervisor's R_min)
    moved = sorted(s.split(" =")[0] for s in diff["start"] if "pythonfmu" in s)
    assert moved == ["theta"], diff["start"]
    assert "Native C: needs no Python" in nat.get("description")
