"""Exception classes shared by every mav-igc package.

`InputError` is the base of every "bad input" error: a data file, a scenario, a
command-line value or an FMU parameter that is wrong. The CLI turns it into a
one-line message and exit code 2, never a traceback. Messages name the file,
the key or variable, the value and what was wrong.
"""

__all__ = ["InputError", "MavIgcError"]


class MavIgcError(Exception):
    """Base of all mav-igc errors."""


class InputError(MavIgcError, ValueError):
    """Bad user input (file, key, value). The CLI exits with code 2."""
