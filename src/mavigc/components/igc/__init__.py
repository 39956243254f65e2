"""mav-igc controller package."""
