"""The linear loop the baseline flies, for the design and the margins (host side only).

Plant: the 15-state model of the IGC's design (`igc.plantmodel`: the plant's own
trim and numerical linearisation, `plant.trim`, `plant.linearize`, plus the paper's
servos), ZOH-discretised at the law's 0.02 s; its two guidance slots x1, x2 carry the
baseline's guidance kinematics (still air, small angles, about a straight leg):
    "l1":   x1 = cross-track e [m], x2 = track-angle error [rad]: e' = Va0 x2,
            x2' = chi' (`igc.igc_model.course_rows`: the plant's own course rate);
    "pn":   x1 = the range-scaled miss distance at range r (`kinematic_guidance`, the IGC's
            loop that flies), x2 a decoupled slot;
    "open": no guidance loop (the bank command held), x1, x2 decoupled slots.
Law: `baseline.law` linearised about the trim by hand, line by line (each row below is a
line of law.step; tests/test_baseline_design.py holds it to finite differences of the
stepper itself). The controller's states are c = [int_phi, int_speed, int_energy, lpf];
the augmented state X = [x (15), c (4)]. Injections w (one per loop, where the loop's
output enters) let the design open one loop at a time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mavigc.components.baseline.params import G0

__all__ = ["MEAS", "INJECT", "N_PLANT", "N_CTRL", "PlantLoop", "plant_loop", "LinearLaw",
           "linear_law", "closed_loop", "return_ratio", "GAIN_KEYS"]

#: what the law measures, in the rows of PlantLoop.C (g1, g2: the guidance signals)
MEAS = ("q", "theta", "h", "r", "phi", "va", "g1", "g2")
#: where one loop's output enters: the elevator before the roll-off, the rudder, the
#: thrust (with its mix), the pitch command, the bank command
INJECT = ("elevator", "rudder", "thrust", "theta_c", "phi_c")
N_PLANT = 15
N_CTRL = 4
#: the designed gains (the keys of the dicts the design passes around)
GAIN_KEYS = ("k_yaw", "k_q", "k_theta", "elevator_filter", "k_phi", "k_phi_i", "k_speed",
             "k_speed_i", "k_energy", "k_energy_i", "k_mix")


@dataclass(frozen=True)
class PlantLoop:
    """Discrete plant (Ad 15x15, Bd 15x3 on elevator cmd, rudder cmd, thrust), the
    measurement rows C (MEAS x 15), the trim (`plant.trim.TrimResult`), the guidance
    kinematics ("l1", "pn", "open") and the continuous model it came from."""

    Ad: np.ndarray
    Bd: np.ndarray
    C: np.ndarray
    trim: object
    guidance: str
    dt: float
    A: np.ndarray
    B: np.ndarray


def plant_loop(guidance: str, airspeed: float, dt: float, params=None, range_m: float = 40.0,
               reference_range: float = 40.0, turn_rate: float = 0.0,
               climb_rate: float = 0.0) -> PlantLoop:
    """The plant trimmed at (airspeed, turn rate, climb rate) with the guidance kinematics
    of `guidance` (PN at range `range_m` with the law's r0)."""
    from mavigc.components.igc.igc_model import XI, course_rows, kinematic_guidance
    from mavigc.components.igc.plantmodel import trim_and_model
    from mavigc.components.igc.synthesis import discretize

    m, t = trim_and_model(params, airspeed, turn_rate, climb_rate)
    if guidance == "pn":
        m = kinematic_guidance(m, range_m, reference_range, "course")
        A, B = m.A.copy(), m.B.copy()
    else:
        A, B = m.A.copy(), m.B.copy()
        chi_x, chi_u, _, _ = course_rows(A, B, m.trim)
        for slot in (XI.X1, XI.X2):
            A[slot], A[:, slot], B[slot] = 0.0, 0.0, 0.0
        if guidance == "l1":
            A[XI.X1, XI.X2] = m.trim.airspeed
            A[XI.X2], B[XI.X2] = chi_x, chi_u
        elif guidance == "open":
            A[XI.X1, XI.X1] = A[XI.X2, XI.X2] = -1.0  # decoupled slots
        else:
            raise ValueError(f"guidance must be 'l1', 'pn' or 'open', got {guidance!r}")
    Ad, Bd = discretize(A, B, dt)
    C = np.zeros((len(MEAS), N_PLANT))
    for row, slot in zip(MEAS[:5], (XI.Q, XI.THETA, XI.H, XI.R, XI.PHI), strict=True):
        C[MEAS.index(row), slot] = 1.0
    va = math.sqrt(t.u ** 2 + t.v ** 2 + t.w ** 2)  # airspeed deviation, still air
    C[MEAS.index("va"), [XI.U, XI.V, XI.W]] = t.u / va, t.v / va, t.w / va
    C[MEAS.index("g1"), XI.X1] = 1.0
    if guidance == "l1":
        C[MEAS.index("g2"), XI.X2] = 1.0
    return PlantLoop(Ad, Bd, C, t, guidance, dt, A, B)


@dataclass(frozen=True)
class LinearLaw:
    """u = Ku X + Kw w, c+ = Zx X + Zw w, and the loops' signals s = Sx X + Sw w (rows by
    name), X = [x (15), c (4)], w = INJECT."""

    Ku: np.ndarray
    Kw: np.ndarray
    Zx: np.ndarray
    Zw: np.ndarray
    signals: dict


def _guidance_row(loop: PlantLoop, law: dict, ex) -> np.ndarray:
    """a_lat [m/s^2] as a row: L1 (K V^2 / L1)(-e / L1 - chi_err), PN N Va0^2 y / r0^2."""
    if loop.guidance == "l1":
        v = float(loop.trim.airspeed)  # ground speed = airspeed in still air, level flight
        l1 = max(law["l1_damping"] * law["l1_period"] * v / math.pi, law["l1_min"])
        k = 4.0 * law["l1_damping"] ** 2 * v * v / l1
        return -k * (ex["g1"] / l1 + ex["g2"])
    if loop.guidance == "pn":
        return law["nav_constant"] * law["pn_airspeed"] ** 2 / law["reference_range"] ** 2 \
            * ex["g1"]
    return 0.0 * ex["g1"]


def linear_law(loop: PlantLoop, law: dict) -> LinearLaw:
    """`baseline.law.step` linearised at the trim; `law` holds the BaselineParams fields
    (the design's candidate gains)."""
    n_x, n_w = N_PLANT + N_CTRL, len(INJECT)
    eye = np.eye(n_x + n_w)
    ex = {name: np.concatenate([loop.C[i], np.zeros(N_CTRL + n_w)])
          for i, name in enumerate(MEAS)}
    c_phi, c_v, c_e, c_lpf = (eye[N_PLANT + i] for i in range(N_CTRL))
    w = {name: eye[n_x + i] for i, name in enumerate(INJECT)}
    t = loop.trim
    alpha = 1.0 - math.exp(-law["elevator_filter"] * loop.dt)
    e_h = -ex["h"]
    e_v = -ex["va"]
    e_e = e_h + (law["airspeed"] / G0) * e_v
    thrust = law["k_energy"] * e_e + law["k_energy_i"] * c_e + w["thrust"]
    theta_dev = -(law["k_speed"] * e_v + law["k_speed_i"] * c_v) + w["theta_c"]
    elev_dev = (law["k_theta"] * (ex["theta"] - theta_dev) + law["k_q"] * ex["q"]
                + law["k_mix"] * thrust + w["elevator"])
    lpf = (1.0 - alpha) * c_lpf + alpha * elev_dev
    phi_c = _guidance_row(loop, law, ex) / G0 + w["phi_c"]
    e_phi = phi_c - ex["phi"]
    v0, phi0, theta0 = float(law["airspeed"]), float(t.phi), float(t.theta)
    yd = (ex["r"] - G0 / v0 * (math.cos(phi0) * math.cos(theta0) * ex["phi"]
                               - math.sin(phi0) * math.sin(theta0) * ex["theta"])
          + G0 / v0 ** 2 * math.sin(phi0) * math.cos(theta0) * ex["va"])
    rudder = (law["k_phi"] * e_phi + law["k_phi_i"] * c_phi - law["k_yaw"] * yd
              + w["rudder"])
    U = np.vstack([lpf, rudder, thrust])
    Z = np.vstack([c_phi + loop.dt * e_phi, c_v + loop.dt * e_v, c_e + loop.dt * e_e, lpf])
    signals = {"yaw_damper": yd, "theta_error": ex["theta"] - theta_dev, "q": ex["q"],
               "bank_error": e_phi, "speed_error": e_v, "energy_error": e_e}
    return LinearLaw(U[:, :n_x], U[:, n_x:], Z[:, :n_x], Z[:, n_x:],
                     {k: (v[:n_x], v[n_x:]) for k, v in signals.items()})


def closed_loop(loop: PlantLoop, lin: LinearLaw):
    """(A_open, B_open, Acl, Bw): X+ = A_open X + B_open u with u = Ku X + Kw w, so
    X+ = Acl X + Bw w; (A_open, B_open, I, Ku) is the loop broken at the plant input."""
    n_x = N_PLANT + N_CTRL
    A_open = np.zeros((n_x, n_x))
    A_open[:N_PLANT, :N_PLANT] = loop.Ad
    A_open[N_PLANT:] = lin.Zx
    B_open = np.zeros((n_x, 3))
    B_open[:N_PLANT] = loop.Bd
    Acl = A_open + B_open @ lin.Ku
    Bw = B_open @ lin.Kw
    Bw[N_PLANT:] += lin.Zw
    return A_open, B_open, Acl, Bw


def return_ratio(loop: PlantLoop, law: dict, zero: dict, inject: str, signal: str,
                 omega: np.ndarray) -> np.ndarray:
    """H(e^{jwT}): the transfer from the injection `inject` to the loop signal `signal`
    with the loop's own gains set to the values in `zero` (0: the loop open), every other
    loop closed with `law`'s gains; the loop's return ratio is -C(z) H(z) for a loop whose
    output C(z) s enters at `inject`."""
    lin = linear_law(loop, {**law, **zero})
    _, _, Acl, Bw = closed_loop(loop, lin)
    b = Bw[:, INJECT.index(inject)]
    sx, sw = lin.signals[signal]
    n = Acl.shape[0]
    out = np.empty(len(omega), complex)
    for i, w in enumerate(omega):
        z = np.exp(1j * w * loop.dt)
        out[i] = sx @ np.linalg.solve(z * np.eye(n) - Acl, b) + sw[INJECT.index(inject)]
    return out

