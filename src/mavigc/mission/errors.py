"""Exception classes of the mission layer (scenario files, roles, runs).

Bad input is an `InputError` subclass: the CLI prints one line and exits with code 2. A
run that started and then failed is not an exception at all: the executors return a
`cosim.result.RunResult` with ``status="failed"`` and the reason.
"""

from __future__ import annotations

from mavigc.fmi.errors import InputError

__all__ = ["ScenarioError", "InterfaceMismatchError", "ParameterRejectedError"]


class ScenarioError(InputError):
    """A scenario file is malformed: unknown, missing or wrong-typed key."""


class InterfaceMismatchError(InputError):
    """An FMU does not provide the interface its role expects.

    ``diff`` holds one line per difference (missing variable, wrong causality, type,
    unit or step size); ``str(exc)`` is a single line that names the FMU and role.
    """

    def __init__(self, message: str, diff: list[str]):
        super().__init__(message)
        self.diff = list(diff)


class ParameterRejectedError(InputError):
    """A component rejected its parameters at initialization (the FMU's message says why)."""
