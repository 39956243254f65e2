"""The native BaselineController: the law's numbers generated from the Python, around the
hand-written sampled law (c/baseline_model.c).

Generated (`BaselineController_gen.c`):

* the law's parameters: the packaged baseline/data/baseline.toml, loaded and validated by
  baseline.params' own loader (`load_params()`: every key, unit and check), every field of
  `BaselineParams` as an exact C literal in a `BlParams` struct (the field names the
  Python's), and the derived constants of `baseline.law.make_law` at the sample period
  (the elevator roll-off's 1 - exp(-w_f dt), L1's 4 zeta^2 and sin(capture), PN's
  N Va0^2), computed by make_law itself; so the native law flies exactly the pythonfmu
  BaselineController's default law;
* the state before the first sample, `baseline.law.initial` of that law (the trims held,
  integrals 0, the shaped references NaN);
* the law's slots (baseline.law.LawInput: the declared inputs in order; LawState: the 10
  state slots) and the copy of the declared inputs into the law's input vector;
* the guidance choices (baseline.params.GUIDANCE_CHOICES, with the tuple text its message
  quotes), G0 and pi, the sample period and the clock's tolerance
  (fmikit.component.SampleClock).

`param_file` other than "" is refused at initialisation with a message (the parameters
are compiled in; the pythonfmu BaselineController reads other files); `guidance` is
checked in C as baseline.stepper.configure does, with its message. `check_contract` holds
the declaration, the law's slots, its `Law` fields, the parameters' fields and the
signatures of the functions the C mirrors to what the C reads.
"""

from __future__ import annotations

import math

from mavigc.fmi.native.build import NativeContractError
from mavigc.fmi.native.cgen import c_double

__all__ = ["check_contract", "generated_c", "sources"]

MODEL_C = "baseline_model.c"
INPUTS = ("q", "theta", "h", "r", "phi", "airspeed", "gps_v_north", "gps_v_east",
          "miss_distance", "rho", "range", "mode", "phi_ref", "h_ref", "cross_track",
          "track_angle_error")
OUTPUTS = ("elevator_cmd", "rudder_cmd", "thrust_cmd")
PARAMETERS = ("guidance", "param_file")
#: baseline.law.LawState, as the C keeps it
STATE = ("ELEVATOR", "RUDDER", "THRUST", "INT_PHI", "INT_SPEED", "INT_ENERGY",
         "ELEVATOR_LPF", "H_CMD", "PHI_CMD", "LAST_ETA")
#: baseline.law.Law's fields; the C has p (BL_P), l1 (the configuration) and the rest
#: (generated constants)
LAW_FIELDS = ("p", "l1", "alpha", "k_l1", "sin_capture", "pn_gain", "dt")
#: baseline.params.BaselineParams' fields, every one of which the C reads (BL_P.<name>)
PARAMS = ("airspeed", "theta_trim", "phi_trim", "elevator_trim", "rudder_trim",
          "thrust_trim", "yaw_damper_trim", "elevator_min", "elevator_max", "rudder_min",
          "rudder_max", "thrust_min", "thrust_max", "k_yaw", "k_theta", "k_q",
          "elevator_filter", "k_phi", "k_phi_i", "k_speed", "k_speed_i", "k_energy",
          "k_energy_i", "k_mix", "nav_constant", "reference_range", "pn_airspeed",
          "l1_period", "l1_damping", "l1_min", "l1_capture", "l1_past_time",
          "ground_speed_min", "phi_max", "bank_rate_max", "climb_rate_max", "h_error_max",
          "theta_c_max", "airspeed_min")
GUIDANCE = ("pn", "l1")
#: the signatures of the law's functions the C mirrors (baseline_model.c names each)
SIGNATURES = {"make_law": ["p", "guidance", "dt"], "initial": ["law"], "output": ["x"],
              "step": ["t", "x", "u", "law"], "pn_acceleration": ["d", "range_", "law"],
              "l1_acceleration": ["cross_track", "chi_err", "rho", "range_", "ground_speed",
                                  "last_eta", "law"],
              "yaw_damper_signal": ["r", "phi", "theta", "airspeed", "law"],
              "_bank_command": ["u", "x", "law"],
              "_shaped_altitude": ["h_c", "h", "h_ref", "law"],
              "_clip": ["v", "lo", "hi"], "_integrate": ["z", "e", "dt", "raw", "lo", "hi"]}


