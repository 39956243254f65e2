"""The paper's synthesis as a method (`mav-igc design --method paper`, issue 21).

Section IV-A as written: the 15-state IGC model with Theorem I's guidance chain
(x1' = x2, x2' = sigma (N - 1) a_c, sigma = +1 as printed), the paper's seven outputs, the
d column of F free; the weighted generalised plant (W1 low-pass on the h and x1 errors, W2
high-pass on h and x1, W3 constant on U_I), discretised at 0.02 s; the LMI (lmi1), in its
bounded-real form (synthesis.py), solved for (P_d, F_d, gamma) with the slack N_d fixed;
N_d chosen by a genetic algorithm (scipy's differential evolution, the project's "GA")
minimising the paper's index of the closed loop (`synthesis.damping_index`: short-period
and Dutch-roll damping, spiral and altitude poles, spectral radius).

The paper gives neither the encoding of N_d nor the GA's settings. A diagonal N_d, or the
Riccati matrix of a state feedback, makes the LMI infeasible on this plant for every slack
tried (measured, docs/reproduction.md): with N_d fixed the LMI asks F to make the closed
loop contract in the metric N_d, and a metric unrelated to any SOF loop admits none. So a
GA individual encodes N_d through a gain F_N of the paper's form: N_d is the Lyapunov
matrix of the generalised plant closed by F_N (A_N' N_d A_N - N_d = -I, which exists when
F_N stabilises it); the LMI with that N_d then gives the gain F_d (the LMI's, not F_N),
and the index is F_d's. An F_N that does not stabilise scores 100 + 100 rho (no slack).
Starts: the zero gain and seeded L-BFGS solutions of a smooth pole-region penalty (as in
`synthesis.ga_stabilising_gain`).

Variants (`PaperSpec`): guidance_sign -1 (Theorem I with the physical sign), model
"kinematic" (the loop that flies: d' = -r_a chi' at unscaled d) with `ranges` scored
too; `mav-igc design --method paper-flyable` is the measured smallest change that flies
(see `FLYABLE`).
"""

from __future__ import annotations

import logging
import math
import time
import warnings
from dataclasses import asdict, dataclass, replace

import numpy as np

from mavigc.components.igc.igc_model import YI, IgcModel
from mavigc.components.igc.synthesis import (
    SAMPLE_PERIOD,
    GainMap,
    balance,
    closed_loop,
    delayed_radius,
    discretize,
    gain_map,
    generalised_plant,
    hinf_norm_discrete,
    modal_index,
    pole_region_penalty,
)
from mavigc.components.igc.weights import Weights

__all__ = ["PaperSpec", "FLYABLE", "SlackLmi", "paper_models", "ga_slack",
           "design_paper_igc", "design_paper_rollhold", "flying_loops"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PaperSpec:
    """The paper's synthesis and its switches (every default: the paper as written).

    model: "theorem1" (the paper's chain) or "kinematic" (the loop that flies, unscaled d).
    guidance_sign: sigma of x2' = sigma (N - 1) a_c (+1 as printed; -1 the physical sign).
    ranges: r_a [m] of the kinematic models scored besides the design model's (kinematic
        model only; the first is the design model's range).
    chi_source: the course of the kinematic row ("heading": the paper's chi ~ psi).
    extra_delay: extra samples of command delay the GA's index also scores (0: the paper).
    level: the GA's index also scores the loop at the level operating point (the paper
        scores its design point only).
    index: the GA's fitness of the LMI's F: "paper" (`synthesis.damping_index` of the
        design model's closed loop: damping, spiral, radius) or "robust" (the robust
        design's index, `designer.robust_index` of its case set on the paper's seven
        outputs: trims, ranges, delays, perturbed plants, disk margins, statics).
    reference_range: r0 [m] of the law's range scaling the kinematic model and the gain
        file assume (0: d unscaled, the paper's).
    slack_seed: "none" (the GA's starts: the zero gain and L-BFGS pole-region starts) or
        "robust" (the slack of the robust search's gain on the same case set, and the GA's
        population around it; needs index "robust").
    warm_starts, popsize, maxiter: the GA's budget (DE population popsize x 21).
    """

    model: str = "theorem1"
    guidance_sign: float = 1.0
    nav_constant: float = 3.0
    zeta_min: float = 0.4
    ranges: tuple = (40.0,)
    chi_source: str = "heading"
    extra_delay: int = 0
    level: bool = False
    index: str = "paper"
    reference_range: float = 0.0
    slack_seed: str = "none"
    warm_starts: int = 16
    popsize: int = 3
    maxiter: int = 8

    def to_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}


