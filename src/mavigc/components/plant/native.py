"""The native MavPlant: the generated C around the hand-written stepper (c/plant_model.c).

Everything the C would otherwise restate is generated here from the Python:

* the RK4 kernel: `plant.kernel.c_source()` verbatim (rhs and its callees, from
  plant/dynamics.py);
* `air_data` (the outputs' airspeed, alpha, beta) and `ground_velocity` (the GPS fix's
  gps_v_north, gps_v_east): plant/dynamics.py's functions through plant.kernel's
  translator;
* the folding of the data-file parameters into the equations' constants
  (`dynamics._fold`), traced to straight-line C (`fmi.native.cgen.trace_to_c`), so a param_file
  gives the same constant array, bit for bit, as `dynamics.constants(load_params(file))`;
* the data file's schema (`plant.params.SCHEMA`: keys, sections, units), the physical
  checks of `plant.params._check_physical` (read from its source), the packaged
  mav150.toml (its text: parsed at run time like any param_file, one code path);
* which state slot each output and each `init_<name>` parameter is (plant.interface).

The parameters come from a data file read at fmi2ExitInitializationMode, as in the
pythonfmu build: `param_file` = "" is the packaged mav150.toml compiled into the binary
(no resource folder needed), any other value a TOML file the C reads (a TOML 1.0 reader,
c/mavfmu_toml.c, with plant.params' checks and messages). What the hand-written C reads
by name is checked against the declaration here (`check_contract`), so a renamed or added
plant variable fails the native build with a message instead of a silent mismatch.
"""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

from mavigc.fmi.native.build import NativeContractError
from mavigc.fmi.native.cgen import PY_POW_C, c_string, expand_starred_returns, trace_to_c

__all__ = ["NativeContractError", "check_contract", "generated_c", "kernel_source", "sources"]

MODEL_C = "plant_model.c"
INPUTS = ("elevator_cmd", "rudder_cmd", "thrust_cmd", "wind_north", "wind_east", "wind_down")
EXTRA_OUTPUTS = ("airspeed", "alpha", "beta", "thrust", "gps_north", "gps_east",
                 "gps_v_north", "gps_v_east", "sat_time_elevator", "sat_time_rudder",
                 "sat_time_thrust")
OTHER_PARAMETERS = ("gps_period", "substep", "param_file", "air_relative_start")


def check_contract() -> None:
    """The plant's declaration has the variables c/plant_model.c reads and writes."""
    from mavigc.components.plant.interface import DECLARATION, STATE_OUTPUTS

    d = DECLARATION
    want_out = (*STATE_OUTPUTS, *EXTRA_OUTPUTS)
    want_par = {f"init_{n}" for n in STATE_OUTPUTS} | set(OTHER_PARAMETERS)
    problems = []
    if d.inputs != INPUTS:
        problems.append(f"inputs {d.inputs} (the C reads {INPUTS})")
    if d.outputs != want_out:
        problems.append(f"outputs {d.outputs} (the C writes {want_out})")
    if set(d.parameters) != want_par:
        problems.append(f"parameters {sorted(d.parameters)} (the C reads {sorted(want_par)})")
    if d.names("calculatedParameter") != ("compiled_kernel",):
        problems.append(f"calculated parameters {d.names('calculatedParameter')}")
    if problems:
        raise NativeContractError("the MavPlant declaration changed: " + "; ".join(problems)
                                  + f"; update src/mavigc/components/plant/c/{MODEL_C} and "
                                  "plant/native.py")


def kernel_source() -> tuple[str, str]:
    """(file name, text) of plant.kernel's generated C: the RK4 and the equations."""
    from mavigc.components.plant import kernel

    text, _consts, digest = kernel.c_source()
    return kernel.source_name(digest), text


def _physical_checks() -> tuple[list[str], list[tuple[str, str]]]:
    """The names plant.params._check_physical requires > 0 and its (lo, hi) limit pairs,
    read from its source; its realisability test must be the one the C has."""
    from mavigc.components.plant import params

    fn = next(n for n in ast.parse(inspect.getsource(params)).body
              if isinstance(n, ast.FunctionDef) and n.name == "_check_physical")
    loops = [n for n in fn.body if isinstance(n, ast.For)]
    ifs = [n for n in fn.body if isinstance(n, ast.If)]
    try:
        positive = [e.value for e in loops[0].iter.elts]
        limits = [(a.elts[0].value, a.elts[1].value) for a in loops[1].iter.elts]
        test = ast.unparse(ifs[0].test)
    except (IndexError, AttributeError) as exc:
        raise NativeContractError(f"plant.params._check_physical has a new shape ({exc}); "
                                  "update plant/native.py and "
                                  f"src/mavigc/components/plant/c/{MODEL_C}") from None
    if len(loops) != 2 or len(ifs) != 1 or test != "p.s_xz ** 2 > p.s_xx * p.s_zz":
        raise NativeContractError("plant.params._check_physical changed (checks: "
                                  f"{len(loops)} loops, {len(ifs)} ifs, {test!r}); update "
                                  f"src/mavigc/components/plant/c/{MODEL_C} and plant/native.py")
    return positive, limits


def _fold_c() -> str:
    """dynamics._fold traced: double P[SCHEMA order] -> double K[Constants order]."""
    from dataclasses import fields

    from mavigc.components.plant import dynamics
    from mavigc.components.plant.params import SCHEMA, PlantParams

    names = list(SCHEMA)
    consts = [f.name for f in fields(dynamics.Constants)]

    def make_args(leaf):
        return (PlantParams(**{n: leaf(f"P[{i}]") for i, n in enumerate(names)}),)

    def outputs(k):
        return [(f"K[{i}]", getattr(k, n)) for i, n in enumerate(consts)]

    return trace_to_c(dynamics._fold, make_args, outputs, "plant_fold",
                      "const double *P, double *K")


