"""Design products: the robust design of the IGC and roll-hold gains on the loop that
flies (case sets, search, the paper's LMI stage, gain documents, linear acceptance), the
paper's F_d check and the robustness table. Host-side (imports the synthesis stack;
cvxpy only through synthesis)."""

from __future__ import annotations

import logging
import math
import time
from dataclasses import asdict, dataclass, replace

import numpy as np

from mavigc.components.igc.gains import FORMAT, U_NAMES, Y_NAMES, Y_NAMES_VA
from mavigc.components.igc.igc_model import (
    XI,
    YI,
    IgcModel,
    kinematic_guidance,
    with_airspeed_output,
)
from mavigc.components.igc.margins import loop_margins
from mavigc.components.igc.modes import continuous_poles, mode_summary
from mavigc.components.igc.plantmodel import (
    design_model,
    model_at_trim,
    perturbed_params,
    trim_and_model,
    trim_disturbance,
)
from mavigc.components.igc.robust import (
    GainParam,
    MarginCase,
    PoleCase,
    StaticCase,
    margin_penalty,
    pole_penalty,
    static_penalty,
)
from mavigc.components.igc.robust import index as case_index
from mavigc.components.igc.synthesis import (
    GA_COLUMN_SCALE,
    GA_ROW_SCALE,
    SAMPLE_PERIOD,
    DesignError,
    _verified,
    balance,
    certificate_fixed_f,
    closed_loop,
    delay_augment,
    delayed_radius,
    discretize,
    generalised_plant,
    hinf_norm_discrete,
    plant_closed_loop_discrete,
    solve_lmi_fixed_n,
)
from mavigc.components.igc.weights import Weights
from mavigc.components.plant.paper import DESIGN_POINT
from mavigc.components.plant.params import load_params

__all__ = ["PAPER_FD", "PAPER_TRIM", "LEVEL_TRIM", "rollhold_model", "paper_fd_verdict",
           "robustness_table", "DesignSpec", "igc_cases", "rollhold_cases", "robust_index",
           "robust_search", "robust_lmi", "design_igc_robust", "design_rollhold_robust",
           "linear_acceptance", "steady_reference", "margins_at", "ACCEPT",
           "ROLLHOLD_WEIGHTS"]

log = logging.getLogger(__name__)

#: the paper's published gain F_d = [F_d1, F_d2] (eqs. kgain2D1, kgain2D2), on Y_I
PAPER_FD = np.array([
    [-0.0060, -0.3378, -0.8032, 0.0002, -0.0007, 0.0, -0.1008],
    [0.0, 0.0987, 0.0, -0.0528, 0.0008, -0.0937, -0.0002],
    [-1.152, 36.54, 0.0042, -5.325, -19.1, 0.0004, 0.0091],
])
PAPER_TRIM = DESIGN_POINT  # airspeed m/s, turn rate rad/s, climb rate m/s (paper sec. IV-A)
LEVEL_TRIM = (8.0, 0.0, 0.0)  # straight level flight (the missions fly mostly there)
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


def _trim_table(tp) -> dict:
    d = tp.to_dict()
    d["y_trim"] = tp.y_trim().tolist()
    d["u_trim"] = tp.u_trim().tolist()
    return d


def _margin_entry(m: IgcModel, F: np.ndarray) -> dict:
    return {"trim": [m.trim.airspeed, m.trim.turn_rate, m.trim.climb_rate],
            "extra_samples_0": delayed_radius(m, F, delay=0),
            "extra_samples_1": delayed_radius(m, F, delay=1),
            "extra_samples_2": delayed_radius(m, F, delay=2)}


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


def gain_model(g, params=None, airspeed=DESIGN_POINT[0], turn_rate=DESIGN_POINT[1],
               climb_rate=DESIGN_POINT[2], range_m=None):
    """The design model a gain file's F closes, freshly trimmed at (airspeed, turn rate,
    climb rate): the loop that flies (kinematic guidance at the file's reference range, or
    `range_m`; the airspeed output if F has eight columns) for gains of the robust design,
    the paper's Theorem-I model otherwise (with the file's `guidance_sign`, `--method
    paper`'s +1). Returns (model, kinematic)."""
    m = design_model(params, airspeed, turn_rate, climb_rate, g.doc.get("nav_constant", 3.0),
                     float(g.doc.get("guidance_sign", -1.0)))
    kin = g.doc.get("guidance") == "kinematic"
    if kin:
        r0 = float(g.doc.get("reference_range", g.doc.get("design_spec", {}).get(
            "reference_range", 40.0)))
        m = kinematic_guidance(m, r0 if range_m is None else range_m, r0,
                               g.doc.get("chi_source", "course"))
        if g.kind == "rollhold":
            m = rollhold_model(m)
    if g.F.shape[1] == 8:
        m = with_airspeed_output(m)
    return m, kin