#: `--method paper-flyable`: the smallest change of the paper's synthesis that flies (issue
#: 21, measured: docs/reproduction.md "The paper's synthesis on our plant")
FLYABLE = PaperSpec(model="kinematic", chi_source="course", index="robust",
                    reference_range=40.0, slack_seed="robust")


def paper_models(params, spec: PaperSpec, point, rollhold: bool = False) -> IgcModel:
    """The design model at trim `point` (airspeed, turn rate, climb rate): the Theorem-I
    model with the spec's sign, or the kinematic loop at the first range (unscaled d);
    roll-hold: the guidance chain cut."""
    from mavigc.components.igc.igc_model import kinematic_guidance
    from mavigc.components.igc.plantmodel import trim_and_model

    m, _ = trim_and_model(params, *point, spec.nav_constant, guidance_sign=spec.guidance_sign)
    if spec.model == "kinematic":
        r = spec.ranges[0]
        m = kinematic_guidance(m, r, spec.reference_range or r, spec.chi_source)
    elif spec.model != "theorem1":
        raise ValueError(f"model must be 'theorem1' or 'kinematic', got {spec.model!r}")
    if rollhold:
        from mavigc.components.igc.designer import rollhold_model

        m = rollhold_model(m)
    return m


class SlackLmi:
    """The paper's LMI with the slack N_d a parameter: compiled once (cvxpy DPP), solved
    for (P, F, gamma) per N_d. F restricted to the affine set `gmap`."""

    def __init__(self, g, gmap: GainMap, solver: str = "CLARABEL", eps: float = 1e-7):
        import cvxpy as cp

        self.g, self.gmap, self.solver = g, gmap, solver
        n = g.A.shape[0]
        nw, nz = g.Bw.shape[1], g.Cz.shape[0]
        nu, ny = g.Bu.shape[1], g.Cy.shape[0]
        self.N = cp.Parameter((n, n))
        P = cp.Variable((n, n), symmetric=True)
        self.z = cp.Variable(gmap.T.shape[1])
        F = cp.reshape(gmap.T @ self.z + gmap.c, (nu, ny), order="C")
        self.gam = cp.Variable(nonneg=True)
        NA = self.N @ g.A + (self.N @ g.Bu) @ F @ g.Cy
        NB = self.N @ g.Bw + (self.N @ g.Bu) @ F @ g.Dyw
        Ccl = g.Cz + g.Dzu @ F @ g.Cy
        Dcl = g.Dzw + g.Dzu @ F @ g.Dyw
        Z = np.zeros
        lmi = cp.bmat([
            [P, Z((n, nw)), NA.T, Ccl.T],
            [Z((nw, n)), self.gam * np.eye(nw), NB.T, Dcl.T],
            [NA, NB, self.N + self.N.T - P, Z((n, nz))],
            [Ccl, Dcl, Z((nz, n)), self.gam * np.eye(nz)],
        ])
        self.prob = cp.Problem(cp.Minimize(self.gam),
                               [0.5 * (lmi + lmi.T) >> eps * np.eye(2 * n + nw + nz)])
        self.solves = 0

    def solve(self, N: np.ndarray):
        """(F, gamma, status) for slack N (F None when infeasible or failed)."""
        import cvxpy as cp

        self.N.value = N
        self.solves += 1
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                self.prob.solve(solver=self.solver)
        except (cp.error.SolverError, ArithmeticError, ValueError):
            return None, math.inf, "solver_error"
        st = self.prob.status
        if st not in ("optimal", "optimal_inaccurate") or self.z.value is None:
            return None, math.inf, st
        F = self.gmap.F(np.asarray(self.z.value))
        return (F, float(self.gam.value), st) if np.all(np.isfinite(F)) else \
            (None, math.inf, "non_finite")


