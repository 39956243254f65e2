"""mav-igc environment package: wind, Dryden turbulence and gusts (the MavEnvironment FMU)."""