def robustness_table(g, params=None, airspeeds=(7.0, 8.0, 9.0), turn_rates=(0.0, 0.4, 0.8),
                     climb_rate=0.0) -> list:
    """Closed-loop discrete spectral radius of a gain file's gain over a grid of plant trims,
    with 0, 1 and 2 extra samples of computation delay (the loop it was designed on:
    `gain_model`)."""
    rows = []
    for va in airspeeds:
        for tr in turn_rates:
            try:
                m, kin = gain_model(g, params, va, tr, climb_rate)
            except Exception as exc:  # trim failure at a grid point is reported, not fatal
                rows.append({"airspeed": va, "turn_rate": tr, "error": str(exc)})
                continue
            Acl = plant_closed_loop_discrete(m, g.F)
            ms = mode_summary(Acl, dt=SAMPLE_PERIOD, kinematic=kin,
                              rollhold=g.kind == "rollhold")
            rows.append({"airspeed": va, "turn_rate": tr, "climb_rate": climb_rate,
                         "spectral_radius": ms["spectral_radius"],
                         "spectral_radius_delayed": delayed_radius(m, g.F, delay=1),
                         "spectral_radius_delayed_2": delayed_radius(m, g.F, delay=2),
                         "zeta_sp": ms["short_period"]["zeta"],
                         "zeta_dr": ms["dutch_roll"]["zeta"], "min_zeta": ms["min_zeta"]})
    return rows


# =======================================================================================
# Robust design on the loop that flies (issue 10): kinematic guidance, range-scaled miss
# distance, optional airspeed output, delays, perturbed plants, margins, statics
# =======================================================================================

@dataclass(frozen=True)
class DesignSpec:
    """What the gain must hold (see src/mavigc/components/igc/README.md, "Robust design").

    outputs: "va" (Y_I plus the airspeed: eight outputs, a documented departure) or
        "paper" (the paper's seven). reference_range: r0 of the law's range scaling [m].
    chi_source: the supervisor's course ("course": GPS; "heading": the paper's chi ~ psi).
    trims: (airspeed, turn rate, climb rate) points besides the operating and design points.
    ranges: further ranges r_a [m] of the guidance kinematics at the operating point.
    delays: extra samples of command delay every loop is closed with (0 = as deployed).
    mass, inertia, effectiveness: perturbation scales (mass and inertia re-linearised about
        the nominal trim; effectiveness scales each command's deviation from trim).
    alpha_channel, alpha_all: balanced disk margins at the plant input (loop at a time; all
        channels at once, unstructured bound) at the operating and design points.
    static limits: the steady deviations a 10 % mass change may cause (altitude m,
        airspeed m/s, steady miss distance m) and, in roll-hold, the bank error [rad]
        under the mass and effectiveness perturbations at phi_ref = +-phi_r.
    """

    outputs: str = "va"
    reference_range: float = 40.0
    chi_source: str = "course"
    nav_constant: float = 3.0
    trims: tuple = ((7.0, 0.0, 0.0), (9.0, 0.0, 0.0), (8.0, 0.3, 0.0), (8.0, -0.3, 0.0),
                    (8.0, 0.0, 1.0), (8.0, 0.0, -1.0))
    ranges: tuple = (15.0, 120.0, 400.0)
    delays: tuple = (0, 1, 2)
    mass: tuple = (0.9, 1.1)
    inertia: tuple = (0.8, 1.2)
    effectiveness: tuple = (0.8, 1.2)
    alpha_channel: float = 0.70
    alpha_all: float = 0.36
    static_h: float = 4.0
    static_va: float = 0.5
    static_d: float = 3.0
    static_phi: float = float(np.deg2rad(2.0))
    phi_r: float = float(np.deg2rad(10.0))

    def to_dict(self) -> dict:

        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}


#: damping targets of the delayed loops (0, 1, 2 extra samples): fast (|s| > 3 rad/s) and
#: slow oscillatory poles
DELAY_ZETA = {0: (0.42, 0.32), 1: (0.25, 0.2), 2: (0.12, 0.1), 3: (0.05, 0.05)}


def _kin(model: IgcModel, spec: DesignSpec, r: float | None = None) -> IgcModel:
    m = kinematic_guidance(model, spec.reference_range if r is None else r,
                           spec.reference_range, spec.chi_source)
    return with_airspeed_output(m) if spec.outputs == "va" else m