def _lyapunov_slack(g, F: np.ndarray):
    """N_d of a gain F_N: the Lyapunov matrix X of the generalised plant closed by F_N,
    A' X A - X = -I (None if F_N does not make it Schur stable)."""
    from scipy.linalg import solve_discrete_lyapunov

    A = g.A + g.Bu @ F @ g.Cy
    if np.max(np.abs(np.linalg.eigvals(A))) >= 1.0:
        return None
    X = solve_discrete_lyapunov(A.T, np.eye(A.shape[0]))
    return 0.5 * (X + X.T)


def _index(F, mats, dmats, zeta_min):
    """The paper's GA index of F on the design loops `mats` and delayed loops `dmats`."""
    return modal_index(F, mats, dmats, SAMPLE_PERIOD, zeta_min, (10.0, 10.0, 5.0, 5.0))


def ga_slack(model: IgcModel, weights: Weights, tracked, seed: int, spec: PaperSpec,
             gmap: GainMap, extra_models=(), quick: bool = False, on_start=None,
             score=None, seed_gain: np.ndarray | None = None):
    """The GA stage: N_d (encoded by F_N, module docstring) minimising the paper's index of
    the LMI's F_d (`score(F)`, default the paper's index over the design model and
    `extra_models`). Returns (F_d, gamma, N_d, index, history, generalised plant); F_d None
    when no slack the GA tried made the LMI feasible."""
    from scipy.optimize import differential_evolution, minimize

    from mavigc.components.igc.synthesis import delay_augment

    gp = generalised_plant(model, weights, tracked=tracked)
    gb = balance(gp)
    lmi = SlackLmi(gb, gmap)
    models = (model, *extra_models)
    mats = [(*discretize(m.A, m.B, SAMPLE_PERIOD), m.C) for m in models]
    dmats = [delay_augment(*discretize(m.A, m.B, SAMPLE_PERIOD), m.C, spec.extra_delay)
             for m in models] if spec.extra_delay else []
    Ad, Bd = discretize(model.A, model.B, SAMPLE_PERIOD)
    nz = gmap.T.shape[1]
    history = []
    cache: dict = {}
    best = {"J": math.inf, "F": None, "gamma": math.inf, "N": None}

    def fitness(x):
        key = x.tobytes()
        if key in cache:
            return cache[key]
        FN = gmap.F(x)
        N = _lyapunov_slack(gb, FN)
        if N is None:
            r = float(np.max(np.abs(np.linalg.eigvals(gb.A + gb.Bu @ FN @ gb.Cy))))
            J = 100.0 + 100.0 * r
        else:
            F, gam, _st = lmi.solve(N)
            if F is None:
                J = 60.0
            else:
                J = (score(F) if score is not None else
                     _index(F, mats, dmats, spec.zeta_min)) + 1e-3 * min(gam, 1e3)
                if J < best["J"]:
                    best.update(J=J, F=F, gamma=gam, N=N)
        cache[key] = J
        return J

    def smooth(x):  # warm start: a stabilising F_N (pole region, every model)
        J, G = 0.0, np.zeros(nz)
        for Ad_, Bd_, C_ in mats:
            j, g = pole_region_penalty(Ad_, Bd_, C_, gmap.F(x), SAMPLE_PERIOD, zeta_min=0.3)
            J, G = J + j, G + gmap.grad(g.reshape(gmap_shape))
        return J, G

    gmap_shape = (3, model.C.shape[0])
    rng = np.random.default_rng(seed)
    x0, f0 = np.zeros(nz), fitness(np.zeros(nz))
    history.append({"stage": "warm", "k": 0, "index": f0})
    bound = 1.0
    if seed_gain is not None:  # the slack of a given gain's loop, and a GA around it
        xs = np.linalg.lstsq(gmap.T, seed_gain.ravel() - gmap.c, rcond=None)[0]
        bound = max(1.0, 1.5 * float(np.max(np.abs(xs))))
        fs = fitness(xs)
        history.append({"stage": "seed", "index": fs})
        x0, f0 = xs, fs
    n_warm = 0 if seed_gain is not None else (
        spec.warm_starts // 2 if quick else spec.warm_starts)
    for k in range(1, n_warm + 1):
        r = minimize(smooth, rng.uniform(-0.3, 0.3, nz), jac=True, method="L-BFGS-B",
                     bounds=[(-1.0, 1.0)] * nz, options={"maxiter": 400})
        fk = fitness(r.x)
        history.append({"stage": "warm", "k": k, "index": fk})
        if on_start:
            on_start(k, fk)
        if fk < f0:
            x0, f0 = r.x, fk
    popsize = max(1, spec.popsize // (2 if quick else 1))
    init = "sobol"
    if seed_gain is not None:  # the population around the seed (5 % of the box)
        init = np.clip(x0 + 0.05 * bound * rng.uniform(-1.0, 1.0, (popsize * nz, nz)),
                       -bound, bound)
        init[0] = x0
    de = differential_evolution(fitness, [(-bound, bound)] * nz, seed=seed,
                                x0=None if seed_gain is not None else x0,
                                popsize=popsize,
                                maxiter=max(1, spec.maxiter // (2 if quick else 1)),
                                tol=0.0, polish=False, init=init)
    history.append({"stage": "ga", "index": float(de.fun), "evaluations": int(de.nfev),
                    "lmi_solves": lmi.solves, "best_index": best["J"]})
    return best["F"], best["gamma"], best["N"], best["J"], history, gp


def flying_loops(F: np.ndarray, params, point, chi_source: str, ranges=(15.0, 40.0,
                 120.0, 400.0), rollhold: bool = False, reference_range: float = 0.0
                 ) -> dict:
    """What F does on the loop that flies at trim `point`: the kinematic guidance (d' =
    -r_a chi', the miss distance unscaled: the law without a reference range) at each range,
    with the supervisor's course ("course") and the paper's heading: spectral radius with
    0, 1, 2 extra samples."""
    from mavigc.components.igc.igc_model import kinematic_guidance
    from mavigc.components.igc.plantmodel import trim_and_model

    m, _ = trim_and_model(params, *point)
    out = {}
    for src in ("heading", "course"):
        for r in ranges:
            km = kinematic_guidance(m, r, reference_range or r, src)
            if rollhold:
                from mavigc.components.igc.designer import rollhold_model

                km = rollhold_model(km)
            out[f"{src}/r{r:g}"] = [delayed_radius(km, F, delay=d) for d in (0, 1, 2)]
    out["note"] = ("spectral radius with 0, 1, 2 extra samples of the loop that flies: "
                   "kinematic guidance d' = -r_a chi' (course) or -r_a psi' - Va c (heading) "
                   "at r_a, d unscaled (or scaled by (r0/max(r_a, r0))^2 with the file's "
                   "reference_range)")
    return out


def _margins(F, m):
    from mavigc.components.igc.designer import margins_at

    try:
        return margins_at(F, m)
    except (ValueError, np.linalg.LinAlgError) as exc:
        return {"error": str(exc)}


def _doc(kind, F, gam, gp, hist, spec, seed, quick, t0, op, design, design_name, weights,
         tracked, params, flying):
    from mavigc.components.igc.designer import _limits as limits_of
    from mavigc.components.igc.designer import (
        _margin_entry,
        _trim_table,
        steady_reference,
    )
    from mavigc.components.igc.gains import FORMAT, U_NAMES, Y_NAMES
    from mavigc.components.igc.igc_model import kinematic_guidance
    from mavigc.components.igc.modes import continuous_poles, mode_summary

    gsw = hinf_norm_discrete(*closed_loop(gp, F), gp.dt)[0]
    Ad, Bd = discretize(design.A, design.B, SAMPLE_PERIOD)
    Ado, Bdo = discretize(op.A, op.B, SAMPLE_PERIOD)
    z_d = np.linalg.eigvals(Ad + Bd @ F @ design.C)
    z_o = np.linalg.eigvals(Ado + Bdo @ F @ op.C)
    # steady references (climb, roll-hold turn) of the airframe at the operating point:
    # the law's feed-forwards when its options use them
    kin_op = kinematic_guidance(replace(op, guidance="theorem1"), 40.0, 40.0)
    u_c, y_c = steady_reference(kin_op, "climb")
    doc = {
        "format": FORMAT, "kind": kind, "method": "paper", "F": F, "outputs": list(Y_NAMES),
        "inputs": list(U_NAMES),
        "units": {"F": "rad (elevator, rudder) or N (thrust) per unit of Y: rad/s, rad, m, "
                       "rad/s, rad/s, rad, m (miss distance, unscaled)"},
        "sample_period": SAMPLE_PERIOD, "nav_constant": spec.nav_constant,
        "guidance": spec.model, "guidance_sign": spec.guidance_sign,
        "chi_source": spec.chi_source,
        "trim": _trim_table(op.trim), "design_trim": _trim_table(design.trim),
        "limits": limits_of(params), "gamma": gam, "gamma_sweep": gsw, "solver": "CLARABEL",
        "status": "slack_lmi",
        "closed_loop_poles": [[float(s.real), float(s.imag)]
                              for s in continuous_poles(z_d, SAMPLE_PERIOD)],
        "closed_loop_poles_operating_point": [[float(s.real), float(s.imag)]
                                              for s in continuous_poles(z_o, SAMPLE_PERIOD)],
        "modes": mode_summary(Ad + Bd @ F @ design.C, dt=SAMPLE_PERIOD,
                              kinematic=spec.model == "kinematic",
                              rollhold=kind == "rollhold"),
        "modes_operating_point": mode_summary(Ado + Bdo @ F @ op.C, dt=SAMPLE_PERIOD,
                                              kinematic=spec.model == "kinematic",
                                              rollhold=kind == "rollhold"),
        "margins": {"operating_point": _margins(F, op), design_name: _margins(F, design)},
        "delay_margin": {name: _margin_entry(m, F) for name, m in
                         (("design_trim", design), ("operating_point", op))},
        "flying_loop": flying,
        "design_spec": spec.to_dict(), "weights": weights.to_dict(),
        "references": ["h", "x1" if kind == "igc" else "phi"],
        "seed": seed, "quick": quick, "history": hist,
        "design_time_s": time.perf_counter() - t0,
        "design_model": {"Ad": Ad, "Bd": Bd, "C": design.C,
                         "note": f"discrete (ZOH, sample_period) 15-state {spec.model} model "
                                 "at 'design_trim' (the model the LMI was solved on)"},
        "climb_feedforward": {"u": u_c, "y": y_c, "signal": "h_ref rate",
                              "note": "linear steady climb per m/s at the operating point"},
        "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    if kind == "rollhold":
        u_ff, y_ff = steady_reference(kin_op, "phi")
        y_ff[YI.X1] = 0.0
        doc["feedforward"] = {"signal": "phi_ref", "u": u_ff, "y": y_ff,
                              "note": "linear steady banked turn per rad of (phi_ref - "
                                      "phi_trim) (controller parameter rollhold_feedforward "
                                      "= 0: phi_ref on phi alone, the paper's form)"}
    return doc


def _design(kind, params, spec, seed, quick, design_point, operating_point, on_start):
    from mavigc.components.igc.designer import LEVEL_TRIM, PAPER_TRIM, ROLLHOLD_WEIGHTS
    from mavigc.components.igc.synthesis import DesignError
    from mavigc.components.plant.params import load_params

    t0 = time.perf_counter()
    params = params if params is not None else load_params()
    rollhold = kind == "rollhold"
    design_point = design_point or (LEVEL_TRIM if rollhold else PAPER_TRIM)
    operating_point = operating_point or LEVEL_TRIM
    score = seed_gain = None
    if spec.index == "robust":  # the robust design's case set on the paper's seven outputs
        from mavigc.components.igc.designer import (
            DesignSpec,
            igc_cases,
            robust_index,
            rollhold_cases,
        )

        dspec = DesignSpec(outputs="paper", chi_source=spec.chi_source,
                           nav_constant=spec.nav_constant,
                           reference_range=spec.reference_range or 40.0)
        cs = (rollhold_cases(params, dspec, quick, operating_point) if rollhold else
              igc_cases(params, dspec, quick, design_point, operating_point))

        def score(F):
            return robust_index(cs, F, grad=False)[0]

        if spec.slack_seed == "robust":
            from mavigc.components.igc.designer import robust_search

            seed_gain = robust_search(cs, seed, quick)[0]
    elif spec.index != "paper":
        raise ValueError(f"index must be 'paper' or 'robust', got {spec.index!r}")
    design = paper_models(params, spec, design_point, rollhold)
    op = paper_models(params, spec, operating_point, rollhold)
    extra = []
    if spec.model == "kinematic" and not rollhold:
        from mavigc.components.igc.igc_model import kinematic_guidance
        from mavigc.components.igc.plantmodel import trim_and_model

        base = trim_and_model(params, *design_point, spec.nav_constant)[0]
        extra = [kinematic_guidance(base, r, r, spec.chi_source) for r in spec.ranges[1:]]
    if spec.level and operating_point != design_point:
        extra.append(op)
    weights = ROLLHOLD_WEIGHTS if rollhold else Weights()
    tracked = (YI.H, YI.PHI) if rollhold else (YI.H, YI.X1)
    gmap = gain_map()
    if rollhold:  # the d column zero (d unused in roll-hold)
        T, c = gmap.T.copy(), gmap.c.copy()
        for i in range(3):
            T[i * 7 + YI.X1, :] = 0.0
            c[i * 7 + YI.X1] = 0.0
        gmap = GainMap(T, c)
    F, gam, _N, J, hist, gp = ga_slack(design, weights, tracked, seed, spec, gmap, extra,
                                       quick, on_start, score, seed_gain)
    if F is None:
        raise DesignError(f"paper method ({kind}): no slack the GA tried made the LMI "
                          f"feasible ({hist[-1]['lmi_solves']} LMI solves; no gain of the "
                          "paper's form it tried stabilises the design model)")
    flying = flying_loops(F, params, operating_point, spec.chi_source, rollhold=rollhold,
                          reference_range=spec.reference_range)
    doc = _doc(kind, F, gam, gp, hist, spec, seed, quick, t0, op, design,
               "paper_trim" if rollhold and design_point != operating_point else
               "design_point", weights, tracked, params, flying)
    doc["paper_index"] = J
    if spec.reference_range and not rollhold:
        doc["reference_range"] = spec.reference_range
    return doc


def design_paper_igc(params=None, spec: PaperSpec | None = None, seed: int = 1,
                     quick: bool = False, design_point=None, operating_point=None,
                     on_start=None) -> dict:
    """The IGC gain by the paper's synthesis (module docstring) at the paper's design point
    (8 m/s, 0.8 rad/s, 1 m/s); the gain file's trim is the level operating point."""
    return _design("igc", params, spec or PaperSpec(), seed, quick, design_point,
                   operating_point, on_start)


def design_paper_rollhold(params=None, spec: PaperSpec | None = None, seed: int = 1,
                          quick: bool = False, operating_point=None, on_start=None) -> dict:
    """The roll-hold gain by the same synthesis (the paper uses the roll controller of its
    ref. [hari1], not given): guidance chain cut, W1/W2 on (h, phi), at the level trim."""
    return _design("rollhold", params, spec or PaperSpec(), seed, quick, None,
                   operating_point, on_start)