def _air_data_c(known: str) -> str:
    """dynamics.air_data and dynamics.ground_velocity through plant.kernel's translator
    (air_data's starred return expanded)."""
    from mavigc.components.plant import dynamics, kernel
    from mavigc.fmi.native.cgen import translate_functions

    path = Path(inspect.getfile(dynamics))
    return translate_functions(
        kernel.translate, path.read_text(encoding="utf-8"), ["air_data", "ground_velocity"],
        kernel.constant_names(),
        vars(dynamics), "dynamics.py", known=known,
        normalise=lambda tree: expand_starred_returns(tree, ["air_data"]))


def generated_c(kernel_text: str) -> str:
    """MavPlant_gen.c: everything of the plant's C that comes from its Python."""
    from mavigc.components.plant.interface import DECLARATION, STATE_OUTPUTS
    from mavigc.components.plant.params import SCHEMA, _default_path
    from mavigc.components.plant.state import S

    check_contract()
    names = list(SCHEMA)
    index = {n: i for i, n in enumerate(names)}
    sections = list(dict.fromkeys(sec for sec, _u, _m in SCHEMA.values()))
    positive, limits = _physical_checks()
    data_file = _default_path()
    default_text = data_file.read_text(encoding="utf-8")
    init = {f"init_{n}": slot for n, (slot, _d) in STATE_OUTPUTS.items()}
    decl_init = [v.name for v in DECLARATION.variables if v.name in init]
    out = ["/* Generated by plant.native from plant/params.py (the data-file schema and",
           "   checks), plant/data/mav150.toml (the packaged data), plant/dynamics.py (_fold,",
           "   air_data, ground_velocity), plant/interface.py and plant/state.py: do not",
           "   edit. */", "",
           f"#define PLANT_NP {len(names)}"]
    for label, col in (("NAMES", names), ("SECTIONS", [SCHEMA[n][0] for n in names]),
                       ("UNITS", [SCHEMA[n][1] for n in names])):
        out.append(f"static const char *const PLANT_PARAM_{label}[PLANT_NP] = {{")
        out += [f'    "{x}",' for x in col] + ["};"]
    out += [f"#define PP_{n} {i}" for i, n in enumerate(names)]
    out.append(f"#define PLANT_N_SECTIONS {len(sections)}")
    out.append("static const char *const PLANT_SECTIONS[PLANT_N_SECTIONS] = {"
               + ", ".join(f'"{s}"' for s in sections) + "};")
    out.append(f"#define PLANT_N_POSITIVE {len(positive)}")
    out.append("static const int PLANT_POSITIVE[PLANT_N_POSITIVE] = {"
               + ", ".join(str(index[n]) for n in positive) + "};  /* "
               + ", ".join(positive) + " */")
    out.append(f"#define PLANT_N_LIMITS {len(limits)}")
    out.append("static const int PLANT_LIMITS[PLANT_N_LIMITS][2] = {"
               + ", ".join(f"{{{index[a]}, {index[b]}}}" for a, b in limits) + "};")
    from mavigc.components.plant import kernel

    out.append("static const char *const PLANT_CONST_NAMES[NK] = {"
               + ", ".join(f'"{n}"' for n in kernel.constant_names()) + "};")
    out += [f"#define PS_{s.name} {int(s)}" for s in S]
    out.append(f'#define PLANT_DEFAULT_ORIGIN "{data_file.name} (packaged)"')
    out.append("/* plant/data/mav150.toml, read like any param_file */")
    out.append("static const char PLANT_DEFAULT_TOML[] =")
    out.append(c_string(default_text) + ";")
    out.append("")
    out.append(PY_POW_C)
    out.append("/* dynamics._fold traced: the data file's values P (plant.params.SCHEMA "
               "order) ->\n   the equations' constants K (dynamics.Constants order) */")
    out.append(_fold_c())
    out.append("")
    out.append("/* dynamics.air_data and dynamics.ground_velocity, translated by "
               "plant.kernel */")
    out.append(_air_data_c(kernel_text))
    out.append("")
    out.append("/* the state outputs (plant.interface.STATE_OUTPUTS) */")
    out.append("static void plant_publish_state(MavInstance *m, const double *x)\n{")
    out += [f"    V_{n} = x[{int(slot)}];  /* {S(slot).name} */"
            for n, (slot, _d) in STATE_OUTPUTS.items()]
    out.append("}")
    out.append("")
    out.append("/* plant.stepper.configure: x0 from init_<name> (STATE_OUTPUTS order) */")
    out.append("static int plant_initial_state(MavInstance *m, double *x0)\n{")
    out.append("    char b[40];")
    out.append("    int k;")
    out.append("    for (k = 0; k < NX; ++k) x0[k] = 0.0;")
    for n, (slot, _d) in STATE_OUTPUTS.items():
        out.append(f"    if (!isfinite(V_init_{n}))")
        out.append(f'        return mav_fail(m, "ParameterError", "parameter \'init_{n}\' must '
                   f'be finite, got %s", mav_repr(V_init_{n}, b));')
        out.append(f"    x0[{int(slot)}] = V_init_{n};")
    out.append("    return 0;")
    out.append("}")
    assert sorted(decl_init) == sorted(init)
    return "\n".join(out) + "\n"


def default_data_file() -> Path:
    from mavigc.components.plant.params import _default_path

    return _default_path()


def sources() -> list[tuple[str, str]]:
    """The plant's generated C files, in include order (the NativeSpec `generate` hook)."""
    name, text = kernel_source()
    return [(name, text), ("MavPlant_gen.c", generated_c(text))]
