"""`WaypointSupervisorSlave`: Algorithm I as an FMI 2.0 co-simulation FMU (pythonfmu 0.7.0).

The whole FMU: the interface is `supervisor.interface.DECLARATION`, the behaviour
`supervisor.stepper.STEPPER` (timing there); `mavigc.fmi.slave.StepperSlave` copies the
variables in and out.
"""

from __future__ import annotations

from mavigc.components.supervisor.stepper import STEPPER
from mavigc.fmi.slave import StepperSlave

__all__ = ["WaypointSupervisorSlave"]


class WaypointSupervisorSlave(StepperSlave):
    """Waypoint supervisor (Harikumar et al., Algorithm I) with the project's FMU contract."""

    stepper = STEPPER
