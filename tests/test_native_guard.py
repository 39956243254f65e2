"""The native shell's FMI 2.0 state machine (src/mavigc/fmi/native/c/mavfmu_shell.c), through fmpy's
low-level API: the rules of tests/test_fmi_guard.py (mavigc.fmi.base.MavFmuBase), answered with
the statuses FMI 2.0 defines, which pythonfmu cannot return: fmi2Error for a refused call
and a failed computation, the instance then in state Error (FMI 2.0 section 2.1.3), out of
which fmi2SetFMUstate, fmi2Reset and fmi2FreeInstance lead.

References: FMI 2.0.4 sections 2.1.3 (statuses), 2.1.5 (logger, fmi2SetDebugLogging),
2.1.8 (FMU state), 2.2.7 (causality/variability), 4.2.2 (fmi2DoStep), 4.2.4 (the
co-simulation state machine).
"""

from __future__ import annotations

import ctypes
import math
from functools import partial

import pytest

import guard_support
from fmikit_toys.host import hosted
from guard_support import (
    BAD_STEP_SIZES,
    ERROR,
    NONFINITE_PARAMETERS,
    NOT_STEP_MODE,
    OK,
    OUT_OF_ORDER,
    UNKNOWN_REFERENCES,
    WARNING,
    Case,
    H,
    assert_fixed_parameter_settable_in_initialization,
    assert_fly_alike,
    into,
    nan_input_set_in_initialization,
    out_of_order,
    out_of_order_rule,
    ready,
    real_outputs,
    status,
    unknown_reference_words,
)
from native_support import native_fixture

pytestmark = pytest.mark.integration

plant = native_fixture("MavPlant")
#: the native shell logs one line per refusal
refusal = partial(guard_support.refusal, only=True)


def in_error_state(c: Case) -> None:
    """State Error: fmi2Get* answers, fmi2DoStep and fmi2Set* are refused naming the
    first error; fmi2Reset brings the instance back and it flies."""
    assert c.run(c.fmu.getReal, [c.vr("north")])[0] == OK
    st, msgs = c.step(0.0)
    assert st == ERROR
    refusal(msgs, "the instance is in state Error since")
    st, msgs = c.set("setReal", "elevator_cmd", 0.0)
    assert st == ERROR
    refusal(msgs, "in state Error since", "fmi2SetFMUstate, fmi2Reset")
    assert c.run(c.fmu.reset)[0] == OK
    ready(c.fmu)
    assert c.step(0.0)[0] == OK
    assert c.host.real(c.fmu, "north") > 0.0


# ------------------------------------------------------------------ fmi2DoStep
@pytest.mark.parametrize("state, word", NOT_STEP_MODE)
def test_dostep_outside_step_mode_is_an_error(plant, state, word):
    with hosted(plant) as host:
        c = Case(host)
        into(c.fmu, state)
        st, msgs = c.step(0.0)
        assert st == ERROR
        line = refusal(msgs, "fmi2DoStep", word, "section 4.2.4", "nothing was computed")
        assert line.startswith("MavPlant 'i' fmi2DoStep(t=0.0 s, dt=0.02 s) refused: ")
        in_error_state(c)


@pytest.mark.parametrize("dt", BAD_STEP_SIZES)
def test_step_size_not_positive_and_finite_is_an_error(plant, dt):
    with hosted(plant) as host:
        c = Case(host)
        ready(c.fmu)
        north = host.real(c.fmu, "north")
        st, msgs = c.step(0.0, dt)
        assert st == ERROR
        refusal(msgs, "communicationStepSize must be finite and > 0", "section 4.2.2")
        assert host.real(c.fmu, "north") == north


def test_wrong_communication_point_is_an_error(plant):
    with hosted(plant) as host:
        c = Case(host)
        ready(c.fmu)
        assert c.step(0.0)[0] == OK
        st, msgs = c.step(1.0)
        assert st == ERROR
        refusal(msgs, "currentCommunicationPoint must be 0.02 s")


