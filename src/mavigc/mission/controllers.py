"""Which controller flies: `--controller` specs of `mav-igc compare` and `robustness`.

    SPEC   := [LABEL=]TARGET[:NAME=VALUE[,NAME=VALUE ...]]
    TARGET := a registered controller component ("igc", "baseline") | an FMU file (.fmu)

e.g. ``igc``, ``baseline-l1=baseline:guidance=l1``, ``mine=fmus/MyController.fmu:k_phi=0.4``.
A spec becomes the `[controller]` section every scenario of a comparison flies with
(`Choice.section`): ``{component = ..., parameters = {...}}`` or ``{fmu = ..., ...}``.
A packaged component can fly in process (`runner = "direct"`); an FMU flies through the
FMU master. VALUE: true/false, an integer, a number, else text.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mavigc.fmi.errors import InputError
from mavigc.registry import of_role

__all__ = ["Choice", "ControllerSpecError", "parse_choice", "DEFAULT_CHOICES"]

#: what `mav-igc compare` flies when no --controller is given: the IGC and the baseline
#: with each of its guidance laws (PN: the IGC's guidance, separated control; L1: what
#: conventional guidance and control reach)
DEFAULT_CHOICES = ("igc", "baseline-pn=baseline:guidance=pn", "baseline-l1=baseline:guidance=l1")


class ControllerSpecError(InputError):
    """A --controller spec that names nothing we can fly."""


@dataclass(frozen=True)
class Choice:
    """A controller to fly: its label, the packaged component or FMU, its parameters."""

    label: str
    component: str | None = None  # a registered controller component
    fmu: Path | None = None  # or an FMU file
    parameters: dict[str, Any] = field(default_factory=dict)

    @property
    def direct(self) -> bool:
        """Whether it can fly in process (a packaged component's stepper)."""
        return self.component is not None

    @property
    def section(self) -> dict[str, Any]:
        """The scenario `[controller]` section that flies it."""
        out: dict[str, Any] = ({"component": self.component} if self.component else
                               {"fmu": str(self.fmu)})
        if self.parameters:
            out["parameters"] = dict(self.parameters)
        return out


def _value(text: str) -> Any:
    if text in ("true", "false"):
        return text == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def parse_choice(spec: str, option: str = "--controller") -> Choice:
    """A `Choice` from SPEC (module docstring); ControllerSpecError naming what is wrong."""
    label, eq, rest = spec.partition("=")
    if not eq or ":" in label or "/" in label or label.endswith(".fmu"):
        label, rest = "", spec
    target, _, params = rest.partition(":")
    if re.fullmatch(r"[A-Za-z]:", rest[:2]) and rest[2:3] in ("\\", "/"):  # C:\... paths
        target, _, params = rest[2:].partition(":")
        target = rest[:2] + target
    names = [u.name for u in of_role("controller")]
    parameters: dict[str, Any] = {}
    for item in filter(None, params.split(",")):
        k, eq, v = item.partition("=")
        if not eq or not k.isidentifier():
            raise ControllerSpecError(f"{option} {spec!r}: expected NAME=VALUE after ':', "
                                      f"got {item!r}")
        parameters[k] = _value(v)
    if target in names:
        return Choice(label or _label(target, parameters), component=target,
                      parameters=parameters)
    path = Path(target)
    if target.endswith(".fmu"):
        if not path.is_file():
            raise ControllerSpecError(f"{option} {spec!r}: FMU file {target!r} not found")
        return Choice(label or path.stem, fmu=path.resolve(), parameters=parameters)
    raise ControllerSpecError(f"{option} {spec!r}: {target!r} is neither a controller "
                              f"component ({', '.join(names)}) nor an .fmu file")


def _label(component: str, parameters: dict[str, Any]) -> str:
    return component + "".join(f"-{v}" for v in parameters.values() if isinstance(v, str))
