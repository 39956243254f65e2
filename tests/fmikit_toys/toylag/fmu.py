"""ToyLag slave: first-order lag with internal state, a counter and fault injection.

Variables: input u [m]; outputs y [m], count (Integer, steps taken); parameters tau [s]
(default read from data/lag.toml), fail_at [s] (raise inside step once t >= fail_at,
negative = never), fail_init (Boolean, raise in exit_initialization), substep [s].
"""

import tomllib
from pathlib import Path

from mavigc.fmi.base import MavFmuBase, SampleClock
from toylag.model import lag_step

_DATA = Path(__file__).parent / "data" / "lag.toml"


class ToyLagSlave(MavFmuBase):
    """First-order lag integrated on an internal fixed substep grid."""

    default_step_size = 0.1
    description = "Toy first-order lag for mavigc.fmi tests"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        tau = tomllib.loads(_DATA.read_text())["tau"]
        self.add_real("u", "input", "m", "lag input", start=1.0)
        self.add_real("y", "output", "m", "lag output (state at the end of the step)")
        self.add_integer("count", "output", "number of internal substeps taken")
        self.add_real("tau", "parameter", "s", "time constant", start=tau)
        self.add_real("substep", "parameter", "s", "internal integration substep", start=0.05)
        self.add_real("fail_at", "parameter", "s", "raise in step once t >= fail_at (<0: never)",
                      start=-1.0)
        self.add_boolean("fail_init", "parameter", "raise in exit_initialization", start=False)
        self._x = 0.0  # m, lag state (not a registered variable)
        self._clock = None

    def exit_initialization(self):
        if self.fail_init:
            raise ValueError(f"fail_init requested (tau={self.tau} s)")
        self._clock = SampleClock(self.substep)

    def step(self, t, dt):
        if 0.0 <= self.fail_at <= t:
            raise ZeroDivisionError(f"injected fault at t={t} s (100% sure)")
        for _ in self._clock.ticks(t, dt):
            self._x = lag_step(self._x, self.u, self.tau, self.substep)
            self.count += 1
        self.y = self._x

    def snapshot(self):
        return {"x": self._x}

    def restore(self, state):
        self._x = state["x"]
