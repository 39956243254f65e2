"""The native modelDescription generator (fmi.native.modeldesc) against the pythonfmu build of
the same Declaration: equal except for fmi.native.modeldesc.INTENDED_DIFFERENCES.

Reference: the modelDescription.xml of each pythonfmu FMU (mavigc.fmi.base.MavFmuBase.to_xml on
pythonfmu 0.7.0) and mavigc.fmi.base.settable_states / _kind on its registered variables.
Every component is compared, also those without a native build yet: the generator needs
only the declaration.
"""

from __future__ import annotations

import importlib
import math
import xml.etree.ElementTree as ET
import zipfile

import pytest

from mavigc.mission.buildcli import SPECS
from mavigc.registry import components
from native_support import native_fmu

pytestmark = pytest.mark.integration

DECLS = {u.model_name: u.declaration_ref.partition(":")[0] for u in components().values()}
SLAVES = {name: SPECS[name].slave for name in DECLS}


def _xml_of_fmu(path) -> ET.Element:
    with zipfile.ZipFile(path) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


def _generated(name: str) -> ET.Element:
    from mavigc.fmi.native.modeldesc import model_description

    decl = importlib.import_module(DECLS[name]).DECLARATION
    meta = {"generationTool": "t", "generationDateAndTime": "2026-01-01T00:00:00+00:00",
            "description": "d", "author": "the mav-igc developers", "license": "MIT",
            "version": "0.1.0", "copyright": "Copyright (c) 2026 the mav-igc developers"}
    return ET.fromstring(model_description(decl, guid="g", metadata=meta, stateful=True,
                                           source_files=[f"{name}_fmu.c"], stop_time=100.0))


def _differences(py: ET.Element, nat: ET.Element, decl) -> dict[str, list[str]]:
    """Every difference between the two descriptions, filed under the names of
    INTENDED_DIFFERENCES (anything else under "unexpected")."""
    out: dict[str, list[str]] = {}

    def add(key, what):
        out.setdefault(key, []).append(what)

    for k in sorted(set(py.attrib) | set(nat.attrib)):
        if py.get(k) != nat.get(k):
            add(k if k in ("guid", "generationTool", "generationDateAndTime", "description")
                else "unexpected", f"root {k}")
    py_children = [c.tag for c in py]
    nat_children = [c.tag for c in nat]
    if py_children != nat_children:
        add("unexpected", f"children {py_children} != {nat_children}")
    cs_p, cs_n = py.find("CoSimulation"), nat.find("CoSimulation")
    if cs_p.get("needsExecutionTool") == "true" and cs_n.get("needsExecutionTool") == "false":
        add("needsExecutionTool", "pythonfmu: true (CPython in the host), native: false")
    if {k: v for k, v in cs_p.attrib.items() if k != "needsExecutionTool"} != \
            {k: v for k, v in cs_n.attrib.items() if k != "needsExecutionTool"}:
        add("unexpected", f"CoSimulation {cs_p.attrib} != {cs_n.attrib}")
    if [c.tag for c in cs_p] != [] or [c.tag for c in cs_n] != ["SourceFiles"]:
        add("unexpected", "CoSimulation children")
    else:
        add("SourceFiles", "CoSimulation/SourceFiles")
    for tag in ("UnitDefinitions", "DefaultExperiment", "ModelStructure"):
        a, b = py.find(tag), nat.find(tag)
        if (a is None) != (b is None) or (a is not None and ET.tostring(a) != ET.tostring(b)):
            add("unexpected", tag)
    cats_p = [c.attrib for c in py.find("LogCategories")]
    cats_n = [c.attrib for c in nat.find("LogCategories")]
    if cats_n[:len(cats_p)] != cats_p or [c["name"] for c in cats_n[len(cats_p):]] != [
            "logFmiCalls", "logEvents"]:
        add("unexpected", "LogCategories")
    else:
        add("LogCategories", "two more")
    mv_p, mv_n = list(py.find("ModelVariables")), list(nat.find("ModelVariables"))
    if len(mv_p) != len(mv_n):
        add("unexpected", "number of variables")
    for sp, sn, v in zip(mv_p, mv_n, decl.variables, strict=False):
        if sp.attrib != sn.attrib:
            add("unexpected", f"{sp.get('name')}: {sp.attrib} != {sn.attrib}")
        (tp,), (tn,) = list(sp), list(sn)
        if tp.tag != tn.tag:
            add("unexpected", f"{v.name}: type")
        a, b = dict(tp.attrib), dict(tn.attrib)
        if "start" in a and tp.tag == "Real" and a["start"] != b.get("start"):
            x, y = float(a["start"]), float(b["start"])
            assert y == float(v.default), f"{v.name}: native start {y!r} != {v.default!r}"
            assert math.isclose(x, y, rel_tol=1e-15), (v.name, x, y)  # %.16g rounding
            add("start", f"{v.name} = {y!r}" + (f" (pythonfmu: {x!r})" if x != y else ""))
            a.pop("start"), b.pop("start")
        if a != b:
            add("unexpected", f"{v.name}: {a} != {b}")
    return out


