"""Stored references against what the code produces now (regenerate: tests/regen.py).

1. Every component README's variable table is `Declaration.markdown_table()` of its
   interface declaration, the one definition of the interface (reference: the
   declaration itself; a README edited by hand, or a declaration changed without its
   README, fails here).
2. The paper's two missions (scenarios/straight.toml, rectangle.toml; paper section V),
   flown in process (`mission.run.run_direct`, bit-identical to the FMU master, see
   tests/test_direct.py), every 0.5 s, against tests/reference/<name>.csv stored with
   17 significant digits. Per-signal tolerance: 1e-9 of the signal's range over the
   mission (plus 1e-12 absolute), so round-off from another BLAS passes and any change of
   model, law, gains or schedule fails with the first differing signal and time.
"""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import numpy as np
import pytest

from mavigc.registry import components
from regen import regenerating

ROOT = Path(__file__).resolve().parents[1]
REF = Path(__file__).resolve().parent / "reference"

READMES = {f"src/{u.package.replace('.', '/')}/README.md": u.declaration_ref.partition(":")[0]
           for u in components().values()}
_BLOCK = re.compile(r"(<!-- variables: generated from `(?P<mod>[\w.]+)\.DECLARATION`[^\n]*-->\n)"
                    r"(?P<body>.*?)(<!-- end variables -->)", re.S)


@pytest.mark.parametrize("readme", sorted(READMES))
def test_readme_variable_table_is_the_declaration(readme):
    path = ROOT / readme
    text = path.read_text(encoding="utf-8")
    m = _BLOCK.search(text)
    assert m is not None, f"{readme}: no generated variable block"
    assert m["mod"] == READMES[readme]
    table = importlib.import_module(m["mod"]).DECLARATION.markdown_table() + "\n"
    if regenerating():
        path.write_text(text[:m.start("body")] + table + text[m.end("body"):], encoding="utf-8")
        return
    assert m["body"] == table, (f"{readme}: the variable table differs from "
                                f"{m['mod']}.DECLARATION; MAV_IGC_REGENERATE=1 rewrites it")


DECIMATE = 25  # rows: every 0.5 s at the 0.02 s tick


@pytest.mark.parametrize("name", ["straight", "rectangle"])
def test_paper_mission_matches_stored_trajectory(name):
    from mavigc.mission.run import run_direct

    run = run_direct(ROOT / "scenarios" / f"{name}.toml")
    r = run.result
    rows = np.column_stack([r.time, r.data])[::DECIMATE]
    header = ["time"] + r.columns
    path = REF / f"{name}.csv"
    if regenerating():
        REF.mkdir(exist_ok=True)
        np.savetxt(path, rows, delimiter=",", header=",".join(header), comments="",
                   fmt="%.17g")
        return
    stored_header = path.read_text(encoding="utf-8").splitlines()[0].split(",")
    assert stored_header == header, "columns changed: MAV_IGC_REGENERATE=1 and review the diff"
    stored = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    assert stored.shape == rows.shape, (f"{name}: {rows.shape[0]} rows now, "
                                        f"{stored.shape[0]} stored (the mission ends elsewhere)")
    for j, col in enumerate(header):
        scale = float(np.ptp(stored[:, j])) or 1.0
        bad = np.abs(rows[:, j] - stored[:, j]) > 1e-9 * scale + 1e-12
        assert not bad.any(), (f"{name}: {col} differs first at t = "
                               f"{rows[np.argmax(bad), 0]:g} s "
                               f"({rows[np.argmax(bad), j]!r} vs {stored[np.argmax(bad), j]!r})")


_GEN = re.compile(r"(<!-- generated: (?P<name>[\w:]+) [^\n]*-->\n)(?P<body>.*?)"
                  r"(<!-- end generated -->)", re.S)


def test_components_page_is_the_registry():
    """docs/components.md's generated blocks are mission.contract's tables (the registry
    and the roles): MAV_IGC_REGENERATE=1 rewrites them."""
    from mavigc.mission.contract import BLOCKS

    path = ROOT / "docs" / "components.md"
    text = path.read_text(encoding="utf-8")
    blocks = list(_GEN.finditer(text))
    assert {m["name"] for m in blocks} == set(BLOCKS)
    if regenerating():
        for m in reversed(blocks):
            text = text[:m.start("body")] + BLOCKS[m["name"]]() + "\n" + text[m.end("body"):]
        path.write_text(text, encoding="utf-8")
        return
    for m in blocks:
        assert m["body"] == BLOCKS[m["name"]]() + "\n", (
            f"docs/components.md block {m['name']!r} differs; MAV_IGC_REGENERATE=1 rewrites it")
