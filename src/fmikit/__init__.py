"""mav-igc fmikit package."""
