"""mav-igc plant package."""
