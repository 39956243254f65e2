"""Exception classes of the co-simulation engine.

Bad input (a system description, a connection, an FMU that cannot be read) is an
`InputError` subclass: the CLI prints one line and exits with code 2. A run that
started and then failed is not an exception at all: the executors return a
`RunResult` with ``status="failed"`` and the reason.
"""

from __future__ import annotations

from mavigc.fmi.errors import InputError

__all__ = ["SystemError_", "ConnectionCheckError", "FmuLoadError"]


class SystemError_(InputError):  # noqa: N801 - avoid shadowing the builtin SystemError
    """The system description is inconsistent (roles, order, step sizes, duration)."""


class ConnectionCheckError(SystemError_):
    """A connection names a missing variable or joins incompatible variables."""


class FmuLoadError(InputError):
    """An FMU file is missing or its modelDescription cannot be read."""
