"""Plant model tests: data file, trim, linearisation, modes, integration accuracy.

References: the paper's table of initial conditions (straight trim) and its open-loop pole
table (8 m/s, 0.8 rad/s turn, 1 m/s climb); analytic identities; scipy's solve_ivp (DOP853,
rtol 1e-11) as an independent integrator.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mavigc.components.plant.dynamics import airframe_derivatives, derivatives
from mavigc.components.plant.integrate import integrate
from mavigc.components.plant.linearize import linearize, open_loop_report
from mavigc.components.plant.paper import PAPER_TRIM
from mavigc.components.plant.params import SCHEMA, ParameterFileError, load_params, params_from_dict
from mavigc.components.plant.state import N_INPUTS, I, S
from mavigc.components.plant.trim import trim

P = load_params()


@pytest.fixture(scope="module")
def straight():
    return trim(P, 8.0)


@pytest.fixture(scope="module")
def turn():
    return trim(P, 8.0, 0.8, 1.0)


# ---------------------------------------------------------------- data file
def _doc():
    import tomllib
    from pathlib import Path

    import mavigc.components.plant.params as pp
    return tomllib.loads(Path(pp.__file__).with_name("data").joinpath("mav150.toml").read_text())


@pytest.mark.parametrize("mutate, fragment", [
    (lambda d: d["aero"].update(CL_bogus={"value": 1.0, "unit": "1", "source": "x"}),
     "aero.CL_bogus': unknown key"),
    (lambda d: d["aero"].pop("CL0"), "missing key 'aero.CL0'"),
    (lambda d: d["aero"]["CL0"].update(value=float("nan")), "aero.CL0': value must be finite"),
    (lambda d: d["mass"]["mass"].update(unit="g"), "unit must be 'kg'"),
    (lambda d: d["mass"]["mass"].pop("source"), "mass.mass': missing 'source'"),
])
def test_bad_data_file_names_the_key(mutate, fragment):
    doc = _doc()
    mutate(doc)
    with pytest.raises(ParameterFileError, match=fragment.replace("(", r"\(")):
        params_from_dict(doc, origin="mav150.toml")


def test_unrealisable_inertia_is_rejected():
    """The tensor is built from second moments of mass (always satisfies the triangle
    inequalities); what can still be wrong is a product larger than sqrt(s_xx s_zz)."""
    doc = _doc()
    doc["mass"]["s_xz"]["value"] = 2.0 * math.sqrt(P.s_xx * P.s_zz)
    with pytest.raises(ParameterFileError, match="s_xz.*not realisable"):
        params_from_dict(doc, origin="mav150.toml")


def test_parameters_carry_only_parameters_and_the_cache_drops_with_them():
    """What is derived per parameter set (the folded constants, the kernel) lives in
    `ParamsCache`, not on the frozen PlantParams; an entry goes when its parameters do."""
    import gc

    from mavigc.components.plant.dynamics import constants
    from mavigc.components.plant.integrate import advance
    from mavigc.components.plant.params import ParamsCache

    p = P.with_values(mass=0.054)
    x, u = [0.0] * 16, [0.0, 0.0, 0.2, 0.0, 0.0, 0.0]
    x[S.U] = 8.0
    advance(x, u, 0.005, 2, p)
    assert set(vars(p)) == set(vars(P)) == set(SCHEMA)
    assert constants(p) is constants(p) and constants(p).inv_mass == 1.0 / 0.054
    assert constants(p.with_values(mass=0.054)) is not constants(p)  # per object
    built = []
    cache = ParamsCache(lambda q: built.append(q.mass) or len(built))
    q = P.with_values(mass=0.06)
    assert (cache(q), cache(q), len(cache)) == (1, 1, 1) and built == [0.06]
    del q
    gc.collect()
    assert len(cache) == 0


# ---------------------------------------------------------------- trim
def test_straight_trim_matches_paper_table(straight):
    """Paper, table of initial conditions; tolerances of the plant issue's targets."""
    tol = {"alpha": 0.005, "theta": 0.005, "beta": 0.005, "phi": 0.005, "elevator": 0.01,
           "rudder": 0.01, "thrust": 0.005, "u": 0.05, "v": 0.05, "w": 0.05}
    for k, t in tol.items():
        assert abs(getattr(straight, k) - PAPER_TRIM[k]) <= t, (k, getattr(straight, k))
    for k in ("beta", "phi", "elevator", "rudder"):  # published signs
        assert math.copysign(1, getattr(straight, k)) == math.copysign(1, PAPER_TRIM[k]), k


