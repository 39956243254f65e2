"""Point-mass closed loop: Algorithm I + PN (N = 3) with a bank-limited turn-rate model.

Validates the supervisor independently of the 6-DOF aircraft and the IGC controller.
References: paper section V (100 m x 200 m rectangle, start (0,0) heading north, first
waypoint (80,0), Va = 8 m/s, phi_r = 10 deg, 1 Hz XY update, 0.02 s control update);
PN law eq. (gdlawf), optimal for N = 3 (paper section III-A); coordinated level turn
chi_dot = g tan(phi) / Va.
"""

import math

import numpy as np
import pytest

from mavigc.components.supervisor.algorithm import (
    Mode,
    SupervisorInputs,
    initial_state,
    output,
    pn_acceleration,
    update,
)
from mavigc.components.supervisor.params import G0, load_params

VA = 8.0                      # [m/s] paper Table I
PHI_MAX = np.deg2rad(20.0)    # [rad] bank limit, the same phi_max that sets R_min
ROLL_TAU = 0.3                # [s] first-order bank response (our assumption)
DT = 0.02                     # [s] paper: control update 0.02 s


def fly(params, gps_period=1.0, n_const=3.0, t_end=300.0):
    """Simulate; returns (final state, log array [t, north, east, chi, mode, index])."""
    north, east, chi, phi = 0.0, 0.0, 0.0, 0.0
    fix = (north, east)
    n_gps = int(round(gps_period / DT))
    state, log = None, []
    for k in range(int(round(t_end / DT))):
        t = k * DT
        if k % n_gps == 0:
            fix = (north, east)  # GPS fix, held until the next one (paper: 1 Hz)
        u = SupervisorInputs(gps_north=fix[0], gps_east=fix[1], psi=chi)
        state = initial_state(params, u) if state is None else state
        state = update(t, state, u, params)
        y = output(t, state, u, params)
        log.append((t, north, east, chi, y.mode, y.waypoint_index))
        if y.mission_complete:
            break
        if y.mode == Mode.ROLL_HOLD:
            phi_cmd = y.phi_ref
        else:
            phi_cmd = math.atan(pn_acceleration(y.rho, max(y.range, 1e-6), VA, n_const) / G0)
        phi_cmd = float(np.clip(phi_cmd, -PHI_MAX, PHI_MAX))
        phi += DT * (phi_cmd - phi) / ROLL_TAU
        chi += DT * G0 * math.tan(phi) / VA
        north += DT * VA * math.cos(chi)
        east += DT * VA * math.sin(chi)
    return state, np.array(log)


@pytest.mark.parametrize("gps_period", [1.0, 0.02])
@pytest.mark.parametrize("reach_check", ["igc", "any"])
def test_rectangle_all_waypoints_reached(gps_period, reach_check):
    params = load_params(reach_check=reach_check)   # paper rectangle, r_t = 10 m
    state, log = fly(params, gps_period=gps_period)
    n_wp = len(params.waypoints)
    assert state.mission_complete
    assert (state.n_reached, state.n_infeasible, state.n_missed) == (n_wp, 0, 0)
    # every waypoint is actually approached to within r_t + one GPS interval of travel
    for i, wp in enumerate(params.waypoints):
        rows = log[log[:, 5] == i]
        closest = np.min(np.hypot(rows[:, 1] - wp.north, rows[:, 2] - wp.east))
        assert closest < params.r_t + VA * gps_period
    # roll-hold was used at the corners (|rho| > 20 deg after each switch), IGC otherwise
    assert np.any(log[:, 4] == Mode.ROLL_HOLD) and np.any(log[:, 4] == Mode.IGC)
    # the mission takes about the perimeter / Va (600 m / 8 m/s = 75 s) plus the corners
    assert 75.0 < log[-1, 0] < 130.0


def test_rectangle_infeasible_when_r_min_too_large():
    # With R_min = 100 m (an aircraft that cannot turn inside the rectangle) the corner
    # waypoints fail eq. (rcons4) on the point when |rho| drops to 20 deg, and are skipped.
    state, _ = fly(load_params(R_min=100.0, feasibility_target="point"))
    assert state.mission_complete and state.n_infeasible > 0
