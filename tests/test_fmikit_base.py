"""Fast tests of mavigc.fmi.base.MavFmuBase, run in-process (no FMU build).

References: FMI 2.0.4 standard (ModelStructure, causality/variability/initial
tables, schema order of fmiModelDescription), pythonfmu 0.7.0 Fmi2Slave behaviour.
"""

import json

import pytest
from pythonfmu.enums import Fmi2Status

from mavigc.fmi.base import FmuCallError, MavFmuBase, SampleClock
from mavigc.fmi.errors import FmuDefinitionError, FmuStateError, InputError


class Counter(MavFmuBase):
    """Integrates u; keeps a hidden step counter; can be made to fail."""

    default_step_size = 0.02

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.add_real("u", "input", "m/s", "rate", start=2.0)
        self.add_real("x", "output", "m", "integral of u")
        self.add_integer("n", "output", "steps taken")
        self.add_boolean("done", "output", "n >= 3")
        self.add_string("label", "parameter", "free text", start="a")
        self.add_real("k", "calculatedParameter", "1", "derived gain")
        self._hidden = []  # appended each step: internal state outside registered vars
        self.boom = None

    def step(self, t, dt):
        if self.boom:
            raise self.boom
        self.x += self.u * dt
        self.n += 1
        self.done = self.n >= 3
        self._hidden.append(self.n)

    def snapshot(self):
        return {"hidden": self._hidden}

    def restore(self, state):
        self._hidden = state["hidden"]


class Stateless(MavFmuBase):
    can_handle_variable_step = False
    default_step_size = 0.05

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.add_real("y", "output", "rad", "angle")

    def step(self, t, dt):
        pass


def _messages(slave):
    return [(m.status, m.category, m.msg) for m in slave.log_queue]


def ready(slave, t0=0.0):
    """The FMI 2.0 sequence up to stepComplete: setup, enter, exit initialization mode."""
    slave.setup_experiment(t0)
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    return slave


def test_real_without_unit_or_with_unknown_unit_is_rejected():
    class NoUnit(Stateless):
        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.add_real("z", "output", "", "no unit")

    class BadUnit(Stateless):
        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.add_real("z", "output", "furlong", "unknown unit")

    with pytest.raises(FmuDefinitionError, match="'z'.*no unit"):
        NoUnit(instance_name="a")
    with pytest.raises(FmuDefinitionError, match="furlong"):
        BadUnit(instance_name="a")


def test_bad_causality_and_continuous_integer_are_rejected():
    class BadCausality(Stateless):
        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.add_integer("i", "outptu", "typo")

    class ContinuousInt(Stateless):
        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.add_integer("i", "output", "count", variability="continuous")

    with pytest.raises(FmuDefinitionError, match="outptu"):
        BadCausality(instance_name="a")
    with pytest.raises(FmuDefinitionError, match="continuous"):
        ContinuousInt(instance_name="a")


def test_model_description_units_structure_and_flags():
    root = Counter(instance_name="a").to_xml()
    tags = [child.tag for child in root]
    # FMI 2.0 schema order: CoSimulation, UnitDefinitions, ..., LogCategories, DefaultExperiment
    assert tags.index("UnitDefinitions") == tags.index("CoSimulation") + 1
    assert tags.index("DefaultExperiment") < tags.index("ModelVariables")
    units = {u.get("name"): u.find("BaseUnit").attrib for u in root.iter("Unit")}
    assert units == {"1": {}, "m": {"m": "1"}, "m/s": {"m": "1", "s": "-1"}}
    variables = {sv.get("name"): sv for sv in root.find("ModelVariables")}
    assert variables["x"].find("Real").get("unit") == "m"
    assert variables["u"].find("Real").get("start") == "2"
    assert variables["n"].get("variability") == "discrete"
    assert variables["done"].get("variability") == "discrete"
    assert variables["k"].get("initial") == "calculated"
    assert all(sv.get("description") for sv in variables.values())
    outputs = root.find("ModelStructure/Outputs")
    assert [(u.get("index"), u.get("dependencies")) for u in outputs] == [
        ("2", ""), ("3", ""), ("4", "")]
    initial = [u.get("index") for u in root.find("ModelStructure/InitialUnknowns")]
    assert initial == ["2", "3", "4", "6"]  # outputs + calculatedParameter k
    cs = root.find("CoSimulation").attrib
    assert cs["canGetAndSetFMUstate"] == cs["canSerializeFMUstate"] == "true"
    assert cs["needsExecutionTool"] == "true"  # CPython with numpy in the host process
    assert root.find("DefaultExperiment").get("stepSize") == "0.02"
    cs = Stateless(instance_name="b").to_xml().find("CoSimulation").attrib
    assert cs["canGetAndSetFMUstate"] == "false"  # no snapshot/restore: not claimed
    assert cs["canHandleVariableCommunicationStepSize"] == "false"


