"""Shared FMI plumbing of mav-igc, shipped (vendored) inside every FMU.

- `mavigc.fmi.base`: `MavFmuBase`, the pythonfmu base class of our FMUs.
- `mavigc.fmi.build`: `build_fmu(spec, out_dir)`, the vendoring FMU builder (host only).
- `mavigc.fmi.buildall`: the registry of our three FMUs and the `build` sub-command.
- `mavigc.fmi.errors`: exception classes shared by every package.

This file imports nothing: the FMUs import only what they use.
"""