def check_contract() -> None:
    import inspect
    from dataclasses import fields

    from mavigc.components.baseline import law
    from mavigc.components.baseline import params as bp
    from mavigc.components.baseline.interface import DECLARATION as d
    from mavigc.components.baseline.interface import SAMPLE_PERIOD

    problems = []
    if d.inputs != INPUTS:
        problems.append(f"inputs {d.inputs} (the C reads {INPUTS})")
    if tuple(n.lower() for n in law.LawInput.__members__) != d.inputs or \
            [int(v) for v in law.LawInput] != list(range(len(d.inputs))):
        problems.append("LawInput is no longer the declared inputs in order")
    if d.outputs != OUTPUTS:
        problems.append(f"outputs {d.outputs} (the C writes {OUTPUTS})")
    if d.parameters != PARAMETERS:
        problems.append(f"parameters {d.parameters} (the C reads {PARAMETERS})")
    if d.names("local") != ("sample_period",) or d.step != SAMPLE_PERIOD \
            or d.variable_step:
        problems.append("sample_period must be the one local and the fixed step the law's "
                        "SAMPLE_PERIOD")
    types = {n: d.var(n).type for n in d.inputs}
    if types != {n: ("Integer" if n == "mode" else "Real") for n in INPUTS}:
        problems.append(f"input types {types} (the C has mode Integer, the rest Real)")
    if tuple(law.LawState.__members__) != STATE or \
            [int(v) for v in law.LawState] != list(range(len(STATE))):
        problems.append(f"LawState {tuple(law.LawState.__members__)} (the C keeps {STATE})")
    if tuple(law.Law._fields) != LAW_FIELDS:
        problems.append(f"Law fields {law.Law._fields} (the C has {LAW_FIELDS})")
    got = tuple(f.name for f in fields(bp.BaselineParams))
    if got != PARAMS:
        problems.append(f"BaselineParams fields {got} (the C reads {PARAMS})")
    if tuple(bp.GUIDANCE_CHOICES) != GUIDANCE:
        problems.append(f"GUIDANCE_CHOICES {bp.GUIDANCE_CHOICES} (the C has {GUIDANCE})")
    for fn, want in SIGNATURES.items():
        f = getattr(law, fn, None)
        sig = list(inspect.signature(f).parameters) if callable(f) else None
        if sig != want:
            problems.append(f"law.{fn}{tuple(sig) if sig else ' (gone)'} changed its "
                            "signature")
    if problems:
        raise NativeContractError("the BaselineController changed: " + "; ".join(problems)
                                  + f"; update src/mavigc/components/baseline/c/{MODEL_C} "
                                  "and baseline/native.py")


def _c_value(x: float) -> str:
    """An exact C literal of x, NaN and the infinities by name (math.h)."""
    if math.isnan(x):
        return "NAN"
    if math.isinf(x):
        return "INFINITY" if x > 0 else "-INFINITY"
    return c_double(x)


