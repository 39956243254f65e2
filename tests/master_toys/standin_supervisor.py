"""Stand-in for the WaypointSupervisor role (master tests only): contract variables and
units; a waypoint is "reached" when the GPS position is within r_t of it (no guidance:
miss_distance, rho and phi_ref stay 0, mode 0). mission_complete after the last one.
"""

import math

from pythonfmu import Boolean, Fmi2Causality, Fmi2Variability, Integer, Real, String
from pythonfmu.default_experiment import DefaultExperiment
from unitslave import UnitSlave


class WaypointSupervisorStandin(UnitSlave):
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=0.02)
    UNITS = {"gps_north": "m", "gps_east": "m", "psi": "rad", "miss_distance": "m", "rho": "rad",
             "range": "m", "phi_ref": "rad", "r_t": "m", "gps_v_north": "m/s", "gps_v_east": "m/s",
             "course": "rad", "h_ref": "m", "h_ref_default": "m"}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in ("gps_north", "gps_east", "psi", "gps_v_north", "gps_v_east"):
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        for name, kind in (("miss_distance", Real), ("rho", Real), ("range", Real),
                           ("mode", Integer), ("phi_ref", Real), ("waypoint_index", Integer),
                           ("mission_complete", Boolean), ("n_reached", Integer),
                           ("n_infeasible", Integer), ("n_missed", Integer),
                           ("last_event", Integer), ("course", Real), ("h_ref", Real)):
            setattr(self, name, False if kind is Boolean else 0)
            self.register_variable(kind(name, causality=Fmi2Causality.output))
        self.waypoints = "100,0"
        self.r_t = 10.0
        self.register_variable(String("waypoints", causality=Fmi2Causality.parameter,
                                      variability=Fmi2Variability.fixed))
        self.register_variable(Real("r_t", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed))
        self.h_ref_default = 20.0
        self.register_variable(Real("h_ref_default", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed))
        self._wps = []

    def exit_initialization_mode(self):
        self._wps = [tuple(float(x) for x in p.split(",")[:2])
                     for p in self.waypoints.split(";")]
        self.h_ref = self.h_ref_default

    def do_step(self, current_time, step_size):
        self.last_event = 0
        if self.waypoint_index < len(self._wps):
            n, e = self._wps[self.waypoint_index]
            self.range = math.hypot(n - self.gps_north, e - self.gps_east)
            if self.range < self.r_t:
                self.n_reached += 1
                self.last_event = 1
                self.waypoint_index += 1
        self.mission_complete = self.waypoint_index >= len(self._wps)
        return True
