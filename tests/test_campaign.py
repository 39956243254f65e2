"""Campaigns (`mission.campaign`): the file format, reproducibility, plant scalings, the
local pool and Dask backends, failures, resume, and the report.

References: the values of run i are defined as a function of (seed, i) alone (docs/
campaigns.md), so they are compared with themselves computed in other orders and from
other backends; the Wilson interval against its defining equation (Wilson 1927) and the
published 0/10 bound; scalings against the unscaled plant (exact products, the trim
identity of the effectiveness definition); the wind start against `plant.dynamics.air_data`.
Small, short campaigns (10 s missions) keep this file fast; no test is timed.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from mavigc.mission.campaign.execute import run_campaign
from mavigc.mission.campaign.plantscale import (
    EFFECTIVENESS,
    controller_trim,
    dump_doc,
    scaled_doc,
    scaled_params,
    scaled_stepper,
)
from mavigc.mission.campaign.spec import CampaignError, load_campaign, set_key
from mavigc.mission.campaign.store import read_rows
from mavigc.mission.scenario import load_scenario
from mavigc.mission.stats import wilson

ROOT = Path(__file__).resolve().parents[1]
RECT = ROOT / "scenarios" / "rectangle.toml"
MAV = [sys.executable, "-m", "mavigc.mission.cli"]


def _campaign(tmp_path: Path, body: str, name: str = "c.toml", runs: int = 4,
              seed: int = 7, head: str = "", duration: float | None = 10.0) -> Path:
    """A campaign on the rectangle, flown for `duration` [s] (None: the scenario's 160 s)."""
    short = "" if duration is None else f'"duration" = {duration}\n'
    text = (f'name = "t"\nscenarios = ["{RECT}"]\nruns = {runs}\nseed = {seed}\n'
            f"timeout = 120.0\n{head}\n[dispersions]\n{short}{body}\n")
    p = tmp_path / name
    p.write_text(text)
    return p


_MIX = """
"system.scheme" = { dist = "grid", values = ["gauss-seidel", "jacobi"] }
"supervisor.r_t" = { dist = "normal", mean = 10.0, std = 1.0, low = 8.0, high = 12.0 }
"plant.parameters.init_psi" = { dist = "uniform", low = -0.1, high = 0.1 }
[plant_scaling]
mass = { dist = "uniform", low = 0.9, high = 1.1 }
elevator_effectiveness = { dist = "choice", values = [0.8, 1.2] }
[wind]
initial = "air"
speed = { dist = "uniform", low = 0.0, high = 2.0 }
from = { dist = "uniform", low = 0.0, high = 6.283185307179586 }
"""


# ---- the plan: values from (seed, index) alone --------------------------------------

def test_values_depend_on_seed_and_index_only(tmp_path):
    camp = load_campaign(_campaign(tmp_path, _MIX, runs=40))
    forward = [camp.run(i).values for i in range(40)]
    backward = [camp.run(i).values for i in reversed(range(40))][::-1]
    assert forward == backward
    assert load_campaign(_campaign(tmp_path, _MIX, "d.toml", runs=40)).plan() == camp.plan()
    other = load_campaign(_campaign(tmp_path, _MIX, "e.toml", runs=40, seed=8))
    assert [r.values["plant_scaling.mass"] for r in other.plan()] != [
        v["plant_scaling.mass"] for v in forward]
    # a column's values do not move when another dispersion is added or removed
    fewer = load_campaign(_campaign(tmp_path, _MIX.replace(
        '"plant.parameters.init_psi" = { dist = "uniform", low = -0.1, high = 0.1 }\n', ""),
        "f.toml", runs=40))
    assert [r.values["plant_scaling.mass"] for r in fewer.plan()] == [
        v["plant_scaling.mass"] for v in forward]
    # grid cells by run index: alternating, balanced
    assert [v["system.scheme"] for v in forward[:4]] == ["gauss-seidel", "jacobi"] * 2


def test_distributions_stay_in_their_support_and_moments(tmp_path):
    body = """
"plant.parameters.init_psi" = { dist = "uniform", low = -0.5, high = 1.5 }
"plant.parameters.init_phi" = { dist = "normal", mean = 0.01, std = 0.02, low = -0.01 }
"supervisor.parameters.reach_check" = { dist = "choice", values = ["any", "igc"], weights = [1, 0] }
"plant.parameters.gps_period" = { dist = "choice", values = [0.5, 1.0, 2.0] }
"supervisor.parameters.missed_samples" = { dist = "integers", low = 3, high = 5 }
"""
    n = 2000
    camp = load_campaign(_campaign(tmp_path, body, runs=n), check_runs=False)
    plan = camp.plan()
    u = np.array([r.values["plant.parameters.init_psi"] for r in plan])
    assert u.min() >= -0.5 and u.max() <= 1.5
    # uniform on [a, b]: mean (a+b)/2, variance (b-a)^2/12; 5 standard errors
    assert abs(u.mean() - 0.5) < 5 * math.sqrt(4 / 12 / n)
    assert abs(u.var() - 4 / 12) < 0.05
    g = np.array([r.values["plant.parameters.init_phi"] for r in plan])
    assert g.min() >= -0.01
    assert {r.values["supervisor.parameters.reach_check"] for r in plan} == {"any"}
    assert {r.values["plant.parameters.gps_period"] for r in plan} == {0.5, 1.0, 2.0}
    ints = {r.values["supervisor.parameters.missed_samples"] for r in plan}
    assert ints == {3, 4, 5} and all(isinstance(i, int) for i in ints)


def test_wilson_interval():
    z = 1.959963984540054
    for k, n in ((0, 10), (3, 10), (10, 10), (47, 200), (999, 1000)):
        lo, hi = wilson(k, n)
        p = k / n
        # the bounds solve (p_hat - p)^2 = z^2 p (1 - p) / n (Wilson 1927)
        for b in (lo, hi):
            assert abs((p - b) ** 2 - z * z * b * (1 - b) / n) < 1e-12
        assert lo <= p <= hi
    assert wilson(0, 10)[1] == pytest.approx(0.2775, abs=1e-4)  # Agresti & Coull 1998
    assert wilson(0, 0) == (None, None)


# ---- validation: one line naming the file and the key, exit 2, nothing written --------

_BAD = [
    ("unknown top key", 'color = "red"', "key 'color'"),
    ("runs", None, "key 'runs'"),
    ("dist name", '"plant.parameters.init_psi" = { dist = "gauss", mean = 0 }',
     "dispersions.\"plant.parameters.init_psi\".dist"),
    ("uniform order", '"plant.parameters.init_psi" = { dist = "uniform", low = 1, high = 0 }',
     ".high'"),
    ("no such FMU parameter", '"plant.parameters.wind_eastt" = 1.0',
     "dispersions.\"plant.parameters.wind_eastt\""),
    ("bad scheme", '"system.scheme" = { dist = "grid", values = ["gauss-seidel", "seidel"] }',
     "dispersions.\"system.scheme\""),
    ("bad key path", '"plant..parameters" = 1.0', "dispersions.\"plant..parameters\""),
    ("type", '"supervisor.r_t" = "ten"', "dispersions.\"supervisor.r_t\""),
    ("gain file", '"controller.gain_file" = { dist = "choice", values = ["nope.json"] }',
     "values[0]"),
    ("scaling name", "[plant_scaling]\nmas = 1.1", "key 'plant_scaling.mas'"),
    ("negative factor", "[plant_scaling]\nmass = { dist = \"uniform\", low = -1, high = -0.5 }",
     "key 'plant_scaling.mass'"),
    ("wind frame", "[wind]\nspeed = 1.0\nfrom = 0.0", "key 'wind.initial'"),
    ("grid cells", '"plant.parameters.gps_period" = { dist = "grid", values = [1.0, 2.0, 0.5] }',
     "key 'runs'"),
]


@pytest.mark.parametrize("what, body, where", _BAD, ids=[b[0] for b in _BAD])
def test_bad_campaign_is_one_line_exit_2_nothing_written(tmp_path, what, body, where):
    if body is None:
        path = tmp_path / "c.toml"
        path.write_text(f'name = "t"\nscenarios = ["{RECT}"]\nruns = 0\nseed = 1\n')
    elif body.startswith("color"):
        path = _campaign(tmp_path, "", head=body)
    else:
        path = _campaign(tmp_path, body)
    with pytest.raises(CampaignError) as exc:
        load_campaign(path)
    msg = str(exc.value)
    assert msg.startswith(f"{path}: key ") and where in msg and "\n" not in msg
    out = tmp_path / "out"
    p = subprocess.run([*MAV, "campaign", str(path), "--out", str(out)], capture_output=True,
                       text=True, cwd=ROOT)
    assert p.returncode == 2, p.stderr
    assert p.stderr.count("\n") == 1 and where in p.stderr
    assert not out.exists()


def test_fmu_runner_refuses_effectiveness(tmp_path):
    path = _campaign(tmp_path, "[plant_scaling]\nrudder_effectiveness = 1.1",
                     head='runner = "fmu"')
    with pytest.raises(CampaignError, match="plant_scaling.rudder_effectiveness"):
        load_campaign(path, check_runs=False)
    direct = _campaign(tmp_path, "[plant_scaling]\nrudder_effectiveness = 1.1", "d.toml")
    from mavigc.mission.campaign.spec import default_runner

    # the default runner (native where a C compiler is, else direct) takes effectiveness
    assert load_campaign(direct, check_runs=False).runner == default_runner()
    with pytest.raises(CampaignError, match="plant_scaling.rudder_effectiveness"):
        load_campaign(direct, check_runs=False, runner="fmu")  # --runner fmu


# ---- scenario documents, plant scalings, wind ------------------------------------------

def test_scenario_from_document_equals_the_file():
    raw = tomllib.loads(RECT.read_text())
    a = load_scenario(RECT, check_fmus=False)
    b = load_scenario(RECT, check_fmus=False, data=raw)
    assert a == b
    set_key(raw, "supervisor.waypoints[1][0]", 70.0)
    set_key(raw, "plant.parameters.wind_east", 1.5)
    c = load_scenario(RECT, check_fmus=False, data=raw)
    assert c.waypoints[1] == (70.0, 100.0)
    assert c.component("plant").parameters["wind_east"] == 1.5


def test_scaled_parameters_are_exact_products_and_survive_a_file(tmp_path):
    from mavigc.components.plant.params import load_params

    base = load_params()
    p = scaled_params("", {"mass": 1.1, "inertia": 0.8, "s_yy": 1.25})
    assert p.mass == base.mass * 1.1
    assert p.s_xx == base.s_xx * 0.8 and p.s_zz == base.s_zz * 0.8
    assert p.s_yy == base.s_yy * (0.8 * 1.25)
    assert p.Cm_de == base.Cm_de
    f = tmp_path / "plant.toml"
    f.write_text(dump_doc(scaled_doc("", {"mass": 1.1, "inertia": 0.8, "s_yy": 1.25})))
    assert load_params(f) == p  # full precision: the FMU runner flies the same numbers


def test_effectiveness_scales_the_deviation_from_trim():
    """u_eff = u_trim + k (sat(u) - u_trim): at the trim command the plant steps exactly
    as the unscaled one; off trim it steps as the unscaled plant given trim + k (u - trim)."""
    from mavigc.components.plant.stepper import STEPPER

    k = {n: f for n, f in zip(EFFECTIVENESS, (0.8, 1.2, 0.9), strict=True)}
    trim = controller_trim("")
    wrapped = scaled_stepper(STEPPER, k)
    values = STEPPER.parameter_values()
    cw, cb = wrapped.configure(values), STEPPER.configure(values)
    Inp = STEPPER.declaration.Inputs
    for dev in ((0.0, 0.0, 0.0), (0.05, -0.03, 0.02)):
        u = Inp(*(t + d for t, d in zip(trim, dev, strict=True)), 0.0, 0.0, 0.0)
        ueff = Inp(*(t + f * d for t, f, d in zip(trim, k.values(), dev, strict=True)),
                   0.0, 0.0, 0.0)
        xw = wrapped.initial(0.0, u, cw)
        xb = STEPPER.initial(0.0, ueff, cb)
        _, yw = wrapped.step(0.0, 0.02, xw, u, cw)
        _, yb = STEPPER.step(0.0, 0.02, xb, ueff, cb)
        assert np.allclose(yw, yb, rtol=1e-13, atol=1e-15)
    # saturation: a command beyond the limit is clipped first, and still counts
    p = cw.cfg.plant
    u = Inp(-10.0, trim[1], trim[2], 0.0, 0.0, 0.0)
    x = wrapped.initial(0.0, u, cw)
    _, y = wrapped.step(0.0, 0.02, x, u, cw)
    lo = cb.plant.elevator_min
    assert p.elevator_min == trim[0] + 0.8 * (lo - trim[0])
    assert y.sat_time_elevator == 0.02 and y.sat_time_rudder == 0.0


def test_wind_start_in_air_keeps_the_air_relative_state(tmp_path):
    """initial = "air": with the wind the initial airspeed, alpha and beta are those of the
    scenario in still air (plant.dynamics.air_data)."""
    from mavigc.components.plant.dynamics import air_data
    from plant_support import start_velocity

    camp = load_campaign(_campaign(tmp_path, "[wind]\ninitial = \"air\"\nspeed = 2.5\n"
                                   "from = 2.0"))
    doc, derived = camp.scenario_doc(camp.run(0))
    assert derived["plant.parameters.wind_north"] == pytest.approx(-2.5 * math.cos(2.0))
    from mavigc.mission.scenario import load_scenario

    assert doc["plant"]["initial_velocity"] == "air"
    pw = load_scenario(RECT, check_fmus=False, data=doc).component("plant").parameters
    p0 = tomllib.loads(RECT.read_text())["plant"]["parameters"]
    still = air_data(p0["init_u"], p0["init_v"], p0["init_w"], p0["init_phi"],
                     p0["init_theta"], p0["init_psi"], 0.0, 0.0, 0.0)
    windy = air_data(*start_velocity(pw), pw["init_phi"], pw["init_theta"], pw["init_psi"],
                     pw["wind_north"], pw["wind_east"], 0.0)
    assert np.allclose(still[3:], windy[3:], atol=1e-12)
    ground = load_campaign(_campaign(tmp_path, "[wind]\ninitial = \"ground\"\nspeed = 2.5\n"
                                     "from = 2.0", "g.toml"))
    gdoc = ground.scenario_doc(ground.run(0))[0]
    assert gdoc["plant"]["initial_velocity"] == "ground"
    pg = load_scenario(RECT, check_fmus=False, data=gdoc).component("plant").parameters
    assert start_velocity(pg)[0] == p0["init_u"]


# ---- running: local pool, Dask, failures, resume ---------------------------------------

def _table(out: Path) -> str:
    return (out / "table.csv").read_text()


def test_local_campaign_writes_table_summary_plots(tmp_path):
    path = _campaign(tmp_path, _MIX, runs=4)
    res = run_campaign(load_campaign(path), tmp_path / "out", workers=2, progress=False)
    out = res.out_dir
    for f in ("campaign.json", "runs.jsonl", "table.csv", "summary.json", "summary.md",
              "trajectories.png", "success.png", "cross_track_cdf.png"):
        assert (out / f).is_file(), f
    assert not (out / "timeseries").exists()
    lines = _table(out).splitlines()
    assert len(lines) == 5 and lines[0].startswith("index,scenario,duration,system.scheme")
    s = json.loads((out / "summary.json").read_text())
    complete = sum(1 for ln in lines[1:] if ",complete," in ln)
    assert s["finished"] == 4 and s["success"]["complete"] == complete
    assert not s["interrupted"]
    rows = list(read_rows(out / "runs.jsonl", keep_track=True))
    assert all(r["sim_time_s"] <= 10.0 and len(r["track"]) >= 10 for r in rows)
    assert all((out / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
               for f in ("trajectories.png", "success.png", "cross_track_cdf.png"))
    # the row is what a single run of that scenario gives (mission.run.run_direct)
    from mavigc.mission.campaign.worker import run_task

    row0, _ = run_task(load_campaign(path).task(load_campaign(path).run(0)))
    mine = next(r for r in rows if r["index"] == 0)
    assert {k: v for k, v in row0.items() if k != "wall_time_s"} == {
        k: v for k, v in mine.items() if k != "wall_time_s"}


def test_equal_tables_for_one_and_two_workers_and_dask(tmp_path):
    pytest.importorskip("distributed")
    from distributed import LocalCluster

    # dashboard_address=":0" below: a free port for the scheduler's HTTP server (None
    # still binds 8787, and warns "Port 8787 is already in use" in make test whenever
    # another cluster runs on the machine)
    path = _campaign(tmp_path, _MIX, runs=6)
    camp = load_campaign(path)
    run_campaign(camp, tmp_path / "w1", workers=1, progress=False)
    run_campaign(camp, tmp_path / "w2", workers=2, progress=False)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster:
        res = run_campaign(camp, tmp_path / "dask", scheduler=cluster.scheduler_address,
                           progress=False)
    assert res.summary["timing"]["backend"] == "dask"
    assert _table(tmp_path / "w1") == _table(tmp_path / "w2") == _table(tmp_path / "dask")
    strip = ("timing",)
    sums = [{k: v for k, v in json.loads((tmp_path / d / "summary.json").read_text()).items()
             if k not in strip} for d in ("w1", "dask")]
    assert sums[0] == sums[1]


def test_dask_scheduler_from_the_environment_variable(tmp_path):
    pytest.importorskip("distributed")
    from distributed import LocalCluster

    path = _campaign(tmp_path, "", runs=2)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster:
        env = {**os.environ, "DASK_SCHEDULER_ADDRESS": cluster.scheduler_address}
        p = subprocess.run([*MAV, "campaign", str(path), "--out", str(tmp_path / "o"),
                            "--quiet"], capture_output=True, text=True, cwd=ROOT, env=env)
    assert p.returncode == 0, p.stderr
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["timing"]["backend"] \
        == "dask"


def test_unreachable_scheduler_is_bad_input(tmp_path):
    path = _campaign(tmp_path, "", runs=2)
    p = subprocess.run([*MAV, "campaign", str(path), "--out", str(tmp_path / "o"),
                        "--scheduler", "tcp://127.0.0.1:9"], capture_output=True, text=True,
                       cwd=ROOT)
    assert p.returncode == 2 and "cannot reach the Dask scheduler" in p.stderr
    assert not (tmp_path / "o").exists()


# Runs from index `MAV_TEST_GATE_FROM` on wait for the file `MAV_TEST_GATE` (in the helper
# process that flies them): the campaign is mid-way, whatever the machine's speed, for as
# long as the test needs. A helper whose parent died stops waiting.
_GATE = """
import os, time
import mavigc.mission.campaign.worker as w
_real = w.run_task
def run_task(task):
    gate = os.environ.get("MAV_TEST_GATE")
    if gate and task["index"] >= int(os.environ["MAV_TEST_GATE_FROM"]):
        parent = os.getppid()
        while not os.path.exists(gate):
            if os.getppid() != parent:
                os._exit(3)
            time.sleep(0.05)
    return _real(task)
w.run_task = run_task
"""


def _site(tmp_path: Path, code: str) -> dict:
    """The environment of a process that runs `code` as its sitecustomize."""
    site = tmp_path / "site"
    site.mkdir(exist_ok=True)
    (site / "sitecustomize.py").write_text(code)
    return {**os.environ, "PYTHONPATH": os.pathsep.join(
        p for p in (str(site), os.environ.get("PYTHONPATH", "")) if p)}


class _DaskCluster:
    """A real `dask scheduler` and one `dask worker` (one thread), separate processes."""

    def __init__(self, tmp_path: Path, name: str, env: dict):
        from badinput import wait_for

        dask = str(Path(sys.executable).with_name("dask"))
        info = tmp_path / f"{name}.json"
        self.procs = []
        self.scheduler = subprocess.Popen(
            [dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--dashboard-address",
             ":0", "--scheduler-file", str(info)], cwd=tmp_path, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL)
        self.procs.append(self.scheduler)
        wait_for(lambda: info.is_file() and "address" in info.read_text()
                 or self.scheduler.poll() is not None, what="the scheduler file")
        self.address = json.loads(info.read_text())["address"]
        self.worker = subprocess.Popen(
            [dask, "worker", "--scheduler-file", str(info), "--nthreads", "1", "--nworkers",
             "1", "--no-dashboard"], cwd=tmp_path, env=env, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL)
        self.procs.append(self.worker)

    def close(self) -> None:
        for p in self.procs:
            if p.poll() is None:
                p.kill()
            p.wait()


def test_a_lost_scheduler_records_no_run_and_resume_gives_the_uninterrupted_table(tmp_path):
    """Kill the `dask scheduler` process mid-campaign (issue 22): the runs in flight used
    to be appended as "crashed" (FutureCancelledError, scheduler-connection-lost), a
    58-line traceback, and --resume kept them. Now: exit 1 and one line, only the runs
    that finished in runs.jsonl, and --resume on a new cluster gives, byte for byte, the
    table of the campaign run uninterrupted."""
    pytest.importorskip("distributed")
    from badinput import wait_for

    path = _campaign(tmp_path, _MIX, runs=8)
    ref = tmp_path / "ref"
    run_campaign(load_campaign(path), ref, workers=1, progress=False, plots=False)
    gate = tmp_path / "go"
    env = {**_site(tmp_path, _GATE), "MAV_TEST_GATE": str(gate), "MAV_TEST_GATE_FROM": "3"}
    out = tmp_path / "o"
    runs = out / "runs.jsonl"
    first = _DaskCluster(tmp_path, "first", env)
    try:
        proc = subprocess.Popen([*MAV, "campaign", str(path), "--out", str(out), "--scheduler",
                                 first.address, "--no-plots", "--quiet"], cwd=ROOT,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        wait_for(lambda: runs.is_file() and len(runs.read_text().splitlines()) >= 3
                 or proc.poll() is not None, what="3 rows")
        first.scheduler.kill()  # SIGKILL: no goodbye to the client
        first.scheduler.wait()
        _, err = proc.communicate(timeout=600)
    finally:
        gate.touch()
        first.close()
    assert proc.returncode == 1, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("mav-igc campaign: lost the connection to the Dask scheduler "
                               f"{first.address}")
    assert f"3 of 8 runs kept in {out}" in lines[0] and "--resume completes it" in lines[0]
    kept = list(read_rows(runs))
    assert sorted(r["index"] for r in kept) == [0, 1, 2]
    assert len(runs.read_text().splitlines()) == 3  # nothing else appended, not even torn
    assert json.loads((out / "summary.json").read_text())["interrupted"]
    second = _DaskCluster(tmp_path, "second", dict(os.environ))
    try:
        p = subprocess.run([*MAV, "campaign", str(path), "--out", str(out), "--resume",
                            "--scheduler", second.address, "--no-plots", "--quiet"],
                           capture_output=True, text=True, cwd=ROOT, timeout=600)
    finally:
        second.close()
    assert p.returncode == 0, p.stderr
    assert (out / "table.csv").read_bytes() == (ref / "table.csv").read_bytes()
    assert not json.loads((out / "summary.json").read_text())["interrupted"]


def test_rows_of_runs_cut_off_by_a_lost_scheduler_are_not_results(tmp_path):
    """runs.jsonl written before issue 22 holds "crashed" rows for the runs a lost
    scheduler cut off: read as not run (resume runs them), a real crash still counts."""
    lost = {"index": 1, "status": "crashed", "reason": "Dask task failed: FutureCancelledError"
            ": mav-igc-x-1 cancelled for reason: scheduler-connection-lost."}
    crash = {"index": 2, "status": "crashed", "reason": "worker process died (killed by "
             "SIGSEGV)"}
    ok = {"index": 0, "status": "complete", "reason": ""}
    f = tmp_path / "runs.jsonl"
    f.write_text("".join(json.dumps(r) + "\n" for r in (ok, lost, crash)))
    assert [r["index"] for r in read_rows(f)] == [0, 2]


_SABOTAGE = """
import os, signal, time
import mavigc.mission.campaign.worker as w
_real = w.run_task
def run_task(task):
    if task["index"] == 1:
        os.kill(os.getpid(), signal.SIGSEGV)
    if task["index"] == 2:
        time.sleep(600)
    return _real(task)
w.run_task = run_task
"""


@pytest.mark.slow  # waits out the 20 s timeout of the hanging run on purpose
def test_crash_and_hang_are_recorded_and_the_campaign_goes_on(tmp_path):
    """Run 1 kills its process (SIGSEGV), run 2 hangs past the timeout: both recorded with
    their reason, and the other runs fly as usual."""
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(_SABOTAGE)
    path = _campaign(tmp_path, "", runs=5).read_text().replace("timeout = 120.0",
                                                               "timeout = 20.0")
    (tmp_path / "c.toml").write_text(path)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        p for p in (str(site), os.environ.get("PYTHONPATH", "")) if p)}
    p = subprocess.run([*MAV, "campaign", str(tmp_path / "c.toml"), "--out",
                        str(tmp_path / "o"), "--workers", "2", "--no-plots"],
                       capture_output=True, text=True, cwd=ROOT, env=env)
    assert p.returncode == 0, p.stderr
    rows = {r["index"]: r for r in read_rows(tmp_path / "o" / "runs.jsonl")}
    assert sorted(rows) == [0, 1, 2, 3, 4]
    assert rows[1]["status"] == "crashed" and "SIGSEGV" in rows[1]["reason"]
    assert rows[2]["status"] == "timeout" and "20 s" in rows[2]["reason"]
    # the others fly their 10 s (the rectangle is not finished by then: "incomplete")
    assert all(rows[i]["status"] == "incomplete" and rows[i]["sim_time_s"] == 10.0
               for i in (0, 3, 4))
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["status_counts"]["crashed"] == 1 and s["status_counts"]["timeout"] == 1


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_interrupt_keeps_finished_runs_and_resume_completes(tmp_path, sig):
    path = _campaign(tmp_path, _MIX, runs=10, duration=None)
    ref = tmp_path / "ref"
    run_campaign(load_campaign(path), ref, workers=2, progress=False, plots=False)
    out = tmp_path / "o"
    # runs from index 2 on wait for a file that never comes (the helper waits first), so
    # the interrupt lands mid-campaign, with exactly runs 0 and 1 done, however loaded the
    # machine (it was "2 s longer each", a bet on the machine's speed)
    env = {**_site(tmp_path, _GATE), "MAV_TEST_GATE": str(tmp_path / "never"),
           "MAV_TEST_GATE_FROM": "2"}
    # SIGINT as at a terminal: a shell's background job (make test &) inherits it ignored
    proc = subprocess.Popen([*MAV, "campaign", str(path), "--out", str(out), "--workers",
                             "1", "--no-plots", "--quiet"], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    runs = out / "runs.jsonl"
    from badinput import wait_for

    wait_for(lambda: runs.is_file() and len(runs.read_text().splitlines()) >= 2
             or proc.poll() is not None, timeout=900, what="2 rows")
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=900)
    assert proc.returncode == 128 + sig, err  # 130 SIGINT, 143 SIGTERM (as mav-igc run)
    kept = list(read_rows(runs))
    assert len(kept) == 2 and "--resume completes it" in err
    assert json.loads((out / "summary.json").read_text())["interrupted"]
    # no run was recorded as failed by the interruption itself
    assert all(r["status"] not in ("crashed", "timeout") for r in kept)
    # a torn last line (killed mid-write) is dropped, then the rest is run
    with open(runs, "a") as f:
        f.write('{"index": 7, "status": "compl')
    p = subprocess.run([*MAV, "campaign", str(path), "--out", str(out), "--no-plots"],
                       capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 2 and "--resume" in p.stderr
    p = subprocess.run([*MAV, "campaign", str(path), "--out", str(out), "--resume",
                        "--no-plots", "--quiet"], capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    assert _table(out) == _table(ref)
    assert not json.loads((out / "summary.json").read_text())["interrupted"]


def test_resume_refuses_another_campaign(tmp_path):
    path = _campaign(tmp_path, "", runs=2)
    run_campaign(load_campaign(path), tmp_path / "o", workers=1, progress=False, plots=False)
    other = _campaign(tmp_path, "", name="c.toml", runs=2, seed=99)
    p = subprocess.run([*MAV, "campaign", str(other), "--out", str(tmp_path / "o"),
                        "--resume"], capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 2 and "seed" in p.stderr and "different campaign" in p.stderr


def test_timeseries_only_when_asked(tmp_path):
    path = _campaign(tmp_path, "", runs=2)
    res = run_campaign(load_campaign(path), tmp_path / "o", workers=1, progress=False,
                       timeseries=True, plots=False)
    files = sorted((res.out_dir / "timeseries").iterdir())
    assert [f.name for f in files] == ["run-000000.csv", "run-000001.csv"]
    lines = files[0].read_text().splitlines()
    assert lines[0].startswith("time [s],") and len(lines) == 1 + 501  # 10 s at 0.02 s
    row = next(read_rows(res.out_dir / "runs.jsonl", keep_track=True))
    assert set(row) >= {"track", "metrics"} and "data" not in row


@pytest.mark.integration
def test_fmu_runner_gives_the_direct_table(tmp_path, fmus):
    """runner = "fmu" (the three FMUs, a scaled plant through a written data file) flies
    the same table as the in-process runner, to the last digit."""
    body = (f'"plant.fmu" = "{fmus["plant"]}"\n"controller.fmu" = "{fmus["controller"]}"\n'
            f'"supervisor.fmu" = "{fmus["supervisor"]}"\n'
            '"system.scheme" = { dist = "grid", values = ["gauss-seidel", "jacobi"] }\n'
            "[plant_scaling]\nmass = { dist = \"uniform\", low = 0.9, high = 1.1 }\n"
            "s_xx = { dist = \"uniform\", low = 0.8, high = 1.2 }\n")
    direct = load_campaign(_campaign(tmp_path, body, "d.toml", runs=2))
    fmu = load_campaign(_campaign(tmp_path, body, "f.toml", runs=2, head='runner = "fmu"'))
    run_campaign(direct, tmp_path / "d", workers=2, progress=False, plots=False)
    run_campaign(fmu, tmp_path / "f", workers=2, progress=False, plots=False)
    assert _table(tmp_path / "d") == _table(tmp_path / "f")
    rows = list(read_rows(tmp_path / "f" / "runs.jsonl"))
    assert [r["status"] for r in rows] == ["incomplete"] * 2  # flown their 10 s, no error
    assert all(r["sim_time_s"] == 10.0 and r["metrics"]["airspeed_min"] for r in rows)


@pytest.mark.parametrize("name", ["plant_dispersion.toml", "wind.toml"])
def test_shipped_campaigns_locally_and_on_a_local_cluster(tmp_path, name):
    """Each shipped campaign (its first 4 runs: --runs) through the CLI, on local workers
    and on a distributed.LocalCluster: table, summary and plots, equal tables."""
    pytest.importorskip("distributed")
    from distributed import LocalCluster

    path = ROOT / "campaigns" / name
    assert load_campaign(path).runs >= 100
    cmd = [*MAV, "campaign", str(path), "--runs", "4", "--quiet"]
    p = subprocess.run([*cmd, "--out", str(tmp_path / "local"), "--workers", "2"],
                       capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster:
        p = subprocess.run([*cmd, "--out", str(tmp_path / "dask"), "--scheduler",
                            cluster.scheduler_address], capture_output=True, text=True,
                           cwd=ROOT)
    assert p.returncode == 0, p.stderr
    for d in ("local", "dask"):
        for f in ("table.csv", "summary.json", "summary.md", "trajectories.png",
                  "success.png", "cross_track_cdf.png"):
            assert (tmp_path / d / f).is_file(), (d, f)
    assert _table(tmp_path / "local") == _table(tmp_path / "dask")
    assert len(_table(tmp_path / "local").splitlines()) == 5
    # the first 4 rows of the plan are those of a longer run of it: extend to 6 by resume
    p = subprocess.run([*MAV, "campaign", str(path), "--runs", "6", "--quiet", "--resume",
                        "--no-plots", "--out", str(tmp_path / "local")],
                       capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    six = _table(tmp_path / "local").splitlines()
    assert len(six) == 7 and six[:5] == _table(tmp_path / "dask").splitlines()


def test_cli_help_lists_campaign():
    p = subprocess.run([*MAV, "campaign", "--help"], capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 0 and "--scheduler" in p.stdout and "--resume" in p.stdout