def generated_c() -> str:
    from dataclasses import fields

    from mavigc.components.baseline import law
    from mavigc.components.baseline.interface import DECLARATION as d
    from mavigc.components.baseline.interface import SAMPLE_PERIOD
    from mavigc.components.baseline.params import G0, GUIDANCE_CHOICES, PARAM_FILE, load_params
    from mavigc.fmi.component import SampleClock

    check_contract()
    p = load_params()  # the packaged file, every key and check of baseline.params
    laws = {g: law.make_law(p, g, SAMPLE_PERIOD) for g in GUIDANCE_CHOICES}
    if [laws[g].l1 for g in GUIDANCE_CHOICES] != [False, True]:
        raise NativeContractError("make_law: guidance 'l1' no longer sets Law.l1 alone")
    derived = {f: getattr(laws["pn"], f) for f in LAW_FIELDS[2:]}
    if any(getattr(laws["l1"], f) != v for f, v in derived.items()) or \
            derived["dt"] != SAMPLE_PERIOD:
        raise NativeContractError("make_law: the derived constants depend on the guidance "
                                  "or dt is not the sample period (the C has one set)")
    x0 = law.initial(laws["pn"])
    if len(x0) != len(STATE) or repr(law.initial(laws["l1"])) != repr(x0):  # NaN == NaN
        raise NativeContractError("law.initial: not one state of the LawState slots")
    out = ["/* Generated by baseline/native.py from baseline/law.py, baseline/params.py",
           "   (the packaged baseline.toml, loaded and checked by load_params) and",
           "   baseline/interface.py: do not edit. */", "",
           f"#define BL_N_INPUTS {len(d.inputs)}  /* baseline.law.LawInput */"]
    out += [f"#define BL_IN_{s.name} {int(s)}  /* {d.inputs[int(s)]} */" for s in law.LawInput]
    out.append(f"#define BL_NS {len(law.LawState)}  /* baseline.law.LawState */")
    out += [f"#define BL_S_{s.name} {int(s)}" for s in law.LawState]
    out += [f"#define BL_PERIOD ({c_double(SAMPLE_PERIOD)})  /* s, params.SAMPLE_PERIOD */",
            f"#define BL_CLOCK_RTOL ({c_double(SampleClock(SAMPLE_PERIOD).rel_tol)})",
            f"#define BL_G0 ({c_double(G0)})  /* m/s^2, baseline.params.G0 */",
            f"#define BL_PI ({c_double(math.pi)})  /* math.pi */",
            f'#define BL_PARAM_FILE "{PARAM_FILE}"',
            "/* baseline.params.GUIDANCE_CHOICES */",
            f"static const char *const BL_GUIDANCE[{len(GUIDANCE_CHOICES)}] = {{"
            + ", ".join(f'"{g}"' for g in GUIDANCE_CHOICES) + "};",
            f"#define BL_N_GUIDANCE {len(GUIDANCE_CHOICES)}",
            f'#define BL_GUIDANCE_REPR "{tuple(GUIDANCE_CHOICES)!r}"',
            '#define BL_GUIDANCE_L1 "l1"  /* make_law: Law.l1 */',
            "/* baseline.params.BaselineParams, SI units and radians */",
            "typedef struct {"]
    for f in fields(p):
        out.append(f"    double {f.name};  /* {f.metadata['unit']}: {f.metadata['doc']} */")
    out += ["} BlParams;", "", "/* the packaged law parameters, baseline/data/"
            f"{PARAM_FILE} as load_params() reads it */", "static const BlParams BL_P = {"]
    out += [f"    {c_double(getattr(p, f.name))},  /* {f.name} */" for f in fields(p)]
    out += ["};", "/* baseline.law.make_law(BL_P, guidance, BL_PERIOD): the derived constants */",
            f"#define BL_ALPHA ({c_double(derived['alpha'])})  /* 1 - exp(-elevator_filter dt) */",
            f"#define BL_K_L1 ({c_double(derived['k_l1'])})  /* 4 l1_damping^2 */",
            f"#define BL_SIN_CAPTURE ({c_double(derived['sin_capture'])})  /* sin(l1_capture) */",
            f"#define BL_PN_GAIN ({c_double(derived['pn_gain'])})  /* N pn_airspeed^2 */",
            f"#define BL_DT ({c_double(derived['dt'])})  /* Law.dt */",
            "/* baseline.law.initial(law): the state before the first sample */",
            f"static const double BL_X0[BL_NS] = {{{', '.join(_c_value(v) for v in x0)}}};",
            "", "/* the declared inputs in baseline.law.LawInput order */",
            "static void bl_inputs(const MavInstance *m, double *u)\n{"]
    for i, name in enumerate(d.inputs):
        cast = "(double)" if d.var(name).type != "Real" else ""
        out.append(f"    u[{i}] = {cast}V_{name};")
    out.append("}")
    return "\n".join(out) + "\n"


def sources() -> list[tuple[str, str]]:
    return [("BaselineController_gen.c", generated_c())]
