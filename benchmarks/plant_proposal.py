"""Prototype of the proposed plant hot path, measured against the current one.

NOT used by the FMUs: src/plant is owned by the plant engineer. This module shows, with
numbers, what the proposal in docs/benchmarks.md buys and that it changes nothing but
round-off: `python -m benchmarks.plant_proposal` prints per-call times and the largest
deviation from `plant.integrate.rk4_step` over the benchmark trajectory.

The proposal, in three independent parts:
1. `make_rhs(p)`: one closure per parameter set with every derived constant folded in
   (rho D^4 ct0, qbar S / m, the Gamma terms, 1/Iyy, cos/sin of the thrust yaw, ...),
   air data, propeller, forces, moments, rigid body and servos inlined into one function
   of 16 scalars: no tuple returns, no attribute look-ups, no list concatenation.
2. `make_rk4(p)`: RK4 with the 16 states as locals (generated code), so no list is built
   for the intermediate stages; the held inputs are saturated once per step, not per RHS.
3. (accuracy permitting) a 10 ms substep: `accuracy()` reports the errors against the
   plant test's DOP853 reference and its budget for 5, 10 and 20 ms.
"""

from __future__ import annotations

import math
import time

from plant.params import PlantParams

_STATE = ("u", "w", "q", "theta", "h", "v", "pr", "r", "phi", "psi", "north", "east",
          "de", "de_dot", "dr", "dr_dot")