def test_step_exception_is_logged_with_traceback_and_discards():
    slave = ready(Counter(instance_name="ctr"))
    slave.boom = ZeroDivisionError("divide by 0% margin")
    assert slave.do_step(0.0, 0.02) is False  # pythonfmu turns False into fmi2Discard
    (status, category, msg), = _messages(slave)
    assert status == Fmi2Status.error and category == "logStatusError"
    assert "ZeroDivisionError: divide by 0%% margin" in msg  # '%' escaped for printf hosts
    assert "Traceback" in msg and "in step" in msg
    slave.boom = None
    assert slave.do_step(0.02, 0.02) is False  # latched until fmi2Reset
    assert "refused" in _messages(slave)[-1][2]


def test_init_hook_exception_is_logged_then_raised():
    class BadInit(Stateless):
        def exit_initialization(self):
            raise KeyError("gain_file")

    slave = BadInit(instance_name="b")
    slave.setup_experiment(0.0)
    slave.enter_initialization_mode()
    with pytest.raises(FmuCallError, match="KeyError"):
        slave.exit_initialization_mode()  # pythonfmu turns the raise into fmi2Fatal
    assert "fmi2ExitInitializationMode failed: KeyError: 'gain_file'" in _messages(slave)[0][2]


def test_state_round_trip_restores_hidden_state_and_does_not_alias():
    slave = ready(Counter(instance_name="a"))
    slave.do_step(0.0, 0.02)
    state = slave._get_fmu_state()
    json.dumps(state)  # serialisable, as fmi2SerializeFMUstate needs
    for k in (1, 2):
        slave.do_step(0.02 * k, 0.02)
    first = (slave.x, slave.n, slave._hidden[:])
    slave._set_fmu_state(state)
    assert (slave.x, slave.n, slave._hidden) == (pytest.approx(0.04), 1, [1])
    for k in (1, 2):
        slave.do_step(0.02 * k, 0.02)
    assert (slave.x, slave.n, slave._hidden) == first
    assert slave.log_queue == []  # the restored instance continued at t = 0.02 s
    assert state["internal"]["hidden"] == [1]  # later steps did not mutate the saved state


def test_snapshot_that_is_not_json_is_reported():
    slave = Counter(instance_name="a")
    slave._hidden = {1, 2}
    with pytest.raises(FmuCallError, match="not JSON-serialisable") as info:
        slave._get_fmu_state()
    assert isinstance(info.value.__cause__, FmuStateError)


def test_sample_clock_on_integer_grid():
    """A 1 s clock seen by a 0.02 s master fires at k = 0, 50, 100 (t_k = k * 0.02)."""
    clock = SampleClock(1.0)
    fired = [k for k in range(151) if len(clock.ticks(k * 0.02, 0.02)) == 1]
    assert fired == [0, 50, 100, 150]
    assert list(SampleClock(0.05).ticks(0.1, 0.1)) == [2, 3]
    assert SampleClock(0.02).is_multiple(0.06) and not SampleClock(0.02).is_multiple(0.03)
    with pytest.raises(InputError):  # a bad period is bad input (it comes from a parameter)
        SampleClock(0.0)


class Early(MavFmuBase):
    """Publishes y = 2 * gain at initialisation; a negative gain is bad input."""

    early_outputs = True

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.add_real("gain", "parameter", "1", "gain (must be >= 0)", start=1.0)
        self.add_real("y", "output", "m", "2 * gain")
        self.exits = 0

    def exit_initialization(self):
        from mavigc.fmi.errors import InputError
        self.exits += 1
        if self.gain < 0:
            raise InputError(f"parameter 'gain' must be >= 0, got {self.gain}")
        self.y = 2.0 * self.gain

    def step(self, t, dt):
        pass


def test_early_outputs_are_valid_in_initialization_mode():
    s = Early(instance_name="e", resources="")
    s.gain = 3.0
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    assert s.y == 6.0 and s.exits == 1  # readable before exit
    s.exit_initialization_mode()
    assert s.exits == 2


