"""Bad FMI calls, made through fmpy's low-level API on the built FMUs (issue 12, "The FMI
state machine inside our FMUs"): each case asserts the status the host gets and that
the FMU's log line names the call, the variable and the rule.

References: FMI 2.0.4 section 2.1.3 (statuses), 2.2.7 (causality/variability), 4.2.2
(fmi2DoStep: communicationStepSize must be > 0.0), 4.2.4 (the co-simulation state
machine and which fmi2Set* each state allows); pythonfmu 0.7.0's C++ wrapper, which can
return only OK / Discard (doStep) / Fatal (an exception) from Python (docs/interop.md).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from fmikit_toys.host import hosted
from fmikit_toys.specs import GUARDTOY
from guard_support import (
    BAD_STEP_SIZES,
    DISCARD,
    FATAL,
    NONFINITE_PARAMETERS,
    NOT_STEP_MODE,
    OK,
    OUT_OF_ORDER,
    UNKNOWN_REFERENCES,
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
    refusal,
    status,
    unknown_reference_words,
)

pytestmark = pytest.mark.integration


# ------------------------------------------------------------------ fmi2DoStep
@pytest.mark.parametrize("state, word", NOT_STEP_MODE)
def test_dostep_outside_step_mode_is_discarded(built_fmus, state, word):
    with hosted(built_fmus("MavPlant")) as host:
        c = Case(host)
        into(c.fmu, state)
        st, msgs = c.step(0.0)
        assert st == DISCARD
        line = refusal(msgs, "fmi2DoStep", word, "section 4.2.4")
        assert "MavPlant 'i'" in line and "AttributeError" not in line


@pytest.mark.parametrize("dt", BAD_STEP_SIZES)
def test_dostep_step_size_not_positive_and_finite_is_discarded(built_fmus, dt):
    with hosted(built_fmus("MavPlant")) as host:
        c = Case(host)
        ready(c.fmu)
        north = host.real(c.fmu, "north")
        st, msgs = c.step(0.0, dt)
        assert st == DISCARD
        refusal(msgs, "communicationStepSize must be finite and > 0", "section 4.2.2")
        assert host.real(c.fmu, "north") == north  # nothing integrated (backwards or not)


def test_dostep_at_a_wrong_communication_point_is_discarded(built_fmus):
    with hosted(built_fmus("MavPlant")) as host:
        c = Case(host)
        ready(c.fmu)
        st, msgs = c.step(1.0)
        assert st == DISCARD
        refusal(msgs, "currentCommunicationPoint must be 0.0 s")


def test_refused_step_leaves_the_state_unchanged_and_a_legal_retry_works(built_fmus):
    """Discard here means "nothing computed": the same step, made legally, gives exactly
    the samples of an instance that never saw the bad call."""
    with hosted(built_fmus("MavPlant")) as host:
        a, b = Case(host, "a"), Case(host, "b")
        ready(a.fmu)
        ready(b.fmu)
        assert a.step(0.0, -H)[0] == DISCARD
        assert_fly_alike(host, a, b, range(3))


@pytest.mark.parametrize("fmu_name, var, value", [
    ("MavPlant", "elevator_cmd", math.nan),
    ("MavPlant", "wind_north", math.inf),
    ("IgcController", "phi", math.nan),
    ("IgcController", "h_ref", -math.inf),
    ("WaypointSupervisor", "gps_north", math.nan),
])
def test_nonfinite_real_input_is_discarded_naming_it(built_fmus, fmu_name, var, value):
    with hosted(built_fmus(fmu_name)) as host:
        c = Case(host)
        ready(c.fmu)
        assert c.step(0.0)[0] == OK
        c.fmu.setReal([c.vr(var)], [value])
        outputs = real_outputs(host)
        before = c.fmu.getReal(outputs)
        st, msgs = c.step(H)
        assert st == DISCARD
        refusal(msgs, f"input '{var}' = {value!r}", "not finite")
        assert c.fmu.getReal(outputs) == before  # no NaN reached an output


def test_fixed_step_fmu_refuses_a_step_that_is_not_a_whole_period(built_fmus):
    with hosted(built_fmus("IgcController")) as host:
        c = Case(host)
        ready(c.fmu)
        st, msgs = c.step(0.0, 0.03)
        assert st == DISCARD
        refusal(msgs, "whole number of the component's 0.02 s period",
                "canHandleVariableCommunicationStepSize = false")


def test_fixed_step_fmu_refuses_a_changing_step_but_takes_a_constant_multiple(built_fmus):
    """FMI 2.0: canHandleVariableCommunicationStepSize = false means one constant step;
    a constant 0.04 s (two 0.02 s samples, inputs held) is legal, switching to 0.02 not."""
    with hosted(built_fmus("IgcController")) as host:
        c = Case(host)
        ready(c.fmu)
        for k in range(3):
            assert c.step(k * 0.04, 0.04)[0] == OK
        st, msgs = c.step(0.12, 0.02)
        assert st == DISCARD
        refusal(msgs, "must stay 0.04 s")


def test_fixed_step_rule_uses_the_declared_period(built_fmus):
    """GuardToy declares 0.1 s: 0.2 s is a whole number of periods, 0.15 s is not."""
    with hosted(built_fmus(GUARDTOY)) as host:
        a, b = Case(host, "a"), Case(host, "b")
        ready(a.fmu)
        ready(b.fmu)
        assert a.step(0.0, 0.2)[0] == OK
        st, msgs = b.step(0.0, 0.15)
        assert st == DISCARD
        refusal(msgs, "0.1 s period")


# ------------------------------------------------------------------ fmi2Set*
@pytest.mark.parametrize("fmu_name, var, setter, value, words", [
    ("MavPlant", "north", "setReal", 5.0, ["'north'", "an output", "section 2.2.7"]),
    ("IgcController", "elevator_cmd", "setReal", 0.1, ["'elevator_cmd'", "an output"]),
    ("WaypointSupervisor", "mode", "setInteger", 1, ["'mode'", "an output"]),
    ("WaypointSupervisor", "mission_complete", "setBoolean", True,
     ["'mission_complete'", "an output"]),
    ("MavPlant", "compiled_kernel", "setInteger", 1,
     ["'compiled_kernel'", "a fixed calculatedParameter"]),
])
def test_setting_what_the_fmu_computes_is_fatal_and_not_applied(built_fmus, fmu_name, var,
                                                                  setter, value, words):
    with hosted(built_fmus(fmu_name)) as host:
        c = Case(host)
        ready(c.fmu)
        st, msgs = c.set(setter, var, value)
        assert st == FATAL  # pythonfmu 0.7.0 has no fmi2Error for a Python callback
        line = refusal(msgs, f"fmi2{setter[0].upper()}{setter[1:]}", *words)
        assert "the value was not applied" in line


@pytest.mark.parametrize("fmu_name, var, setter, value", [
    ("MavPlant", "gps_period", "setReal", 0.5),
    ("MavPlant", "param_file", "setString", "/tmp/other.toml"),
    ("IgcController", "gain_file", "setString", "/tmp/other.json"),
    ("WaypointSupervisor", "waypoints", "setString", "1,2;3,4"),
    ("WaypointSupervisor", "missed_samples", "setInteger", 9),
])
def test_fixed_parameter_after_initialization_is_fatal(built_fmus, fmu_name, var, setter,
                                                       value):
    with hosted(built_fmus(fmu_name)) as host:
        c = Case(host)
        ready(c.fmu)
        st, msgs = c.set(setter, var, value)
        assert st == FATAL
        refusal(msgs, f"'{var}'", "a fixed parameter",
                "only inputs and tunable parameters may be set")


def test_the_controller_sample_period_is_a_constant(built_fmus):
    # the law's period cannot be changed at all (every gain file is designed for it)
    with hosted(built_fmus("IgcController")) as host:
        c = Case(host)
        st, msgs = c.set("setReal", "sample_period", 0.04)
        assert st == FATAL
        refusal(msgs, "'sample_period'", "a constant", "can never be set")


def test_fixed_parameter_in_initialization_mode_is_accepted(built_fmus):
    with hosted(built_fmus("MavPlant")) as host:
        assert_fixed_parameter_settable_in_initialization(host)


def test_tunable_parameter_and_inputs_may_be_set_between_steps(built_fmus):
    with hosted(built_fmus(GUARDTOY)) as host:
        c = Case(host)
        ready(c.fmu)
        assert c.run(c.fmu.setReal, [c.vr("gain"), c.vr("u")], [3.0, 2.0]) == (OK, [])
        assert c.run(c.fmu.setBoolean, [c.vr("on")], [True]) == (OK, [])
        c.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.1)
        assert host.real(c.fmu, "y") == 6.0


def test_setting_a_constant_or_a_calculated_parameter_is_fatal(built_fmus):
    with hosted(built_fmus(GUARDTOY)) as host:
        a, b = Case(host, "a"), Case(host, "b")
        st, msgs = a.set("setReal", "c", 1.0)  # even when instantiated
        assert st == FATAL
        refusal(msgs, "'c'", "a constant local", "can never be set")
        st, msgs = b.set("setReal", "twice", 1.0)
        assert st == FATAL
        refusal(msgs, "'twice'", "calculatedParameter")


def test_setting_an_input_after_terminate_is_fatal(built_fmus):
    with hosted(built_fmus("MavPlant")) as host:
        c = Case(host)
        into(c.fmu, "terminated")
        st, msgs = c.set("setReal", "elevator_cmd", 0.0)
        assert st == FATAL
        refusal(msgs, "'elevator_cmd'", "in state Terminated no fmi2Set* is allowed")


# ------------------------------------------------------------------ value references
@pytest.mark.parametrize("call, args", UNKNOWN_REFERENCES)
def test_unknown_value_reference_is_named(built_fmus, call, args):
    with hosted(built_fmus("MavPlant")) as host:
        c = Case(host)
        ready(c.fmu)
        st, msgs = c.run(getattr(c.fmu, call), *args)
        assert st == FATAL
        refusal(msgs, *unknown_reference_words(host, call, args))


def test_value_reference_of_another_type_is_named(built_fmus):
    with hosted(built_fmus("MavPlant")) as host:
        c = Case(host)
        ready(c.fmu)
        st, msgs = c.run(c.fmu.getReal, [c.vr("compiled_kernel")])
        assert st == FATAL
        refusal(msgs, "'compiled_kernel'", "a Integer, not a Real", "use fmi2GetInteger")


# ------------------------------------------------------------------ call sequence
@pytest.mark.parametrize("sequence, failing, words", OUT_OF_ORDER)
def test_out_of_order_calls_are_fatal(built_fmus, sequence, failing, words):
    with hosted(built_fmus("WaypointSupervisor")) as host:
        st, msgs = out_of_order(Case(host), sequence, failing)
        assert st == FATAL
        refusal(msgs, *words, out_of_order_rule(words))


@pytest.mark.parametrize("var, value", NONFINITE_PARAMETERS)
def test_nonfinite_parameter_fails_initialization_naming_it(built_fmus, var, value):
    with hosted(built_fmus("MavPlant")) as host:
        c = Case(host)
        into(c.fmu, "init")
        c.fmu.setReal([c.vr(var)], [value])
        st, msgs = c.run(c.fmu.exitInitializationMode)
        assert st == FATAL
        refusal(msgs, "fmi2ExitInitializationMode", f"a fixed parameter '{var}'",
                f"is {value!r}", "not a finite number")


def test_nonfinite_input_set_in_initialization_is_refused_at_the_first_step(built_fmus):
    """Inputs are checked where the answer can be fmi2Discard, not at exit (fmi2Fatal)."""
    with hosted(built_fmus("MavPlant")) as host:
        st, msgs = nan_input_set_in_initialization(host)
        assert st == DISCARD
        refusal(msgs, "input 'thrust_cmd' = nan")


def test_wrong_guid_is_accepted_because_pythonfmu_never_passes_it_to_python(built_fmus):
    """A documented limitation, not a guard (docs/interop.md): pythonfmu 0.7.0's
    fmi2Instantiate never reads its fmuGUID argument. If this starts failing, pythonfmu
    checks the GUID itself and the docs must say so."""
    with hosted(built_fmus("WaypointSupervisor")) as host:
        fmu = host.new("g", guid="{00000000-0000-0000-0000-000000000000}")
        ready(fmu)
        assert status(fmu.doStep, currentCommunicationPoint=0.0, communicationStepSize=H) == OK


# ------------------------------------------------------------------ after fmi2Fatal
_AFTER_FATAL = r'''
import json, os, sys
sys.path.insert(0, sys.argv[2])
from fmikit_toys.host import Host
from guard_support import ready, status as st
host = Host(sys.argv[1])
vr = host.vr
out = {}
a = host.new("a")
ready(a)
out["fatal"] = st(a.setReal, [vr["north"]], [1.0])
# what FMI forbids after fmi2Fatal, which pythonfmu 0.7.0 crashed on (exit 139)
out["get_after"] = st(a.getReal, [vr["north"]])
out["step_after"] = st(a.doStep, currentCommunicationPoint=0.0, communicationStepSize=0.02)
a.freeInstance()
b = host.new("b")
ready(b)
out["fatal_b"] = st(b.getReal, [99999])
out["reset"] = st(b.reset)
ready(b)
out["step_after_reset"] = st(b.doStep, currentCommunicationPoint=0.0, communicationStepSize=0.02)
out["north_after_reset"] = b.getReal([vr["north"]])[0]
b.terminate(); b.freeInstance()
import gc; gc.collect()
out["messages"] = [m[3] for m in host.messages]
print(json.dumps(out), flush=True)
os._exit(0)
'''


def test_calls_after_fatal_get_fatal_again_and_never_crash(built_fmus, tmp_path):
    """pythonfmu 0.7.0 frees its references to the instance on an exception and then uses
    them; MavFmuBase keeps them alive, so even a host that ignores fmi2Fatal (forbidden)
    gets fmi2Fatal again, frees, or resets, and the process lives (a subprocess here)."""
    script = tmp_path / "after_fatal.py"
    script.write_text(_AFTER_FATAL)
    proc = subprocess.run([sys.executable, str(script), str(built_fmus("MavPlant")),
                           str(Path(__file__).parent)], capture_output=True, text=True,
                          timeout=900)
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["fatal"] == out["get_after"] == out["step_after"] == out["fatal_b"] == FATAL
    assert out["reset"] == OK and out["step_after_reset"] == OK
    assert out["north_after_reset"] > 0.0  # the reset instance flies
    assert any("state Fatal since" in m and "'north'" in m for m in out["messages"])