def steady_reference(model: IgcModel, kind: str):
    """Linear steady state of the airframe + servos (x1, x2 excluded) per unit of a
    reference, at constant airspeed and with h = 0: kind "ac" (a steady turn per m/s^2 of
    a_c = Va chi'), "phi" (a steady banked turn per rad of bank), "climb" (a steady climb
    per m/s of h', no turn). Returns (u 3, y n_y with y[x1] = 0)."""
    keep = [i for i in range(15) if i not in (XI.X1, XI.X2)]
    n = len(keep)
    A = model.A[np.ix_(keep, keep)]
    B = model.B[keep]
    t = model.trim
    va = math.sqrt(t.u**2 + t.v**2 + t.w**2)
    ac = np.zeros(n + 3)
    ac[:n] = va * model.course_x[keep]
    ac[n:] = va * model.course_u
    hrow = np.zeros(n + 3)
    hrow[keep.index(XI.H)] = 1.0
    varow = np.zeros(n + 3)
    for s, c in ((XI.U, t.u), (XI.V, t.v), (XI.W, t.w)):
        varow[keep.index(s)] = c / va
    dyn = np.hstack([A, B])
    rhs_extra = 1.0
    if kind == "ac":
        M = np.vstack([dyn, ac, hrow, varow])
        rhs = np.zeros(n + 3)
        rhs[n] = rhs_extra
    elif kind == "phi":
        prow = np.zeros(n + 3)
        prow[keep.index(XI.PHI)] = 1.0
        M = np.vstack([dyn, prow, hrow, varow])
        rhs = np.zeros(n + 3)
        rhs[n] = 1.0
    elif kind == "climb":
        ih = keep.index(XI.H)
        M = np.vstack([np.delete(dyn, ih, axis=0), dyn[ih], hrow, varow, ac])
        rhs = np.zeros(n + 3)
        rhs[n - 1] = 1.0
    else:
        raise ValueError(f"kind must be 'ac', 'phi' or 'climb', got {kind!r}")
    z = np.linalg.solve(M, rhs)
    x = np.zeros(15)
    x[keep] = z[:n]
    y = model.C @ x
    y[YI.X1] = 0.0
    return z[n:], y


def _va_row(model: IgcModel) -> np.ndarray:
    t = model.trim
    va = math.sqrt(t.u**2 + t.v**2 + t.w**2)
    row = np.zeros(15)
    row[XI.U], row[XI.V], row[XI.W] = t.u / va, t.v / va, t.w / va
    return row


def _unit(i: int) -> np.ndarray:
    e = np.zeros(15)
    e[i] = 1.0
    return e


def _scale_b(model: IgcModel, k: np.ndarray) -> IgcModel:
    """Each command's effectiveness scaled (on its deviation from trim): B diag(k)."""
    return replace(model, B=model.B * np.asarray(k)[None, :])


def _pole_cases(name: str, model: IgcModel, delays, slow=False, weight=1.0) -> list:
    Ad, Bd = discretize(model.A, model.B, SAMPLE_PERIOD)
    out = []
    for dl in delays:
        zf, zs = DELAY_ZETA[dl]
        out.append(PoleCase(f"{name}/delay{dl}", *delay_augment(Ad, Bd, model.C, dl),
                            delay=dl, weight=weight, zeta_fast=zf, zeta_slow=zs,
                            sigma_max=-0.01 if slow else -0.05))
    return out


@dataclass
class CaseSet:
    """The loops, margins and statics of one robust design, and the gain parametrisation."""

    poles: list
    margins: list
    statics: list
    param: object
    models: dict
    extra: dict


#: GA search scale of F's airspeed column (the eighth output) [rad or N per m/s], beside
#: synthesis.GA_COLUMN_SCALE's seven: our choice (issue 10's designs were searched with it)
GA_AIRSPEED_SCALE = 0.2


def _ga_scale(ny: int) -> np.ndarray:
    """The GA's per-entry scale of F (3 x ny): rows per command, columns per output."""
    return np.outer(GA_ROW_SCALE, np.r_[GA_COLUMN_SCALE, GA_AIRSPEED_SCALE][:ny])


def _margin_cases(spec: DesignSpec, **models: IgcModel) -> list:
    """One disk-margin case per named model (discretised at the law's sample period)."""
    out = []
    for name, m in models.items():
        Ad, Bd = discretize(m.A, m.B, SAMPLE_PERIOD)
        out.append(MarginCase(name, Ad, Bd, m.C, spec.alpha_channel, spec.alpha_all))
    return out


def _limits(p) -> dict:
    """The actuator limits of the plant data `p` as the gain file stores them [rad, rad,
    N] (the plant data file is their one home)."""
    return {"u_min": [p.elevator_min, p.rudder_min, p.thrust_min],
            "u_max": [p.elevator_max, p.rudder_max, p.thrust_max]}


