"""The engine on toy pythonfmu FMUs (tests/master_toys): schedule, coupling, failures.

References: the exact coupling delay of a Gauss-Seidel scheme (FMPy's container test
asserts samples such as [0.0, 0.0, 0.5]); the closed loop x' = u, u = gain (ref - x)
with a zero-order hold gives x_{k+1} = x_k + h gain (ref - x_k) exactly (h = 0.5 s,
gain = 1/s, ref = 1 m: 0, 0.5, 0.75, 0.875 m), computed by hand.
"""

import json
import logging
import math
from pathlib import Path

import numpy as np
import pytest

from mavigc.cosim.engine import run_system
from mavigc.cosim.errors import ConnectionCheckError
from mavigc.cosim.result import RunOptions, Threshold
from mavigc.cosim.system import Component, Connection, System, read_interface
from mavigc.mission.errors import InterfaceMismatchError
from mavigc.mission.results import summarize, write_results
from mavigc.mission.roles import ROLES, Expected, RoleSpec, check_role, interface_diff

pytestmark = pytest.mark.integration

TOYS = Path(__file__).parent / "master_toys"


@pytest.fixture(scope="module")
def toys(toy_fmu):
    """The toy FMUs by model name (ToyCounter, ...)."""
    built = (toy_fmu(script.stem) for script in sorted(TOYS.glob("toy*.py")))
    return {fmu.stem: fmu for fmu in built}


@pytest.fixture(autouse=True, params=["c", "python"])
def tick_loop(request, monkeypatch):
    """Every test here on both tick loops of the engine: the C loop (cosim.cloop, the
    default where a C compiler is found) and the Python one (MAV_IGC_LOOP=python)."""
    monkeypatch.setenv("MAV_IGC_LOOP", request.param)
    return request.param


def _opts(duration, **kw):
    # plain pythonfmu 0.7.0 FMUs have no InitialUnknowns: fmpy validation would fail
    return RunOptions(duration=duration, validate=False, **kw)


def _loop(toys, order, x0=0.0, h=0.5):
    return System(
        components=[Component("plant", toys["ToyIntegrator"], {"x0": x0}, h),
                    Component("ctrl", toys["ToyController"], {"ref": 1.0, "gain": 1.0}, h)],
        connections=[Connection.parse("plant.x", "ctrl.y"),
                     Connection.parse("ctrl.u", "plant.u")],
        order=order)


def test_n_steps_end_exactly_at_n_ticks(toys):
    s = System([Component("c", toys["ToyCounter"], {}, 0.1)], (), ["c"])
    r = run_system(s, _opts(1.0))
    assert r.status == "complete", r.reason
    assert len(r.time) == 11 and r.time[-1] == 1.0
    assert r.signal("c.count")[-1] == 10
    # the FMU saw t_k = k * tick from integers: the last step starts at exactly 0.9
    assert r.signal("c.t_seen")[-1] == 0.9
    np.testing.assert_array_equal(r.signal("c.t_seen")[1:], np.arange(10) * 100_000_000 / 1e9)


