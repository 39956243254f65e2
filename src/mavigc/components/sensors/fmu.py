"""`MavSensorsSlave`: the Sensors as an FMI 2.0 co-simulation FMU (pythonfmu 0.7.0).

The whole FMU: the interface is `sensors.interface.DECLARATION`, the behaviour
`sensors.stepper.STEPPER`; `mavigc.fmi.slave.StepperSlave` copies the variables in and out.
"""

from __future__ import annotations

from mavigc.components.sensors.stepper import STEPPER
from mavigc.fmi.slave import StepperSlave

__all__ = ["MavSensorsSlave"]


class MavSensorsSlave(StepperSlave):
    """GPS, rate, attitude, altitude and airspeed errors with the project's FMU contract."""

    stepper = STEPPER
