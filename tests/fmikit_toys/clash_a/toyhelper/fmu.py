"""Slave reporting `toyhelper.constants.GAIN`; identical in clash_a and clash_b."""

from mavigc.fmi.base import MavFmuBase
from toyhelper.constants import GAIN


class ToyHelperSlave(MavFmuBase):
    """Outputs y = GAIN * u; which GAIN it sees proves which module it imported."""

    default_step_size = 0.1

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.add_real("u", "input", "1", "input", start=1.0)
        self.add_real("y", "output", "1", "GAIN * u")

    def step(self, t, dt):
        self.y = GAIN * self.u
