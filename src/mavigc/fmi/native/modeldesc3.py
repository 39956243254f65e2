"""The FMI 3.0 modelDescription.xml (and sources/buildDescription.xml) of a native FMU,
from the same `mavigc.fmi.component.Declaration` as the FMI 2.0 one (fmi.native.modeldesc).

Everything the FMI 2.0 description says is said again in FMI 3.0's words, from the same
`fmi.native.modeldesc.fmi_variables` (causality, variability, initial, exact start values,
units and display units, min/max/nominal):

- types: Real -> Float64, Integer -> Int32, Boolean, String (start as <Start value>);
- value references: the FMI 2.0 ones (position in the declaration); FMI 3.0's one
  independent variable `time` comes last, value reference = number of declared variables;
- CoSimulation: canHandleVariableCommunicationStepSize as in 2.0, fixedInternalStepSize =
  the declaration's `fixed_internal_step` (the controller's 0.02 s, the supervisor's
  sample period), hasEventMode = false, no intermediate update, no early return;
- ModelStructure: <Output valueReference=... dependencies=""> (no direct feedthrough),
  <InitialUnknown> for the calculated outputs and calculatedParameters;
- DefaultExperiment, UnitDefinitions and LogCategories as in 2.0; FMI 3.0 has no
  SourceFiles element: sources/buildDescription.xml lists the one translation unit.
"""

from __future__ import annotations

from collections.abc import Mapping
from xml.etree.ElementTree import Element, SubElement, indent, tostring

from mavigc.fmi.component import Declaration
from mavigc.fmi.native.modeldesc import add_units_logs_experiment, fmi_variables

__all__ = ["FMI3_TYPES", "TIME_NAME", "build_description", "model_description3",
           "time_value_reference"]

#: FMI 2.0 type -> FMI 3.0 element
FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}
#: the independent variable FMI 3.0 requires
TIME_NAME = "time"


def time_value_reference(decl: Declaration) -> int:
    """The value reference of `time`: after every declared variable (theirs unchanged)."""
    return len(decl.variables)


def _start_text(v) -> str:
    from mavigc.fmi.native.modeldesc import _start_text as start2

    return start2(v)


def model_description3(decl: Declaration, *, token: str, metadata: Mapping[str, str],
                       stateful: bool, stop_time: float) -> str:
    """modelDescription.xml (FMI 3.0) of the native FMU of `decl` (text, UTF-8)."""
    if any(v.name == TIME_NAME for v in decl.variables):
        raise ValueError(f"{decl.model_name}: a declared variable is named {TIME_NAME!r}, "
                         "the name of FMI 3.0's independent variable")
    fvars = fmi_variables(decl)
    attrib = {"fmiVersion": "3.0", "modelName": decl.model_name, "instantiationToken": token,
              "description": metadata["description"]}
    for key in ("author", "version", "copyright", "license"):
        if metadata.get(key):
            attrib[key] = metadata[key]
    attrib.update({"generationTool": metadata["generationTool"],
                   "generationDateAndTime": metadata["generationDateAndTime"],
                   "variableNamingConvention": "structured"})
    root = Element("fmiModelDescription", attrib)
    flag = str(stateful).lower()
    cs = {"modelIdentifier": decl.model_name, "needsExecutionTool": "false",
          "canBeInstantiatedOnlyOncePerProcess": "false",
          "canGetAndSetFMUState": flag, "canSerializeFMUState": flag,
          "providesDirectionalDerivatives": "false", "providesAdjointDerivatives": "false",
          "providesPerElementDependencies": "false", "providesIntermediateUpdate": "false",
          "providesEvaluateDiscreteStates": "false",
          "canHandleVariableCommunicationStepSize": str(decl.variable_step).lower(),
          "canReturnEarlyAfterIntermediateUpdate": "false", "hasEventMode": "false"}
    if decl.fixed_internal_step is not None:
        cs["fixedInternalStepSize"] = repr(float(decl.fixed_internal_step))
    SubElement(root, "CoSimulation", cs)
    add_units_logs_experiment(root, decl, stop_time)
    mv = SubElement(root, "ModelVariables")
    for f in fvars:
        v = f.var
        a = {"name": v.name, "valueReference": str(f.vr), "description": v.description,
             "causality": v.causality, "variability": f.variability}
        if f.initial is not None:
            a["initial"] = f.initial
        if v.type == "Real":
            a["unit"] = v.unit
            if v.display_unit:
                a["displayUnit"] = v.display_unit
            for key, value in (("min", v.min), ("max", v.max), ("nominal", v.nominal)):
                if value is not None:
                    a[key] = repr(float(value))
        elif v.type == "Integer":
            for key, value in (("min", v.min), ("max", v.max)):
                if value is not None:
                    a[key] = str(int(value))
        if f.requires_start and v.type != "String":
            a["start"] = _start_text(v)
        node = SubElement(mv, FMI3_TYPES[v.type], a)
        if f.requires_start and v.type == "String":
            SubElement(node, "Start", value=str(v.default))
    SubElement(mv, "Float64", {"name": TIME_NAME,
                               "valueReference": str(time_value_reference(decl)),
                               "description": "simulation time", "causality": "independent",
                               "variability": "continuous", "unit": "s"})
    ms = SubElement(root, "ModelStructure")
    for f in fvars:
        if f.var.causality == "output":
            SubElement(ms, "Output", valueReference=str(f.vr), dependencies="")
    for f in fvars:
        if f.var.causality == "calculatedParameter" or (
                f.var.causality == "output" and f.initial in ("approx", "calculated")):
            SubElement(ms, "InitialUnknown", valueReference=str(f.vr))
    indent(root, "\t")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, "unicode") + "\n"


def build_description(model_identifier: str, source: str) -> str:
    """sources/buildDescription.xml (FMI 3.0 source code FMUs): the one C99 translation
    unit, with the flags that keep results bit for bit."""
    root = Element("fmiBuildDescription", fmiVersion="3.0")
    conf = SubElement(root, "BuildConfiguration", modelIdentifier=model_identifier)
    files = SubElement(conf, "SourceFileSet", language="C99",
                       compilerOptions="-ffp-contract=off -fno-fast-math")
    SubElement(files, "SourceFile", name=source)
    indent(root, "\t")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, "unicode") + "\n"
