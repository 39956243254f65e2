"""The system description: integer tick grid, multi-rate periods, order and connections.

References: FMPy simulateCS (integer step count, no `t += h`); the anti-pattern of
accumulated time (0.1 added ten times is 0.9999999999999999, an identity of IEEE 754).
"""

import pytest

from mavigc.cosim.errors import ConnectionCheckError, SystemError_
from mavigc.cosim.system import Component, Connection, System, seconds_to_ns


def _sys(steps, order=None):
    comps = [Component(f"c{i}", f"/nonexistent/{i}.fmu", {}, h) for i, h in enumerate(steps)]
    return System(comps, (), order or [c.role for c in comps])


def test_base_tick_is_gcd_of_integer_steps():
    s = _sys([0.01, 0.02, 1.0])
    assert s.tick_ns == 10_000_000
    assert s.tick == 0.01
    assert [s.period_ticks(r) for r in ("c0", "c1", "c2")] == [1, 2, 100]


def test_time_is_k_times_tick_not_accumulated():
    s = _sys([0.1])
    acc = 0.0
    for _ in range(10):
        acc += 0.1
    assert acc != 1.0  # the accumulation anti-pattern
    assert s.time(10) == 1.0
    assert s.n_ticks(1.0) == 10
    assert s.time(s.n_ticks(86400.0)) == 86400.0


def test_duration_must_be_a_multiple_of_the_tick():
    with pytest.raises(SystemError_, match="not an integer multiple"):
        _sys([0.02]).n_ticks(1.01)


def test_step_off_the_nanosecond_grid_is_refused():
    with pytest.raises(SystemError_, match="whole number of nanoseconds"):
        seconds_to_ns(1e-10, "step")
    assert seconds_to_ns(0.02, "step") == 20_000_000


def test_order_must_name_every_role_once():
    with pytest.raises(SystemError_, match="stepping order"):
        _sys([0.02, 0.02], order=["c0"])
    with pytest.raises(SystemError_, match="duplicate"):
        System([Component("a", "x.fmu"), Component("a", "y.fmu")], (), ["a", "a"])


def test_connection_parse():
    c = Connection.parse("plant.h", "controller.h")
    assert (c.from_role, c.from_var, c.to_role, c.to_var) == ("plant", "h", "controller", "h")
    assert str(c) == "plant.h -> controller.h"
    with pytest.raises(ConnectionCheckError, match="role.variable"):
        Connection.parse("plant", "controller.h")


def test_components_are_frozen():
    c = Component("p", "x.fmu", {"a": 1.0}, 0.02)
    with pytest.raises(AttributeError):
        c.step = 0.01
    with pytest.raises(TypeError):
        c.parameters["a"] = 2.0