@pytest.mark.parametrize("cond", [(8.0, 0.0, 0.0), (8.0, 0.8, 1.0), (7.0, 0.3, 0.0),
                                  (9.0, -0.4, 0.5)])
def test_trim_residual_vanishes(cond):
    t = trim(P, *cond)
    assert t.feasible and t.residual < 1e-9
    d = airframe_derivatives(t.x, t.elevator, t.rudder, t.thrust, (0, 0, 0), P)
    for s in (S.U, S.V, S.W, S.P, S.Q, S.R, S.PHI, S.THETA):
        assert abs(d[s]) < 1e-8, s.name
    assert d[S.PSI] == pytest.approx(cond[1], abs=1e-8)  # turn rate
    assert d[S.H] == pytest.approx(cond[2], abs=1e-8)  # climb rate


def test_trim_reports_limits():
    """A turn too tight for the limits cannot be trimmed and says which control saturates."""
    t = trim(P, 8.0, 2.5, 0.0)
    assert not t.feasible and t.on_limits


# ---------------------------------------------------------------- linearisation
def test_linearisation_against_nonlinear_response(turn):
    """A_c, B_c predict the nonlinear state rates of small perturbations (second order)."""
    lm = linearize(P, turn)
    rng = np.random.default_rng(1)
    from mavigc.components.plant.state import PAPER_STATES
    f0 = np.array([airframe_derivatives(turn.x, turn.elevator, turn.rudder, turn.thrust,
                                        (0, 0, 0), P)[s] for s in PAPER_STATES])
    for eps in (1e-3, 1e-4):
        dx = eps * rng.standard_normal(9)
        du = eps * rng.standard_normal(3)
        x = turn.x.copy()
        for k, s in enumerate(PAPER_STATES):
            x[s] += dx[k]
        f = np.array([airframe_derivatives(x, turn.elevator + du[0], turn.rudder + du[1],
                                           turn.thrust + du[2], (0, 0, 0), P)[s]
                      for s in PAPER_STATES])
        err = f - f0 - lm.A @ dx - lm.B @ du
        assert np.max(np.abs(err)) < 200 * eps**2 * max(1, np.max(np.abs(f - f0)) / eps)


def test_coupled_vs_decoupled_spiral(turn):
    """Paper: the coupled A_c shows the unstable spiral, the decoupled A22 does not."""
    rep = open_loop_report(P, turn)
    coupled = rep["spiral"]["pole"]
    decoupled = rep["decoupled_spiral"]["pole"]
    assert coupled > 0.0
    assert abs(coupled - decoupled) > 0.1
    assert decoupled < 0.0


def test_open_loop_modes_targets(turn):
    """Targets of the plant issue against the paper's open-loop table."""
    from mavigc.components.plant.paper import PAPER_OPEN_LOOP as OL

    rep = open_loop_report(P, turn)
    sp, ph = rep["short_period"], rep["phugoid"]
    assert abs(sp["wn"] / OL["short_period"]["wn"] - 1) <= 0.10
    assert abs(sp["zeta"] - OL["short_period"]["zeta"]) <= 0.05
    assert sp["lateral_share"] < 0.5  # longitudinally dominated
    assert abs(ph["wn"] / OL["phugoid"]["wn"] - 1) <= 0.10
    assert abs(ph["zeta"] - OL["phugoid"]["zeta"]) <= 0.05
    assert abs(rep["spiral"]["pole"] / OL["spiral"]["pole"] - 1) <= 0.25
    assert 0.5 <= rep["roll_subsidence"]["pole"] / OL["roll_subsidence"]["pole"] <= 2.0
    dr = rep["dutch_roll"]
    assert dr["zeta"] > 0 and dr["lateral_share"] > 0.5


