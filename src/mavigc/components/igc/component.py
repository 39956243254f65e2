"""The IGC controller, described once for the registry (`mavigc.registry`)."""

from mavigc.fmi.unit import ComponentUnit, NativeBuild, Section

COMPONENT = ComponentUnit(
    name="igc", role="controller", package=__package__, slave="IgcControllerSlave",
    uses=("mavigc.components.plant",),  # plant.paper: the paper's numbers
    native=NativeBuild(
        "c/controller_model.c", generate=f"{__package__}.native:sources",
        notes=("The gains are the packaged igc_gain.json and rollhold_gain.json, compiled "
               "in; gain_file and rollhold_gain_file other than '' are refused at "
               "fmi2ExitInitializationMode (use the pythonfmu IgcController for other gain "
               "files).",),
        compiled_in=("gain_file", "rollhold_gain_file")),
    section=Section(keys=("gain_file",), parameters={"gain_file": "gain_file"},
                    translate=f"{__package__}.scenario:translate"),
    margins=f"{__package__}.report:component_margins",
)
