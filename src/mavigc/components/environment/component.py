"""The environment (wind, shear, Dryden turbulence, gusts), described once for the registry."""

from mavigc.fmi.unit import ComponentUnit, Section

COMPONENT = ComponentUnit(
    name="environment", role="environment", package=__package__,
    uses=("mavigc.components.plant",),  # plant.paper: the paper's numbers
    slave="MavEnvironmentSlave",
    section=Section(keys=("seed", "wind", "wind_speed", "wind_from_deg", "wind_down", "shear",
                          "shear_altitude", "turbulence", "w20", "sigma", "scale_length",
                          "altitude", "airspeed", "turbulence_axis_deg", "gust"),
                    translate=f"{__package__}.scenario:translate"),
)
