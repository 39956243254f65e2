"""Parameters checked before anything starts, from the components' own declarations.

`check_parameters(scenario, system)` (called by `scenario.build_system`) gives every
component the scenario flies that is one of ours (its stepper, or an FMU whose modelName
is a registered component's) the parameter values the scenario sets, on top of its
declaration's start values, and refuses, with one `ScenarioError` line naming the
scenario file and the key to fix:

* a value outside the declared range (`Var.min` / `Var.max`, inclusive);
* a period that must be a whole number of the component's communication steps
  (`Var.step_multiple`: the plant's `gps_period` off the 0.02 s grid);
* whatever the component's own `configure` refuses (`substep <= 0`, a `reach_check`
  that is not one of its choices, a data or gain file it cannot read): the same function
  its FMU runs at initialisation, so the same message, but before the banner, the FMU
  extraction and the output folder, instead of "component 'plant' rejected its
  parameters: ParameterError: ..." after them.

A component that is not ours (another FMU) is left to its own initialisation.
"""

from __future__ import annotations

import math
import re

from mavigc.cosim.system import NS_PER_S
from mavigc.fmi.errors import InputError

__all__ = ["check_parameters", "scenario_key", "key_of_message"]

_NAMED = re.compile(r"parameter '(\w+)'")


def scenario_key(spec, name: str) -> str:
    """The scenario key that sets parameter `name` of component `spec`."""
    return spec.keys.get(name, f"{spec.role}.parameters.{name}")


def key_of_message(spec, text: str, names=None) -> str | None:
    """The scenario key a component's refusal is about: the parameter it names
    ("parameter 'gps_period' ..."), else the one whose value (a file name) it quotes."""
    named = _NAMED.search(text)
    if named and (names is None or named.group(1) in names):
        return scenario_key(spec, named.group(1))
    for name, value in spec.parameters.items():
        if isinstance(value, str) and len(value) > 3 and value in text:
            return scenario_key(spec, name)
    # "reach_check: must be one of ...": the first parameter named in the text
    hits = [(m.start(), name) for name in (names or spec.parameters)
            for m in [re.search(rf"(?<![\w.]){re.escape(name)}(?![\w.])", text)] if m]
    return scenario_key(spec, min(hits)[1]) if hits else None


def _declaration(component, spec):
    """The declaration of `component` when it is one of ours, else None."""
    if component.stepper is not None:
        return component.stepper.declaration
    from mavigc.registry import of_role

    model = component.interface.model_name if component.interface is not None else None
    for unit in of_role(component.role):
        if unit.model_name == model:
            return unit.declaration
    return None


def check_parameters(scenario, system) -> None:
    """Refuse, naming the key, a parameter value the component would refuse (module doc)."""
    from mavigc.mission.errors import ScenarioError
    from mavigc.registry import of_role

    for c in system.components:
        spec = scenario.component(c.role)
        decl = _declaration(c, spec)
        if decl is None:
            continue
        values = decl.start_values()
        values.update({k: v for k, v in c.parameters.items() if k in values})
        step = c.step_ns / NS_PER_S
        for name in decl.parameters:
            why = _declared(decl.var(name), values[name], step, c.role)
            if why:
                raise ScenarioError(f"{scenario.path}: key '{scenario_key(spec, name)}': {why}")
        stepper = c.stepper
        if stepper is None:
            stepper = next((u.stepper for u in of_role(c.role)
                            if u.model_name == decl.model_name), None)
        if stepper is None:
            continue
        try:
            stepper.configure({n: values[n] for n in decl.parameters})
        except InputError as exc:
            text = str(exc)
            key = key_of_message(spec, text, decl.parameters)
            where = f"key '{key}'" if key else f"[{c.role}]"
            raise ScenarioError(f"{scenario.path}: {where}: {text}") from None


def _declared(var, value, step: float, role: str) -> str | None:
    """What is wrong with `value` against the declaration `var` (None: nothing)."""
    if var.type not in ("Real", "Integer") or isinstance(value, bool) or not isinstance(
            value, int | float):
        return None
    if var.min is not None and value < var.min:
        return f"{var.name} = {value!r} is below its least value {var.min!r} ({var.description})"
    if var.max is not None and value > var.max:
        return f"{var.name} = {value!r} is above its greatest value {var.max!r} " \
            f"({var.description})"
    if var.step_multiple and math.isfinite(value) and value > 0:
        n = value / step
        if abs(n - round(n)) > 1e-9 * max(1.0, n) or round(n) < 1:
            return (f"{var.name} = {value!r} s is not a whole number of the {role}'s "
                    f"{step:g} s communication steps (its instants would fall between "
                    f"steps); e.g. {max(1, round(n)) * step:g} s")
    return None
