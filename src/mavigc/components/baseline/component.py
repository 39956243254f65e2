"""The conventional separated guidance and control baseline, described once for the registry."""

from mavigc.fmi.unit import ComponentUnit

COMPONENT = ComponentUnit(
    name="baseline", role="controller", package=__package__, slave="BaselineControllerSlave",
    margins=f"{__package__}.report:component_margins",
)
