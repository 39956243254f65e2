"""A second, independent master: libcosim (libcosimpy, Open Simulation Platform) runs our FMUs.

What is compared, and why (the numbers are in docs/interop.md):

1. Same stepping scheme -> same samples. A feed-forward chain (plant -> supervisor, the
   plant on constant commands) has no loop, so libcosim's Jacobi scheme and our
   Gauss-Seidel give the same data flow. On a binary-exact grid (1/64 s, where
   t_k = k/64 and every step is exactly 1/64 s in floating point) libcosim and our master
   agree to 1e-9 on every output.
2. libcosim's time arithmetic. libcosim keeps integer nanoseconds but hands the FMU
   dt = double(t_{k+1}) - double(t_k), e.g. 0.019999999999999997 at t = 0.04 s, where
   our master passes 0.02 exactly. On the 0.02 s grid this alone moves the open-loop
   plant by ~1e-7 m in 10 s (the open-loop spiral mode amplifies last-bit differences).
3. The straight-line mission, closed loop. libcosim's fixed-step algorithm is Jacobi:
   every FMU steps from the outputs of the previous communication point, so the
   supervisor -> controller and controller -> plant paths each get one extra step
   (0.02 s) of delay compared with our Gauss-Seidel order (supervisor, controller,
   plant). An independent reference loop on fmpy, which implements exactly libcosim's
   scheme (Jacobi, its initialisation, its dt), reproduces libcosim to 1e-9; the same
   loop in Gauss-Seidel with exact dt reproduces our master to 1e-9. The remaining
   difference between the two masters is therefore the scheme (and the dt rounding),
   and it is bounded over the mission's well-flown window.

libcosim runs in a subprocess (``python this_file.py SPEC OUT``): its worker threads and
its own FMU unloading then never share a process with fmpy's instances. Skipped, with the
reason, only where libcosimpy cannot be installed (it is in the `test` extra).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
SCENARIO = REPO / "scenarios" / "straight.toml"
CONTROLLER_SRC = REPO / "src" / "mavigc" / "components" / "igc" / "fmu.py"
NS = 1_000_000_000

pytestmark = pytest.mark.integration

# ----------------------------------------------------------------- libcosim runner
# Runs in a subprocess; stdlib + libcosimpy only.
RUNNER = r'''
import json, sys
from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

log_output_level(CosimLogLevel.ERROR)
spec = json.load(open(sys.argv[1]))
if spec.get("ssp"):
    ex = CosimExecution.from_ssp_file(spec["ssp"])  # step sizes from the SSP annotations
    index = {i.name.decode(): i.index for i in ex.slave_infos()}
else:
    ex = CosimExecution.from_step_size(int(spec["step_ns"]))
    index = {}
    for role, path in spec["fmus"].items():
        index[role] = ex.add_local_slave(CosimLocalSlave(path, role))
var = {r: {v.name.decode(): (v.reference, CosimVariableType(v.type).name)
           for v in ex.slave_variables(i)} for r, i in index.items()}
if not spec.get("ssp"):
    setters = {"REAL": ex.real_initial_value, "INTEGER": ex.integer_initial_value,
               "BOOLEAN": ex.boolean_initial_value, "STRING": ex.string_initial_value}
    for role, starts in spec["starts"].items():
        for name, value in starts.items():
            vr, typ = var[role][name]
            assert setters[typ](index[role], vr, value), (role, name, value)
    def connect_integer(*args):
        # libcosimpy 0.0.6: connect_integer_variables calls a misspelt private attribute
        # (__connect_integer_variables; the wrapper is stored as __connect_int_variables).
        try:
            return ex.connect_integer_variables(*args)
        except AttributeError:
            return ex._CosimExecution__connect_int_variables(ex._CosimExecution__ptr, *args)

    connect = {"REAL": ex.connect_real_variables, "INTEGER": connect_integer,
               "BOOLEAN": ex.connect_boolean_variables}
    for fr, fv, tr, tv in spec["connections"]:
        vo, typ = var[fr][fv]
        vi, _ = var[tr][tv]
        assert connect[typ](index[fr], vo, index[tr], vi) == 0, (fr, fv, tr, tv)  # 0: success
obs = CosimObserver.create_last_value()
ex.add_observer(obs)
getters = {"REAL": obs.last_real_values, "INTEGER": obs.last_integer_values,
           "BOOLEAN": obs.last_boolean_values, "STRING": obs.last_string_values}
columns = spec["record"]
rows, times, error = [], [], ""
for k in range(spec["n_steps"]):
    if not ex.step(1):
        error = f"step {k} failed: {ex.status()}"
        break
    row = []
    for col in columns:
        role, name = col.split(".", 1)
        vr, typ = var[role][name]
        v = getters[typ](index[role], [vr])[0]
        row.append(v.decode() if isinstance(v, bytes) else float(v))
    rows.append(row)
    times.append(ex.status().current_time)
with open(sys.argv[2], "w") as f:
    json.dump({"columns": columns, "rows": rows, "time_ns": times, "error": error,
               "roles": sorted(index)}, f)
# Skip the exit handlers: pythonfmu 0.7.0's binary reads a freed PyState object in its
# library destructor at process exit (found with valgrind, see tests/c_host/fmu_host.c),
# which aborts now and then ("corrupted double-linked list") after the work is done.
sys.stdout.flush()
sys.stderr.flush()
import os
os._exit(0)
'''


def _libcosim_available() -> str:
    try:
        import libcosimpy  # noqa: F401
    except ImportError as exc:  # pragma: no cover - depends on the machine
        return f"libcosimpy cannot be installed/imported here: {exc}"
    return ""


@pytest.fixture(scope="module")
def libcosim(tmp_path_factory):
    """run(spec) -> result dict of RUNNER in a fresh subprocess."""
    reason = _libcosim_available()
    if reason:
        pytest.skip(reason)
    folder = tmp_path_factory.mktemp("libcosim")
    runner = folder / "libcosim_runner.py"
    runner.write_text(RUNNER)
    count = [0]

    def run(spec: dict) -> dict:
        count[0] += 1
        sp, op = folder / f"spec{count[0]}.json", folder / f"out{count[0]}.json"
        sp.write_text(json.dumps(spec))
        proc = subprocess.run([sys.executable, str(runner), str(sp), str(op)],
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, f"libcosim runner failed:\n{proc.stderr[-3000:]}"
        out = json.loads(op.read_text())
        assert out["error"] == "", out["error"]
        return out

    return run


# ----------------------------------------------------------------- helpers
def outputs_of(path: Path) -> list[tuple[str, str]]:
    from fmpy import read_model_description

    md = read_model_description(str(path))
    return [(v.name, v.type) for v in md.modelVariables
            if v.causality == "output" and v.type in ("Real", "Integer", "Boolean")]


def our_master(components, connections, order, duration):
    """Run our master (cosim.engine.run_system) on a hand-made System."""
    from mavigc.cosim.engine import run_system
    from mavigc.cosim.result import RunOptions
    from mavigc.cosim.system import Component, Connection, System

    system = System(components=tuple(Component(r, p, s, st) for r, p, s, st in components),
                    connections=tuple(Connection(*c) for c in connections), order=order)
    result = run_system(system, RunOptions(duration=duration))
    assert result.status == "complete", result.reason
    return result


def max_diffs(columns, a: np.ndarray, b: np.ndarray) -> dict[str, float]:
    d = np.abs(np.asarray(a, float) - np.asarray(b, float))
    return {c: float(np.nanmax(d[:, j])) if len(d) else 0.0 for j, c in enumerate(columns)}


def worst(diffs: dict[str, float]) -> tuple[str, float]:
    k = max(diffs, key=diffs.get)
    return k, diffs[k]


# ----------------------------------------------------------------- 1. same scheme
CHAIN_CONNECTIONS = [("plant", n, "supervisor", n) for n in ("gps_north", "gps_east", "psi")]
PLANT_START = {"rudder_cmd": 0.135, "elevator_cmd": -0.25}  # open loop, a gentle right turn


def test_same_scheme_libcosim_equals_our_master(built_fmus, libcosim):
    """Feed-forward plant -> supervisor on an exact binary grid (1/64 s): both masters pass
    the same t and dt and the same data flow, so every output agrees to 1e-9."""
    plant, sup = built_fmus("MavPlant"), built_fmus("WaypointSupervisor")
    step = 1 / 64  # [s] = 15 625 000 ns, exact in binary floating point
    starts = {"plant": {**PLANT_START, "substep": 1 / 256, "gps_period": 0.5},
              "supervisor": {"sample_period": step, "waypoints": "60.0,20.0;120.0,60.0"}}
    n = 640  # 10 s
    ours = our_master([("plant", plant, starts["plant"], step),
                       ("supervisor", sup, starts["supervisor"], step)],
                      CHAIN_CONNECTIONS, ("supervisor", "plant"), n * step)
    cols = [f"plant.{v}" for v, _ in outputs_of(plant)] + \
           [f"supervisor.{v}" for v, _ in outputs_of(sup)]
    lc = libcosim({"fmus": {"plant": str(plant), "supervisor": str(sup)},
                   "step_ns": round(step * NS), "n_steps": n, "starts": starts,
                   "connections": CHAIN_CONNECTIONS, "record": cols})
    assert lc["time_ns"][-1] == n * round(step * NS)
    mine = np.column_stack([ours.signal(c)[1:] for c in cols])
    diffs = max_diffs(cols, mine, np.array(lc["rows"]))
    name, value = worst(diffs)
    assert value <= 1e-9, f"{name} differs by {value:g} (all: {diffs})"
    # not vacuous: the MAV turned and the supervisor's geometry moved
    assert np.ptp(ours.signal("plant.psi")) > 0.3
    assert np.ptp(ours.signal("supervisor.rho")) > 0.3


def test_libcosim_passes_dt_as_a_difference_of_rounded_times(built_fmus, libcosim):
    """On the 0.02 s grid, libcosim's dt = double(t_{k+1}) - double(t_k) differs from 0.02 in
    the last bits. A reference loop on fmpy with exactly that dt matches libcosim to 1e-9
    over all 10 s; our master (exact 0.02) differs only by that rounding, amplified by the
    open-loop dynamics: bounded by 1e-8 on every output while the attitude stays clear of
    the 3-2-1 Euler singularity (|theta| < 80 deg). The open-loop plant tumbles; near
    theta = 90 deg the Euler rates divide by cos(theta) and any round-off difference
    grows without bound (measured: 1e-9 -> 1e-2 in one tick at 0.002 rad from it), so
    past that point the two runs are not comparable to round-off by any master."""
    plant, sup = built_fmus("MavPlant"), built_fmus("WaypointSupervisor")
    starts = {"plant": dict(PLANT_START), "supervisor": {"waypoints": "60.0,20.0;120.0,60.0"}}
    n = 500
    cols = [f"plant.{v}" for v, _ in outputs_of(plant)] + \
           [f"supervisor.{v}" for v, _ in outputs_of(sup)]
    lc = libcosim({"fmus": {"plant": str(plant), "supervisor": str(sup)},
                   "step_ns": 20_000_000, "n_steps": n, "starts": starts,
                   "connections": CHAIN_CONNECTIONS, "record": cols})
    dts = {(k + 1) * 0.02 - k * 0.02 for k in range(n)}
    assert len(dts) > 1  # the rounding really happens on this grid
    ref = reference_loop({"plant": plant, "supervisor": sup}, starts, CHAIN_CONNECTIONS,
                         ("supervisor", "plant"), n, scheme="jacobi", dt="libcosim")
    diffs = max_diffs(cols, ref.rows(cols), np.array(lc["rows"]))
    assert worst(diffs)[1] <= 1e-9, worst(diffs)
    ours = our_master([("plant", plant, starts["plant"], 0.02),
                       ("supervisor", sup, starts["supervisor"], 0.02)],
                      CHAIN_CONNECTIONS, ("supervisor", "plant"), n * 0.02)
    mine = np.column_stack([ours.signal(c)[1:] for c in cols])
    theta = np.abs(ours.signal("plant.theta")[1:])
    clear = int(np.argmax(theta >= np.deg2rad(80.0))) if (theta >= np.deg2rad(80.0)).any() \
        else len(theta)
    assert clear >= 150, f"only {clear} ticks before the Euler singularity: not a test"
    diffs = max_diffs(cols, mine[:clear], np.array(lc["rows"])[:clear])
    name, value = worst(diffs)
    assert value <= 1e-8, f"{name}: {value:g} (first {clear} ticks)"
    print(f"dt-rounding differences (ours vs libcosim, first {clear} ticks open loop):",
          {k: f"{v:.2e}" for k, v in diffs.items() if v})


# ----------------------------------------------------------------- reference loop
class RefRun:
    def __init__(self, columns, rows):
        self.columns, self._rows = columns, np.array(rows, float)

    def rows(self, cols):
        idx = [self.columns.index(c) for c in cols]
        return self._rows[:, idx]


def reference_loop(fmus, starts, connections, order, n, scheme, dt):
    """An independent master on fmpy (the conformance driver's Instance):

    scheme "jacobi": libcosim's fixed_step_algorithm (every FMU steps from the outputs
    of the previous communication point; transfer after all steps);
    scheme "gauss-seidel": our master (in `order`, each reads the latest outputs).
    dt "libcosim": double(t_{k+1}) - double(t_k); "exact": the step itself.
    Initialisation as both masters do it: start values, then outputs -> inputs once in
    initialisation mode, exit, and the post-initialisation outputs feed the first step.
    """
    from test_conformance import Fmu, Instance

    files = {r: Fmu(p) for r, p in fmus.items()}
    inst = {r: Instance(files[r], r, starts.get(r), None, init=False) for r in fmus}
    out_names = {r: [v.name for v in files[r].outputs] for r in fmus}

    def get(r):
        return dict(zip(out_names[r], inst[r].outputs(), strict=True))

    try:
        for r, i in inst.items():
            i.slave.setupExperiment(startTime=0.0)
            for k, v in (starts.get(r) or {}).items():
                if files[r].var[k].causality == "parameter":
                    i.set(k, v)
            i.slave.enterInitializationMode()
            for k, v in (starts.get(r) or {}).items():
                i.set(k, v)
        latest = {r: get(r) for r in fmus}
        for fr, fv, tr, tv in connections:
            inst[tr].set(tv, latest[fr][fv])
        for i in inst.values():
            i.slave.exitInitializationMode()
        latest = {r: get(r) for r in fmus}
        columns = [f"{r}.{v}" for r in fmus for v in out_names[r]]
        rows = []
        for k in range(n):
            t = k * 20_000_000 / NS
            h = ((k + 1) * 20_000_000 / NS - t) if dt == "libcosim" else 0.02
            snapshot = {r: dict(v) for r, v in latest.items()}
            for r in order:
                src = snapshot if scheme == "jacobi" else latest
                for fr, fv, tr, tv in connections:
                    if tr == r:
                        inst[r].set(tv, src[fr][fv])
                inst[r].slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)
                latest[r] = get(r)
            rows.append([latest[r][v] for r in fmus for v in out_names[r]])
        return RefRun(columns, rows)
    finally:
        for i in inst.values():
            i.close()
        for f in files.values():
            f.close()


# ----------------------------------------------------------------- 3. the mission
def _scenario_system(built_fmus, tmp_path):
    """The straight scenario with the FMUs of this session's build."""
    from mavigc.mission.scenario import build_system, load_scenario

    text = SCENARIO.read_text()
    from native_support import mission_fmus

    fmus = mission_fmus(built_fmus)
    for role, path in fmus.items():
        text = text.replace(f"[{role}]\n", f"[{role}]\nfmu = \"{path}\"\n", 1)
    path = tmp_path / "straight.toml"
    path.write_text(text)
    scenario = load_scenario(path)
    system, options = build_system(scenario)
    return scenario, system, options, fmus


