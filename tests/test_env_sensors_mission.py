"""Environment and sensors in missions: optional roles, wiring, scenario keys, and the
flights they change (or must not change).

References: scenarios/README.md (the [environment] and [sensors] keys, the default wiring);
the missions without the optional roles as the reference for "calm air and zero-error
sensors fly exactly as without them"; the in-process loop (cosim.direct) as the reference
for the FMU engine (cosim.engine) on a turbulent mission.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np
import pytest

from mavigc.components.environment.params import W20_PRESETS
from mavigc.mission.cli import main
from mavigc.mission.roles import DEFAULT_CONNECTIONS, default_connections, default_order
from mavigc.mission.run import run_direct
from mavigc.mission.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def _scenario(tmp_path, base: str, extra: str, name="x", **replace) -> Path:
    text = (SCENARIOS / f"{base}.toml").read_text()
    for old, new in replace.items():
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    path = tmp_path / f"{name}.toml"
    path.write_text(text + "\n" + textwrap.dedent(extra))
    return path


def _columns(result, prefixes=("plant.", "supervisor.", "controller.")):
    return {c: result.data[:, i] for i, c in enumerate(result.columns) if c.startswith(prefixes)}


# ----------------------------------------------------------------------------- wiring
def test_without_optional_roles_the_wiring_and_order_are_unchanged():
    s = load_scenario(SCENARIOS / "rectangle.toml", check_fmus=False)
    assert [c.role for c in s.components] == ["plant", "controller", "supervisor"]
    assert s.connections == DEFAULT_CONNECTIONS
    assert s.order == ("supervisor", "controller", "plant")


def test_shipped_wind_scenarios_wire_environment_and_sensors():
    for name in ("rectangle_turbulence_light", "straight_crosswind"):
        s = load_scenario(SCENARIOS / f"{name}.toml", check_fmus=False)
        roles = [c.role for c in s.components]
        assert set(roles) == {"plant", "controller", "supervisor", "environment", "sensors"}
        assert s.order == ("environment", "sensors", "supervisor", "controller", "plant")
        cons = {str(c) for c in s.connections}
        for a in ("north", "east", "down"):
            assert f"environment.wind_{a} -> plant.wind_{a}" in cons
        assert "plant.h -> environment.h" in cons
        assert "sensors.gps_north -> supervisor.gps_north" in cons
        assert "sensors.psi_meas -> supervisor.psi" in cons
        for c in ("q", "theta", "h", "p", "r", "phi"):
            assert f"sensors.{c}_meas -> controller.{c}" in cons
            assert f"plant.{c} -> sensors.{c}" in cons
        assert "sensors.gps_v_north -> supervisor.gps_v_north" in cons
        # the pitot: the airspeed the law reads is the sensors', nothing plant -> law
        assert "sensors.airspeed_meas -> controller.airspeed" in cons
        assert "plant.airspeed -> sensors.airspeed" in cons
        assert not any(x.startswith("plant.") and ("-> supervisor" in x or "-> controller" in x)
                       for x in cons)
        env = s.component("environment").parameters
        assert env["turbulence_axis"] == pytest.approx(
            math.atan2(env["mean_wind_east"], env["mean_wind_north"]))
        # the MAV starts at its trim air velocity in the air that moves at t = 0, the
        # environment's first output (mean, shear, the turbulence's first draw): ground =
        # air + wind, the wind triangle written out here (3-2-1 R_nb)
        run = run_direct(s, duration=0.02)
        row = {c: run.result.signal(c)[0] for c in run.result.columns}
        wind = [row[f"environment.wind_{a}"] for a in ("north", "east", "down")]
        assert abs(wind[2]) > 0.05  # the turbulence is on at t = 0 (not only the mean wind)
        cf, sf = math.cos(row["plant.phi"]), math.sin(row["plant.phi"])
        ct, st = math.cos(row["plant.theta"]), math.sin(row["plant.theta"])
        cp, sp = math.cos(row["plant.psi"]), math.sin(row["plant.psi"])
        R_nb = np.array([[ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp],
                         [ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp],
                         [-st, sf * ct, cf * ct]])
        air = np.array([row["plant.u"], row["plant.v"], row["plant.w"]]) - R_nb.T @ wind
        assert air == pytest.approx([7.78, -0.43, 1.81], abs=1e-4)  # paper's trim
    light = load_scenario(SCENARIOS / "rectangle_turbulence_light.toml", check_fmus=False)
    assert light.component("environment").parameters["w20"] == W20_PRESETS["light"]


def test_default_connections_of_any_role_set():
    only_env = default_connections(["plant", "controller", "supervisor", "environment"])
    assert set(DEFAULT_CONNECTIONS) < set(only_env)
    assert len(only_env) == len(DEFAULT_CONNECTIONS) + 4  # 3 wind, 1 altitude
    assert default_order({"plant", "sensors", "supervisor", "controller"}) == (
        "sensors", "supervisor", "controller", "plant")


# ----------------------------------------------------------------------------- flights
@pytest.mark.parametrize("base", ["rectangle", "straight"])
def test_calm_air_and_zero_error_sensors_fly_exactly_as_without(base, tmp_path):
    plain = run_direct(SCENARIOS / f"{base}.toml")
    path = _scenario(tmp_path, base, """
        [environment]
        seed = 3
        [sensors]
        seed = 3
        errors = "none"
        """)
    both = run_direct(path)
    a, b = _columns(plain.result), _columns(both.result)
    assert set(a) == set(b) and plain.result.data.shape[0] == both.result.data.shape[0]
    for c in a:
        assert np.array_equal(a[c], b[c], equal_nan=True), c
    assert plain.summary["status"] == both.summary["status"] == "complete"


def test_turbulence_is_the_same_whatever_the_scheme_or_order(tmp_path):
    """Without shear the environment reads no input: its outputs are a function of the
    seed and time, so Gauss-Seidel, Jacobi and another order give them bit for bit while
    the flights themselves differ."""
    path = _scenario(tmp_path, "rectangle_turbulence_light", "")
    gs = run_direct(path, duration=4.0, stop=False)
    jac = run_direct(path, duration=4.0, stop=False, scheme="jacobi")
    other = _scenario(tmp_path, "rectangle_turbulence_light", """
        [system]
        order = ["sensors", "supervisor", "controller", "plant", "environment"]
        """, name="y")
    late = run_direct(other, duration=4.0, stop=False)
    env = ("environment.",)
    e_gs, e_j, e_l = (_columns(r.result, env) for r in (gs, jac, late))
    assert len(e_gs) == 9
    for c in e_gs:
        assert np.array_equal(e_gs[c], e_j[c]) and np.array_equal(e_gs[c], e_l[c]), c
    h = gs.result.columns.index("plant.h")
    assert not np.array_equal(gs.result.data[:, h], jac.result.data[:, h])


def test_sensor_errors_change_the_flight_and_the_seed_selects_them(tmp_path):
    a = run_direct(_scenario(tmp_path, "straight", "[sensors]\nseed = 1\n", "a"), duration=5.0)
    b = run_direct(_scenario(tmp_path, "straight", "[sensors]\nseed = 2\n", "b"), duration=5.0)
    c = run_direct(_scenario(tmp_path, "straight", "[sensors]\nseed = 1\n", "c"), duration=5.0)
    i = a.result.columns.index("sensors.theta_meas")
    assert np.array_equal(a.result.data, c.result.data)
    assert not np.array_equal(a.result.data[:, i], b.result.data[:, i])


@pytest.mark.integration
def test_fmu_engine_equals_in_process_loop_on_a_turbulent_mission(built_fmus, tmp_path):
    from mavigc.mission.roles import ROLES
    from mavigc.mission.run import run_scenario

    fmus = {role: built_fmus(spec.fmu_name) for role, spec in ROLES.items()}  # all five
    text = (SCENARIOS / "straight_crosswind.toml").read_text()
    text = text.replace("duration = 90.0", "duration = 8.0")
    for role, path in fmus.items():
        head = f"[{role}]\n"
        if head in text:
            text = text.replace(head, f'{head}fmu = "{path}"\n', 1)
        else:
            text += f'\n[{role}]\nfmu = "{path}"\n'
    scen = tmp_path / "short.toml"
    scen.write_text(text)
    fmu_run = run_scenario(scen, out=tmp_path / "fmu", progress=False, plots=False)
    direct = run_direct(scen)
    assert fmu_run.result.columns == direct.result.columns
    assert fmu_run.result.data.shape == direct.result.data.shape == (401, 66)
    assert np.array_equal(fmu_run.result.data, direct.result.data, equal_nan=True)
    w = fmu_run.result.columns.index("environment.w_g")
    assert np.std(fmu_run.result.data[:, w]) > 0.05  # it is turbulent


# ----------------------------------------------------------------------------- keys
GOOD = """\
name = "t"
duration = 10.0
[supervisor]
waypoints = [[100.0, 0.0], [200.0, 0.0]]
"""

BAD = {
    "env_unknown": ("[environment]\nturbulance = 'light'\n", "'environment.turbulance'"),
    "env_preset": ("[environment]\nturbulence = 'extreme'\n", "'environment.turbulence'"),
    "env_both_winds": ("[environment]\nwind = [1.0, 0.0, 0.0]\nwind_speed = 2.0\n",
                       "'environment.wind': give either"),
    "env_no_from": ("[environment]\nwind_speed = 2.0\n", "'environment.wind_from_deg'"),
    "env_wind_len": ("[environment]\nwind = [1.0, 0.0]\n", "'environment.wind': expected"),
    "env_seed": ("[environment]\nseed = -3\n", "'environment.seed'"),
    "env_seed_type": ("[environment]\nseed = 1.5\n", "'environment.seed'"),
    "env_w20_and_preset": ("[environment]\nturbulence = 'light'\nw20 = 3.0\n",
                           "'environment.w20'"),
    "env_altitude": ("[environment]\nturbulence = 'light'\naltitude = 500.0\n",
                     "'environment.altitude'"),
    "env_sigma": ("[environment]\nsigma = [1.0, -1.0, 0.5]\n", "'environment.sigma'"),
    "env_gust_dir": ("[[environment.gust]]\nstart = 1.0\nduration = 2.0\namplitude = 1.0\n",
                     "'environment.gust[0].direction'"),
    "env_gust_both": ("[[environment.gust]]\nstart = 1.0\nduration = 2.0\nlength = 5.0\n"
                      "amplitude = 1.0\ndirection = [0, 0, 1]\n",
                      "'environment.gust[0].duration'"),
    "env_gust_key": ("[[environment.gust]]\nstrat = 1.0\n", "'environment.gust[0].strat'"),
    "env_twice": ("[environment]\nseed = 1\n[environment.parameters]\nseed = 2\n",
                  "'environment.parameters.seed'"),
    "plant_wind_with_env": ("[plant.parameters]\nwind_north = 1.0\n[environment]\nseed = 1\n",
                            "'plant.parameters.wind_north'"),
    "sens_unknown": ("[sensors]\ngps_rate = 5.0\n", "'sensors.gps_rate'"),
    "sens_errors": ("[sensors]\nerrors = 'some'\n", "'sensors.errors'"),
    "sens_period": ("[sensors]\ngps_period = 0.0\n", "'sensors.gps_period'"),
    "sens_param_type": ("[sensors.parameters]\nnoise_q = [1]\n",
                        "'sensors.parameters.noise_q'"),
    "order_without_optional": ("[sensors]\nseed = 1\n[system]\n"
                               "order = ['supervisor', 'controller', 'plant']\n",
                               "'system.order'"),
    "connection_to_absent_role": ("[system]\nconnections = [['environment.wind_north', "
                                  "'plant.wind_north']]\n", "'system.connections[0]'"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_optional_keys_are_one_line_exit_2_no_output(case, tmp_path, capsys, monkeypatch):
    extra, expected = BAD[case]
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "x.toml"
    path.write_text(GOOD + extra)
    out = tmp_path / "out"
    code = main(["run", str(path), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert str(path) in err[0] and expected in err[0], err[0]
    assert not out.exists()


def test_keys_become_fmu_parameters(tmp_path):
    path = tmp_path / "k.toml"
    path.write_text(GOOD + textwrap.dedent("""
        [environment]
        seed = 4
        wind_speed = 2.0
        wind_from_deg = 90.0
        shear = [0.01, 0.0]
        turbulence = "moderate"
        airspeed = 10.0
        [[environment.gust]]
        start = 5.0
        length = 10.0
        amplitude = 3.0
        direction = [0.0, 0.0, -2.0]
        [sensors]
        seed = 9
        errors = "none"
        gps_period = 0.5
        [sensors.parameters]
        gps_noise = 1.5
        """))
    s = load_scenario(path, check_fmus=False)
    env = s.component("environment").parameters
    assert env["mean_wind_north"] == pytest.approx(0.0, abs=1e-15)
    assert env["mean_wind_east"] == pytest.approx(-2.0)  # from the east, blowing west
    assert env["turbulence_axis"] == pytest.approx(-math.pi / 2)
    assert (env["shear_north"], env["shear_altitude"], env["altitude"]) == (0.01, 20.0, 20.0)
    assert env["w20"] == W20_PRESETS["moderate"] and env["seed"] == 4
    assert env["gusts"] == "5.0,2.0,0.0,0.0,-3.0"  # duration 2 d_m / V = 20 / 10 s
    sen = s.component("sensors").parameters
    assert sen["gps_noise"] == 1.5 and sen["gps_bias_sigma"] == 0.0 and sen["gps_period"] == 0.5
    assert sen["gps_latency"] == 0.0 and sen["noise_theta"] == 0.0 and sen["seed"] == 9