def _trimmed_cases(params, spec: DesignSpec, quick: bool, operating_point, second, shape):
    """What both design problems start from: the plant data (packaged if None), the trim
    and model at the operating point, the second named model (second = (name, trim point)),
    their pole cases at every delay, and the spec's trims (the first two if quick) at no and
    the longest delay; `shape` maps a kinematic model to the loop designed. Returns
    (params, operating-point model, its trim, models by name, pole cases)."""
    params = params if params is not None else load_params()
    n_c = spec.nav_constant
    op_m, op_t = trim_and_model(params, *operating_point, n_c)
    name, point = second
    models = {"operating_point": shape(_kin(op_m, spec)),
              name: shape(_kin(trim_and_model(params, *point, n_c)[0], spec))}
    poles = _pole_cases("operating_point", models["operating_point"], spec.delays)
    poles += _pole_cases(name, models[name], spec.delays)
    for pt in (spec.trims[:2] if quick else spec.trims):
        m = shape(_kin(trim_and_model(params, *pt, n_c)[0], spec))
        models[f"trim{pt}"] = m
        poles += _pole_cases(f"trim{pt}", m, (0, max(spec.delays)))
    return params, op_m, op_t, models, poles


def igc_cases(params, spec: DesignSpec, quick: bool = False,
              design_point=PAPER_TRIM, operating_point=LEVEL_TRIM) -> CaseSet:
    """The robust IGC design problem on the loop that flies."""
    params, op_m, op_t, models, poles = _trimmed_cases(
        params, spec, quick, operating_point, ("design_point", design_point), lambda m: m)
    n_c = spec.nav_constant
    op, dp = models["operating_point"], models["design_point"]
    tail = (0, max(spec.delays))
    ranges = spec.ranges[::2] if quick else spec.ranges
    for r in ranges:
        m = _kin(op_m, spec, r)
        models[f"range{r:g}"] = m
        poles += _pole_cases(f"range{r:g}", m, tail, slow=True)
    statics = []
    ny = op.C.shape[0]
    rows = [_unit(XI.H), _va_row(op), _unit(XI.X1)]
    for s in spec.mass:
        pp = perturbed_params(params, mass=s)
        m = _kin(model_at_trim(pp, op_t, n_c), spec)
        models[f"mass{s:g}"] = m
        poles += _pole_cases(f"mass{s:g}", m, tail)
        statics.append(StaticCase(
            f"mass{s:g}", m.A, m.B, m.C, trim_disturbance(pp, op_t), np.array(rows),
            np.zeros(3), np.array([spec.static_h, spec.static_va, spec.static_d]),
            labels=("h", "va", "d")))
    if not quick:
        for s in spec.inertia:
            m = _kin(model_at_trim(perturbed_params(params, inertia=(s, s, s)), op_t, n_c),
                     spec)
            poles += _pole_cases(f"inertia{s:g}", m, tail)
        for i, nm in enumerate(("elevator", "rudder", "thrust")):
            for s in spec.effectiveness:
                k = np.ones(3)
                k[i] = s
                poles += _pole_cases(f"{nm}{s:g}", _scale_b(op, k), (max(spec.delays),))
    margins = _margin_cases(spec, operating_point=op, design_point=dp)
    k1 = n_c * operating_point[0] ** 2 / spec.reference_range**2
    u_ff, y_ff = steady_reference(op, "ac")
    param = GainParam.tied(ny, YI.X1, _ga_scale(ny), (k1, u_ff, y_ff))
    return CaseSet(poles, margins, statics, param, models,
                   {"k1": k1, "u_ff": u_ff, "y_ff": y_ff, "op_trim": op_t,
                    "limits": _limits(params)})


def rollhold_cases(params, spec: DesignSpec, quick: bool = False,
                   operating_point=LEVEL_TRIM) -> CaseSet:
    """The robust roll-hold design problem (guidance chain cut, x1 column zero): the loops
    at the level trim, the paper's banked climb and the trims of the spec, delays, perturbed
    plants; margins at level and at the paper's trim; the bank error at phi_ref = +-phi_r
    under mass and effectiveness perturbations (statics through the feed-forward)."""
    params, _, op_t, models, poles = _trimmed_cases(
        params, spec, quick, operating_point, ("paper_trim", PAPER_TRIM), rollhold_model)
    n_c = spec.nav_constant
    op, pp_ = models["operating_point"], models["paper_trim"]
    tail = (0, max(spec.delays))
    u_ff, y_ff = steady_reference(op, "phi")
    ny = op.C.shape[0]
    statics = []
    rows = np.array([_unit(XI.PHI), _unit(XI.H), _va_row(op)])
    lim = np.array([spec.static_phi, spec.static_h, spec.static_va])
    perturbed = []
    for s in spec.mass:
        pp = perturbed_params(params, mass=s)
        m = rollhold_model(_kin(model_at_trim(pp, op_t, n_c), spec))
        poles += _pole_cases(f"mass{s:g}", m, tail)
        perturbed.append((f"mass{s:g}", m, trim_disturbance(pp, op_t)))
    for i, cn in enumerate(("elevator", "rudder", "thrust")):
        for s in spec.effectiveness:
            k = np.ones(3)
            k[i] = s
            perturbed.append((f"{cn}{s:g}", _scale_b(op, k), np.zeros(15)))
            if not quick:
                poles += _pole_cases(f"{cn}{s:g}", _scale_b(op, k), (max(spec.delays),))
    for nm, m, f in perturbed:
        for sgn in (1.0, -1.0):
            dphi = sgn * spec.phi_r
            statics.append(StaticCase(
                f"{nm}/phi{'+' if sgn > 0 else '-'}", m.A, m.B, m.C, f, rows,
                np.array([dphi, 0.0, 0.0]), lim, r=y_ff * dphi, u0=u_ff * dphi,
                labels=("phi", "h", "va")))
    margins = _margin_cases(spec, operating_point=op, paper_trim=pp_)
    param = GainParam.tied(ny, YI.X1, _ga_scale(ny), None, zero_cols=(YI.X1,))
    return CaseSet(poles, margins, statics, param, models,
                   {"u_ff": u_ff, "y_ff": y_ff, "op_trim": op_t, "limits": _limits(params)})


