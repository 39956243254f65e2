"""Exception classes shared by every mav-igc package.

`InputError` is the base of every "bad input" error: a data file, a scenario, a
command-line value or an FMU parameter that is wrong. The CLI turns it into a
one-line message and exit code 2, never a traceback. Messages name the file,
the key or variable, the value and what was wrong.
"""

__all__ = [
    "FmuBuildError",
    "FmuDefinitionError",
    "FileReadError",
    "FmuStateError",
    "InputError",
    "MavIgcError",
    "OutputPathError",
    "VendoringError",
]


class MavIgcError(Exception):
    """Base of all mav-igc errors."""


class InputError(MavIgcError, ValueError):
    """Bad user input (file, key, value). The CLI exits with code 2."""


class FmuDefinitionError(MavIgcError, TypeError):
    """An FMU class registers a variable wrongly (missing unit, bad causality, ...).

    Raised while the slave class is constructed, i.e. at build time, so a broken
    interface never reaches a modelDescription.
    """


class FmuStateError(MavIgcError):
    """`snapshot()` returned something that is not a JSON-serialisable dict."""


class FmuBuildError(MavIgcError):
    """Building an FMU failed: missing slave class, bad spec, or `fmpy validate` problems."""


class VendoringError(FmuBuildError):
    """A vendored source still imports a bare project package, or uses a forbidden form."""


class OutputPathError(InputError):
    """An output path cannot be used: it is a file, or a folder that is not a result."""


class FileReadError(InputError):
    """A file we were given cannot be read: missing, a folder, not UTF-8, not valid TOML
    or JSON, a name too long (`mavigc.fmi.datafile`)."""
