"""One timed workload in its own process, pinned to one core (`python -m benchmarks.worker
KIND SCENARIO REPEATS [TICKS]`); prints one JSON line with every repetition.

KIND: fmu (cosim.engine through fmpy), fmu-cached (the same inside cosim.engine.fmu_cache:
FMUs extracted once per process), jsbsim (JSBSim's c172x, the peer workload), direct
(cosim.direct, no FMI), profile (direct
with per-component timers), libcosim (libcosimpy on the same FMUs and step), probe (a
fixed pure-Python loop: how fast the machine is right now, to see its drift), bridge (the
FMI calls the master makes per tick, and the cost of the cheapest one: a getReal of one
variable, through fmpy's ctypes and pythonfmu's C++-to-Python bridge, per FMU).
Each repetition is a complete mission: load/instantiate, run, free (fmu, libcosim).
"""

from __future__ import annotations

import json
import os
import sys
import time


def pin_one_core() -> int:
    """Pin this process to one core it is allowed on (the first); return it."""
    core = min(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {core})
    return core


def _fmu(path, repeats):
    from dataclasses import replace

    from mavigc.cosim.engine import run_system
    from mavigc.mission.scenario import build_system, load_scenario

    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        system, options = build_system(load_scenario(path))
        t1 = time.perf_counter()
        c1 = time.process_time()
        r = run_system(system, options)
        t2 = time.perf_counter()
        cpu = time.process_time() - c1  # this process's CPU time: a shared machine's
        # other load lengthens the wall time but not this (much)
        # fixed cost: unzip, load, instantiate, initialise, one tick, free
        one = replace(options, duration=system.tick)
        t3 = time.perf_counter()
        c3 = time.process_time()
        run_system(system, one)
        fixed = time.perf_counter() - t3
        fixed_cpu = time.process_time() - c3
        out.append({"wall_s": t2 - t1, "cpu_s": cpu, "prepare_s": t1 - t0, "fixed_s": fixed,
                    "fixed_cpu_s": fixed_cpu,
                    "sim_s": r.sim_time_s,
                    "ticks": len(r.time) - 1, "status": r.status, "reason": r.reason})
    return out


def _fmu_cached(path, repeats):
    """The fmu workload inside `cosim.engine.fmu_cache()` (each FMU extracted once per
    process, as a campaign helper flies them): the fixed cost without the unzip."""
    from mavigc.cosim.engine import fmu_cache

    with fmu_cache():
        return _fmu(path, repeats)


JSBSIM_SIM_S = 95.0  # [s] simulated, the rectangle's length
JSBSIM_DT = 1.0 / 120.0  # [s] JSBSim's default rate