def robust_index(cs: CaseSet, F: np.ndarray, grad: bool = True):
    """(J, dJ/dF, info) of a gain on a case set (J = 0: every target met)."""
    return case_index(F, cs.poles, cs.margins, grad=grad, statics=cs.statics)


#: name prefixes of the perturbed-plant cases (left out of the first stage)
PERTURBED = ("mass", "inertia", "elevator", "rudder", "thrust")


def _core(cs: CaseSet) -> CaseSet:
    """The first-stage subset: the nominal plant (every trim, range and delay) and the
    margins; no perturbed plants, no statics."""
    keep = [c for c in cs.poles if not c.name.startswith(PERTURBED)]
    return CaseSet(keep, cs.margins, [], cs.param, cs.models, cs.extra)


def _relaxed(cs: CaseSet) -> CaseSet:
    """The homotopy's first stage: the core cases with relaxed damping (fast 0.2, slow 0.15)
    and margin (0.4 per channel, 0.2 all at once) targets: find a stabilising gain first."""
    poles = [replace(c, zeta_fast=min(c.zeta_fast, 0.2), zeta_slow=min(c.zeta_slow, 0.15))
             for c in cs.poles]
    margins = [replace(c, alpha_channel=min(c.alpha_channel, 0.4), alpha_all=min(c.alpha_all, 0.2),
                   _R=c._R) for c in cs.margins]
    return CaseSet(poles, margins, [], cs.param, cs.models, cs.extra)


def robust_search(cs: CaseSet, seed: int = 1, quick: bool = False, n_starts: int | None = None,
                  tol: float = 1e-4, log_cb=None, skip: int = 0):
    """The GA stage on the robust index, by homotopy and continuation: a start (the zero
    gain, then points drawn uniformly in the scaled box with the seeded generator) is
    optimised by L-BFGS (analytic gradients) on (1) the nominal cases with relaxed damping
    and margin targets, (2) the nominal cases with the real ones (every trim, range and
    delay, the margins), (3) the whole case set (perturbed plants, statics); a stage that
    ends without a stabilising gain (index > 1) ends the start. Returns the (skip+1)-th
    start that meets every target (J <= tol; the acceptance loop's candidates), else the
    last one that did, else the best. Deterministic for a seed (measured: 7 of 10 IGC
    starts and 4 of 6 roll-hold starts meet every target; 2 of 10 without stage 1).
    Returns (F, J, history)."""
    from scipy.optimize import minimize

    par = cs.param
    nz = par.T.shape[1]
    rng = np.random.default_rng(seed)
    n_starts = n_starts if n_starts is not None else (4 if quick else 12)
    core = _core(cs)
    stages = (_relaxed(core), core, cs)

    def fun(case_set):
        def f(z):
            J, G, _ = robust_index(case_set, par.F(z))
            return J + 1e-4 * float(z @ z), par.grad(G) + 2e-4 * z
        return f

    funs = [fun(c) for c in stages]
    best = met = None
    history = []
    n_met = 0
    for k in range(n_starts + skip):
        z = np.zeros(nz) if k == 0 else rng.uniform(-0.3, 0.3, nz)
        entry = {"stage": "start", "k": k}
        for i, (f, c) in enumerate(zip(funs, stages, strict=True)):
            last = i == len(stages) - 1
            r = minimize(f, z, jac=True, method="L-BFGS-B",
                         options={"maxiter": (300 if quick else 800) if last else 400})
            z = r.x
            Ji = robust_index(c, par.F(z), grad=False)[0]
            entry[f"index_stage{i + 1}"] = Ji
            if Ji > 1.0 and not last:
                break
        J = robust_index(cs, par.F(z), grad=False)[0]
        entry["index"] = J
        history.append(entry)
        if log_cb:
            log_cb(k, J)
        if J <= tol:
            n_met += 1
            met = (z, J)
            if n_met > skip:
                return par.F(z), J, history
        elif best is None or J < best[1]:
            best = (z, J)
    if met is not None:  # fewer than skip + 1 candidates: the last that met every target
        history.append({"stage": "candidates", "found": n_met, "asked": skip + 1})
        return par.F(met[0]), met[1], history
    return par.F(best[0]), best[1], history