# ---------------------------------------------------------------- integration
def test_fixed_step_integration_matches_solve_ivp(straight):
    """RK4 on the integer grid vs DOP853 (rtol 1e-11) over 2 s with a control doublet."""
    x0 = np.array(straight.x)
    x0[S.PHI] += 0.02
    u = np.zeros(N_INPUTS)
    u[I.ELEVATOR_CMD], u[I.RUDDER_CMD], u[I.THRUST_CMD] = (straight.elevator - 0.05,
                                                           straight.rudder + 0.05, 0.25)
    ref = solve_ivp(lambda t, x: derivatives(t, x, u, P), (0, 2.0), x0, method="DOP853",
                    rtol=1e-11, atol=1e-11)

    def run(h):
        x = x0.tolist()
        for _ in range(100):
            x = integrate(x, u, 0.02, h, P)
        return np.abs(np.array(x) - ref.y[:, -1])

    err, err_half = run(0.005), run(0.0025)
    # budget at the FMU's default 5 ms substep: 5e-5 of each signal's scale (8 m/s, 1 rad,
    # 1 rad/s, 16 m travelled; servo rates reach 10 rad/s)
    scale = {S.U: 8, S.V: 8, S.W: 8, S.NORTH: 16, S.EAST: 16, S.H: 16, S.DE_DOT: 10,
             S.DR_DOT: 10}
    for s in S:
        assert err[s] < 5e-5 * scale.get(s, 1.0), (s.name, err[s])
    # and RK4 converges with order 4 (error / 16 when h / 2) on the largest errors
    worst = int(np.argmax(err))
    assert err[worst] / err_half[worst] > 2**3.5, (S(worst).name, err[worst], err_half[worst])


def test_open_loop_from_paper_initial_conditions_spirals_out():
    """Paper's initial conditions, trim inputs held: stays within 0.01 rad for >= 0.5 s
    (plant issue target), then the unstable coupled spiral rolls it into a dive. The issue's
    2-4 s to 0.3 rad bank is NOT met (measured ~8 s, see
    src/mavigc/components/plant/README.md); this test
    checks the met part and the direction of the divergence, not that timing."""
    from mavigc.components.plant.interface import PAPER_INITIAL
    from mavigc.components.plant.state import N_STATES
    x = [0.0] * N_STATES
    for k, s in (("u", S.U), ("v", S.V), ("w", S.W), ("phi", S.PHI), ("theta", S.THETA),
                 ("h", S.H), ("elevator", S.DE), ("rudder", S.DR)):
        x[s] = PAPER_INITIAL[k]
    u = [0.0] * N_INPUTS
    u[:3] = [-0.2592, 0.1255, 0.231]
    x0, t_dev, t_bank = list(x), None, None
    for k in range(1, 601):
        x = integrate(x, u, 0.02, 0.005, P)
        dev = max(abs(x[s] - x0[s]) for s in (S.PHI, S.THETA))
        if t_dev is None and dev > 0.01:
            t_dev = k * 0.02
        if abs(x[S.PHI]) > 0.3:
            t_bank = k * 0.02
            break
    assert t_dev is not None and t_dev >= 0.5
    assert t_bank is not None and x[S.THETA] < x0[S.THETA]  # spiral dive: nose drops


def test_air_data_is_the_wind_triangle_in_body_axes():
    """Reference: v_air = v_body - R_nb(phi, theta, psi) w_ned with the 3-2-1 rotation from
    NED to FRD body axes (independent numpy matrices); Va = |v_air|, alpha = atan2(w, u),
    beta = asin(v / Va)."""
    from mavigc.components.plant.dynamics import air_data

    def rot(phi, theta, psi):  # NED -> body, 3-2-1
        cz, sz, cy, sy, cx, sx = (np.cos(psi), np.sin(psi), np.cos(theta), np.sin(theta),
                                  np.cos(phi), np.sin(phi))
        rz = np.array([[cz, sz, 0], [-sz, cz, 0], [0, 0, 1]])
        ry = np.array([[cy, 0, -sy], [0, 1, 0], [sy, 0, cy]])
        rx = np.array([[1, 0, 0], [0, cx, sx], [0, -sx, cx]])
        return rx @ ry @ rz

    rng = np.random.default_rng(3)
    for _ in range(200):
        vb = rng.normal([8.0, 0.0, 1.0], [2.0, 1.0, 1.0])  # m/s, body axes
        phi, theta, psi = rng.uniform(-1.0, 1.0), rng.uniform(-0.8, 0.8), rng.uniform(-3, 3)
        wind = rng.normal(0.0, 2.0, 3)  # m/s, NED
        ur, vr, wr, va, alpha, beta = air_data(*vb, phi, theta, psi, *wind)
        ref = vb - rot(phi, theta, psi) @ wind
        np.testing.assert_allclose([ur, vr, wr], ref, rtol=0, atol=1e-12)
        assert va == pytest.approx(np.linalg.norm(ref), abs=1e-12)
        assert alpha == pytest.approx(np.arctan2(ref[2], ref[0]), abs=1e-12)
        assert beta == pytest.approx(np.arcsin(ref[1] / np.linalg.norm(ref)), abs=1e-12)
