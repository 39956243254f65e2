"""The generated parts of docs/components.md: the components and each role's contract.

Both come from `mavigc.registry` and `mavigc.mission.roles`, so the page says what the
code checks (tests/test_references.py holds the page to them; MAV_IGC_REGENERATE=1
rewrites the blocks).
"""

from __future__ import annotations

from mavigc.mission.roles import ROLES, required_outputs
from mavigc.registry import ROLES as ROLE_LIST
from mavigc.registry import components

__all__ = ["BLOCKS", "components_table", "roles_table", "signals_table"]


def components_table() -> str:
    """One row per registered component: name, role, FMU, builds, scenario keys."""
    rows = ["| component | role | FMU (modelIdentifier) | builds | scenario keys | what it is |",
            "|---|---|---|---|---|---|"]
    for u in components().values():
        decl = u.declaration
        builds = "pythonfmu, native C" if u.native is not None else "pythonfmu"
        default = " (default)" if ROLES[u.role].component == u.name else ""
        keys = ", ".join(f"`{k}`" for k in u.section.keys) or "-"
        what = decl.description.split(":")[0].split(" (")[0]
        rows.append(f"| `{u.name}` | {u.role}{default} | {decl.model_name} | {builds} | "
                    f"{keys} | {what} |")
    return "\n".join(rows)


def roles_table() -> str:
    """One row per role: optional or not, its default component, its step and what a
    component must publish to fill it."""
    rows = ["| role | default component | step | a component in it must publish |",
            "|---|---|---|---|"]
    for r in ROLE_LIST:
        spec = ROLES[r.name]
        need = ", ".join(f"`{n}` [{spec.variables[n].unit or '-'}]"
                         for n in required_outputs(r.name)) or "nothing"
        kind = " (optional)" if r.optional else ""
        rows.append(f"| {r.name}{kind} | `{spec.component}` ({spec.fmu_name}) | "
                    f"{spec.step:g} s | {need} |")
    return "\n".join(rows)


def signals_table() -> str:
    """Every signal the default components publish (what any component may read)."""
    rows = ["| signal | published by | type | unit | what |", "|---|---|---|---|---|"]
    for r in ROLE_LIST:
        decl = components()[ROLES[r.name].component].declaration
        for n in decl.outputs:
            v = decl.var(n)
            rows.append(f"| `{n}` | {r.name} | {v.type} | {v.unit or '-'} | {v.description} |")
    return "\n".join(rows)


#: marker name -> text generator of docs/components.md's generated blocks
BLOCKS = {"components": components_table, "roles": roles_table, "signals": signals_table}
