"""`WaypointSupervisorSlave`: Algorithm I as an FMI 2.0 co-simulation FMU (pythonfmu 0.7.0).

Thin on purpose: inputs are copied into `SupervisorInputs`, `supervisor.algorithm.update`
and `output` are called, and the result is copied into the output variables. All logic,
frames and sign conventions live in `supervisor.algorithm` (see `supervisor/README.md`).

Timing: the supervisor samples on the grid k * sample_period (default 0.02 s). In a doStep
from t to t + dt, every sample instant in [t, t + dt) runs `update` with the inputs set
before the step (zero-order hold), then the outputs are recomputed. So after
doStep(t_k) the outputs are the decision made from the inputs at t_k, which the master's
Gauss-Seidel order (supervisor, controller, plant) hands to the controller at t_k.
"""

from __future__ import annotations

import math

from fmikit.base import MavFmuBase, SampleClock
from supervisor.algorithm import (
    SupervisorInputs,
    SupervisorOutputs,
    SupervisorState,
    initial_state,
    output,
    update,
)
from supervisor.params import DEFAULT_WAYPOINTS, SupervisorParams, parse_waypoints

__all__ = ["WaypointSupervisorSlave"]

_DEFAULTS = SupervisorParams(waypoints=DEFAULT_WAYPOINTS)
_OUTPUT_NAMES = SupervisorOutputs._fields


def _encode(value):
    """Non-finite floats as strings, so the snapshot is strict JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    return value


def _decode(value):
    return float(value) if isinstance(value, str) else value


class WaypointSupervisorSlave(MavFmuBase):
    """Waypoint supervisor (Harikumar et al., Algorithm I) with the project's FMU contract."""

    description = ("Waypoint supervisor, Algorithm I of Harikumar et al.: guidance geometry "
                   "(rho, range, miss distance), roll-hold/IGC mode, waypoint switching")
    default_step_size = _DEFAULTS.sample_period  # s
    early_outputs = True  # initial outputs readable in initialization mode
    can_handle_variable_step = True

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        d = _DEFAULTS
        # inputs
        self.add_real("gps_north", "input", "m", "GPS north position, NED, held between fixes",
                      start=0.0)
        self.add_real("gps_east", "input", "m", "GPS east position, NED, held between fixes",
                      start=0.0)
        self.add_real("psi", "input", "rad",
                      "heading clockwise from north; used as course chi (small beta)",
                      start=0.0)
        # outputs
        self.add_real("miss_distance", "output", "m",
                      "d = r_a sin(rho), eq. (Glawd); > 0: waypoint to the right")
        self.add_real("rho", "output", "rad",
                      "LOS angle relative to the velocity, eq. (rho1), (-pi, pi]; > 0: right")
        self.add_real("range", "output", "m", "r_a, distance to the current waypoint, eq. (ra1)")
        self.add_integer("mode", "output", "0 = IGC, 1 = roll-hold (|rho| > rho_switch)")
        self.add_real("phi_ref", "output", "rad",
                      "roll reference: sgn(rho) phi_r in roll-hold, 0 in IGC / after the end")
        self.add_integer("waypoint_index", "output", "current waypoint, 0-based")
        self.add_boolean("mission_complete", "output", "all waypoints reached or skipped")
        self.add_integer("n_reached", "output", "number of waypoints reached (r_a < r_t)")
        self.add_integer("n_infeasible", "output",
                         "number of waypoints skipped as infeasible, eq. (rcons4)")
        self.add_integer("n_missed", "output", "number of missed-waypoint events (fly-by)")
        self.add_integer("last_event", "output",
                         "most recent event: 0 none, 1 reached, 2 infeasible, 3 missed")
        # parameters
        self.add_string("waypoints", "parameter", "waypoints 'n1,e1;n2,e2;...' [m], NED",
                        start=DEFAULT_WAYPOINTS)
        self.add_real("r_t", "parameter", "m", "reach threshold on r_a", start=d.r_t)
        self.add_real("R_min", "parameter", "m",
                      "minimum turn radius for the feasibility test, eq. (rcons4)",
                      start=d.R_min)
        self.add_real("phi_r", "parameter", "rad", "roll-hold bank magnitude", start=d.phi_r)
        self.add_real("rho_switch", "parameter", "rad",
                      "|rho| above which roll-hold is used (paper: 20 deg)", start=d.rho_switch)
        self.add_real("sample_period", "parameter", "s", "supervisor sample period",
                      start=d.sample_period)
        self.add_string("on_missed", "parameter",
                        "after a missed waypoint: 'continue' (paper) or 'advance'",
                        start=d.on_missed)
        self.add_string("reach_check", "parameter",
                        "test r_a < r_t in 'igc' mode only (paper) or in 'any' mode",
                        start=d.reach_check)
        self.add_integer("missed_samples", "parameter",
                         "consecutive r_a increases after its minimum that declare a miss",
                         start=d.missed_samples)
        self.add_real("missed_margin", "parameter", "m",
                      "r_a must exceed its minimum by this much to declare a miss",
                      start=d.missed_margin)
        self._t0 = 0.0
        self._params: SupervisorParams | None = None
        self._clock: SampleClock | None = None
        self._state = SupervisorState()

    # ---------------------------------------------------------------- copy in / out
    def _inputs(self) -> SupervisorInputs:
        return SupervisorInputs(gps_north=float(self.gps_north),
                                gps_east=float(self.gps_east), psi=float(self.psi))

    def _publish(self, t: float, u: SupervisorInputs | None = None) -> None:
        y = output(t, self._state, self._inputs() if u is None else u, self._params)
        for name, value in zip(_OUTPUT_NAMES, y, strict=True):
            setattr(self, name, value)

    def _build_params(self) -> SupervisorParams:
        """Parameters from the FMU variables; bad values raise an InputError naming them."""
        return SupervisorParams(
            waypoints=parse_waypoints(str(self.waypoints), source="parameter 'waypoints'"),
            r_t=float(self.r_t), R_min=float(self.R_min), phi_r=float(self.phi_r),
            rho_switch=float(self.rho_switch), on_missed=str(self.on_missed),
            reach_check=str(self.reach_check), missed_samples=int(self.missed_samples),
            missed_margin=float(self.missed_margin), sample_period=float(self.sample_period))

    # ---------------------------------------------------------------- hooks
    def setup(self, t0: float) -> None:
        self._t0 = float(t0)

    def _configure(self) -> None:
        """Parameters (from the FMU variables) and the sample clock they define."""
        self._params = self._build_params()
        self._clock = SampleClock(self._params.sample_period)

    def exit_initialization(self) -> None:
        self._configure()
        self._state = initial_state(self._params, self._inputs())
        self._publish(self._t0)

    def step(self, t: float, dt: float) -> bool:
        ticks = self._clock.ticks(t, dt)
        if len(ticks) == 0:
            return True  # no sample instant in [t, t + dt): outputs hold
        u = self._inputs()
        for k in ticks:
            self._state = update(k * self._clock.period, self._state, u, self._params)
        self._publish(t, u)
        return True

    def snapshot(self) -> dict:
        return {"state": {k: _encode(v) for k, v in self._state.to_dict().items()},
                "t0": self._t0}

    def restore(self, state: dict) -> None:
        self._t0 = float(state["t0"])
        self._configure()
        self._state = SupervisorState.from_dict(
            {k: _decode(v) for k, v in state["state"].items()})
