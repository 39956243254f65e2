"""The in-process executor (`cosim.direct`, via `mission.run.run_direct`) against the FMU
master on the same scenario, row by row.

Reference: the FMU master (`cosim.engine.run_system` through fmpy) running the built
MavPlant and WaypointSupervisor FMUs on the rectangle (scenarios/rectangle.toml, paper
section V). The direct loop calls the same functions in the same Gauss-Seidel order on
the same integer tick grid, and doubles cross the FMI boundary unchanged, so the rows
must agree to round-off (we ask for 1e-12 relative, 1e-12 absolute per signal; in
practice they are bit-identical). This equality is what makes the benchmark's overhead
ratio (FMU master / direct) a comparison of like with like.

Two controllers: the open-loop trim stand-in (tests/master_toys/standin_igc.py against
`mission.run.TRIM_HOLD`), always; and the real IgcController FMU against
`igc.law`, once that FMU can be built.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mavigc.cosim.engine import run_system
from mavigc.mission.run import TRIM_HOLD, run_direct
from mavigc.mission.scenario import build_system, load_scenario

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[1]


def _scenario(tmp_path: Path, plant: Path, supervisor: Path, controller: Path | None,
              duration: float | None = None, validate: bool = True) -> Path:
    """scenarios/rectangle.toml with the FMU paths set (same keys otherwise)."""
    text = (ROOT / "scenarios" / "rectangle.toml").read_text()
    text = text.replace("[plant.parameters]", f'[plant]\nfmu = "{plant}"\n\n[plant.parameters]')
    text = text.replace("[supervisor]\n", f'[supervisor]\nfmu = "{supervisor}"\n')
    if duration is not None:
        text = text.replace("duration = 160.0", f"duration = {duration}")
    if controller is not None:
        text += f'\n[controller]\nfmu = "{controller}"\n'
    if not validate:
        text += "\n[system]\nvalidate = false\n"
    path = tmp_path / "rectangle.toml"
    path.write_text(text)
    return path


def _fmu_run(path: Path, scheme: str | None = None):
    scenario = load_scenario(path)
    if scheme is not None:
        from dataclasses import replace

        scenario = replace(scenario, scheme=scheme)
    system, options = build_system(scenario)
    return run_system(system, options)


#: Row 0 (after initialisation) used to differ in plant.thrust: the engine's one
#: outputs->inputs pass runs inside initialization mode, and the FMUs published their
#: initial outputs only at exit. They now publish them at enter too, so no row is exempt.
KNOWN_ROW0: set[str] = set()


def _compare(fmu, direct):
    assert direct.result.status == fmu.status, (direct.result.reason, fmu.reason)
    assert direct.result.reason == fmu.reason
    assert len(direct.result.time) == len(fmu.time)
    np.testing.assert_array_equal(direct.result.time, fmu.time)
    missing = [c for c in fmu.columns if not direct.result.has(c)]
    assert not missing, missing
    for c in fmu.columns:
        first = 1 if c in KNOWN_ROW0 else 0
        np.testing.assert_allclose(direct.result.signal(c)[first:], fmu.signal(c)[first:],
                                   rtol=1e-12, atol=1e-12, err_msg=c)


HOLD = {"controller": TRIM_HOLD}


@pytest.fixture(scope="module")
def standin_igc(toy_fmu):
    return toy_fmu("standin_igc")


def test_direct_equals_fmu_master_open_loop(tmp_path, built_fmus, standin_igc):
    # open loop from the paper's initial conditions: ends in ground contact at ~11 s,
    # which also checks that both stop on the same tick with the same reason
    path = _scenario(tmp_path, built_fmus("MavPlant"), built_fmus("WaypointSupervisor"),
                     standin_igc, validate=False)
    fmu = _fmu_run(path)
    direct = run_direct(path, steppers=HOLD)
    assert fmu.status == "failed" and "ground contact" in fmu.reason
    _compare(fmu, direct)
    assert direct.summary["waypoints"] and direct.summary["status"] == "failed"


def test_direct_without_stops_runs_the_duration(tmp_path, built_fmus):
    path = _scenario(tmp_path, built_fmus("MavPlant"), built_fmus("WaypointSupervisor"),
                     None, duration=2.0)
    run = run_direct(path, steppers=HOLD, stop=False, record=False, profile=True)
    assert run.ticks == 100 and run.result.data.shape[0] == 1
    assert run.result.time[-1] == pytest.approx(2.0)
    assert set(run.profile) == {"plant", "controller", "supervisor", "loop"}


def test_direct_equals_fmu_master_multirate(tmp_path, built_fmus, standin_igc):
    # the supervisor at 0.04 s (every other tick) and the plant at 0.02 s: the schedule of
    # both executors is the same lcm-periodic table
    path = _scenario(tmp_path, built_fmus("MavPlant"), built_fmus("WaypointSupervisor"),
                     standin_igc, duration=3.0, validate=False)
    path.write_text(path.read_text().replace("[supervisor]\n", "[supervisor]\nstep = 0.04\n"))
    fmu = _fmu_run(path)
    _compare(fmu, run_direct(path, steppers=HOLD))


def test_direct_equals_fmu_master_closed_loop(tmp_path, built_fmus):
    ctl = built_fmus("IgcController")  # a build failure is a failure, never a skip
    path = _scenario(tmp_path, built_fmus("MavPlant"), built_fmus("WaypointSupervisor"), ctl)
    fmu = _fmu_run(path)
    direct = run_direct(path)
    _compare(fmu, direct)
    from mavigc.mission.results import summarize

    ref = summarize(fmu, direct.scenario.name, direct.scenario.waypoints)
    for key in ("status", "reason", "waypoints", "metrics"):
        assert direct.summary[key] == ref[key], key


def test_direct_equals_fmu_master_jacobi(tmp_path, built_fmus):
    # Jacobi stepping (every component reads the outputs of the start of the tick) through
    # both executors: the same rows, to the end of the mission
    path = _scenario(tmp_path, built_fmus("MavPlant"), built_fmus("WaypointSupervisor"),
                     built_fmus("IgcController"))
    fmu = _fmu_run(path, scheme="jacobi")
    direct = run_direct(path, scheme="jacobi")
    _compare(fmu, direct)
    gs = run_direct(path)  # and Jacobi is not Gauss-Seidel: the rows differ from tick 1
    assert not np.array_equal(gs.result.data[1:3], direct.result.data[1:3])
