"""Shared FMI plumbing of mav-igc, shipped (vendored) inside every FMU.

- `fmikit.base`: `MavFmuBase`, the pythonfmu base class of our FMUs.
- `fmikit.build`: `build_fmu(spec, out_dir)`, the vendoring FMU builder (host only).
- `fmikit.buildall`: the registry of our three FMUs and the `build` sub-command.
- `fmikit.errors`: exception classes shared by every package.

This file imports nothing: the FMUs import only what they use.
"""
