"""Shared by tests/test_fmi_guard.py (the pythonfmu FMUs, mavigc.fmi.base.MavFmuBase) and
tests/test_native_guard.py (the native shell): the host side of a bad FMI call and the
call sequences both guards refuse. Each test file asserts the status its FMUs answer.

References: FMI 2.0.4 sections 2.1.3 (statuses), 4.2.4 (the co-simulation state machine).
"""

from __future__ import annotations

import math

from fmpy.fmi1 import FMICallException

#: fmi2Status (FMI 2.0.4 section 2.1.3)
OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
H = 0.02  # s, the step of MavPlant, IgcController and WaypointSupervisor


def status(call, *args, **kwargs) -> int:
    """The fmi2Status the FMU returned (fmpy raises for Discard and worse)."""
    try:
        call(*args, **kwargs)
    except FMICallException as exc:
        return exc.status
    return OK


def ready(fmu, t0=0.0):
    fmu.setupExperiment(startTime=t0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    return fmu


def into(fmu, state: str):
    """A fresh instance taken to `state`: "instantiated" (as it is), "init"
    (Initialization Mode) or "terminated" (through step mode)."""
    if state != "instantiated":
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
    if state == "terminated":
        fmu.exitInitializationMode()
        fmu.terminate()
    return fmu


class Case:
    """One host and one instance; `run` returns (status, the instance's new messages)."""

    def __init__(self, host, name="i"):
        self.host, self.name = host, name
        self.fmu = host.new(name)

    def run(self, call, *args, **kwargs):
        before = len(self.host.messages)
        st = status(call, *args, **kwargs)
        new = [m for m in self.host.messages[before:] if m[0] == self.name]
        if st == FATAL:  # FMI 2.0: no further call on this instance (close() skips it)
            self.host.instances.remove(self.fmu)
        return st, new

    def step(self, t: float, dt: float = H):
        """`run` of fmi2DoStep(t, dt)."""
        return self.run(self.fmu.doStep, currentCommunicationPoint=t, communicationStepSize=dt)

    def set(self, setter: str, var: str, value):
        """`run` of fmi2Set<Type> ("setReal", ...) of one variable by name."""
        return self.run(getattr(self.fmu, setter), [self.vr(var)], [value])

    def vr(self, name):
        return self.host.vr[name]


def refusal(messages, *words, only: bool = False):
    """The one refusal line (status fmi2Error, logStatusError) containing every word;
    `only`: it is the only refusal line among `messages`."""
    lines = [m[3] for m in messages if m[1] == ERROR and m[2] == "logStatusError"]
    hits = [t for t in lines if all(w in t for w in words)]
    assert hits, f"no error line with {words} in {messages}"
    if only:
        assert len(lines) == 1, lines  # one line per refusal
    return hits[0]


def real_outputs(host) -> list[int]:
    """The value references of the FMU's Real outputs."""
    return [v.valueReference for v in host.md.modelVariables
            if v.causality == "output" and v.type == "Real"]


def assert_fly_alike(host, a: Case, b: Case, ks) -> None:
    """Step both cases at t = k H for k in `ks` (each step OK): they end in the same
    north, h, theta, and they flew (north > 0)."""
    for k in ks:
        for c in (a, b):
            assert c.step(k * H)[0] == OK
    outs = [host.real(c.fmu, n) for c in (a, b) for n in ("north", "h", "theta")]
    assert outs[:3] == outs[3:] and outs[0] > 0.0


def assert_fixed_parameter_settable_in_initialization(host) -> None:
    """MavPlant's init_h is set in Initialization Mode (no message) and flown from."""
    c = Case(host)
    into(c.fmu, "init")
    assert c.run(c.fmu.setReal, [c.vr("init_h")], [35.0]) == (OK, [])
    c.fmu.exitInitializationMode()
    assert host.real(c.fmu, "h") == 35.0


def nan_input_set_in_initialization(host):
    """MavPlant's thrust_cmd set to NaN in Initialization Mode: exit is accepted (no
    message); (status, messages) of the first fmi2DoStep."""
    c = Case(host)
    into(c.fmu, "init")
    c.fmu.setReal([c.vr("thrust_cmd")], [math.nan])
    assert c.run(c.fmu.exitInitializationMode) == (OK, [])
    return c.step(0.0)


def unknown_reference_words(host, call: str, args) -> tuple[str, ...]:
    """What the refusal of `call` ("getReal", ...) on an unknown reference names."""
    n = len(host.md.modelVariables)
    return (f"fmi2{call[0].upper()}{call[1:]}", f"unknown value reference {args[0][0]}",
            f"value references 0..{n - 1}")


#: (state, the words naming it): fmi2DoStep outside step mode
NOT_STEP_MODE = [("instantiated", "state Instantiated"), ("init", "state Initialization Mode"),
                 ("terminated", "state Terminated")]

#: fmi2DoStep's communicationStepSize that is not finite and > 0 (section 4.2.2)
BAD_STEP_SIZES = [-H, 0.0, math.nan, math.inf]

#: (call, its arguments): calls on a value reference the FMU does not have
UNKNOWN_REFERENCES = [("getReal", ([9999],)), ("setReal", ([9999], [1.0])),
                      ("getInteger", ([123456],)), ("getString", ([777],))]

#: (Real parameter, a non-finite value) that fail fmi2ExitInitializationMode
NONFINITE_PARAMETERS = [("init_h", math.nan), ("gps_period", math.inf)]

#: (calls made, the call then out of order, the words of its refusal)
OUT_OF_ORDER = [
    ([], "exitInitializationMode", ["fmi2ExitInitializationMode", "state Instantiated"]),
    (["setupExperiment", "enterInitializationMode"], "enterInitializationMode",
     ["fmi2EnterInitializationMode", "state Initialization Mode"]),
    (["setupExperiment", "enterInitializationMode", "exitInitializationMode"],
     "setupExperiment", ["fmi2SetupExperiment", "state stepComplete"]),
    (["setupExperiment"], "setupExperiment", ["fmi2SetupExperiment", "called twice"]),
    ([], "terminate", ["fmi2Terminate", "state Instantiated"]),
    (["setupExperiment", "enterInitializationMode"], "terminate",
     ["fmi2Terminate", "state Initialization Mode"]),
]


def out_of_order(c: Case, sequence, failing: str):
    """Make the calls `sequence`, then `run` the call `failing`: (status, messages)."""
    for name in sequence:
        call = getattr(c.fmu, name)
        call(startTime=0.0) if name == "setupExperiment" else call()
    call = getattr(c.fmu, failing)
    return c.run(call, startTime=0.0) if failing == "setupExperiment" else c.run(call)


def out_of_order_rule(words) -> str:
    """The rule an out-of-order refusal (OUT_OF_ORDER) cites besides its `words`."""
    return "section 4.2.4" if "twice" not in words[1] else "once"
