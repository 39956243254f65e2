"""Design products: the IGC and roll-hold gain documents, the paper's F_d check and the
robustness table. Host-side (imports the synthesis stack; cvxpy only through synthesis)."""

from __future__ import annotations

import logging
import time
from dataclasses import replace

import numpy as np

from controller.gains import FORMAT, U_NAMES, Y_NAMES
from controller.igc_model import XI, YI, IgcModel
from controller.modes import continuous_poles, mode_summary
from controller.synthesis import (
    SAMPLE_PERIOD,
    delayed_radius,
    design,
    discretize,
    plant_closed_loop_discrete,
    static_guidance,
    steady_state,
)
from controller.weights import Weights

__all__ = ["PAPER_FD", "PAPER_TRIM", "LEVEL_TRIM", "rollhold_model", "gain_document",
           "design_igc", "design_rollhold", "paper_fd_verdict", "robustness_table",
           "ROLLHOLD_WEIGHTS"]

log = logging.getLogger(__name__)

#: the paper's published gain F_d = [F_d1, F_d2] (eqs. kgain2D1, kgain2D2), on Y_I
PAPER_FD = np.array([
    [-0.0060, -0.3378, -0.8032, 0.0002, -0.0007, 0.0, -0.1008],
    [0.0, 0.0987, 0.0, -0.0528, 0.0008, -0.0937, -0.0002],
    [-1.152, 36.54, 0.0042, -5.325, -19.1, 0.0004, 0.0091],
])
PAPER_TRIM = (8.0, 0.8, 1.0)  # airspeed m/s, turn rate rad/s, climb rate m/s (paper sec. IV-A)
LEVEL_TRIM = (8.0, 0.0, 0.0)  # straight level flight (the missions fly mostly there)
#: range [m] at which the IGC law's steady miss-distance gain equals PPN's N Va^2 / r_a^2
GUIDANCE_RANGE = 40.0
#: further trims the full design must also hold (GA index + refinement acceptance)
ROBUST_POINTS = ((7.0, 0.0, 0.0), (9.0, 0.0, 0.0), (8.0, 0.8, 0.0), (7.0, 0.8, 0.0))
LIMITS = {"u_min": [np.deg2rad(-35.0), np.deg2rad(-25.0), 0.0],
          "u_max": [np.deg2rad(15.0), np.deg2rad(25.0), 0.45]}  # paper sec. V
#: trims whose loop with one extra sample of computational delay (command from y_k applied at
#: t_{k+1}: a real autopilot's compute/transport delay, and Jacobi co-simulation stepping)
#: must be Schur stable too; the full design adds these to the design and operating points
DELAY_POINTS = ROBUST_POINTS + ((9.0, 0.8, 0.0), (8.0, 0.4, 0.0))
#: roll-hold: W1/W2 act on (h, phi) instead of (h, x1); gains per m and per rad
ROLLHOLD_WEIGHTS = Weights(w1_gain=(1.0, 2.0), w2_gain=(0.2, 0.2))


def rollhold_model(model: IgcModel) -> IgcModel:
    """The IGC model with the guidance chain cut (x1, x2 rows replaced by a stable placeholder
    pole at -1 1/s, x1 not measured): the plant for roll tracking with altitude held."""
    A = model.A.copy()
    A[[XI.X1, XI.X2], :] = 0.0
    A[XI.X1, XI.X1] = A[XI.X2, XI.X2] = -1.0
    C = model.C.copy()
    C[YI.X1] = 0.0
    return replace(model, A=A, C=C)


def kinematic_guidance_model(model: IgcModel, r_a: float) -> IgcModel:
    """The IGC model with the physical small-rho kinematics instead of Theorem I's chain:
    d' = -(r_a / Va) a_c (from d = r_a rho, rho' = -chi' - sigma', sigma' = -Va rho / r_a,
    chi' = a_c / Va), x2 a placeholder pole at -1 1/s. Used as an extra GA model at a few
    ranges r_a [m] so the deployed gain also closes the real guidance loop."""
    A = model.A.copy()
    va = model.trim.airspeed
    row = np.zeros(15)
    row[:9] = model.ac_row[:9]
    row[XI.DR] = model.ac_row[9]
    A[XI.X1] = -(r_a / va) * row
    A[XI.X2] = 0.0
    A[XI.X2, XI.X2] = -1.0
    return replace(model, A=A)


#: ranges [m] at which the physical guidance loop is checked by the GA (kinematic models)
KINEMATIC_RANGES = (30.0, 80.0, 200.0)


def _trim_table(tp) -> dict:
    d = tp.to_dict()
    d["y_trim"] = tp.y_trim().tolist()
    d["u_trim"] = tp.u_trim().tolist()
    return d


