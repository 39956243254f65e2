"""The MavPlant, described once for the registry (`mavigc.registry`)."""

from mavigc.fmi.unit import ComponentUnit, NativeBuild, Section

COMPONENT = ComponentUnit(
    name="plant", role="plant", package=__package__, slave="MavPlantSlave",
    data=("data/mav150.toml",),
    fmu_native=(("_native", f"{__package__}.kernel:build_native"),),
    native=NativeBuild(
        "c/plant_model.c", generate=f"{__package__}.native:sources", uses=("mavfmu_toml.c",),
        resources=(("mav150.toml", f"{__package__}.native:default_data_file"),),
        notes=("param_file = '' flies the packaged data (plant/data/mav150.toml, compiled "
               "into the binary; a copy is in resources/ for the reader); any other value is "
               "a TOML data file of the same format, read at fmi2ExitInitializationMode.",)),
    optional_inputs=("wind_north", "wind_east", "wind_down"),
    section=Section(keys=("initial_velocity",),
                    parameters={"air_relative_start": "initial_velocity"},
                    translate=f"{__package__}.scenario:translate"),
)
