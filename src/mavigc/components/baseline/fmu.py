"""`BaselineControllerSlave`: the baseline law as an FMI 2.0 co-simulation FMU.

The whole FMU: the interface is `baseline.interface.DECLARATION`, the behaviour
`baseline.stepper.STEPPER` (timing there); `mavigc.fmi.slave.StepperSlave` copies the
variables in and out. Standard library only at run time.
"""

from __future__ import annotations

from mavigc.components.baseline.stepper import STEPPER
from mavigc.fmi.slave import StepperSlave

__all__ = ["BaselineControllerSlave"]


class BaselineControllerSlave(StepperSlave):
    """Conventional separated guidance and control (issue 19) with the project's contract."""

    stepper = STEPPER