def test_set_fmu_state_recovers_from_an_error_exactly(plant):
    """FMI 2.0 section 2.1.3: after fmi2Error a state saved before may be restored; the
    instance then continues exactly like one that never erred."""
    with hosted(plant) as host:
        a, b = Case(host, "a"), Case(host, "b")
        ready(a.fmu)
        ready(b.fmu)
        for c in (a, b):
            c.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=H)
        saved = a.fmu.getFMUstate()
        assert a.step(H, -H)[0] == ERROR
        st, msgs = a.run(a.fmu.getFMUstate)
        assert st == ERROR  # no state is taken in state Error
        refusal(msgs, "fmi2GetFMUstate", "state Error since")
        assert a.run(a.fmu.setFMUstate, saved) == (OK, [])
        assert_fly_alike(host, a, b, range(1, 4))
        a.fmu.freeFMUstate(saved)


@pytest.mark.parametrize("var, value", [("elevator_cmd", math.nan), ("wind_north", math.inf),
                                        ("thrust_cmd", -math.inf)])
def test_nonfinite_input_is_an_error_naming_it(plant, var, value):
    with hosted(plant) as host:
        c = Case(host)
        ready(c.fmu)
        c.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=H)
        c.fmu.setReal([c.vr(var)], [value])
        outputs = real_outputs(host)
        before = c.fmu.getReal(outputs)
        st, msgs = c.step(H)
        assert st == ERROR
        refusal(msgs, f"input '{var}' = {value!r} is not finite")
        assert c.fmu.getReal(outputs) == before


def test_two_nonfinite_inputs_are_both_named(plant):
    with hosted(plant) as host:
        c = Case(host)
        ready(c.fmu)
        c.fmu.setReal([c.vr("rudder_cmd"), c.vr("wind_down")], [math.nan, math.inf])
        st, msgs = c.step(0.0)
        assert st == ERROR
        refusal(msgs, "input 'rudder_cmd' = nan, input 'wind_down' = inf is not finite")


def test_a_state_that_becomes_nonfinite_is_an_error(plant):
    """The stepper's own check (plant.stepper._step raises FloatingPointError): a
    thrust so large that the state overflows within one step."""
    with hosted(plant) as host:
        c = Case(host)
        into(c.fmu, "init")
        c.fmu.setReal([c.vr("init_u")], [1e300])
        c.fmu.exitInitializationMode()
        st, msgs = c.step(0.0)
        assert st == ERROR
        refusal(msgs, "fmi2DoStep(t=0.0 s, dt=0.02 s) failed: FloatingPointError: plant state "
                      "became non-finite at t = 0.0200 s")
        in_error_state(c)


# ------------------------------------------------------------------ fmi2Set*
@pytest.mark.parametrize("var, setter, value, words", [
    ("north", "setReal", 5.0, ["'north' (vr 6) is an output", "section 2.2.7"]),
    ("compiled_kernel", "setInteger", 0, ["'compiled_kernel'", "a fixed calculatedParameter"]),
])
def test_setting_what_the_fmu_computes_is_an_error_and_not_applied(plant, var, setter, value,
                                                                  words):
    with hosted(plant) as host:
        c = Case(host)
        ready(c.fmu)
        getter = c.fmu.getReal if setter == "setReal" else c.fmu.getInteger
        before = getter([c.vr(var)])
        st, msgs = c.set(setter, var, value)
        assert st == ERROR
        line = refusal(msgs, f"fmi2{setter[0].upper()}{setter[1:]}", *words)
        assert "the value was not applied" in line
        assert getter([c.vr(var)]) == before


def test_a_set_call_is_all_or_nothing(plant):
    with hosted(plant) as host:
        c = Case(host)
        ready(c.fmu)
        st, _ = c.run(c.fmu.setReal, [c.vr("elevator_cmd"), c.vr("north")], [0.1, 1.0])
        assert st == ERROR
        assert host.real(c.fmu, "elevator_cmd") != 0.1  # the legal one was not applied


@pytest.mark.parametrize("var, setter, value", [("gps_period", "setReal", 0.5),
                                                ("param_file", "setString", "/tmp/x.toml")])
def test_fixed_parameter_after_initialization_is_an_error(plant, var, setter, value):
    with hosted(plant) as host:
        c = Case(host)
        ready(c.fmu)
        st, msgs = c.set(setter, var, value)
        assert st == ERROR
        refusal(msgs, f"'{var}'", "a fixed parameter",
                "only inputs and tunable parameters may be set")


