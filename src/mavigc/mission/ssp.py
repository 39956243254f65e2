"""`mav-igc export-ssp SCENARIO --out FILE.ssp`: export a scenario as an SSP 1.0 package.

The package is a zip holding ``SystemStructure.ssd`` and ``resources/<Name>.fmu`` (a
copy of every FMU the scenario names). The SSD has:

- one ``ssd:Component`` per role (name = role, ``source="resources/<Name>.fmu"``),
  with an ``ssd:Connector`` (kind, type, unit) for every input, output and parameter
  of the FMU, so any SSP tool can check the wiring without opening the FMU;
- one ``ssd:Connection`` per scenario connection;
- per component, inline ``ssd:ParameterBindings`` (an ``ssv:ParameterSet`` named after
  the role) with the scenario's start values: plant ``init_*`` and wind, supervisor
  ``waypoints`` (String) and ``r_t``, controller ``h_ref`` (an input: SSP binds start
  values of inputs too) and ``gain_file``;
- ``ssd:Units`` from the FMUs' UnitDefinitions (SI base-unit exponents);
- ``ssd:DefaultExperiment startTime="0" stopTime=<duration>``.

SSP 1.0 has no step size (``DefaultExperiment`` holds start and stop only), so the
rates go into annotations (docs/interop.md, "SSP rates annotation"):

- ``type="com.opensimulationplatform"``: ``osp:FixedStepAlgorithm baseStepSize`` on the
  DefaultExperiment and ``osp:StepSizeHint value`` per component. libcosim reads these
  (its own convention), so ``CosimExecution.from_ssp_file(path)`` needs no step argument.
- ``type="org.mav-igc.rates"``: ``mig:Rates`` with the exact integer-nanosecond tick,
  the stepping scheme of our master ("gauss-seidel" or "jacobi", the scenario's
  `[system] scheme`) and its order, and one
  ``mig:Component name step_ns stepSize`` per role. This is the lossless record; the
  OSP one is derived from it.
- ``type="org.mav-igc.stop"``: ``mig:Stop`` with the scenario's stop conditions
  (stall, ground contact, finiteness, mission_complete) for tools that want them.

Bad input (scenario errors, missing FMUs, an output name not ending in ``.ssp``) is an
`InputError` subclass: exit 2 with one line.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from mavigc.fmi.errors import InputError

__all__ = ["add_arguments_export_ssp", "run_export_ssp", "export_ssp", "SspExportError",
           "NS", "RATES_ANNOTATION", "STOP_ANNOTATION"]

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "mig": "https://github.com/mav-igc/mav-igc/ssp/rates/1.0",
}
RATES_ANNOTATION = "org.mav-igc.rates"
STOP_ANNOTATION = "org.mav-igc.stop"
OSP_ANNOTATION = "com.opensimulationplatform"
_BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


class SspExportError(InputError):
    """The SSP package cannot be written as asked (bad output name, unreadable FMU)."""


def add_arguments_export_ssp(parser) -> None:
    parser.add_argument("scenario", type=Path, help="scenario TOML file")
    parser.add_argument("--out", type=Path, default=None,
                        help="output .ssp file (default: <scenario name>.ssp)")


def run_export_ssp(args) -> int:
    path = export_ssp(args.scenario, args.out)
    print(f"{path}  {path.stat().st_size / 1024:.0f} kB")
    return 0


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _num(x: float) -> str:
    return repr(float(x))  # shortest round-trip text


def _value_element(var, value) -> tuple[str, str]:
    """(ssv tag, value text) for a start value of FMU variable `var`."""
    if var.type == "Real":
        return "Real", _num(value)
    if var.type == "Integer":
        return "Integer", str(int(value))
    if var.type == "Boolean":
        return "Boolean", "true" if value else "false"
    return "String", str(value)


def build_ssd(scenario, system) -> ET.Element:
    """The SystemStructureDescription element of `scenario` (FMU sources under resources/)."""
    for prefix, uri in NS.items():
        ET.register_namespace(prefix, uri)
    root = ET.Element(_q("ssd", "SystemStructureDescription"),
                      {"version": "1.0", "name": scenario.name})
    sysel = ET.SubElement(root, _q("ssd", "System"), {"name": scenario.name})
    if scenario.description:
        sysel.set("description", scenario.description)
    elements = ET.SubElement(sysel, _q("ssd", "Elements"))
    units: dict[str, object] = {}
    for comp in system.components:
        itf = comp.interface
        el = ET.SubElement(elements, _q("ssd", "Component"), {
            "name": comp.role, "type": "application/x-fmu-sharedlibrary",
            "source": f"resources/{itf.model_identifier}.fmu"})
        conns = ET.SubElement(el, _q("ssd", "Connectors"))
        for var in sorted(itf.variables.values(), key=lambda v: v.vr if v.type == "Real"
                          else v.vr + (1 << 32)):
            if var.causality not in ("input", "output", "parameter", "calculatedParameter"):
                continue
            c = ET.SubElement(conns, _q("ssd", "Connector"),
                              {"name": var.name, "kind": var.causality})
            t = ET.SubElement(c, _q("ssc", var.type))
            if var.type == "Real" and var.unit:
                t.set("unit", var.unit)
                units[var.unit] = None
        if comp.parameters:
            pbs = ET.SubElement(el, _q("ssd", "ParameterBindings"))
            pb = ET.SubElement(pbs, _q("ssd", "ParameterBinding"))
            pv = ET.SubElement(pb, _q("ssd", "ParameterValues"))
            ps = ET.SubElement(pv, _q("ssv", "ParameterSet"),
                               {"version": "1.0", "name": comp.role})
            params = ET.SubElement(ps, _q("ssv", "Parameters"))
            for name, value in comp.parameters.items():
                tag, text = _value_element(itf.variables[name], value)
                p = ET.SubElement(params, _q("ssv", "Parameter"), {"name": name})
                ET.SubElement(p, _q("ssv", tag), {"value": text})
        ann = ET.SubElement(ET.SubElement(el, _q("ssd", "Annotations")), _q("ssc", "Annotation"),
                            {"type": OSP_ANNOTATION})
        ET.SubElement(ann, _q("osp", "StepSizeHint"), {"value": _num(comp.step)})
    cons = ET.SubElement(sysel, _q("ssd", "Connections"))
    for c in system.connections:
        ET.SubElement(cons, _q("ssd", "Connection"), {
            "startElement": c.from_role, "startConnector": c.from_var,
            "endElement": c.to_role, "endConnector": c.to_var})

    # Units: the FMUs' UnitDefinitions (first definition of a name wins; ours agree).
    defs = {}
    for itf in (c.interface for c in system.components):
        for u in getattr(itf.md, "unitDefinitions", None) or []:
            defs.setdefault(u.name, u)
    if units:
        uel = ET.SubElement(root, _q("ssd", "Units"))
        for name in units:
            u = ET.SubElement(uel, _q("ssc", "Unit"), {"name": name})
            bu = ET.SubElement(u, _q("ssc", "BaseUnit"))
            base = getattr(defs.get(name), "baseUnit", None)
            for attr in _BASE_UNITS + ("factor", "offset"):
                val = getattr(base, attr, None) if base is not None else None
                if val not in (None, 0) and not (attr == "factor" and val == 1.0):
                    bu.set(attr, str(val))

    de = ET.SubElement(root, _q("ssd", "DefaultExperiment"),
                       {"startTime": "0.0", "stopTime": _num(scenario.duration)})
    anns = ET.SubElement(de, _q("ssd", "Annotations"))
    osp = ET.SubElement(anns, _q("ssc", "Annotation"), {"type": OSP_ANNOTATION})
    ET.SubElement(ET.SubElement(osp, _q("osp", "Algorithm")), _q("osp", "FixedStepAlgorithm"),
                  {"baseStepSize": _num(system.tick)})
    mig = ET.SubElement(anns, _q("ssc", "Annotation"), {"type": RATES_ANNOTATION})
    rates = ET.SubElement(mig, _q("mig", "Rates"), {
        "tick_ns": str(system.tick_ns), "algorithm": system.scheme,
        "order": " ".join(system.order)})
    for comp in system.components:
        ET.SubElement(rates, _q("mig", "Component"), {
            "name": comp.role, "step_ns": str(comp.step_ns), "stepSize": _num(comp.step)})
    st = scenario.stop
    stop = ET.SubElement(anns, _q("ssc", "Annotation"), {"type": STOP_ANNOTATION})
    ET.SubElement(stop, _q("mig", "Stop"), {
        "stall_speed": _num(st.stall_speed), "stall_time": _num(st.stall_time),
        "min_altitude": _num(st.min_altitude),
        "check_finite": "true" if st.check_finite else "false",
        "mission_complete": "supervisor.mission_complete"})
    ET.indent(root)
    return root


def _check_out(out: Path) -> None:
    from mavigc.fmi.paths import check_file_out

    check_file_out(out)  # not a folder, no file in the way above it
    if out.suffix.lower() != ".ssp":
        raise SspExportError(f"--out {out}: the file name must end in '.ssp'")


def export_ssp(scenario_path: Path | str, out: Path | str | None = None) -> Path:
    """Write the SSP package of a scenario; return its path.

    Raises an `InputError` subclass for a bad scenario, missing FMUs or a bad `out`.
    """
    from mavigc.mission.scenario import build_system, load_scenario

    if out is not None:  # checked first: no FMU is read for a bad output name
        _check_out(Path(out))
    scenario = load_scenario(scenario_path)
    system, _options = build_system(scenario)
    out = Path(out) if out is not None else Path(f"{scenario.name}.ssp")
    _check_out(out)
    from mavigc.mission.outlock import hold

    with hold(out):  # one writer per file
        return _write(scenario, system, out)


def _write(scenario, system, out: Path) -> Path:
    root = build_ssd(scenario, system)
    xml = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".ssp-", suffix=".tmp", dir=out.parent)
    os.close(fd)
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("SystemStructure.ssd", xml)
            done = set()
            for comp in system.components:
                name = comp.interface.model_identifier
                if name in done:
                    continue
                done.add(name)
                try:
                    zf.write(comp.fmu, f"resources/{name}.fmu", zipfile.ZIP_STORED)
                except OSError as exc:
                    raise SspExportError(f"FMU {comp.fmu} ({comp.role}): cannot read: "
                                         f"{exc}") from None
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)  # mkstemp makes it 0600; an .ssp is for sharing
        shutil.move(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return out
