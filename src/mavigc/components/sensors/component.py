"""The sensors (GPS, rate gyros, attitude, altimeter, pitot), described once."""

from mavigc.fmi.unit import ComponentUnit, Section

COMPONENT = ComponentUnit(
    name="sensors", role="sensors", package=__package__, slave="MavSensorsSlave",
    uses=("mavigc.components.environment", "mavigc.components.plant"),
    replaces=f"{__package__}.interface:REPLACES",
    section=Section(keys=("seed", "errors", "gps_period", "gps_latency"),
                    translate=f"{__package__}.scenario:translate"),
)