#: the robust index at or below which every target of the case set is met (hinge
#: penalties at round-off), and the index up to which a candidate that misses some of them
#: by a little (e.g. a damping 0.41 where 0.42 is asked) still goes to the acceptance
#: screen, which then decides (the exact linear checks and the missions)
MET = 1e-4
NEARLY_MET = 0.1


def robust_lmi(cs: CaseSet, F: np.ndarray, lmi_model: IgcModel, weights: Weights, tracked,
               solver: str = "CLARABEL", refine_steps: int = 4, tol: float = 1e-4):
    """The paper's LMI stage on a robust gain: the certificate (P, N_d | F) gives gamma,
    then alternating steps (N_d fixed -> P, F, gamma: the paper's step, F restricted to the
    case set's affine gain set) accepted only while gamma decreases and the robust index
    stays within `tol` (a step is line-searched back towards the previous gain until it
    does). Returns (F, gamma, gamma_sweep, N, solver, status, history)."""
    gp = generalised_plant(lmi_model, weights, tracked=tracked)
    gb = balance(gp)
    N, gam = certificate_fixed_f(gb, F, solver)
    history = []
    if N is None or not _verified(gp, F, gam):
        gam = hinf_norm_discrete(*closed_loop(gp, F), gp.dt)[0]
        history.append({"stage": "certificate", "gamma": gam, "certified": False})
        return F, gam, gam, None, "none", "lmi_certificate_failed_gamma_from_sweep", history
    history.append({"stage": "certificate", "gamma": gam, "certified": True})
    status = "certificate"
    J0 = robust_index(cs, F, grad=False)[0]
    best = (F, gam, N)
    for _ in range(refine_steps):
        F2, _g2, _s2, st2 = solve_lmi_fixed_n(gb, best[2], solver, gmap=cs.param)
        if F2 is None:
            break
        lam = 1.0
        Fl = F2
        while robust_index(cs, Fl, grad=False)[0] > max(tol, J0) and lam > 1e-3:
            lam *= 0.5
            Fl = best[0] + lam * (F2 - best[0])
        if lam <= 1e-3:
            history.append({"stage": "refine", "accepted": False, "reason": "robust index"})
            break
        N2, g2c = certificate_fixed_f(gb, Fl, solver)
        ok = N2 is not None and g2c < best[1] * (1 - 1e-4) and _verified(gp, Fl, g2c)
        history.append({"stage": "refine", "gamma": g2c, "step": lam, "accepted": bool(ok)})
        if not ok:
            break
        best = (Fl, g2c, N2)
        status = st2
    F, gam, N = best
    gsw = hinf_norm_discrete(*closed_loop(gp, F), gp.dt)[0]
    return F, gam, gsw, N, solver, status, history


def _robust_report(cs: CaseSet, F: np.ndarray) -> dict:
    J, _, info = robust_index(cs, F, grad=False)
    missed = [c.name for c in cs.poles if pole_penalty(c, F, False)[0] > MET / 10]
    missed += [f"margins {c.name}" for c in cs.margins if margin_penalty(c, F, False)[0] > MET / 10]
    missed += [f"static {c.name}" for c in cs.statics if static_penalty(c, F, False)[0] > MET / 10]
    return {"index": J, "all_targets_met": bool(J <= MET), "targets_missed": missed,
            "spectral_radius": info["radius"],
            "disk_alpha_grid": {k: [float(a) for a in v] for k, v in info["alpha"].items()},
            "static": {c.name: dict(zip(c.labels, map(float, info["static"][c.name]),
                                        strict=True)) for c in cs.statics},
            "note": "radius of every loop of the case set (delay-augmented); disk alpha on "
                    "the design grid (elevator, rudder, thrust, all channels by the "
                    "unstructured bound); steady deviations under the static cases "
                    "(m, m/s, m, rad)"}


def margins_at(F: np.ndarray, model: IgcModel) -> dict:
    """Disk margins per channel and all at once (D-scaled mu bound) and the delay margin at
    the plant input of `model` closed by F (igc.margins)."""
    Ad, Bd = discretize(model.A, model.B, SAMPLE_PERIOD)
    m = loop_margins(Ad, Bd, model.C, F, SAMPLE_PERIOD)
    return {k: ({kk: vv for kk, vv in v.items()} if isinstance(v, dict) else v)
            for k, v in m.items()}