def test_straight_mission_libcosim_vs_our_master(built_fmus, libcosim, tmp_path):
    """The straight-line mission's three FMUs under libcosim, same step and connections."""
    if not CONTROLLER_SRC.is_file():
        pytest.skip("controller FMU not built yet")
    from mavigc.cosim.engine import run_system

    scenario, system, options, fmus = _scenario_system(built_fmus, tmp_path)
    ours = run_system(system, options)
    n = len(ours.time) - 1  # the ticks our master ran (it may stop early, e.g. a stall)
    assert n > 100
    cols = [c for c in ours.columns]
    starts = {c.role: dict(c.parameters) for c in system.components}
    conns = [(c.from_role, c.from_var, c.to_role, c.to_var) for c in system.connections]
    lc = libcosim({"fmus": {r: str(p) for r, p in fmus.items()}, "step_ns": system.tick_ns,
                   "n_steps": n, "starts": starts, "connections": conns, "record": cols})
    lc_rows = np.array(lc["rows"], float)
    mine = ours.data[1:, :]

    # (a) libcosim's scheme, re-implemented independently, reproduces libcosim.
    jac = reference_loop(fmus, starts, conns, system.order, n, "jacobi", "libcosim")
    d_a = max_diffs(cols, jac.rows(cols), lc_rows)
    assert worst(d_a)[1] <= 1e-9, f"libcosim vs Jacobi reference: {worst(d_a)}"
    # (b) the same loop in Gauss-Seidel with exact dt reproduces our master.
    gs = reference_loop(fmus, starts, conns, system.order, n, "gauss-seidel", "exact")
    d_b = max_diffs(cols, gs.rows(cols), mine)
    assert worst(d_b)[1] <= 1e-9, f"our master vs Gauss-Seidel reference: {worst(d_b)}"
    # (c) the dt rounding alone (Gauss-Seidel with libcosim's dt vs our master) is noise:
    # 1e-13 while flying, ~1e-9 in the pitch rate once our run stalls (bound 1e-8).
    gs_lib = reference_loop(fmus, starts, conns, system.order, n, "gauss-seidel", "libcosim")
    d_dt = max_diffs(cols, gs_lib.rows(cols), mine)
    assert worst(d_dt)[1] <= 1e-8, f"dt rounding alone: {worst(d_dt)}"
    # (d) what is left is the scheme: Jacobi = Gauss-Seidel plus one step (0.02 s) of
    # delay on supervisor -> controller and controller -> plant. (a)-(c) prove that this is
    # the whole difference, exactly. Its size is the closed loop's sensitivity to that extra
    # delay, not a property of either master: it is measured and reported (first 2 s and the
    # whole run, libcosim_vs_ours.json), and it must be non-zero (libcosim really is Jacobi).
    step = system.tick
    w = int(round(2.0 / step))
    d_w = max_diffs(cols, lc_rows[:w], mine[:w])
    assert d_w["plant.phi"] > 0.0 and d_w["controller.rudder_cmd"] > 0.0
    d_all = max_diffs(cols, lc_rows, mine)
    report = {"ran_s": n * step, "ours_status": ours.status, "ours_reason": ours.reason,
              "libcosim_minus_ours_first_2s": d_w, "libcosim_minus_ours_whole_run": d_all,
              "scheme_difference_note": "Jacobi adds one 0.02 s step of delay on two links",
              "libcosim_vs_jacobi_reference": d_a,
              "ours_vs_gauss_seidel_reference": d_b, "dt_rounding_only": d_dt}
    (tmp_path / "libcosim_vs_ours.json").write_text(json.dumps(report, indent=1))
    keys = ("plant.north", "plant.east", "plant.h", "plant.phi", "plant.theta", "plant.psi",
            "plant.airspeed", "controller.elevator_cmd", "supervisor.miss_distance")
    for k, v in report.items():
        print(k, {c: f"{v[c]:.3g}" for c in keys if c in v} if isinstance(v, dict) else v)


