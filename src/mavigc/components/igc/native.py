"""The native IgcController: the law's numbers generated from the Python, around the
hand-written stateful law (c/controller_model.c).

Generated (`IgcController_gen.c`):

* the gains: the packaged gain files, loaded and validated by igc.law's own loader
  (`load_law_params("", "", SAMPLE_PERIOD)`: shape, finite entries, Schur stability of the
  stored design model, the sample period), every array of each `GainFile` (with the climb
  feed-forward, when the file has one) as an exact C literal, and the reference range r0
  of the range-scaled miss distance (`LawParams.reference_range`); so the native law flies
  exactly the pythonfmu controller's default gains;
* the law's slots (igc.law.LawInput: which input is h, phi, d, mode, phi_ref,
  h_ref, range, airspeed, waypoint_index; igc.law.LawState: the 12 state slots) and
  the copy of the declared inputs into the law's input vector;
* the sample period and the clock's tolerance (mavigc.fmi.component.SampleClock), CPython's
  float ** (`py_pow`).

`gain_file` / `rollhold_gain_file` other than "" are refused at initialisation with a
message (the gains are compiled in; the pythonfmu IgcController reads other files); the
law options climb_rate_max, h_error_max, transfer_time are FMU parameters, checked in C as
igc.stepper.configure does, and so are the switches range_scaling and
rollhold_feedforward (Booleans). `check_contract` holds the declaration and the law's
slots to what the C reads.
"""

from __future__ import annotations

import math

from mavigc.fmi.native.build import NativeContractError
from mavigc.fmi.native.cgen import PY_POW_C, c_double

__all__ = ["check_contract", "generated_c", "sources"]

MODEL_C = "controller_model.c"
OUTPUTS = ("elevator_cmd", "rudder_cmd", "thrust_cmd")
OPTIONS = ("climb_rate_max", "h_error_max", "transfer_time")
SWITCHES = ("range_scaling", "rollhold_feedforward")
PARAMETERS = (*OPTIONS, "gain_file", "rollhold_gain_file", *SWITCHES)
ARRAYS = ("F", "y_trim", "u_trim", "u_min", "u_max", "ff_u", "ff_y")
CLIMB = ("climb_u", "climb_y")
#: the law's input slots the C reads by name (igc.law._<SLOT>) and their inputs
SLOTS = {"H": "h", "PHI": "phi", "D": "miss_distance", "MODE": "mode", "PHI_REF": "phi_ref",
         "H_REF": "h_ref", "RANGE": "range", "VA": "airspeed", "WP": "waypoint_index"}
#: igc.law.LawState, as the C keeps it
STATE = ("ELEVATOR", "RUDDER", "THRUST", "OFFSET_E", "OFFSET_R", "OFFSET_T", "T_SWITCH",
         "H_CMD", "H_RATE", "LAST_MODE", "LAST_WP", "LAST_PHI_REF")
#: the signatures of the law's functions the C mirrors
SIGNATURES = {"initial": ["params"], "step": ["t", "x", "u", "params", "dt"],
              "_raw": ["u", "params", "h_c", "h_rate", "y_d", "va"],
              "_shaped_altitude": ["h_c", "h", "h_ref", "params", "dt"],
              "scaled_miss_distance": ["d", "r_a", "r0"]}


def check_contract() -> None:
    import inspect

    from mavigc.components.igc import law
    from mavigc.components.igc.interface import DECLARATION as d
    from mavigc.components.igc.interface import LAW_OPTIONS, LAW_SWITCHES

    problems = []
    for slot, name in SLOTS.items():
        index = getattr(law, f"_{slot}", None)
        if index is None or d.inputs[int(index)] != name:
            problems.append(f"law slot {slot} is not input {name!r}")
    if int(law._D) != 6 or d.inputs[:6] != ("q", "theta", "h", "p", "r", "phi"):
        problems.append(f"the measured Y is no longer the inputs {d.inputs[:6]} then d")
    if tuple(law.LawState.__members__) != STATE or \
            [int(v) for v in law.LawState] != list(range(len(STATE))):
        problems.append(f"LawState {tuple(law.LawState.__members__)} (the C keeps {STATE})")
    if d.outputs != OUTPUTS:
        problems.append(f"outputs {d.outputs} (the C writes {OUTPUTS})")
    if d.parameters != PARAMETERS:
        problems.append(f"parameters {d.parameters} (the C reads {PARAMETERS})")
    if tuple(LAW_OPTIONS) != OPTIONS:
        problems.append(f"law options {tuple(LAW_OPTIONS)} (the C checks {OPTIONS})")
    if tuple(LAW_SWITCHES) != SWITCHES or any(d.var(n).type != "Boolean" for n in SWITCHES):
        problems.append(f"law switches {tuple(LAW_SWITCHES)} (the C reads the Booleans "
                        f"{SWITCHES})")
    if d.var("mode").type != "Integer" or d.var("waypoint_index").type != "Integer" \
            or d.names("local") != ("sample_period",):
        problems.append("mode and waypoint_index must be Integer inputs and sample_period "
                        "the one local")
    for fn, want in SIGNATURES.items():
        got = list(inspect.signature(getattr(law, fn)).parameters)
        if got != want:
            problems.append(f"law.{fn}{tuple(got)} changed its signature")
    if problems:
        raise NativeContractError("the IgcController changed: " + "; ".join(problems)
                                  + f"; update src/mavigc/components/igc/c/{MODEL_C} and "
                                  "igc/native.py")


