"""mav-igc master package."""