# ----------------------------------------------------------------- SSP export
def test_export_ssp_runs_in_libcosim_with_parameters_applied(built_fmus, libcosim, tmp_path):
    """`mav-igc export-ssp` -> libcosim loads the .ssp (step sizes from its annotation) and
    runs it; the run equals libcosim driven directly with the scenario's parameters (so
    every binding was applied), and a changed parameter in the scenario shows up."""
    if not CONTROLLER_SRC.is_file():
        pytest.skip("controller FMU not built yet")
    from fmpy.ssp.ssd import read_ssd

    from mavigc.mission.cli import main

    scenario, system, _options, fmus = _scenario_system(built_fmus, tmp_path)
    ssp = tmp_path / "straight.ssp"
    assert main(["export-ssp", str(scenario.path), "--out", str(ssp)]) == 0
    ssd = read_ssd(str(ssp), validate=True)  # SSP 1.0 XSD (fmpy ships it)
    assert sorted(e.name for e in ssd.system.elements) == ["controller", "plant", "supervisor"]
    assert len(ssd.system.connections) == len(system.connections)
    with zipfile.ZipFile(ssp) as zf:
        names = set(zf.namelist())
    assert {"resources/MavPlant.fmu", "resources/IgcController.fmu",
            "resources/WaypointSupervisor.fmu", "SystemStructure.ssd"} <= names

    n = 300
    cols = ["plant.north", "plant.east", "plant.h", "plant.psi", "supervisor.range",
            "supervisor.waypoint_index", "controller.elevator_cmd", "controller.thrust_cmd"]
    starts = {c.role: dict(c.parameters) for c in system.components}
    conns = [(c.from_role, c.from_var, c.to_role, c.to_var) for c in system.connections]
    direct = libcosim({"fmus": {r: str(p) for r, p in fmus.items()}, "step_ns": system.tick_ns,
                       "n_steps": n, "starts": starts, "connections": conns, "record": cols})
    via_ssp = libcosim({"ssp": str(ssp), "n_steps": n, "record": cols})
    assert via_ssp["time_ns"][:3] == [system.tick_ns, 2 * system.tick_ns, 3 * system.tick_ns]
    d = max_diffs(cols, np.array(via_ssp["rows"]), np.array(direct["rows"]))
    assert worst(d)[1] <= 1e-9, d

    # a changed binding changes the run: start 30 m east and 25 m high
    text = scenario.path.read_text().replace("init_east = 0.0", "init_east = 30.0")
    text = text.replace("init_h = 20.0", "init_h = 25.0")
    moved = tmp_path / "moved.toml"
    moved.write_text(text)
    ssp2 = tmp_path / "moved.ssp"
    assert main(["export-ssp", str(moved), "--out", str(ssp2)]) == 0
    run2 = libcosim({"ssp": str(ssp2), "n_steps": 5, "record": ["plant.east", "plant.h"]})
    assert math.isclose(run2["rows"][0][0], 30.0, abs_tol=0.05)
    assert math.isclose(run2["rows"][0][1], 25.0, abs_tol=0.05)


