"""The mav-igc components, one folder each (`mavigc.registry` lists them)."""
