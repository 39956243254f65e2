"""The import graph of src/mavigc, read by AST (nothing imported): layers and cycles.

Reference: docs/develop.md "Layout" — imports go downwards only:

    mission -> cosim -> fmi,   mission -> registry -> components -> fmi

* `mavigc.fmi` (the plumbing in every FMU) imports no component, no cosim, no mission;
* `mavigc.cosim` (the engine) knows nothing of components, roles or missions;
* a component imports no cosim, mission or registry, and another component only for the
  documented facts of the aircraft (`ALLOWED`);
* no cycle between modules, function-local imports included.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"

#: (importing component, imported module): the documented facts of the aircraft
ALLOWED = {
    ("igc", "mavigc.components.plant.paper"),  # the paper's numbers
    ("supervisor", "mavigc.components.plant.paper"),
    ("environment", "mavigc.components.plant.paper"),
    ("sensors", "mavigc.components.plant.paper"),
    ("baseline", "mavigc.components.plant.paper"),
    ("sensors", "mavigc.components.plant.dynamics"),  # ground_velocity: what a GPS measures
    # the IGC's design tools (host only) design against the aircraft's model
    ("igc", "mavigc.components.plant.params"),
    ("igc", "mavigc.components.plant.dynamics"),
    ("igc", "mavigc.components.plant.linearize"),
    ("igc", "mavigc.components.plant.state"),
    ("igc", "mavigc.components.plant.trim"),
    # the baseline is designed and judged on the IGC's linear model and margins machinery
    # (host only: a fair comparison needs one model and one measure)
    *(("baseline", f"mavigc.components.igc.{m}")
      for m in ("igc_model", "plantmodel", "synthesis", "margins", "modes")),
}


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted((SRC / "mavigc").rglob("*.py")):
        parts = list(path.relative_to(SRC).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _imports(mod: str, path: Path) -> list[tuple[str, int]]:
    """(module imported, line) of every mavigc import, anywhere in the file."""
    package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found += [(a.name, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([node.module] if node.module else []))
            found.append((base, node.lineno))
            found += [(f"{base}.{a.name}", node.lineno) for a in node.names
                      if f"{base}.{a.name}" in MODULES]
    return [(m, line) for m, line in found if m.split(".")[0] == "mavigc"]


def _target(name: str) -> str | None:
    """The module of ours an imported name is (a module, or the package holding a name)."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


GRAPH = {mod: sorted({(t, line) for m, line in _imports(mod, path)
                      if (t := _target(m)) and t != mod})
         for mod, path in MODULES.items()}


def _layer(mod: str) -> str:
    return mod.split(".")[1] if mod.count(".") >= 1 else "mavigc"


def _component(mod: str) -> str | None:
    parts = mod.split(".")
    return parts[2] if len(parts) > 2 and parts[1] == "components" else None


def test_the_graph_is_read():
    assert "mavigc.fmi.slave" in MODULES and "mavigc.mission.scenario" in MODULES
    assert ("mavigc.fmi.base", 37) in GRAPH["mavigc.fmi.slave"] or any(
        t == "mavigc.fmi.base" for t, _ in GRAPH["mavigc.fmi.slave"])


@pytest.mark.parametrize("layer, forbidden", [
    ("fmi", {"components", "cosim", "mission", "registry"}),
    ("cosim", {"components", "mission", "registry"}),
])
def test_lower_layers_import_nothing_above_them(layer, forbidden):
    bad = [f"{m}:{line} imports {t}" for m, edges in GRAPH.items() if _layer(m) == layer
           for t, line in edges if _layer(t) in forbidden]
    assert not bad, "\n".join(bad)


def test_components_import_only_fmi_and_the_facts_of_the_aircraft():
    bad = []
    for m, edges in GRAPH.items():
        mine = _component(m)
        if mine is None:
            continue
        for t, line in edges:
            other = _component(t)
            if _layer(t) in ("cosim", "mission", "registry"):
                bad.append(f"{m}:{line} imports {t} (a layer above the components)")
            elif other is not None and other != mine and (mine, t) not in ALLOWED:
                bad.append(f"{m}:{line} imports {t} (another component)")
    assert not bad, "\n".join(bad)


def test_no_import_cycles():
    """Tarjan's strongly connected components over every import (deferred ones too)."""
    index, low, stack, on, cycles = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w, _ in GRAPH[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            scc = []
            while True:
                w = stack.pop()
                on.discard(w)
                scc.append(w)
                if w == v:
                    break
            if len(scc) > 1:
                cycles.append(sorted(scc))

    for v in GRAPH:
        if v not in index:
            visit(v)
    assert not cycles, "\n".join(" <-> ".join(c) for c in cycles)


def test_a_cycle_would_be_found(monkeypatch):
    """The cycle test can fail: a made-up edge back from fmi.base to fmi.slave is one."""
    edges = dict(GRAPH)
    edges["mavigc.fmi.base"] = [*GRAPH["mavigc.fmi.base"], ("mavigc.fmi.slave", 1)]
    monkeypatch.setitem(globals(), "GRAPH", edges)
    with pytest.raises(AssertionError, match="mavigc.fmi.base <-> mavigc.fmi.slave"):
        test_no_import_cycles()


@pytest.mark.slow
def test_the_distribution_installs_one_top_level_package(tmp_path):
    """`pip install .` installs exactly one package of ours: the wheel pip builds holds
    `mavigc/` and its dist-info, nothing else at the top (no `plant`, `controller`, ...)."""
    import subprocess
    import sys
    import zipfile

    root = SRC.parent
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(root), "--no-deps", "-q",
                    "-w", str(tmp_path)], check=True, capture_output=True)
    (wheel,) = tmp_path.glob("mav_igc-*.whl")
    with zipfile.ZipFile(wheel) as z:
        tops = {n.split("/")[0] for n in z.namelist()}
        assert "mavigc/components/plant/c/plant_model.c" in z.namelist()
    assert {t for t in tops if not t.endswith(".dist-info")} == {"mavigc"}, tops
