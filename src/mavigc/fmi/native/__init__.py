"""Native FMI 2.0 co-simulation FMUs of the mav-igc components: C, no Python at run time.

The pythonfmu builds (mavigc.fmi) stay the reference: a native FMU has the same variables,
units, value references, defaults, start values and behaviour, and is built from the same
Declaration (fmi.native.modeldesc) and, wherever the C would restate the Python, from the
Python source itself (fmi.native.cgen, plant.kernel). `mavigc.mission.buildcli.NATIVE` lists
the native FMUs (from the registry); `fmi.native.build.build_native_fmu` builds one
(`mav-igc build --native`).
"""

