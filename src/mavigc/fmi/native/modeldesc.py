"""From one component's `mavigc.fmi.component.Declaration`: the FMI 2.0 view of its variables,
the native FMU's modelDescription.xml and the C table of its variables (`<Model>_vars.h`).

The FMI attributes follow exactly what the pythonfmu build derives from the same
declaration (`mavigc.fmi.slave.StepperSlave` registering through `mavigc.fmi.base.MavFmuBase`):
value reference = position in the declaration; variability and initial from the causality
(MavFmuBase._defaults), the states in which fmi2Set* may set a variable
(mavigc.fmi.base.settable_states) and the kind the messages name (mavigc.fmi.base._kind), all
computed by mavigc.fmi.base itself on the variable as the pythonfmu build registers it; units
and display units (mavigc.fmi.base.unit_definitions), min/max, DefaultExperiment,
ModelStructure (no direct feedthrough; InitialUnknowns). tests/test_native_modeldesc.py
compares the two modelDescriptions; they differ only where `INTENDED_DIFFERENCES` says.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from xml.etree.ElementTree import Element, SubElement, indent, tostring

from mavigc.fmi.component import Declaration, Var

__all__ = ["FmiVar", "INTENDED_DIFFERENCES", "LOG_CATEGORIES", "STATES", "fmi_variables",
           "model_description", "vars_header"]

#: the native shell's states (src/mavigc/fmi/native/c/mavfmu_types.h), in bit order
STATES = ("Instantiated", "Initialization Mode", "stepComplete", "Terminated", "Error",
          "Fatal")

#: log categories of the native FMUs: pythonfmu's five, then two of the native shell
LOG_CATEGORIES = (
    ("logStatusWarning", "Log messages with fmi2Warning status."),
    ("logStatusDiscard", "Log messages with fmi2Discard status."),
    ("logStatusError", "Log messages with fmi2Error status."),
    ("logStatusFatal", "Log messages with fmi2Fatal status."),
    ("logAll", "Log all messages."),
    ("logFmiCalls", "Every FMI function call with its arguments (off unless enabled)."),
    ("logEvents", "What the component decides (GPS fixes, waypoint events; off unless "
                  "enabled)."),
)

#: what differs, on purpose, between a native modelDescription and the pythonfmu one
#: of the same declaration (tests/test_native_modeldesc.py holds the comparison to it)
INTENDED_DIFFERENCES = {
    "guid": "a digest of the FMU's sources and description (reproducible), not a uuid1",
    "generationTool": "names the native build instead of pythonfmu",
    "generationDateAndTime": "the time of the build",
    "description": "the host sentence: no Python needed, instead of the CPython requirement",
    "start": "Real start values round-trip exact (repr); pythonfmu writes %.16g, which "
             "moves the last digit of some doubles",
    "LogCategories": "two more categories: logFmiCalls, logEvents",
    "SourceFiles": "the C sources in sources/ (FMI 2.0 section 4.3.1)",
    "needsExecutionTool": "false: the native binary needs nothing from the host; the "
                          "pythonfmu build says true (CPython with numpy in the host)",
}


@dataclass(frozen=True)
class FmiVar:
    """One variable as FMI sees it."""

    vr: int
    var: Var
    variability: str
    initial: str | None
    settable: frozenset[str]  # names of STATES in which fmi2Set* may set it
    kind: str  # "an output", "a fixed parameter", ... (mavigc.fmi.base._kind)
    slot: int  # index in the storage array of its type

    @property
    def requires_start(self) -> bool:
        """pythonfmu's ScalarVariable.requires_start: the XML carries a start value."""
        return (self.initial in ("exact", "approx") or self.var.causality in ("input",
                                                                               "parameter")
                or self.variability == "constant")


def _registered(v: Var):
    """`v` as the pythonfmu build registers it (mavigc.fmi.base.MavFmuBase.add): a pythonfmu
    ScalarVariable whose variability and initial MavFmuBase._defaults filled in."""
    from pythonfmu import variables
    from pythonfmu.enums import Fmi2Causality, Fmi2Variability

    from mavigc.fmi.base import MavFmuBase

    cls = getattr(variables, v.type)
    causality = Fmi2Causality[v.causality]
    variability, initial = MavFmuBase._defaults(
        cls, causality, Fmi2Variability[v.variability] if v.variability else None, None)
    return cls(v.name, causality=causality, description=v.description,
               variability=variability, initial=initial)


def fmi_variables(decl: Declaration) -> list[FmiVar]:
    """The declaration's variables with their FMI attributes, in value-reference order."""
    from mavigc.fmi.base import STATE_NAMES, _kind, settable_states

    slots: dict[str, int] = {}
    out = []
    for vr, v in enumerate(decl.variables):
        sv = _registered(v)
        slot = slots.get(v.type, 0)
        slots[v.type] = slot + 1
        out.append(FmiVar(vr, v, sv.variability.name,
                          None if sv.initial is None else sv.initial.name,
                          frozenset(STATE_NAMES[s] for s in settable_states(sv)),
                          _kind(sv), slot))
    return out