@pytest.mark.parametrize("name", list(DECLS))
def test_generated_description_equals_pythonfmus_but_for_the_intended(name, built_fmus):
    from mavigc.fmi.native.modeldesc import INTENDED_DIFFERENCES

    decl = importlib.import_module(DECLS[name]).DECLARATION
    diff = _differences(_xml_of_fmu(built_fmus(name)), _generated(name), decl)
    assert "unexpected" not in diff, diff["unexpected"]
    assert set(diff) <= set(INTENDED_DIFFERENCES), set(diff)
    assert {"guid", "SourceFiles", "LogCategories"} <= set(diff)


def test_the_built_native_plant_carries_the_generated_description(built_fmus):
    from mavigc.components.plant.interface import DECLARATION
    from mavigc.fmi.native.modeldesc import INTENDED_DIFFERENCES

    nat = _xml_of_fmu(native_fmu("MavPlant"))
    diff = _differences(_xml_of_fmu(built_fmus("MavPlant")), nat, DECLARATION)
    assert "unexpected" not in diff, diff["unexpected"]
    assert set(diff) == {"guid", "generationTool", "generationDateAndTime", "description",
                         "LogCategories", "SourceFiles", "start",
                         "needsExecutionTool"} <= set(INTENDED_DIFFERENCES)
    assert "Native C: needs no Python" in nat.get("description")
    # the plant's start values differ in their text only ("0" / "0.0"); the supervisor's
    # R_min and phi_r are doubles that %.16g does not round-trip:
    assert not [s for s in diff["start"] if "pythonfmu" in s], diff["start"]
    sup = _differences(_xml_of_fmu(built_fmus("WaypointSupervisor")),
                       _generated("WaypointSupervisor"),
                       importlib.import_module(DECLS["WaypointSupervisor"]).DECLARATION)
    moved = sorted(s.split(" =")[0] for s in sup["start"] if "pythonfmu" in s)
    assert moved == ["R_min", "phi_r"], sup["start"]


@pytest.mark.parametrize("name", list(DECLS))
def test_settable_states_and_kinds_are_fmikit_bases(name):
    """The C table's rules (fmi.native.modeldesc.fmi_variables) against mavigc.fmi.base itself,
    on the pythonfmu slave's registered variables."""
    from mavigc.fmi.base import STATE_NAMES, _kind, settable_states
    from mavigc.fmi.native.modeldesc import fmi_variables

    module, _, cls = SLAVES[name].partition(":")
    slave = getattr(importlib.import_module(module), cls)(instance_name="probe")
    decl = importlib.import_module(DECLS[name]).DECLARATION
    for f, var in zip(fmi_variables(decl), slave.vars.values(), strict=True):
        assert f.var.name == var.name and f.vr == var.value_reference
        assert f.variability == var.variability.name
        assert f.initial == (var.initial.name if var.initial is not None else None)
        assert f.kind == _kind(var)
        want = {STATE_NAMES[s] for s in settable_states(var)}
        assert f.settable == want, (var.name, f.settable, want)
