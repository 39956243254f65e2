"""SimpleController, described once for the registry (`mavigc.registry`)."""

from mavigc.fmi.unit import ComponentUnit

COMPONENT = ComponentUnit(name="simple", role="controller", package=__package__,
                          slave="SimpleControllerSlave", data=())
