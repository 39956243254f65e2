"""The waypoint supervisor (Algorithm I), described once for the registry."""

from mavigc.fmi.unit import ComponentUnit, NativeBuild, Section

COMPONENT = ComponentUnit(
    name="supervisor", role="supervisor", package=__package__,
    uses=("mavigc.components.plant",),  # plant.paper: the paper's numbers
    slave="WaypointSupervisorSlave",
    native=NativeBuild("c/supervisor_model.c", generate=f"{__package__}.native:sources",
                       uses=("mavfmu_math.c",)),
    section=Section(keys=("waypoints", "r_t"), parameters={"waypoints": "waypoints", "r_t": "r_t",
                                            "h_ref_default": "/h_ref"},
                    translate=f"{__package__}.scenario:translate"),
)