def make_rhs(p: PlantParams, wind=(0.0, 0.0, 0.0)):
    """f(u, w, q, theta, h, v, pr, r, phi, psi, north, east, de, de_dot, dr, dr_dot,
    de_cmd, dr_cmd, thrust) -> 16-tuple of derivatives (commands already saturated)."""
    from plant.dynamics import Inertia

    k = Inertia(p)
    D = p.prop_diameter
    rho = p.rho_air
    a_prop = rho * D**4 * p.prop_ct0
    b_prop = rho * D**3 * p.prop_ct1
    inv_2a = 1.0 / (2.0 * a_prop)
    four_a = 4.0 * a_prop
    q_coef = rho * D**5 / (2.0 * math.pi)
    disc = 0.25 * math.pi * D * D
    two_over_rho_disc = 2.0 / (rho * disc)
    swirl_c = p.prop_sense * p.swirl_gain / (rho * disc * 0.5 * D)
    half_rho_s = 0.5 * rho * p.area
    b, c = p.span, p.chord
    ct_y, st_y = math.cos(p.thrust_yaw), math.sin(p.thrust_yaw)
    inv_m = 1.0 / p.mass
    g = p.g
    h_rot_c = p.prop_sense * p.prop_inertia * 2.0 * math.pi
    g1, g2, g3, g4, g5, g6, g7, g8 = k.g1, k.g2, k.g3, k.g4, k.g5, k.g6, k.g7, k.g8
    inv_iyy = 1.0 / k.iyy
    ms, a0 = p.stall_sharpness, p.alpha_stall
    wn2, tzw = p.servo_wn2, p.servo_2zwn
    (CL0, CLa, CLq, CLde, CD0, CDk, CDb, Cm0, Cma, Cm0t, Cmat, Cmq, Cmde, CYb, CYbf, CYdr,
     Clb, Clp, Clr, Cnb, Cnp, Cnr) = (p.CL0, p.CL_alpha, p.CL_q, p.CL_de, p.CD0, p.CD_k,
                                      p.CD_beta, p.Cm0, p.Cm_alpha, p.Cm0_tail,
                                      p.Cm_alpha_tail, p.Cm_q, p.Cm_de, p.CY_beta,
                                      p.CY_beta_fin, p.CY_dr, p.Cl_beta, p.Cl_p, p.Cl_r,
                                      p.Cn_beta, p.Cn_p, p.Cn_r)
    wt, wf, ww = p.wash_tail, p.wash_fin, p.wash_wing
    zv, lv = p.fin_height, p.fin_arm
    zv_b, lv_b = zv / b, lv / b
    cp0, cp1, cp2 = p.prop_cp0, p.prop_cp1, p.prop_cp2
    sense, tz, px = p.prop_sense, p.thrust_z, p.prop_x
    wn_, we_, wd_ = wind
    windy = wn_ != 0.0 or we_ != 0.0 or wd_ != 0.0
    cos, sin, sqrt, exp, atan2, asin = math.cos, math.sin, math.sqrt, math.exp, math.atan2, \
        math.asin

    def f(u, w, q, theta, h, v, pr, r, phi, psi, north, east, de, de_dot, dr, dr_dot,
          de_cmd, dr_cmd, thrust):
        cf, sf = cos(phi), sin(phi)
        ct, st = cos(theta), sin(theta)
        cp, sp = cos(psi), sin(psi)
        ur, vr, wr = u, v, w
        if windy:
            ur -= ct * cp * wn_ + ct * sp * we_ - st * wd_
            vr -= (sf * st * cp - cf * sp) * wn_ + (sf * st * sp + cf * cp) * we_ + sf * ct * wd_
            wr -= (cf * st * cp + sf * sp) * wn_ + (cf * st * sp - sf * cp) * we_ + cf * ct * wd_
        va2 = ur * ur + vr * vr + wr * wr
        va = sqrt(va2)
        if va < 1e-6:
            raise ZeroDivisionError("prototype: zero airspeed not handled")
        alpha = atan2(wr, ur)
        sb = vr / va
        beta = asin(sb if -1.0 < sb < 1.0 else (sb > 0) - (sb < 0))
        inv2v = 0.5 / va
        ph, qh, rh = pr * b * inv2v, q * c * inv2v, r * b * inv2v
        ca, sa = cos(alpha), sin(alpha)
        cb, sbeta = cos(beta), sin(beta)
        # propeller: n from T = a n^2 + b V n
        vax = va * ca * cb
        if vax < 0.0:
            vax = 0.0
        th = thrust if thrust > 0.0 else 0.0
        bb = b_prop * vax
        dsc = bb * bb + four_a * th
        n = (-bb + sqrt(dsc if dsc > 0.0 else 0.0)) * inv_2a
        if n <= 1e-9:
            n = q_prop = 0.0
        else:
            j = vax / (n * D)
            q_prop = q_coef * n * n * (cp0 + cp1 * j + cp2 * j * j)
        ratio = 1.0 + two_over_rho_disc * th / va2
        rm1 = ratio - 1.0
        eta_t, eta_f, eta_w = 1.0 + wt * rm1, 1.0 + wf * rm1, 1.0 + ww * rm1
        swirl = swirl_c * q_prop / (ratio * va2)
        cl_w = (CL0 + CLa * alpha) * eta_w + CLq * qh + CLde * eta_t * de
        a1, a2 = -ms * (alpha - a0), ms * (alpha + a0)
        e1 = exp(a1 if a1 < 50.0 else 50.0)
        e2 = exp(a2 if a2 < 50.0 else 50.0)
        sig = (1.0 + e1 + e2) / ((1.0 + e1) * (1.0 + e2))
        sgn = 1.0 if alpha >= 0.0 else -1.0
        sa2 = sa * sa
        cl = (1.0 - sig) * cl_w + sig * 2.0 * sgn * sa2 * ca
        cd = (1.0 - sig) * (CD0 + CDk * cl_w * cl_w + CDb * beta * beta) + sig * (CD0 + 2.0 * sa2)
        cm = Cm0 + Cma * alpha + eta_t * (Cm0t + Cmat * alpha + Cmq * qh + Cmde * de)
        beta_f = beta + (pr * zv - r * lv) * 2.0 * inv2v - swirl
        cy_fin = eta_f * (CYbf * beta_f + CYdr * dr)
        qs = half_rho_s * va2
        fx = qs * (-cd * ca * cb + cl * sa) + thrust * ct_y
        fy = qs * (-cd * sbeta + CYb * beta + cy_fin) + thrust * st_y
        fz = qs * (-cd * sa * cb - cl * ca)
        l_m = qs * b * (Clb * beta + Clp * ph + Clr * rh + cy_fin * zv_b) - sense * q_prop
        h_rot = h_rot_c * n
        m_m = qs * c * cm + tz * thrust * ct_y - r * h_rot
        n_m = qs * b * (Cnb * beta + Cnp * ph + Cnr * rh - cy_fin * lv_b) + px * thrust * st_y \
            + q * h_rot
        qs_rc = q * sf + r * cf
        inv_ct = 1.0 / ct
        return (r * v - q * w + fx * inv_m - g * st,
                q * u - pr * v + fz * inv_m + g * ct * cf,
                g5 * pr * r - g6 * (pr * pr - r * r) + m_m * inv_iyy,
                q * cf - r * sf,
                st * u - sf * ct * v - cf * ct * w,
                pr * w - r * u + fy * inv_m + g * ct * sf,
                g1 * pr * q - g2 * q * r + g3 * l_m + g4 * n_m,
                g7 * pr * q - g1 * q * r + g4 * l_m + g8 * n_m,
                pr + qs_rc * st * inv_ct,
                qs_rc * inv_ct,
                ct * cp * u + (sf * st * cp - cf * sp) * v + (cf * st * cp + sf * sp) * w,
                ct * sp * u + (sf * st * sp + cf * cp) * v + (cf * st * sp - sf * cp) * w,
                de_dot, wn2 * (de_cmd - de) - tzw * de_dot,
                dr_dot, wn2 * (dr_cmd - dr) - tzw * dr_dot)

    return f