def test_fixed_parameter_in_initialization_mode_is_accepted(plant):
    with hosted(plant) as host:
        assert_fixed_parameter_settable_in_initialization(host)


def test_setting_an_input_after_terminate_is_an_error(plant):
    with hosted(plant) as host:
        c = Case(host)
        into(c.fmu, "terminated")
        st, msgs = c.set("setReal", "elevator_cmd", 0.0)
        assert st == ERROR
        refusal(msgs, "'elevator_cmd'", "in state Terminated no fmi2Set* is allowed")


@pytest.mark.parametrize("call, args", UNKNOWN_REFERENCES)
def test_unknown_value_reference_is_named(plant, call, args):
    with hosted(plant) as host:
        c = Case(host)
        ready(c.fmu)
        st, msgs = c.run(getattr(c.fmu, call), *args)
        assert st == ERROR
        refusal(msgs, *unknown_reference_words(host, call, args))


def test_value_reference_of_another_type_is_named(plant):
    with hosted(plant) as host:
        c = Case(host)
        ready(c.fmu)
        st, msgs = c.run(c.fmu.getReal, [c.vr("compiled_kernel")])
        assert st == ERROR
        refusal(msgs, "'compiled_kernel'", "a Integer, not a Real", "use fmi2GetInteger")


# ------------------------------------------------------------------ call sequence
@pytest.mark.parametrize("sequence, failing, words", OUT_OF_ORDER)
def test_out_of_order_calls_are_errors(plant, sequence, failing, words):
    with hosted(plant) as host:
        st, msgs = out_of_order(Case(host), sequence, failing)
        assert st == ERROR
        refusal(msgs, *words, out_of_order_rule(words))


@pytest.mark.parametrize("var, value", NONFINITE_PARAMETERS)
def test_nonfinite_parameter_fails_initialization_naming_it(plant, var, value):
    with hosted(plant) as host:
        c = Case(host)
        into(c.fmu, "init")
        c.fmu.setReal([c.vr(var)], [value])
        st, msgs = c.run(c.fmu.exitInitializationMode)
        assert st == ERROR
        refusal(msgs, "fmi2ExitInitializationMode", f"a fixed parameter '{var}'",
                f"is {value!r}", "not a finite number")


def test_parameter_the_model_rejects_fails_initialization_then_reset_works(plant):
    with hosted(plant) as host:
        c = Case(host)
        into(c.fmu, "init")
        c.fmu.setReal([c.vr("substep")], [-0.005])
        st, msgs = c.run(c.fmu.exitInitializationMode)
        assert st == ERROR
        refusal(msgs, "fmi2ExitInitializationMode failed: ParameterError: parameter 'substep' "
                      "must be a positive number of s, got -0.005")
        in_error_state(c)


def test_nonfinite_input_set_in_initialization_is_refused_at_the_first_step(plant):
    with hosted(plant) as host:
        st, msgs = nan_input_set_in_initialization(host)
        assert st == ERROR
        refusal(msgs, "input 'thrust_cmd' = nan")


def test_non_finite_start_time_is_refused(plant):
    with hosted(plant) as host:
        c = Case(host)
        st, msgs = c.run(c.fmu.setupExperiment, startTime=math.nan)
        assert st == ERROR
        refusal(msgs, "startTime = nan s is not finite")


# ------------------------------------------------------------------ instantiation
def test_wrong_guid_and_model_exchange_are_refused_at_instantiate(plant):
    """The native binary checks its GUID (pythonfmu 0.7.0 cannot) and its fmuType."""
    with hosted(plant) as host:
        with pytest.raises(Exception, match="Failed to instantiate model"):  # fmpy's text
            host.new("g", guid="{00000000-0000-0000-0000-000000000000}")
        text = [m for m in host.messages if m[0] == "g"]
        assert text and text[0][1] == ERROR and "is not this binary's GUID" in text[0][3]
        fmu = host.new("ok")
        f = fmu.dll.fmi2Instantiate
        f.restype, f.argtypes = ctypes.c_void_p, [ctypes.c_char_p, ctypes.c_int,
                                                  ctypes.c_char_p, ctypes.c_char_p,
                                                  ctypes.c_void_p, ctypes.c_int, ctypes.c_int]
        me = f(b"me", 0, host.md.guid.encode(), None, ctypes.addressof(host.callbacks), 0, 1)
        assert me is None
        assert any(m[0] == "me" and "is not fmi2CoSimulation" in m[3] for m in host.messages)