def jsbsim_flight(fdm_factory=None) -> tuple[float, float, float]:
    """JSBSim's c172x from Python, its own autopilot holding altitude and turning (a new
    heading every 15 s), 95 s at 1/120 s: (simulated s, CPU s of the loop, CPU s of the
    set-up: load the model, trim-free initial conditions, engine running)."""
    import jsbsim

    c0 = time.process_time()
    fdm = jsbsim.FGFDMExec(None)
    fdm.set_debug_level(0)
    fdm.load_model("c172x")
    fdm.set_dt(JSBSIM_DT)
    for k, v in (("ic/h-sl-ft", 3000.0), ("ic/vc-kts", 100.0), ("ic/psi-true-deg", 0.0),
                 ("ic/gamma-deg", 0.0)):
        fdm[k] = v
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    fdm["fcs/mixture-cmd-norm"] = 0.9
    fdm["fcs/throttle-cmd-norm"] = 0.85
    fdm["ap/altitude_setpoint"] = 3000.0
    fdm["ap/altitude_hold"] = 1
    fdm["ap/heading_hold"] = 1
    fdm["ap/heading_setpoint"] = 0.0
    c1 = time.process_time()
    n = int(round(JSBSIM_SIM_S / JSBSIM_DT))
    per_turn = int(round(15.0 / JSBSIM_DT))
    for i in range(n):
        if i % per_turn == 0:
            fdm["ap/heading_setpoint"] = (90.0 * (i // per_turn)) % 360.0
        fdm.run()
    c2 = time.process_time()
    return fdm.get_sim_time(), c2 - c1, c1 - c0


def _jsbsim(repeats):
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        sim, loop_cpu, setup_cpu = jsbsim_flight()
        out.append({"wall_s": time.perf_counter() - t0, "sim_s": sim, "cpu_s": loop_cpu,
                    "setup_cpu_s": setup_cpu})
    return out


def _direct(path, repeats, profile=False):
    from benchmarks.scenario import real_controller_available
    from mavigc.mission.run import TRIM_HOLD, run_direct
    from mavigc.mission.scenario import load_scenario

    sc = load_scenario(path)
    ctl_fmu = sc.component("controller").fmu
    real = real_controller_available(ctl_fmu.parent) is None and ctl_fmu.name == \
        "IgcController.fmu"
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        c0 = time.process_time()
        r = run_direct(path, steppers=None if real else {"controller": TRIM_HOLD},
                       profile=profile)
        t1 = time.perf_counter()
        out.append({"wall_s": t1 - t0, "cpu_s": time.process_time() - c0,
                    "loop_s": r.result.wall_time_s,
                    "sim_s": r.result.sim_time_s, "ticks": r.ticks,
                    "status": r.result.status, "reason": r.result.reason,
                    "profile": r.profile})
    return out


def _libcosim(path, repeats, ticks):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    from mavigc.cosim.system import NS_PER_S
    from mavigc.mission.scenario import build_system, load_scenario

    log_output_level(CosimLogLevel.ERROR)
    sc = load_scenario(path)
    step_ns = build_system(sc)[0].tick_ns  # the master's tick [ns], the same step for libcosim
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        c0 = time.process_time()
        ex = CosimExecution.from_step_size(step_ns)
        index, variables = {}, {}
        for c in sc.components:
            index[c.role] = ex.add_local_slave(CosimLocalSlave(str(c.fmu), c.role))
            variables[c.role] = {v.name.decode(): v for v in ex.slave_variables(index[c.role])}
        for c in sc.components:
            for name, value in c.parameters.items():
                v = variables[c.role][name]
                i, vr = index[c.role], v.reference
                if isinstance(value, str):
                    ok = ex.string_initial_value(i, vr, value)
                elif isinstance(value, bool):
                    ok = ex.boolean_initial_value(i, vr, value)
                elif v.type == 1:  # integer
                    ok = ex.integer_initial_value(i, vr, int(value))
                else:
                    ok = ex.real_initial_value(i, vr, float(value))
                if not ok:
                    raise RuntimeError(f"libcosim: initial value {c.role}.{name} not set")
        for con in sc.connections:
            src = variables[con.from_role][con.from_var]
            dst = variables[con.to_role][con.to_var]
            args = (index[con.from_role], src.reference, index[con.to_role], dst.reference)
            if src.type == 1:
                # libcosimpy 0.0.6: connect_integer_variables calls a misspelt private
                # attribute (AttributeError); the wrapped C function itself is fine
                rc = ex._CosimExecution__connect_int_variables(ex._CosimExecution__ptr, *args)
            else:
                rc = ex.connect_real_variables(*args)
            if rc != 0:
                raise RuntimeError(f"libcosim: connection {con} failed ({rc})")
        # a last-value observer reads every variable after each step, as our master
        # reads (and records) every output; it also gives the final state to check
        obs = CosimObserver.create_last_value()
        ex.add_observer(obs)
        t1 = time.perf_counter()
        c1 = time.process_time()
        ex.step(ticks)
        t2 = time.perf_counter()
        loop_cpu = time.process_time() - c1
        pv, sv = variables["plant"], variables["supervisor"]
        final = dict(zip(("north", "east", "h"), obs.last_real_values(
            index["plant"], [pv[n].reference for n in ("north", "east", "h")]), strict=True))
        # did libcosim fly the same mission to completion? (it steps the ticks our run
        # needed; its default is a Jacobi-like fixed-step scheme)
        final["mission_complete"] = bool(obs.last_boolean_values(
            index["supervisor"], [sv["mission_complete"].reference])[0])
        final["n_reached"] = int(obs.last_integer_values(
            index["supervisor"], [sv["n_reached"].reference])[0])
        del ex, obs
        t3 = time.perf_counter()
        out.append({"wall_s": t3 - t0, "cpu_s": time.process_time() - c0,
                    "setup_s": t1 - t0, "loop_s": t2 - t1, "loop_cpu_s": loop_cpu,
                    "sim_s": ticks * step_ns / NS_PER_S, "ticks": ticks, "final": final})
    return out


def _probe(repeats):
    """A fixed interpreter workload (2 million multiply-adds), the machine-speed probe."""
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        c0 = time.process_time()
        acc = 0
        for i in range(2_000_000):
            acc += i * i
        out.append({"wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0,
                    "check": acc % 1000})
    return out


def _bridge(path, repeats):
    """Calls per tick of the engine's plan (one set per connected input type, one doStep,
    one get per output type, per component, divided by its period in ticks) and the
    median cost of a one-variable
    getReal on each FMU [us] (best of `repeats` medians)."""
    import ctypes
    import shutil
    import statistics

    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    from mavigc.mission.scenario import build_system, load_scenario

    system, _options = build_system(load_scenario(path))
    calls, get1 = {}, {}
    for c in system.components:
        itf = c.interface
        in_types = {itf.variables[con.to_var].type for con in system.connections
                    if con.to_role == c.role}
        out_types = {v.type for v in itf.variables.values()
                     if v.causality == "output" and v.type in ("Real", "Integer", "Boolean")}
        period = c.step_ns // system.tick_ns  # due every `period` ticks
        calls[c.role] = (len(in_types) + 1 + len(out_types)) / period
        d = extract(str(itf.path))
        fmu = FMU2Slave(guid=itf.guid, unzipDirectory=d, modelIdentifier=itf.model_identifier,
                        instanceName=c.role)
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        out = next(v for v in itf.variables.values()
                   if v.causality == "output" and v.type == "Real")
        fn = fmu.dll["fmi2GetReal"]
        fn.argtypes, fn.restype = None, ctypes.c_int
        comp, vr = ctypes.c_void_p(fmu.component), (ctypes.c_uint * 1)(out.vr)
        val, n = (ctypes.c_double * 1)(), ctypes.c_size_t(1)
        meds = []
        for _ in range(repeats):
            ts = []
            for _ in range(2000):
                t0 = time.perf_counter()
                fn(comp, vr, n, val)
                ts.append(time.perf_counter() - t0)
            meds.append(statistics.median(ts) * 1e6)
        get1[c.role] = min(meds)
        fmu.terminate()
        fmu.freeInstance()
        shutil.rmtree(d, ignore_errors=True)
    return [{"calls_per_tick": calls, "get1_us": get1,
             "floor_us": sum(calls[r] * get1[r] for r in calls)}]


def main(argv: list[str]) -> int:
    kind, path, repeats = argv[0], argv[1], int(argv[2])
    core = pin_one_core()
    import logging

    logging.disable(logging.WARNING)
    if kind == "fmu":
        runs = _fmu(path, repeats)
    elif kind == "fmu-cached":
        runs = _fmu_cached(path, repeats)
    elif kind == "jsbsim":
        runs = _jsbsim(repeats)
    elif kind == "direct":
        runs = _direct(path, repeats)
    elif kind == "profile":
        runs = _direct(path, repeats, profile=True)
    elif kind == "probe":
        runs = _probe(repeats)
    elif kind == "bridge":
        runs = _bridge(path, repeats)
    elif kind == "libcosim":
        runs = _libcosim(path, repeats, int(argv[3]))
    else:
        raise SystemExit(f"unknown kind {kind!r}")
    print(json.dumps({"kind": kind, "core": core, "runs": runs}), flush=True)
    # pythonfmu 0.7.0's exit-time use-after-free may abort a process that loaded its
    # FMUs, after the work is done (docs/interop.md): skip the C exit handlers
    sys.stderr.flush()
    os._exit(0)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