def test_early_outputs_defer_bad_parameters_to_exit():
    """A host may still fix a parameter in initialization mode: enter must not fail on it."""
    s = Early(instance_name="e", resources="")
    s.gain = -1.0
    s.setup_experiment(0.0)
    s.enter_initialization_mode()  # deferred
    with pytest.raises(FmuCallError, match="gain' must be >= 0"):
        s.exit_initialization_mode()


def test_get_set_fast_paths_equal_pythonfmu():
    """MavFmuBase serves get/set from one checked attrgetter per value-reference list;
    reference: pythonfmu 0.7.0's own Fmi2Slave.get_*/set_* (per-variable getters/setters)
    give the same values and the same TypeError on a variable of another type."""
    from pythonfmu import Fmi2Slave
    from pythonfmu.variables import Boolean, Integer, Real

    c = ready(Counter(instance_name="c", resources="."))
    c.do_step(0.0, 0.02)
    c.do_step(0.02, 0.02)
    by_type = {t: [vr for vr, v in c.vars.items() if isinstance(v, t)]
               for t in (Real, Integer, Boolean)}
    for _ in range(2):  # the second pass is served from the cached plans
        assert c.get_real(by_type[Real]) == Fmi2Slave.get_real(c, by_type[Real])
        assert c.get_integer(by_type[Integer]) == Fmi2Slave.get_integer(c, by_type[Integer])
        assert c.get_boolean(by_type[Boolean]) == Fmi2Slave.get_boolean(c, by_type[Boolean])
    u_vr = next(vr for vr, v in c.vars.items() if v.name == "u")
    c.set_real([u_vr], [3.5])
    assert c.u == 3.5 and Fmi2Slave.get_real(c, [u_vr]) == [3.5]
    n_vr = by_type[Integer][0]
    with pytest.raises(TypeError, match=f"valueReference={n_vr} is not of type Real"):
        Fmi2Slave.get_real(c, [n_vr])
    with pytest.raises(FmuCallError, match=f"value reference {n_vr} is 'n', a Integer, not "
                                           "a Real: use fmi2GetInteger"):
        c.get_real([n_vr])  # logged first: pythonfmu's own text never reaches the host


class Ranged(MavFmuBase):
    """Variables with min/max and display units; a tunable parameter and a constant."""

    default_step_size = 0.1

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.add_real("cmd", "output", "rad", "command, saturated", min=-0.6, max=0.25,
                      display_unit="deg")
        self.add_real("rate", "input", "rad/s", "rate", start=0.0, display_unit="deg/s")
        self.add_real("gain", "parameter", "1", "gain", variability="tunable", start=1.0,
                      min=0.0, max=5.0)
        self.add_real("period", "local", "s", "sample period", variability="constant",
                      start=0.1)

    def step(self, t, dt):
        self.cmd = min(max(self.gain * self.rate, -0.6), 0.25)


def test_min_max_display_unit_and_constant_in_model_description():
    import math

    root = Ranged(instance_name="r").to_xml()
    reals = {sv.get("name"): (sv, sv.find("Real")) for sv in root.find("ModelVariables")}
    assert {k: reals["cmd"][1].get(k) for k in ("unit", "min", "max", "displayUnit")} == {
        "unit": "rad", "min": "-0.6", "max": "0.25", "displayUnit": "deg"}
    assert reals["rate"][1].get("displayUnit") == "deg/s"
    assert reals["gain"][0].get("variability") == "tunable"
    assert (reals["period"][0].get("variability"), reals["period"][0].get("initial"),
            reals["period"][1].get("start")) == ("constant", "exact", "0.1")
    units = {u.get("name"): u for u in root.iter("Unit")}
    shown = {u: [(d.get("name"), float(d.get("factor"))) for d in units[u].iter("DisplayUnit")]
             for u in units}
    assert shown["rad"] == [("deg", 180 / math.pi)] and shown["rad/s"] == [("deg/s", 180 / math.pi)]
    assert shown["1"] == shown["s"] == []
    assert list(units["rad"])[0].tag == "BaseUnit"  # schema order: BaseUnit, DisplayUnit*
    ex = root.find("DefaultExperiment").attrib
    assert ex == {"startTime": "0.0", "stopTime": "100.0", "stepSize": "0.1"}


