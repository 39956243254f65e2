"""The conventional separated guidance and control baseline, described once for the registry."""

from mavigc.fmi.unit import ComponentUnit, NativeBuild

COMPONENT = ComponentUnit(
    name="baseline", role="controller", package=__package__,
    slave="BaselineControllerSlave",
    uses=("mavigc.components.plant",),  # plant.paper: the paper's numbers
    margins=f"{__package__}.report:component_margins",
    native=NativeBuild(
        "c/baseline_model.c", generate=f"{__package__}.native:sources", uses=("mavfmu_math.c",),
        notes=("The law parameters are the packaged baseline.toml, compiled in; param_file "
               "other than '' is refused at fmi2ExitInitializationMode (use the pythonfmu "
               "BaselineController for another parameter file). guidance is 'pn' or "
               "'l1', as in the pythonfmu build.",),
        compiled_in=("param_file",)),
)
