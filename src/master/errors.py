"""Exception classes of the co-simulation master.

Bad input (a scenario key, a connection, an FMU that does not fit its role) is an
`InputError` subclass: the CLI prints one line and exits with code 2. A run that
started and then failed is not an exception at all: the engine returns a
`RunResult` with ``status="failed"`` and the reason.
"""

from __future__ import annotations

from fmikit.errors import (
    InputError,
    MavIgcError,
    OutputPathError,  # noqa: F401 - re-exported
)

__all__ = [
    "ScenarioError",
    "SystemError_",
    "ConnectionCheckError",
    "InterfaceMismatchError",
    "FmuLoadError",
    "NotImplementedYet",
    "OutputPathError",
    "ParameterRejectedError",
]


class ScenarioError(InputError):
    """A scenario file is malformed: unknown, missing or wrong-typed key."""


class SystemError_(InputError):  # noqa: N801 - avoid shadowing the builtin SystemError
    """The system description is inconsistent (roles, order, step sizes, duration)."""


class ConnectionCheckError(SystemError_):
    """A connection names a missing variable or joins incompatible variables."""


class InterfaceMismatchError(InputError):
    """An FMU does not provide the interface its role expects.

    ``diff`` holds one line per difference (missing variable, wrong causality, type,
    unit or step size); ``str(exc)`` is a single line that names the FMU and role.
    """

    def __init__(self, message: str, diff: list[str]):
        super().__init__(message)
        self.diff = list(diff)


class FmuLoadError(InputError):
    """An FMU file is missing or its modelDescription cannot be read."""


class NotImplementedYet(MavIgcError):
    """A sub-command exists in the CLI but is not implemented yet (exit 1)."""


class ParameterRejectedError(InputError):
    """A component rejected its parameters at initialization (the FMU's message says why)."""