# ------------------------------------------------------------------ modelDescription.xml
def _start_text(v: Var) -> str:
    value = v.default
    if v.type == "Real":
        return repr(float(value))
    if v.type == "Boolean":
        return str(bool(value)).lower()
    if v.type == "Integer":
        return str(int(value))
    return str(value)


def variable_attributes(f) -> dict[str, str]:
    """name, valueReference, description, causality, variability (and initial) of the
    `fmi_variables` entry `f` (FMI 2.0's ScalarVariable, FMI 3.0's typed element)."""
    v = f.var
    a = {"name": v.name, "valueReference": str(f.vr), "description": v.description,
         "causality": v.causality, "variability": f.variability}
    if f.initial is not None:
        a["initial"] = f.initial
    return a


def type_attributes(v: Var) -> dict[str, str]:
    """A Real's unit, min, max, nominal and displayUnit, an Integer's min and max."""
    out: dict[str, str] = {}
    if v.type == "Real":
        out["unit"] = v.unit
        for key, value in (("min", v.min), ("max", v.max), ("nominal", v.nominal)):
            if value is not None:
                out[key] = repr(float(value))
        if v.display_unit:
            out["displayUnit"] = v.display_unit
    elif v.type == "Integer":
        for key, value in (("min", v.min), ("max", v.max)):
            if value is not None:
                out[key] = str(int(value))
    return out


def add_units_logs_experiment(root: Element, decl, stop_time: float) -> None:
    """UnitDefinitions, LogCategories and DefaultExperiment of `decl` (FMI 2.0 and 3.0
    write them alike)."""
    from mavigc.fmi.base import unit_definitions

    defs = unit_definitions((v.unit, v.display_unit) for v in decl.variables
                            if v.type == "Real")
    if defs is not None:
        root.append(defs)
    cats = SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES:
        SubElement(cats, "Category", name=name, description=text)
    SubElement(root, "DefaultExperiment", startTime="0.0", stopTime=str(float(stop_time)),
               stepSize=str(float(decl.step)))


def model_description(decl: Declaration, *, guid: str, metadata: Mapping[str, str],
                      stateful: bool, source_files: Iterable[str],
                      stop_time: float) -> str:
    """modelDescription.xml of the native FMU of `decl` (text, UTF-8 declaration).

    metadata: generationTool, generationDateAndTime, description, author, license,
    version, copyright (the model-level attributes after guid)."""

    fvars = fmi_variables(decl)
    attrib = {"fmiVersion": "2.0", "modelName": decl.model_name, "guid": guid,
              "generationTool": metadata["generationTool"],
              "generationDateAndTime": metadata["generationDateAndTime"],
              "variableNamingConvention": "structured", "description": metadata["description"]}
    for key in ("author", "license", "version", "copyright"):
        if metadata.get(key):
            attrib[key] = metadata[key]
    root = Element("fmiModelDescription", attrib)
    flag = str(stateful).lower()
    cs = SubElement(root, "CoSimulation", {
        "needsExecutionTool": "false",
        "canHandleVariableCommunicationStepSize": str(decl.variable_step).lower(),
        "canInterpolateInputs": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
        "canGetAndSetFMUstate": flag, "canSerializeFMUstate": flag,
        "modelIdentifier": decl.model_name, "canNotUseMemoryManagementFunctions": "true"})
    files = SubElement(cs, "SourceFiles")
    for name in source_files:
        SubElement(files, "File", name=name)
    add_units_logs_experiment(root, decl, stop_time)
    mv = SubElement(root, "ModelVariables")
    for f in fvars:
        v = f.var
        sv = SubElement(mv, "ScalarVariable", variable_attributes(f))
        t = {"start": _start_text(v)} if f.requires_start else {}
        SubElement(sv, v.type, {**t, **type_attributes(v)})
    ms = SubElement(root, "ModelStructure")
    outputs = [f.vr + 1 for f in fvars if f.var.causality == "output"]
    if outputs:
        node = SubElement(ms, "Outputs")
        for i in outputs:
            SubElement(node, "Unknown", index=str(i), dependencies="")
    initial = [f.vr + 1 for f in fvars
               if f.var.causality == "calculatedParameter"
               or (f.var.causality == "output" and f.initial in ("approx", "calculated"))]
    if initial:
        node = SubElement(ms, "InitialUnknowns")
        for i in initial:
            SubElement(node, "Unknown", index=str(i))
    indent(root, "\t")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, "unicode") + "\n"


# ------------------------------------------------------------------ <Model>_vars.h
_C_TYPE = {"Real": "MAV_REAL", "Integer": "MAV_INTEGER", "Boolean": "MAV_BOOLEAN",
           "String": "MAV_STRING"}
