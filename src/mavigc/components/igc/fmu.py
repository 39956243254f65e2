"""`IgcControllerSlave`: the sampled IGC / roll-hold law as an FMI 2.0 co-simulation FMU.

The whole FMU: the interface is `igc.interface.DECLARATION`, the behaviour
`igc.stepper.STEPPER` (timing there); `mavigc.fmi.slave.StepperSlave` copies the
variables in and out. numpy only at run time (no cvxpy, no scipy).

Gain files: `gain_file` = "" uses the packaged resources controller/data/igc_gain.json and
rollhold_gain.json; otherwise the IGC gain file path, with the roll-hold gain taken from
`rollhold_gain_file` ("" = packaged). A file of the wrong shape, with non-finite entries,
or whose F does not stabilise the stored design model fails initialisation with a message
naming the file and the problem.
"""

from __future__ import annotations

from mavigc.components.igc.stepper import STEPPER
from mavigc.fmi.slave import StepperSlave

__all__ = ["IgcControllerSlave"]


class IgcControllerSlave(StepperSlave):
    """IGC controller (Harikumar et al., SOF H-infinity F_d) with the project's FMU contract."""

    stepper = STEPPER