def test_export_ssp_bad_input_exits_2(tmp_path, capsys):
    from mavigc.mission.cli import main

    assert main(["export-ssp", str(tmp_path / "missing.toml"), "--out",
                 str(tmp_path / "x.ssp")]) == 2
    assert "scenario file not found" in capsys.readouterr().err
    assert main(["export-ssp", str(SCENARIO), "--out", str(tmp_path / "x.zip")]) == 2
    assert "must end in '.ssp'" in capsys.readouterr().err
    assert not (tmp_path / "x.zip").exists()
    bad = tmp_path / "bad.toml"
    bad.write_text(SCENARIO.read_text().replace("duration = 90.0", "duration = -1.0"))
    assert main(["export-ssp", str(bad), "--out", str(tmp_path / "b.ssp")]) == 2
    assert "key 'duration'" in capsys.readouterr().err
    assert not (tmp_path / "b.ssp").exists()


def test_ssp_rates_annotation_format(built_fmus, tmp_path):
    """The documented rates annotation: exact ns tick, scheme, order, per-component step."""
    if not CONTROLLER_SRC.is_file():
        pytest.skip("controller FMU not built yet")
    import xml.etree.ElementTree as ET

    from mavigc.mission.ssp import NS as SSPNS
    from mavigc.mission.ssp import RATES_ANNOTATION, export_ssp

    scenario, system, _o, _f = _scenario_system(built_fmus, tmp_path)
    ssp = export_ssp(scenario.path, tmp_path / "r.ssp")
    with zipfile.ZipFile(ssp) as zf:
        root = ET.fromstring(zf.read("SystemStructure.ssd"))
    ann = [a for a in root.iter(f"{{{SSPNS['ssc']}}}Annotation")
           if a.get("type") == RATES_ANNOTATION]
    assert len(ann) == 1
    rates = ann[0].find(f"{{{SSPNS['mig']}}}Rates")
    assert rates.get("tick_ns") == str(system.tick_ns) == "20000000"
    assert rates.get("algorithm") == "gauss-seidel"
    assert rates.get("order").split() == list(system.order)
    comps = {c.get("name"): int(c.get("step_ns")) for c in rates}
    assert comps == {c.role: c.step_ns for c in system.components}
    osp = root.find(f".//{{{SSPNS['osp']}}}FixedStepAlgorithm")
    assert float(osp.get("baseStepSize")) == system.tick


if __name__ == "__main__":  # pragma: no cover - manual use: python this_file.py SPEC OUT
    exec(compile(RUNNER, "libcosim_runner.py", "exec"))
