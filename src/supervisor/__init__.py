"""mav-igc supervisor package."""
