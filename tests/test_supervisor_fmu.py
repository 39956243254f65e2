"""WaypointSupervisorSlave (supervisor.fmu) driven through its FMI callbacks in-process.

References: docs/develop.md "FMU interfaces" (WaypointSupervisor variable contract, 0.02 s
DefaultExperiment); shared/notes/fmi-and-cosimulation.md section 2.5 (units, full state
through get/setFMUstate, exceptions to the FMI logger). The outputs must equal the pure
functions of supervisor.algorithm (the FMU class is a thin copy-in/copy-out layer).
"""

import math

import pytest

from mavigc.components.supervisor.algorithm import SupervisorInputs, initial_state, output, update
from mavigc.components.supervisor.fmu import WaypointSupervisorSlave
from mavigc.components.supervisor.params import load_params
from mavigc.fmi.base import FmuCallError

CONTRACT = {  # name: (causality, unit or None for non-Real)
    "gps_north": ("input", "m"), "gps_east": ("input", "m"), "psi": ("input", "rad"),
    "miss_distance": ("output", "m"), "rho": ("output", "rad"), "range": ("output", "m"),
    "mode": ("output", None), "phi_ref": ("output", "rad"), "waypoint_index": ("output", None),
    "mission_complete": ("output", None), "n_reached": ("output", None),
    "n_infeasible": ("output", None), "n_missed": ("output", None),
    "last_event": ("output", None), "course": ("output", "rad"), "h_ref": ("output", "m"),
    "cross_track": ("output", "m"), "track_angle_error": ("output", "rad"),
    "gps_v_north": ("input", "m/s"), "gps_v_east": ("input", "m/s"),
    "waypoints": ("parameter", None), "r_t": ("parameter", "m"), "R_min": ("parameter", "m"),
    "phi_r": ("parameter", "rad"), "rho_switch": ("parameter", "rad"),
    "sample_period": ("parameter", "s"),
}
OUTPUTS = [n for n, (c, _) in CONTRACT.items() if c == "output"]
WAYPOINTS = "40,0;40,60;0,60"


def make(waypoints=WAYPOINTS):
    slave = WaypointSupervisorSlave(instance_name="sup")
    slave.waypoints = waypoints
    slave.setup_experiment(0.0)
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    return slave


def trajectory(k):
    """A made-up flight path: (north, east, psi) at step k (0.02 s)."""
    t = 0.02 * k
    return 8.0 * t * math.cos(0.01 * t), 8.0 * t * math.sin(0.01 * t), 0.01 * t + 0.02 * t


def set_inputs(slave, k):
    slave.gps_north, slave.gps_east, slave.psi = trajectory(k)


def read(slave):
    return {n: getattr(slave, n) for n in OUTPUTS}


def test_model_description_matches_contract():
    slave = WaypointSupervisorSlave(instance_name="sup")
    root = slave.to_xml()
    assert root.find("DefaultExperiment").get("stepSize") == "0.02"
    found = {}
    for sv in root.find("ModelVariables"):
        child = sv[0]
        found[sv.get("name")] = (sv.get("causality"), child.get("unit"))
        assert sv.get("description")
        if child.tag in ("Integer", "Boolean") and sv.get("causality") == "output":
            assert sv.get("variability") == "discrete"
    for name, spec in CONTRACT.items():
        assert found[name] == spec, name
    assert found["sample_period"] and slave.sample_period == 0.02
    assert root.find("ModelStructure/InitialUnknowns") is not None
    assert root.find("CoSimulation").get("canGetAndSetFMUstate") == "true"


def _fmu_part(y):
    d = y._asdict()
    assert set(d) == set(OUTPUTS)
    return d


def test_outputs_equal_pure_functions():
    """The FMU runs the pure functions with its parameters (the data file's defaults) on
    its inputs (the GPS velocity at its start value where the trajectory gives none)."""
    slave = make()
    p = load_params(waypoints=WAYPOINTS)
    u0 = SupervisorInputs(0.0, 0.0, 0.0)
    state = initial_state(p, u0)
    assert read(slave) == pytest.approx(_fmu_part(output(0.0, state, u0, p)))
    for k in range(600):
        set_inputs(slave, k)
        u = SupervisorInputs(*trajectory(k))
        assert slave.do_step(0.02 * k, 0.02)
        state = update(0.02 * k, state, u, p)
        assert read(slave) == _fmu_part(output(0.02 * k, state, u, p))
    assert slave.n_reached >= 1  # the made-up path reaches the first waypoint


def test_snapshot_restore_reproduces_outputs():
    slave = make()
    for k in range(200):
        set_inputs(slave, k)
        slave.do_step(0.02 * k, 0.02)
    saved = slave._get_fmu_state()
    blob = WaypointSupervisorSlave._fmu_state_to_bytes(saved)   # strict-JSON serialisable
    assert b"NaN" not in blob and b"Infinity" not in blob
    first = []
    for k in range(200, 500):
        set_inputs(slave, k)
        slave.do_step(0.02 * k, 0.02)
        first.append(read(slave))
    slave._set_fmu_state(WaypointSupervisorSlave._fmu_state_from_bytes(blob))
    again = []
    for k in range(200, 500):
        set_inputs(slave, k)
        slave.do_step(0.02 * k, 0.02)
        again.append(read(slave))
    assert again == first
    # and into a fresh instance
    other = make()
    other._set_fmu_state(WaypointSupervisorSlave._fmu_state_from_bytes(blob))
    set_inputs(other, 200)
    other.do_step(4.0, 0.02)
    assert read(other) == first[0]


def test_long_step_equals_sampled_steps_and_short_step_holds():
    a, b = make(), make()
    for s in (a, b):
        set_inputs(s, 0)
    for k in range(5):
        a.do_step(0.02 * k, 0.02)
    b.do_step(0.0, 0.1)                  # 5 sample instants with held inputs
    assert read(a) == read(b)
    before = read(b)
    b.gps_north = 1000.0
    b.do_step(0.1, 0.01)                 # sample at t = 0.1 s runs
    b.do_step(0.11, 0.005)               # no sample instant in [0.11, 0.115): outputs hold
    after_hold = read(b)
    b.gps_north = 2000.0                 # a new input: a step that sampled would show it
    b.do_step(0.115, 0.005)              # [0.115, 0.12): no sample instant, outputs hold
    assert read(b) == after_hold
    assert before != after_hold


def test_malformed_waypoints_fail_initialisation_naming_entry():
    slave = WaypointSupervisorSlave(instance_name="sup")
    slave.waypoints = "40,0;40,sixty;0,60"
    slave.setup_experiment(0.0)
    slave.enter_initialization_mode()
    with pytest.raises(FmuCallError, match=r"entry 2 \('40,sixty'\)"):
        slave.exit_initialization_mode()
    assert any("entry 2" in m.msg and "WaypointParseError" in m.msg for m in slave.log_queue)


def test_bad_parameter_fails_initialisation():
    slave = WaypointSupervisorSlave(instance_name="sup")
    slave.r_t = -1.0
    slave.setup_experiment(0.0)
    slave.enter_initialization_mode()  # FMI 2.0: exit only from initialization mode
    with pytest.raises(FmuCallError, match="r_t"):
        slave.exit_initialization_mode()
