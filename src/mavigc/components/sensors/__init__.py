"""mav-igc sensors package: GPS, rate, attitude, altitude and airspeed errors (MavSensors)."""
