"""`MavPlantSlave`: the MAV plant as an FMI 2.0 co-simulation FMU (pythonfmu 0.7.0).

The whole FMU: the interface is `plant.interface.DECLARATION`, the behaviour
`plant.stepper.STEPPER` (timing there); `mavigc.fmi.slave.StepperSlave` copies the variables
in and out. No direct feedthrough: during doStep(t, dt) the inputs set before the call are
held; the outputs afterwards are the state at t + dt.
"""

from __future__ import annotations

from mavigc.components.plant.stepper import STEPPER
from mavigc.fmi.slave import StepperSlave

__all__ = ["MavPlantSlave"]


class MavPlantSlave(StepperSlave):
    """Nonlinear 6-DOF 150 mm MAV with servos, actuator limits and a 1 Hz GPS."""

    stepper = STEPPER