def gain_document(kind: str, res, model: IgcModel, op_model: IgcModel, quick: bool,
                  tracked) -> dict:
    """Assemble the JSON gain document. `model`: design model; `op_model`: the model at the
    operating point the law linearises about (its trim gives Y_trim, U_trim), whose discrete
    matrices are stored so the FMU can check stability with numpy alone."""
    Ad, Bd = discretize(op_model.A, op_model.B, SAMPLE_PERIOD)
    z_design = np.linalg.eigvals(plant_closed_loop_discrete(model, res.F))
    z_op = np.linalg.eigvals(Ad + Bd @ res.F @ op_model.C)
    return {
        "format": FORMAT,
        "kind": kind,
        "F": res.F,
        "outputs": list(Y_NAMES),
        "inputs": list(U_NAMES),
        "units": {"F": "rad (elevator, rudder) or N (thrust) per unit of Y: rad/s, rad, m"},
        "references": [YI(t).name.lower() for t in tracked],
        "sample_period": SAMPLE_PERIOD,
        "nav_constant": model.nav_constant,
        "trim": _trim_table(op_model.trim),
        "design_trim": _trim_table(model.trim),
        "limits": LIMITS,
        "weights": res.weights.to_dict(),
        "gamma": res.gamma,
        "gamma_sweep": res.gamma_sweep,
        "closed_loop_poles": [[float(s.real), float(s.imag)]
                              for s in continuous_poles(z_design, SAMPLE_PERIOD)],
        "closed_loop_poles_operating_point": [[float(s.real), float(s.imag)]
                                              for s in continuous_poles(z_op, SAMPLE_PERIOD)],
        "modes": res.modes,
        "modes_operating_point": mode_summary(Ad + Bd @ res.F @ op_model.C, dt=SAMPLE_PERIOD),
        "damping_index": res.index,
        "seed": res.seed,
        "quick": quick,
        "solver": res.solver,
        "status": res.status,
        "history": res.history,
        "design_time_s": res.elapsed_s,
        "delay_margin": delay_margin(res.F, model, op_model),
        "design_model": {"Ad": Ad, "Bd": Bd, "C": op_model.C,
                         "note": "discrete (ZOH, sample_period) 15-state model at 'trim'"},
        "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


def delay_margin(F: np.ndarray, model: IgcModel, op_model: IgcModel) -> dict:
    """Spectral radius of the loop with 0 and 1 extra sample of computational delay at the
    design trim and at the operating point (independent numpy eigenvalues)."""
    out = {"note": "spectral radius of the discrete loop (ZOH, sample_period) with the command"
                   " computed from y_k applied at t_k (0 extra samples, as deployed) and at"
                   " t_(k+1) (1 extra sample); the design requires both < 1 (GA index and"
                   " refinement acceptance). The LMI certificate and gamma are for the"
                   " no-delay loop only."}
    for name, m in (("design_trim", model), ("operating_point", op_model)):
        out[name] = _margin_entry(m, F)
    return out


def _margin_entry(m: IgcModel, F: np.ndarray) -> dict:
    return {"trim": [m.trim.airspeed, m.trim.turn_rate, m.trim.climb_rate],
            "extra_samples_0": delayed_radius(m, F, delay=0),
            "extra_samples_1": delayed_radius(m, F, delay=1)}


def design_igc(params=None, design_point=PAPER_TRIM, operating_point=LEVEL_TRIM, seed=1,
               quick=False, nav_constant=3.0, weights: Weights | None = None,
               guidance_sign=-1.0, extra_points=None):
    """Design the IGC gain at design_point (the LMI/gamma model) and store it about
    operating_point (the law's trim); the GA and every refinement step also require the gain
    to hold the operating-point model (one gain for both trims instead of a schedule)."""
    from controller.plantmodel import design_model

    model = design_model(params, *design_point, nav_constant=nav_constant,
                         guidance_sign=guidance_sign)
    op = model if tuple(operating_point) == tuple(design_point) else design_model(
        params, *operating_point, nav_constant=nav_constant, guidance_sign=guidance_sign)
    extra = () if op is model else (op,)
    if extra_points is None:
        extra_points = () if quick else ROBUST_POINTS
    extra += tuple(design_model(params, *pt, nav_constant=nav_constant,
                                guidance_sign=guidance_sign) for pt in extra_points)
    delayed = (model,) + (() if op is model else (op,))
    if not quick:
        delayed += tuple(design_model(params, *pt, nav_constant=nav_constant,
                                      guidance_sign=guidance_sign) for pt in DELAY_POINTS)
    ranges = (80.0,) if quick else KINEMATIC_RANGES
    extra += tuple(kinematic_guidance_model(op, ra) for ra in ranges)
    # d column tied to the steady turn at the operating point: a_c = k d, k = PPN's
    # N Va^2 / r_a^2 at r_a = GUIDANCE_RANGE, altitude held (see synthesis.gain_map)
    va = operating_point[0]
    k = nav_constant * va**2 / GUIDANCE_RANGE**2
    _, u_ff, y_ff = steady_state(op, "ac")
    res = design(model, weights, seed=seed, quick=quick, extra_models=extra,
                 d_column=(k, u_ff, y_ff), delayed_models=delayed)
    doc = gain_document("igc", res, model, op, quick, (YI.H, YI.X1))
    doc["guidance_sign"] = guidance_sign
    doc["static_guidance"] = {
        "k_target": k, "guidance_range": GUIDANCE_RANGE,
        "operating_point": dict(zip(("ac_per_d", "h_per_d"), static_guidance(op, res.F),
                                    strict=True)),
        "design_point": dict(zip(("ac_per_d", "h_per_d"), static_guidance(model, res.F),
                                 strict=True)),
        "units": {"ac_per_d": "1/s2", "h_per_d": "m/m"}}
    doc["robust_points"] = [list(op_pt) for op_pt in ((operating_point,) + tuple(extra_points))
                            if tuple(op_pt) != tuple(design_point)]
    return doc, res, model, op


def design_rollhold(params=None, design_point=LEVEL_TRIM, seed=1, quick=False):
    """Roll-hold gain: track phi_ref with altitude held (x1 column zero), at level trim."""
    from controller.plantmodel import design_model

    model = rollhold_model(design_model(params, *design_point))  # guidance rows cut anyway
    # the same gain must also hold the paper's banked climbing trim, with and without one
    # extra sample of computational delay
    other = rollhold_model(design_model(params, *PAPER_TRIM))
    colscale = np.array([0.5, 1.0, 0.2, 0.5, 0.5, 1.0, 0.0])
    res = design(model, ROLLHOLD_WEIGHTS, seed=seed, quick=quick, tracked=(YI.H, YI.PHI),
                 column_scale=colscale, extra_models=(other,),
                 delayed_models=(model, other))
    doc = gain_document("rollhold", res, model, model, quick, (YI.H, YI.PHI))
    doc["delay_margin"]["paper_trim"] = _margin_entry(other, res.F)
    _, u_ff, y_ff = steady_state(model, "phi")
    doc["feedforward"] = {"signal": "phi_ref", "u": u_ff, "y": y_ff,
                          "note": "linear steady banked turn per rad of (phi_ref - phi_trim),"
                                  " h held: U += u dphi_r, Y_ref += y dphi_r"}
    return doc, res, model


def paper_fd_verdict(model: IgcModel) -> dict:
    """Apply the paper's F_d to our model, as printed and with the sign of the h and x1
    columns flipped (if the paper's Y_d holds E = Y_r - Y1 rather than Y1)."""
    Ad, Bd = discretize(model.A, model.B, SAMPLE_PERIOD)
    out = {}
    for name, S in (("as_printed", np.eye(7)), ("error_sign", np.diag([1, 1, -1, 1, 1, 1, -1]))):
        Acl = Ad + Bd @ PAPER_FD @ S @ model.C
        ms = mode_summary(Acl, dt=SAMPLE_PERIOD)
        out[name] = {"spectral_radius": ms["spectral_radius"], "modes": ms}
    return out


def robustness_table(F: np.ndarray, params=None, airspeeds=(7.0, 8.0, 9.0),
                     turn_rates=(0.0, 0.4, 0.8), climb_rate=0.0, nav_constant=3.0,
                     guidance_sign=-1.0) -> list:
    """Closed-loop discrete spectral radius of one gain over a grid of plant trims, without
    and with one sample of computation delay."""
    from controller.plantmodel import trim_and_model

    rows = []
    for va in airspeeds:
        for tr in turn_rates:
            try:
                m, t = trim_and_model(params, va, tr, climb_rate, nav_constant, guidance_sign)
            except Exception as exc:  # trim failure at a grid point is reported, not fatal
                rows.append({"airspeed": va, "turn_rate": tr, "error": str(exc)})
                continue
            Acl = plant_closed_loop_discrete(m, F)
            ms = mode_summary(Acl, dt=SAMPLE_PERIOD)
            rows.append({"airspeed": va, "turn_rate": tr, "climb_rate": climb_rate,
                         "spectral_radius": ms["spectral_radius"],
                         "spectral_radius_delayed": delayed_radius(m, F, delay=1),
                         "zeta_sp": ms["short_period"]["zeta"],
                         "zeta_dr": ms["dutch_roll"]["zeta"], "min_zeta": ms["min_zeta"],
                         "feasible": bool(getattr(t, "feasible", True)),
                         "on_limits": list(getattr(t, "on_limits", ()))})
    return rows