def test_null_and_foreign_components_are_refused_without_a_crash(plant):
    with hosted(plant) as host:
        fmu = host.new("x")
        dll = fmu.dll
        for fn in ("fmi2DoStep", "fmi2Terminate", "fmi2Reset"):
            getattr(dll, fn).restype = ctypes.c_int
        dll.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double,
                                   ctypes.c_int]
        dll.fmi2Terminate.argtypes = dll.fmi2Reset.argtypes = [ctypes.c_void_p]
        foreign = ctypes.create_string_buffer(4096)
        for comp in (None, ctypes.addressof(foreign)):
            assert dll.fmi2DoStep(comp, 0.0, H, 1) == ERROR
            assert dll.fmi2Terminate(comp) == ERROR
            assert dll.fmi2Reset(comp) == ERROR
        dll.fmi2FreeInstance.argtypes = [ctypes.c_void_p]
        dll.fmi2FreeInstance(None)  # a no-op
        dll.fmi2FreeInstance(ctypes.addressof(foreign))  # refused: not an instance


# ------------------------------------------------------------------ logging
def test_errors_reach_the_logger_with_logging_off_and_percent_is_literal(plant, tmp_path):
    """FMI 2.0 section 2.1.5: the message is a printf format; '%' in a file name must
    arrive as '%'. Errors are logged even with loggingOn = false (pythonfmu drops them)."""
    from fmpy.fmi2 import FMU2Slave

    with hosted(plant) as host:
        fmu = FMU2Slave(guid=host.md.guid, unzipDirectory=host.dir,
                        modelIdentifier="MavPlant", instanceName="quiet")
        fmu.instantiate(loggingOn=False, callbacks=host.callbacks)
        host.instances.append(fmu)
        fmu.setupExperiment(startTime=0.0)
        fmu.setString([host.vr["param_file"]], [str(tmp_path / "100%d %s.toml")])
        fmu.enterInitializationMode()
        assert status(fmu.exitInitializationMode) == ERROR
        lines = [m[3] for m in host.messages if m[0] == "quiet"]
        assert lines == [f"MavPlant 'quiet' fmi2ExitInitializationMode failed: "
                         f"ParameterFileError: {tmp_path}/100%d %s.toml: plant data file not "
                         f"found (parameter 'param_file')"], lines


def test_debug_logging_categories(plant):
    with hosted(plant) as host:
        c = Case(host)
        ready(c.fmu)
        c.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=H)
        assert [m for m in host.messages if m[0] == "i"] == []  # loggingOn: errors only
        c.fmu.setDebugLogging(True, ["logFmiCalls"])
        c.fmu.doStep(currentCommunicationPoint=H, communicationStepSize=H)
        calls = [m for m in host.messages if m[0] == "i" and m[2] == "logFmiCalls"]
        assert [m[3] for m in calls] == [
            "MavPlant 'i' fmi2SetDebugLogging(loggingOn=1, nCategories=1)",
            "MavPlant 'i' fmi2DoStep(t=0.02, dt=0.02)"]
        c.fmu.setDebugLogging(True, ["logEvents"])
        for k in range(2, 60):
            c.fmu.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
        events = [m[3] for m in host.messages if m[0] == "i" and m[2] == "logEvents"]
        assert events and events[0].startswith("MavPlant 'i' GPS fix at t = 1.0000 s")
        c.fmu.setDebugLogging(False, [])  # all off
        n = len(host.messages)
        c.fmu.doStep(currentCommunicationPoint=60 * H, communicationStepSize=H)
        assert len(host.messages) == n
        before = len(host.messages)
        st = status(c.fmu.setDebugLogging, True, ["logNoSuchThing"])
        assert st == OK  # fmpy raises only above fmi2Warning; the status is Warning:
        new = host.messages[before:]
        assert [m[1] for m in new] == [WARNING] and "unknown log category 'logNoSuchThing'" \
            in new[0][3]