def _robust_doc(kind: str, F, cs: CaseSet, spec: DesignSpec, lmi, seed, quick, t0,
                op: IgcModel, design: IgcModel, design_name: str, search_history) -> dict:

    F, gam, gsw, _N, solver, status, lmi_hist = lmi
    Ad, Bd = discretize(op.A, op.B, SAMPLE_PERIOD)
    z_design = np.linalg.eigvals(plant_closed_loop_discrete(design, F))
    z_op = np.linalg.eigvals(Ad + Bd @ F @ op.C)
    outputs = Y_NAMES_VA if op.C.shape[0] == 8 else Y_NAMES
    trim = _trim_table(op.trim)
    if len(outputs) == 8:
        t = op.trim
        trim["y_trim"] = trim["y_trim"] + [math.sqrt(t.u**2 + t.v**2 + t.w**2)]
    dtrim = _trim_table(design.trim)
    if len(outputs) == 8:
        t = design.trim
        dtrim["y_trim"] = dtrim["y_trim"] + [math.sqrt(t.u**2 + t.v**2 + t.w**2)]
    u_c, y_c = steady_reference(op, "climb")
    doc = {
        "format": FORMAT, "kind": kind, "F": F, "outputs": list(outputs),
        "inputs": list(U_NAMES),
        "units": {"F": "rad (elevator, rudder) or N (thrust) per unit of Y: rad/s, rad, m, "
                       "rad/s, rad/s, rad, m (scaled miss distance), m/s (airspeed)"},
        "sample_period": SAMPLE_PERIOD, "nav_constant": spec.nav_constant,
        "guidance": "kinematic", "chi_source": spec.chi_source,
        "trim": trim, "design_trim": dtrim, "limits": cs.extra["limits"],
        "gamma": gam, "gamma_sweep": gsw, "solver": solver, "status": status,
        "closed_loop_poles": [[float(s.real), float(s.imag)]
                              for s in continuous_poles(z_design, SAMPLE_PERIOD)],
        "closed_loop_poles_operating_point": [[float(s.real), float(s.imag)]
                                              for s in continuous_poles(z_op, SAMPLE_PERIOD)],
        "modes": mode_summary(plant_closed_loop_discrete(design, F), dt=SAMPLE_PERIOD,
                              kinematic=True, rollhold=kind == "rollhold"),
        "modes_operating_point": mode_summary(Ad + Bd @ F @ op.C, dt=SAMPLE_PERIOD,
                                              kinematic=True, rollhold=kind == "rollhold"),
        "margins": {"operating_point": margins_at(F, op), design_name: margins_at(F, design)},
        "robust": _robust_report(cs, F),
        "design_spec": spec.to_dict(),
        "delay_margin": {name: _margin_entry(m, F) for name, m in
                         (("design_trim", design), ("operating_point", op))},
        "seed": seed, "quick": quick, "history": search_history + lmi_hist,
        "design_time_s": time.perf_counter() - t0,
        "design_model": {"Ad": Ad, "Bd": Bd, "C": op.C,
                         "note": "discrete (ZOH, sample_period) 15-state model at 'trim'"},
        "climb_feedforward": {"u": u_c, "y": y_c, "signal": "h_ref rate",
                              "note": "linear steady climb per m/s at the operating point "
                                      "(airspeed held, no turn): U += u hdot_c, Y_ref += y "
                                      "hdot_c while the shaped altitude reference moves"},
        "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    return doc


def design_igc_robust(params=None, spec: DesignSpec | None = None, seed: int = 1,
                      quick: bool = False, design_point=PAPER_TRIM,
                      operating_point=LEVEL_TRIM, weights: Weights | None = None,
                      candidate: int = 0, on_start=None):
    """The IGC gain on the loop that flies (robust index search, then the paper's LMI
    stage); raises DesignError when no gain meets the robust targets. candidate: take the
    (candidate+1)-th search start that meets them (the acceptance loop's next try).
    on_start(k, index): called after each search start (progress)."""
    t0 = time.perf_counter()
    spec = spec or DesignSpec()
    cs = igc_cases(params, spec, quick, design_point, operating_point)
    F, J, hist = robust_search(cs, seed, quick, skip=candidate, log_cb=on_start)
    if J > NEARLY_MET:
        raise DesignError(f"no IGC gain meets the robust targets (best index {J:.3g})")
    dp, op = cs.models["design_point"], cs.models["operating_point"]
    lmi = robust_lmi(cs, F, dp, weights or Weights(), (YI.H, YI.X1),
                     refine_steps=0 if quick else 2)
    doc = _robust_doc("igc", lmi[0], cs, spec, lmi, seed, quick, t0, op, dp, "design_point",
                      hist)
    doc["reference_range"] = spec.reference_range
    doc["references"] = ["h", "x1"]
    doc["weights"] = (weights or Weights()).to_dict()
    k1 = cs.extra["k1"]
    doc["static_guidance"] = {"k1": k1, "reference_range": spec.reference_range,
                              "units": "1/s2: a_c = k1 y_d in a steady turn at the "
                                       "operating point (the d column's tie)"}
    return doc, cs


def design_rollhold_robust(params=None, spec: DesignSpec | None = None, seed: int = 1,
                           quick: bool = False, operating_point=LEVEL_TRIM,
                           candidate: int = 0, on_start=None):
    """The roll-hold gain (x1 column zero, phi_ref through the steady-turn feed-forward);
    on_start as for `design_igc_robust`."""
    t0 = time.perf_counter()
    spec = spec or DesignSpec()
    cs = rollhold_cases(params, spec, quick, operating_point)
    F, J, hist = robust_search(cs, seed, quick, skip=candidate, log_cb=on_start)
    if J > NEARLY_MET:
        raise DesignError(f"no roll-hold gain meets the robust targets (best index {J:.3g})")
    op, pp = cs.models["operating_point"], cs.models["paper_trim"]
    lmi = robust_lmi(cs, F, op, ROLLHOLD_WEIGHTS, (YI.H, YI.PHI),
                     refine_steps=0 if quick else 2)
    doc = _robust_doc("rollhold", lmi[0], cs, spec, lmi, seed, quick, t0, op, pp,
                      "paper_trim", hist)
    doc["references"] = ["h", "phi"]
    doc["weights"] = ROLLHOLD_WEIGHTS.to_dict()
    doc["feedforward"] = {"signal": "phi_ref", "u": cs.extra["u_ff"], "y": cs.extra["y_ff"],
                          "note": "linear steady banked turn per rad of (phi_ref - phi_trim),"
                                  " h and airspeed held: U += u dphi_r, Y_ref += y dphi_r"}
    return doc, cs


#: the acceptance targets (issue 10): disk margins at the plant input per channel and all
#: channels at once, delay margin, damping of the short period and Dutch roll
ACCEPT = {"gain_db_channel": 6.0, "phase_deg_channel": 35.0, "gain_db_all": 3.0,
          "phase_deg_all": 18.0, "delay_samples": 2.0, "zeta_sp": 0.4, "zeta_dr": 0.4,
          "zeta_guidance": 0.3}


def linear_acceptance(doc: dict) -> list[str]:
    """The exact linear checks of a gain document (margins with the D-scaled mu bound,
    delay margin, damping >= 0.4 of every oscillatory pole faster than 3 rad/s: the short
    period and the Dutch roll whatever their labels; the guidance mode; at the design point
    and the operating point): the list of what fails (empty: accepted)."""
    fails = []
    for point, m in doc["margins"].items():
        for ch in ("elevator", "rudder", "thrust"):
            if m[ch]["gain_db"] < ACCEPT["gain_db_channel"] or \
                    m[ch]["phase_deg"] < ACCEPT["phase_deg_channel"]:
                fails.append(f"{point}: {ch} disk margin {m[ch]['gain_db']:.2f} dB / "
                             f"{m[ch]['phase_deg']:.1f} deg")
        if m["all"]["gain_db"] < ACCEPT["gain_db_all"] or \
                m["all"]["phase_deg"] < ACCEPT["phase_deg_all"]:
            fails.append(f"{point}: all-channel disk margin {m['all']['gain_db']:.2f} dB / "
                         f"{m['all']['phase_deg']:.1f} deg")
        if m["delay_samples"] < ACCEPT["delay_samples"]:
            fails.append(f"{point}: delay margin {m['delay_samples']:.2f} samples")
    # damping of every oscillatory closed-loop pole faster than 3 rad/s (the short period,
    # the Dutch roll, the servos and any coupled fast mode: independent of the labels)
    for key in ("closed_loop_poles", "closed_loop_poles_operating_point"):
        for re_, im in doc[key]:
            s = complex(re_, im)
            if abs(im) > 1e-6 and abs(s) > 3.0 and -re_ / abs(s) < ACCEPT["zeta_sp"]:
                fails.append(f"{key}: pole {s:.2f} damping {-re_ / abs(s):.3f}")
    for key in ("modes", "modes_operating_point"):
        g = doc[key].get("guidance", {})
        if doc["kind"] == "igc":
            if not g.get("poles"):
                fails.append(f"{key}: no guidance mode")
            for p in g.get("poles", ()):
                s = complex(*p)
                zeta = -s.real / abs(s) if abs(s.imag) > 1e-9 else 1.0
                if s.real >= 0 or zeta < ACCEPT["zeta_guidance"]:
                    fails.append(f"{key}: guidance pole {s:.3f}")
    for name, dm in doc["delay_margin"].items():
        if not dm["extra_samples_2"] < 1.0:
            fails.append(f"{name}: spectral radius {dm['extra_samples_2']:.5f} with 2 extra "
                         "samples")
    return fails