def _array_c(a) -> str:
    import numpy as np

    a = np.asarray(a, dtype=float)
    if a.ndim == 1:
        return "{" + ", ".join(c_double(x) for x in a.tolist()) + "}"
    return "{" + ",\n        ".join(_array_c(row) for row in a) + "}"


def generated_c() -> str:
    from pathlib import Path

    import numpy as np

    from mavigc.components.igc import law
    from mavigc.components.igc.gains import SAMPLE_PERIOD
    from mavigc.components.igc.interface import DECLARATION as d
    from mavigc.fmi.component import SampleClock

    check_contract()
    params = law.load_law_params("", "", SAMPLE_PERIOD)
    gains = (params.igc, params.rollhold)
    ny = gains[0].y_trim.shape[0]
    if ny not in (7, 8):
        raise NativeContractError(f"the gain has {ny} outputs (the C flies 7 or 8)")
    for g in gains:
        shapes = {n: getattr(g, n).shape for n in ARRAYS}
        want = {"F": (3, ny), "y_trim": (ny,), "u_trim": (3,), "u_min": (3,), "u_max": (3,),
                "ff_u": (3,), "ff_y": (ny,)}
        if g.climb_u is not None:
            shapes.update({n: getattr(g, n).shape for n in CLIMB})
            want.update(climb_u=(3,), climb_y=(ny,))
        if shapes != want:
            raise NativeContractError(f"gain file {g.path}: shapes {shapes}, the C has {want}")
    r0 = params.reference_range
    out = ["/* Generated by igc.native from controller/law.py, controller/gains.py",
           "   (the packaged gain files, loaded and checked by load_law_params) and",
           "   controller/interface.py: do not edit. */", "",
           f"#define CTL_NY {ny}  /* Y = q, theta, h, p, r, phi, y_d"
           + (", airspeed */" if ny == 8 else " */"),
           f"#define CTL_N_INPUTS {len(d.inputs)}"]
    for slot in SLOTS:
        index = int(getattr(law, "_" + slot))
        out.append(f"#define CTL_{slot} {index}  /* {d.inputs[index]} */")
    out.append(f"#define CTL_NS {len(law.LawState)}  /* igc.law.LawState */")
    out += [f"#define CTL_S_{s.name} {int(s)}" for s in law.LawState]
    out.append(f"#define CTL_PERIOD ({c_double(SAMPLE_PERIOD)})")
    out.append(f"#define CTL_CLOCK_RTOL ({c_double(SampleClock(SAMPLE_PERIOD).rel_tol)})")
    out.append("/* r0 of the range scaling [m], LawParams.reference_range (NaN: none) */")
    out.append(f"#define CTL_R0 ({c_double(r0) if math.isfinite(r0) else 'NAN'})")
    out.append(f'#define CTL_IGC_FILE "{Path(gains[0].path).name}"')
    out.append(f'#define CTL_ROLLHOLD_FILE "{Path(gains[1].path).name}"')
    out.append("typedef struct {")
    out.append("    double F[3][CTL_NY], y_trim[CTL_NY], u_trim[3], u_min[3], u_max[3], "
               "ff_u[3], ff_y[CTL_NY];")
    out.append("    int has_climb; /* the climb feed-forward (per m/s of climb) */")
    out.append("    double climb_u[3], climb_y[CTL_NY];")
    out.append("} CtlGain;")
    out.append("/* [0] the IGC gain, [1] the roll-hold gain (igc.law.Mode order) */")
    out.append("static const CtlGain CTL_GAINS[2] = {")
    for g in gains:
        out.append(f"    {{ /* {Path(g.path).name}: spectral radius {g.spectral_radius:.6f} */")
        for n in ARRAYS:
            out.append(f"        {_array_c(getattr(g, n))},  /* {n} */")
        has = g.climb_u is not None
        out.append(f"        {int(has)},  /* has_climb */")
        for n, size in zip(CLIMB, (3, ny), strict=True):
            values = getattr(g, n) if has else np.zeros(size)
            out.append(f"        {_array_c(values)},  /* {n} */")
        out.append("    },")
    out.append("};")
    out.append("")
    out.append(PY_POW_C)
    out.append("/* the declared inputs in igc.law.LawInput order */")
    out.append("static void ctl_inputs(const MavInstance *m, double *u)\n{")
    for i, name in enumerate(d.inputs):
        cast = "(double)" if d.var(name).type != "Real" else ""
        out.append(f"    u[{i}] = {cast}V_{name};")
    out.append("}")
    assert int(law.Mode.IGC) == 0 and int(law.Mode.ROLL_HOLD) == 1
    return "\n".join(out) + "\n"


def sources() -> list[tuple[str, str]]:
    return [("IgcController_gen.c", generated_c())]
