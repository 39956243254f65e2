"""tests/test_conformance.py's FMU checks, run on the native FMUs (issue 14): the same
static checks (fmpy validate, units, causality/variability/initial, DefaultExperiment,
descriptions, capability flags) and behaviour (FMU state and its serialization restore
the trajectory, variable steps, reset, two instances in one process), plus what only a
native FMU can show: the native and the pythonfmu build of a component side by side in
one process, each equal to its solo run; and mavigc.fmi.base's initialization-mode rule (the
outputs read there follow the values set there), native == pythonfmu.
"""

from __future__ import annotations

import pytest

import test_conformance as tc
from native_support import native_fmu

pytestmark = pytest.mark.integration


def _native_names():
    from mavigc.mission.buildcli import NATIVE as SPECS

    return list(SPECS)


@pytest.fixture(params=_native_names())
def fmu(request):
    return request.param, native_fmu(request.param)


CHECKS = ["test_fmpy_validate_reports_no_problem", "test_every_real_has_a_defined_unit",
          "test_causality_variability_initial", "test_default_experiment_is_the_component_rate",
          "test_descriptions_say_what_each_variable_is", "test_capability_flags_are_deliberate",
          "test_fmu_state_restores_the_trajectory", "test_variable_step_claim_holds",
          "test_reset_gives_the_trajectory_of_a_fresh_instance",
          "test_two_instances_in_one_process_stay_independent"]


@pytest.mark.parametrize("check", CHECKS)
def test_conformance_check_holds_for_the_native_fmu(fmu, check):
    name, _path = fmu
    if check == "test_variable_step_claim_holds":
        from fmpy import read_model_description

        if not read_model_description(str(fmu[1])).coSimulation.\
                canHandleVariableCommunicationStepSize:
            pytest.skip(f"{name} declares a fixed communication step")
    getattr(tc, check)(fmu)


def test_native_and_pythonfmu_builds_share_a_process(fmu, built_fmus):
    """Interleaved in one process: a native and a pythonfmu instance of the same component
    (same modelIdentifier, different binaries), each equal to its own solo run."""
    name, path = fmu
    solo_native = tc.trajectory(path, name, 80, tc.BASE_START.get(name))
    solo_python = tc.trajectory(built_fmus(name), name, 80, tc.BASE_START.get(name))
    fa, fb = tc.Fmu(path), tc.Fmu(built_fmus(name))
    try:
        a = tc.Instance(fa, "native", tc.BASE_START.get(name), tc.DRIVES[name])
        b = tc.Instance(fb, "python", tc.BASE_START.get(name), tc.DRIVES[name])
        ra, rb = [a.outputs()], [b.outputs()]
        for k in range(80):
            a.step(k * tc.STEP, tc.STEP)
            b.step(k * tc.STEP, tc.STEP)
            ra.append(a.outputs())
            rb.append(b.outputs())
        a.close()
        b.close()
    finally:
        fa.close()
        fb.close()
    tc.assert_rows_equal(solo_native, ra, f"{name}: native beside pythonfmu")
    tc.assert_rows_equal(solo_python, rb, f"{name}: pythonfmu beside native")


# inputs set in initialization mode, per FMU: the outputs there must follow them
_INIT_INPUTS = {
    "MavPlant": {"thrust_cmd": 0.6, "wind_north": 2.0, "wind_east": -1.0},
    "IgcController": {"h": 23.0, "mode": 1, "range": 12.0, "airspeed": 9.0},
    "BaselineController": {"h": 23.0, "mode": 1, "range": 12.0, "airspeed": 9.0,
                           "cross_track": 4.0},
    "WaypointSupervisor": {"gps_north": 30.0, "gps_east": 12.0, "psi": 0.4,
                           "gps_v_north": 7.0, "gps_v_east": 3.0},
}
_INIT_PARAMETER = {"MavPlant": ("init_h", 31.0), "IgcController": ("transfer_time", 0.5),
                   "BaselineController": ("guidance", "l1"),
                   "WaypointSupervisor": ("waypoints", "40,10,33;90,0")}


def test_outputs_in_initialization_mode_follow_the_inputs_set(fmu, built_fmus):
    """mavigc.fmi.base's rule (`_get` / `_set`): a value set in initialization mode makes the
    next fmi2Get* there recompute the initial outputs from the values now set (what a
    master's repeated outputs -> inputs passes rely on); native == pythonfmu at each read."""
    name, path = fmu

    def reads(p):
        f = tc.Fmu(p)
        try:
            inst = tc.Instance(f, "i", None, None, init=False)
            inst.slave.setupExperiment(startTime=0.0)
            inst.slave.enterInitializationMode()
            rows = [inst.outputs()]
            for k, v in _INIT_INPUTS[name].items():
                inst.set(k, v)
            rows += [inst.outputs(), inst.outputs()]  # recomputed once, then as they are
            inst.set(*_INIT_PARAMETER[name])
            rows.append(inst.outputs())
            inst.slave.exitInitializationMode()
            rows.append(inst.outputs())
            inst.close()
            return rows
        finally:
            f.close()

    got, ref = reads(path), reads(built_fmus(name))
    tc.assert_rows_equal(ref, got, f"{name}: outputs read in initialization mode")
    if name in ("IgcController", "BaselineController"):
        assert got[1] == got[2] == got[3]  # no input reaches them (the trim is held)
    else:
        assert got[1] != got[0] and got[3] != got[1], name  # they followed the inputs
    assert got[4] == got[3]  # exit: the same values, parameters final