@pytest.mark.parametrize("kwargs, match", [
    ({"min": 1.0, "max": 0.0}, "min 1.0 > max 0.0"),
    ({"min": float("nan")}, "min must be a finite number"),
    ({"display_unit": "deg", "unit": "m"}, "display unit 'deg' is not defined for unit 'm'"),
    ({"display_unit": "furlong"}, "display unit 'furlong'"),
    ({"causality": "parameter", "start": 2.0, "max": 1.0}, r"start 2.0 is outside \[None, 1.0\]"),
    ({"causality": "parameter", "variability": "constant", "start": 1.0},
     "causality parameter cannot have variability constant"),
    ({"causality": "input", "variability": "fixed", "start": 1.0},
     "causality input cannot have variability fixed"),
    ({"causality": "local", "variability": "constant"}, "constant 'z' needs a start value"),
    ({"name": "_fmi_state"}, "reserved"),
])
def test_bad_real_declarations_are_rejected(kwargs, match):
    args = {"name": "z", "causality": "output", "unit": "rad", "description": "z"} | kwargs

    class Bad(Stateless):
        def __init__(self, **kw):
            super().__init__(**kw)
            self.add_real(**args)

    with pytest.raises(FmuDefinitionError, match=match):
        Bad(instance_name="b")


def test_fixed_step_class_needs_a_period():
    class NoPeriod(MavFmuBase):
        can_handle_variable_step = False

        def step(self, t, dt):
            pass

    with pytest.raises(FmuDefinitionError, match="needs fixed_step or default_step_size"):
        NoPeriod(instance_name="n")


def test_guards_in_process_log_the_rule_and_refuse():
    """The same guards the fmpy corpus (tests/test_fmi_guard.py) sees, without a build."""
    c = Counter(instance_name="c")
    vr = {v.name: vr for vr, v in c.vars.items()}
    assert c.do_step(0.0, 0.02) is False
    assert "called in state Instantiated" in _messages(c)[-1][2]
    ready(c)
    c.u = float("nan")
    assert c.do_step(0.0, 0.02) is False and c.x == 0.0
    assert "input 'u' = nan is not finite" in _messages(c)[-1][2]
    c.u = 1.0
    assert c.do_step(0.0, 0.02) is True
    assert c.do_step(0.0, 0.02) is False  # t did not advance with the step
    assert "currentCommunicationPoint must be 0.02 s" in _messages(c)[-1][2]
    with pytest.raises(FmuCallError, match="'x' .* is an output"):
        c.set_real([vr["x"]], [5.0])
    assert c.x == 0.02  # not applied
    assert all(m[0] == Fmi2Status.error and m[1] == "logStatusError" for m in _messages(c))


def test_fatal_keeps_what_pythonfmu_releases_alive():
    """pythonfmu 0.7.0 drops one reference to the instance, its class and its log queue per
    exception and one more at fmi2FreeInstance/fmi2Reset (measured: a later call then
    crashed, exit 139). Each raise pins one of each, the first raise one more."""
    from mavigc.fmi import base

    class Pinned(Counter):
        pass

    c = ready(Pinned(instance_name="p"))
    vr = {v.name: vr for vr, v in c.vars.items()}

    def pins():
        return [sum(o is x for o in base._PINNED) for x in (c, Pinned, c.log_queue)]

    assert pins() == [0, 0, 0]
    with pytest.raises(FmuCallError):
        c.set_real([vr["x"]], [1.0])
    assert pins() == [2, 2, 2]
    with pytest.raises(FmuCallError, match="state Fatal since"):
        c.get_real([vr["x"]])  # FMI allows no call after Fatal: Fatal again
    assert pins() == [3, 3, 3]
    with pytest.raises(FmuCallError, match="state Fatal"):
        c.do_step(0.0, 0.02)
    assert pins() == [4, 4, 4]


def test_fmu_state_carries_the_state_machine():
    c = ready(Counter(instance_name="s"))
    c.do_step(0.0, 0.02)
    saved = c._get_fmu_state()
    c.do_step(0.02, 0.02)
    c.terminate()
    assert c.do_step(0.04, 0.02) is False  # terminated
    c._set_fmu_state(saved)  # back to stepComplete at t = 0.02 s
    assert c.do_step(0.02, 0.02) is True and c.n == 2


def test_nonfinite_ok_lets_a_parameter_be_infinite():
    class Limits(Stateless):
        nonfinite_ok = frozenset({"limit"})

        def __init__(self, **kw):
            super().__init__(**kw)
            self.add_real("limit", "parameter", "1", "no limit: inf", start=float("inf"))
            self.add_real("lambda", "input", "1", "a Python keyword as a name", start=0.0)

    s = ready(Limits(instance_name="l"))
    assert s.do_step(0.0, 0.05) is True
    setattr(s, "lambda", float("inf"))
    assert s.do_step(0.05, 0.05) is False
    assert "input 'lambda' = inf" in _messages(s)[-1][2]
