"""`MavEnvironmentSlave`: the Environment as an FMI 2.0 co-simulation FMU (pythonfmu 0.7.0).

The whole FMU: the interface is `environment.interface.DECLARATION`, the behaviour
`environment.stepper.STEPPER`; `mavigc.fmi.slave.StepperSlave` copies the variables in and out.
"""

from __future__ import annotations

from mavigc.components.environment.stepper import STEPPER
from mavigc.fmi.slave import StepperSlave

__all__ = ["MavEnvironmentSlave"]


class MavEnvironmentSlave(StepperSlave):
    """Steady wind, shear, Dryden turbulence and gusts with the project's FMU contract."""

    stepper = STEPPER