def test_multirate_schedule(toys):
    s = System([Component("fast", toys["ToyCounter"], {}, 0.01),
                Component("mid", toys["ToyCounter"], {}, 0.02),
                Component("slow", toys["ToyCounter"], {}, 1.0)], (), ["fast", "mid", "slow"])
    r = run_system(s, _opts(2.0))
    assert r.status == "complete", r.reason
    assert s.tick == 0.01 and len(r.time) == 201 and r.time[-1] == 2.0
    k = np.arange(201)
    np.testing.assert_array_equal(r.signal("fast.count"), k)
    np.testing.assert_array_equal(r.signal("mid.count"), (k + 1) // 2)  # stepped at even k
    np.testing.assert_array_equal(r.signal("mid.parity"), ((k + 1) // 2) % 2)
    np.testing.assert_array_equal(r.signal("slow.count"), np.where(k == 0, 0, np.where(
        k <= 100, 1, 2)))  # stepped at k = 0 and k = 100
    assert r.signal("slow.t_seen")[-1] == 1.0 and r.signal("slow.h_seen")[-1] == 1.0
    assert r.signal("mid.t_seen")[-1] == 1.98 and r.signal("mid.h_seen")[-1] == 0.02


def test_gauss_seidel_order_and_exact_coupling_delay(toys):
    # controller first: at tick k it reads x(t_k), so u over [t_k, t_k+1) = 1 - x_k
    r = run_system(_loop(toys, ["ctrl", "plant"]), _opts(1.5))
    np.testing.assert_array_equal(r.signal("plant.x"), [0.0, 0.5, 0.75, 0.875])
    np.testing.assert_array_equal(r.signal("ctrl.u"), [1.0, 1.0, 0.5, 0.25])
    # plant first: the controller at tick k already reads x(t_k+1) (one sample ahead)
    r = run_system(_loop(toys, ["plant", "ctrl"]), _opts(1.5))
    np.testing.assert_array_equal(r.signal("plant.x"), [0.0, 0.5, 0.75, 0.875])
    np.testing.assert_array_equal(r.signal("ctrl.u"), [1.0, 0.5, 0.25, 0.125])


def test_initial_outputs_reach_inputs_before_the_first_step(toys):
    # x0 = 2 m is the plant's output in initialization mode; the controller computes its
    # initial u at exitInitializationMode from that input: u0 = 1 * (1 - 2) = -1 m/s.
    r = run_system(_loop(toys, ["plant", "ctrl"], x0=2.0), _opts(1.0))
    assert r.signal("ctrl.u")[0] == -1.0
    assert r.signal("plant.x")[0] == 2.0
    assert r.signal("plant.x")[1] == 2.0 + 0.5 * -1.0  # the first step used u0


def test_fmu_failure_mid_run_gives_partial_marked_results(toys, tmp_path, caplog):
    s = System([Component("f", toys["ToyFailer"], {"fail_time": 0.3}, 0.1),
                Component("c", toys["ToyCounter"], {}, 0.1)], (), ["c", "f"])
    with caplog.at_level(logging.WARNING):
        r = run_system(s, _opts(1.0))
    assert r.status == "failed" and r.failed_role == "f"
    assert "'f'" in r.reason and "t=0.3 s" in r.reason and "rotor fell off" in r.reason
    assert "Discard" in r.reason
    np.testing.assert_array_equal(r.time, [0.0, 0.1, 0.2, 0.3])  # rows computed so far
    assert r.signal("c.count")[-1] == 3
    assert any(rec.name == "mavigc.cosim.fmu.f" and rec.levelno == logging.ERROR
               and "rotor fell off" in rec.getMessage() for rec in caplog.records)
    summary = summarize(r, "toy", [])
    assert summary["status"] == "failed" and "rotor fell off" in summary["reason"]
    out = write_results(tmp_path / "res", r, summary, plots=False)
    assert json.loads((out / "summary.json").read_text())["status"] == "failed"
    lines = (out / "timeseries.csv").read_text().splitlines()
    assert lines[0].startswith("time [s],f.y [m],c.count [-]")
    assert len(lines) == 1 + 4
    assert [p.name for p in tmp_path.iterdir()] == ["res"]  # no temporary folder left


def test_stop_conditions_as_data(toys):
    s = System([Component("c", toys["ToyCounter"], {"limit": 5}, 0.01)], (), ["c"])
    r = run_system(s, _opts(1.0, stop=(Threshold("c.done", "true", outcome="complete",
                                                 reason="counter done"),)))
    assert r.status == "complete" and r.time[-1] == 0.05 and "counter done" in r.reason
    s = System([Component("p", toys["ToyIntegrator"], {}, 0.1)], (), ["p"])
    r = run_system(s, _opts(1.0, stop=(Threshold("p.x", "<", 1.0, hold_s=0.3,
                                                 reason="stuck"),)))
    # true on rows 0..3: held on more than 0.3 s / 0.1 s = 3 samples at t = 0.3 s
    assert r.status == "failed" and r.time[-1] == 0.3 and "stuck" in r.reason


def test_non_finite_value_stops_the_run(toys):
    s = System([Component("p", toys["ToyIntegrator"], {"x0": math.nan}, 0.1)], (), ["p"])
    r = run_system(s, _opts(1.0))
    assert r.status == "failed" and "non-finite" in r.reason and "p.x" in r.reason


@pytest.mark.parametrize("src,dst,match", [
    ("c.t_seen", "p.u", r"units differ \(s -> m/s\)"),
    ("c.count", "p.u", "types differ"),
    ("p.x", "c.t_seen", "expected 'input'"),
    ("p.u", "c.t_seen", "expected 'output'"),
    ("p.nope", "c.t_seen", "has no variable 'nope'"),
])
def test_connections_are_checked_before_running(toys, src, dst, match):
    s = System([Component("p", toys["ToyIntegrator"], {}, 0.1),
                Component("c", toys["ToyCounter"], {}, 0.1)],
               [Connection.parse(src, dst)], ["p", "c"])
    with pytest.raises(ConnectionCheckError, match=match):
        run_system(s, _opts(1.0))


def test_bad_start_value_name_is_refused(toys):
    s = System([Component("p", toys["ToyIntegrator"], {"x00": 1.0}, 0.1)], (), ["p"])
    with pytest.raises(ConnectionCheckError, match="no variable 'x00'"):
        run_system(s, _opts(1.0))


def test_interface_diff_on_a_swap(toys):
    """The role contract (mission.roles): the required outputs must be there, a namesake
    of the role's variables must have its causality and type; one line per difference."""
    spec = RoleSpec("plant", "ToyIntegrator", {"u": Expected("Real", "input", "m/s"),
                                               "x": Expected("Real", "output", "m")}, 0.5,
                    required=("x",))
    assert interface_diff(read_interface(toys["ToyIntegrator"], validate=False), spec) == []
    diff = interface_diff(read_interface(toys["ToyController"], validate=False), spec)
    assert sorted(diff) == ["- x: missing (role 'plant' must publish it: output Real [m])",
                            "~ u: expected input Real [m/s], got output Real [m/s] "
                            "(causality differ)"]
    counter = read_interface(toys["ToyCounter"], validate=False)
    assert not any(line.startswith("~ step") for line in interface_diff(counter, spec))
    # a step other than the DefaultExperiment's is refused only for a fixed-step FMU
    from dataclasses import replace

    diff = interface_diff(replace(counter, variable_step=False), spec)
    assert ("~ step: role 'plant' runs at 0.5 s, the FMU has a fixed step of 0.01 s "
            "(DefaultExperiment stepSize)") in diff
    with pytest.raises(InterfaceMismatchError) as exc:
        check_role(read_interface(toys["ToyCounter"], validate=False), ROLES["plant"])
    assert "- h: missing (role 'plant' must publish it: output Real [m])" in exc.value.diff
    lines = str(exc.value).splitlines()
    assert "does not fit role 'plant'" in lines[0]
    assert [ln.strip() for ln in lines[1:]] == exc.value.diff  # one difference per line