def make_rk4(p: PlantParams, wind=(0.0, 0.0, 0.0)):
    """rk4(x list, u, h) -> new x list, same contract as plant.integrate.rk4_step."""
    from plant.dynamics import saturate_inputs

    f = make_rhs(p, wind)
    names = tuple(f"x_{s}" for s in _STATE)  # never shadow h (step) or u (inputs)
    xs = ", ".join(names)
    lines = ["def rk4(x, u, h):",
             "    de_c, dr_c, th = sat(u, p)",
             f"    {xs} = x",
             "    hh = 0.5 * h",
             f"    k1 = f({xs}, de_c, dr_c, th)"]
    for stage, (src, step) in enumerate((("k1", "hh"), ("k2", "hh"), ("k3", "h")), start=2):
        args = ", ".join(f"{s} + {step} * {src}[{i}]" for i, s in enumerate(names))
        lines.append(f"    k{stage} = f({args}, de_c, dr_c, th)")
    lines.append("    h6 = h / 6.0")
    lines.append("    return [" + ", ".join(
        f"{s} + h6 * (k1[{i}] + 2.0 * k2[{i}] + 2.0 * k3[{i}] + k4[{i}])"
        for i, s in enumerate(names)) + "]")
    ns = {"f": f, "sat": saturate_inputs, "p": p}
    exec("\n".join(lines), ns)  # noqa: S102 - generated from the fixed state names above
    return ns["rk4"]


def _timeit(fn, n):
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n * 1e6


def measure(n: int = 20000) -> dict:
    """Per-call µs: current RHS / RK4 substep vs the prototype; max deviation over 10 s."""
    from plant.dynamics import derivatives_list
    from plant.fmu import _SLOT, PAPER_INITIAL
    from plant.integrate import rk4_step
    from plant.params import load_params
    from plant.state import N_STATES

    p = load_params()
    x = [0.0] * N_STATES
    for key, slot in _SLOT.items():
        x[slot] = PAPER_INITIAL[key]
    u = (-0.2592, 0.1255, 0.231, 0.0, 0.0, 0.0)
    f = make_rhs(p)
    rk4 = make_rk4(p)
    out = {
        "rhs_us": _timeit(lambda: derivatives_list(0.0, x, u, p), n),
        "rhs_fast_us": _timeit(lambda: f(*x, u[0], u[1], u[2]), n),
        "rk4_substep_us": _timeit(lambda: rk4_step(x, u, 0.005, p), n // 4),
        "rk4_substep_fast_us": _timeit(lambda: rk4(x, u, 0.005), n // 4),
    }
    # same trajectory, 10 s of the open-loop flight (2000 substeps of 5 ms)
    xa, xb, dev = list(x), list(x), 0.0
    for _ in range(2000):
        xa, xb = rk4_step(xa, u, 0.005, p), rk4(xb, u, 0.005)
        dev = max(dev, max(abs(a - b) / max(1.0, abs(a)) for a, b in zip(xa, xb, strict=True)))
    out["max_rel_deviation_10s"] = dev
    out["speedup_rk4"] = out["rk4_substep_us"] / out["rk4_substep_fast_us"]
    return out


def accuracy() -> dict:
    """The plant test's case (tests/test_plant.py, DOP853 rtol 1e-11 over 2 s with a
    doublet): worst error / budget for substeps of 5, 10 and 20 ms (< 1 passes)."""
    import numpy as np
    from scipy.integrate import solve_ivp

    from plant.dynamics import derivatives
    from plant.integrate import integrate
    from plant.params import load_params
    from plant.state import N_INPUTS, I, S
    from plant.trim import trim

    p = load_params()
    tr = trim(p, 8.0)
    x0 = np.array(tr.x)
    x0[S.PHI] += 0.02
    u = np.zeros(N_INPUTS)
    u[I.ELEVATOR_CMD], u[I.RUDDER_CMD], u[I.THRUST_CMD] = tr.elevator - 0.05, tr.rudder + 0.05, 0.25
    ref = solve_ivp(lambda t, x: derivatives(t, x, u, p), (0, 2.0), x0, method="DOP853",
                    rtol=1e-11, atol=1e-11).y[:, -1]
    scale = {S.U: 8, S.V: 8, S.W: 8, S.NORTH: 16, S.EAST: 16, S.H: 16, S.DE_DOT: 10,
             S.DR_DOT: 10}
    res = {}
    for h in (0.005, 0.01, 0.02):
        x = x0.tolist()
        for _ in range(100):
            x = integrate(x, u, 0.02, h, p)
        err = np.abs(np.array(x) - ref)
        ratio = [err[s] / (5e-5 * scale.get(s, 1.0)) for s in S]
        worst = int(np.argmax(ratio))
        res[f"{h * 1000:g}ms"] = {"worst_state": S(worst).name, "error_over_budget":
                                  float(ratio[worst])}
    return res


if __name__ == "__main__":
    import json
    import os

    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    print(json.dumps({"timing": measure(), "accuracy": accuracy()}, indent=1))
