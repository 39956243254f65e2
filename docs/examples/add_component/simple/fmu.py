"""`SimpleControllerSlave`: SimpleController as an FMI 2.0 co-simulation FMU (pythonfmu)."""

from __future__ import annotations

from mavigc.components.simple.stepper import STEPPER
from mavigc.fmi.slave import StepperSlave


class SimpleControllerSlave(StepperSlave):
    """The worked example's controller with the project's FMU contract."""

    stepper = STEPPER
