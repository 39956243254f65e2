"""`IgcControllerSlave`: the sampled IGC / roll-hold law as an FMI 2.0 co-simulation FMU.

Thin on purpose: inputs are copied into a vector, `controller.law.update` computes the
command, and the held command is copied to the outputs. numpy only at run time (no
cvxpy, no scipy.optimize).

Timing: the law samples on the grid k * sample_period (0.02 s, fixed). doStep(t_k, dt)
computes the command from the inputs present at t_k (set by the master before the call)
and outputs it from then until the next sample (zero-order hold). With the master's
order supervisor -> controller -> plant, the command applied over [t_k, t_k+1) was
computed from the plant outputs at t_k: one sample, no extra delay. A doStep covering
several sample instants uses the same (held) inputs for all of them.

Gain files: `gain_file` = "" uses the packaged resources controller/data/igc_gain.json and
rollhold_gain.json; otherwise the IGC gain file path, with the roll-hold gain taken from
`rollhold_gain_file` ("" = packaged). A file of the wrong shape, with non-finite entries,
or whose F does not stabilise the stored design model fails instantiation (exit of
initialisation) with a message naming the file and the problem.
"""

from __future__ import annotations

from operator import attrgetter

import numpy as np

from controller.gains import SAMPLE_PERIOD
from controller.law import LawInput, LawParams, initial_state, load_law_params, update
from fmikit.base import MavFmuBase, SampleClock
from plant.paper import INITIAL_ALTITUDE

__all__ = ["IgcControllerSlave"]

_INPUTS = (
    ("q", "rad/s", "body pitch rate"),
    ("theta", "rad", "pitch angle (3-2-1 Euler)"),
    ("h", "m", "altitude (h = -down)"),
    ("p", "rad/s", "body roll rate"),
    ("r", "rad/s", "body yaw rate"),
    ("phi", "rad", "roll angle (3-2-1 Euler)"),
    ("miss_distance", "m", "d = r_a sin(rho) from the supervisor; > 0: waypoint to the right"),
    ("phi_ref", "rad", "roll reference in roll-hold mode"),
    ("h_ref", "m", "altitude reference"),
)


#: FMU input variable names in LawInput slot order (LawInput.Q -> "q", ...)
_INPUT_NAMES = tuple(s.name.lower() for s in sorted(LawInput))
_INPUT_VALUES = attrgetter(*_INPUT_NAMES)


class IgcControllerSlave(MavFmuBase):
    """IGC controller (Harikumar et al., SOF H-infinity F_d) with the project's FMU contract."""

    description = ("Integrated guidance and control law U = U_trim + F (Y - Y_trim - R), "
                   "static output feedback H-infinity gain, IGC / roll-hold modes, saturated")
    default_step_size = SAMPLE_PERIOD
    early_outputs = True  # the trim command is readable in initialization mode
    can_handle_variable_step = False

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name, unit, desc in _INPUTS:
            self.add_real(name, "input", unit, desc,
                          start=INITIAL_ALTITUDE if name in ("h", "h_ref") else 0.0)
        self.add_integer("mode", "input", "0 = IGC, 1 = roll-hold (from the supervisor)",
                         start=0)
        self.add_real("elevator_cmd", "output", "rad",
                      "elevator servo command, trim + feedback, saturated [-35, 15] deg")
        self.add_real("rudder_cmd", "output", "rad",
                      "rudder servo command, trim + feedback, saturated [-25, 25] deg")
        self.add_real("thrust_cmd", "output", "N", "thrust command, saturated [0, 0.45] N")
        self.add_real("sample_period", "parameter", "s",
                      "law sample period (fixed 0.02 s; must match the gain file)",
                      variability="fixed", start=SAMPLE_PERIOD)
        self.add_string("gain_file", "parameter",
                        "IGC gain file (JSON, mav-igc-gain/1); '' = built-in resource",
                        variability="fixed", start="")
        self.add_string("rollhold_gain_file", "parameter",
                        "roll-hold gain file; '' = built-in resource",
                        variability="fixed", start="")
        self._params: LawParams | None = None
        self._clock: SampleClock | None = None
        self._x = np.zeros(3)
        self.elevator_cmd = self.rudder_cmd = self.thrust_cmd = 0.0

    # ---------------------------------------------------------------- copy in / out
    def _inputs(self) -> np.ndarray:
        return np.array(_INPUT_VALUES(self), dtype=float)

    def _publish(self) -> None:
        self.elevator_cmd, self.rudder_cmd, self.thrust_cmd = self._x.tolist()

    def _load(self) -> LawParams:
        return load_law_params(str(self.gain_file), str(self.rollhold_gain_file),
                               float(self.sample_period))

    # ---------------------------------------------------------------- hooks
    def exit_initialization(self) -> None:
        self._params = self._load()
        self._clock = SampleClock(float(self.sample_period))
        self._x = initial_state(self._params)
        self._publish()

    def step(self, t: float, dt: float) -> bool:
        ticks = self._clock.ticks(t, dt)
        if len(ticks) == 0:
            return True
        u = self._inputs()
        for k in ticks:
            self._x = update(k * self._clock.period, self._x, u, self._params)
        self._publish()
        return True

    def snapshot(self) -> dict:
        return {"x": [float(v) for v in self._x]}

    def restore(self, state: dict) -> None:
        self._x = np.asarray(state["x"], dtype=float)
        self._publish()
