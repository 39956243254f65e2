"""GuardToy slave: a fixed-step (0.1 s) discrete gain with one variable of each kind.

Variables: inputs u [rad] (Real), n (Integer), on (Boolean); output y [rad] =
gain * u + offset when `on`, else offset, and count (Integer, steps taken); tunable
parameter gain [1] in [0, 10]; fixed parameter offset [rad], shown in deg, in
[-pi, pi]; String parameter label; constant local c [1]; calculatedParameter twice [1].
"""

import math

from mavigc.fmi.base import MavFmuBase


class GuardToySlave(MavFmuBase):
    """Discrete gain sampled every 0.1 s (canHandleVariableCommunicationStepSize false)."""

    default_step_size = 0.1
    can_handle_variable_step = False
    description = "Toy gain for the FMI-call guard tests"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.add_real("u", "input", "rad", "gain input", start=1.0)
        self.add_integer("n", "input", "integer input (unused)", start=0)
        self.add_boolean("on", "input", "gain on", start=True)
        self.add_real("y", "output", "rad", "gain * u + offset (offset alone when off)",
                      min=-100.0, max=100.0, display_unit="deg")
        self.add_integer("count", "output", "steps taken")
        self.add_real("gain", "parameter", "1", "gain", variability="tunable", start=2.0,
                      min=0.0, max=10.0)
        self.add_real("offset", "parameter", "rad", "output offset", start=0.0,
                      min=-math.pi, max=math.pi, display_unit="deg")
        self.add_string("label", "parameter", "free text", start="toy")
        self.add_real("c", "local", "1", "a constant", variability="constant", start=3.0)
        self.add_real("twice", "calculatedParameter", "1", "2 * gain at initialization")

    def exit_initialization(self):
        self.twice = 2.0 * self.gain
        self.y = self.offset

    def step(self, t, dt):
        self.y = (self.gain * self.u if self.on else 0.0) + self.offset
        self.count += 1