_C_CAUSALITY = {"parameter": "MAV_PARAMETER", "calculatedParameter": "MAV_CALCULATED",
                "input": "MAV_INPUT", "output": "MAV_OUTPUT", "local": "MAV_LOCAL"}
_C_VARIABILITY = {"constant": "MAV_CONSTANT", "fixed": "MAV_FIXED", "tunable": "MAV_TUNABLE",
                  "discrete": "MAV_DISCRETE", "continuous": "MAV_CONTINUOUS"}
_STORE = {"Real": "r", "Integer": "i", "Boolean": "b", "String": "s"}


def _c_str(s: str) -> str:
    from mavigc.fmi.native.cgen import c_string

    return c_string(s).strip()


def vars_header(decl: Declaration, guid: str, fixed_period: float | None,
                source: str) -> str:
    """The C table of the declaration's variables for the shell (see mavfmu.h)."""
    from mavigc.fmi.native.cgen import c_double

    fvars = fmi_variables(decl)
    n = {t: sum(1 for f in fvars if f.var.type == t) for t in _C_TYPE}
    guard = f"{decl.model_name.upper()}_VARS_H"
    lines = [f"/* Generated by fmi.native.modeldesc from {source} (the component's mavigc.fmi",
             "   Declaration): do not edit. Value reference = index into MAV_VARS. */",
             f"#ifndef {guard}", f"#define {guard}", '#include "mavfmu_types.h"', "",
             f'#define MAV_MODEL_NAME "{decl.model_name}"', f'#define MAV_GUID "{guid}"',
             f"#define MAV_N_VARS {len(fvars)}", f"#define MAV_N_REAL {n['Real']}",
             f"#define MAV_N_INTEGER {n['Integer']}", f"#define MAV_N_BOOLEAN {n['Boolean']}",
             f"#define MAV_N_STRING {n['String']}",
             f"#define MAV_VARIABLE_STEP {int(decl.variable_step)}",
             f"#define MAV_FIXED_PERIOD ({c_double(fixed_period or decl.step)})", ""]
    lines.append("static const MavVar MAV_VARS[MAV_N_VARS] = {")
    for f in fvars:
        bits = " | ".join(f"MAV_BIT({i})" for i, s in enumerate(STATES) if s in f.settable)
        lines.append(f'    {{"{f.var.name}", {_C_TYPE[f.var.type]}, '
                     f"{_C_CAUSALITY[f.var.causality]}, {_C_VARIABILITY[f.variability]}, "
                     f'{f.slot}, {bits or "0u"}, "{f.kind}"}},  /* vr {f.vr} */')
    lines.append("};")
    by_type = {t: [f for f in fvars if f.var.type == t] for t in _C_TYPE}

    def start(f: FmiVar) -> str:
        value = f.var.default
        if f.var.type == "Real":
            return c_double(value)
        if f.var.type == "Integer":
            return str(int(value))
        if f.var.type == "Boolean":
            return "MAV_TRUE" if value else "MAV_FALSE"
        return _c_str(str(value))

    for t, cname, ctype in (("Real", "MAV_REAL_START", "double"),
                            ("Integer", "MAV_INTEGER_START", "mav_int"),
                            ("Boolean", "MAV_BOOLEAN_START", "mav_bool"),
                            ("String", "MAV_STRING_START", "char *const")):
        items = [f"    {start(f)},  /* {f.var.name} */" for f in by_type[t]] or ["    0"]
        lines += [f"static const {ctype} {cname}[MAV_LEN(MAV_N_{t.upper()})] = {{", *items,
                  "};"]
    real_params = [f.vr for f in fvars if f.var.type == "Real"
                   and f.var.causality == "parameter"]
    step_inputs = [f.vr for f in fvars if f.var.type == "Real" and (
        f.var.causality == "input" or (f.var.causality == "parameter"
                                       and f.variability == "tunable"))]
    for cname, vrs in (("MAV_REAL_PARAMS", real_params), ("MAV_STEP_INPUTS", step_inputs)):
        lines.append(f"#define MAV_N_{cname[4:]} {len(vrs)}")
        lines.append(f"static const int {cname}[MAV_LEN({len(vrs)})] = "
                     f"{{{', '.join(map(str, vrs)) or '0'}}};")
    lines.append("")
    lines.append("/* V_<name>: the variable's storage, in the model code (instance m) */")
    for f in fvars:
        lines.append(f"#define V_{f.var.name} (m->{_STORE[f.var.type]}[{f.slot}])")
    lines += ["", "#endif", ""]
    return "\n".join(lines)


def check_start_values(decl: Declaration) -> None:
    """Every Real start is a finite double (the C literal needs one)."""
    for v in decl.variables:
        if v.type == "Real" and not math.isfinite(float(v.default)):
            raise ValueError(f"{decl.model_name}: start of {v.name!r} is not finite")
