"""Stand-in for the MavPlant role (master tests only): contract variables and units,
but a kinematic point mass flying at constant airspeed Va = 8 m/s on heading psi, with
the turn rate psi' = 2 * (rudder_cmd - 0.1255 rad) [rad/s] (an arbitrary toy law) and
the GPS equal to the true position every step. Altitude, attitude and servo outputs
hold the paper's trim values; thrust echoes thrust_cmd.
"""

import math

from pythonfmu import Fmi2Causality, Fmi2Variability, Real
from pythonfmu.default_experiment import DefaultExperiment
from unitslave import UnitSlave

TRIM = {"u": 7.78, "v": -0.43, "w": 1.81, "p": 0.0, "q": 0.0, "r": 0.0, "phi": -0.0361,
        "theta": 0.2304, "psi": 0.0, "north": 0.0, "east": 0.0, "h": 20.0,
        "elevator": -0.2592, "rudder": 0.1255}
UNITS = {"u": "m/s", "v": "m/s", "w": "m/s", "p": "rad/s", "q": "rad/s", "r": "rad/s",
         "phi": "rad", "theta": "rad", "psi": "rad", "north": "m", "east": "m", "h": "m",
         "elevator": "rad", "rudder": "rad", "airspeed": "m/s", "alpha": "rad", "beta": "rad",
         "thrust": "N", "gps_north": "m", "gps_east": "m", "gps_v_north": "m/s",
         "gps_v_east": "m/s", "sat_time_elevator": "s",
         "sat_time_rudder": "s", "sat_time_thrust": "s", "elevator_cmd": "rad",
         "rudder_cmd": "rad", "thrust_cmd": "N", "wind_north": "m/s", "wind_east": "m/s",
         "wind_down": "m/s"}


class MavPlantStandin(UnitSlave):
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=0.02)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in ("elevator_cmd", "rudder_cmd", "thrust_cmd", "wind_north", "wind_east",
                     "wind_down"):
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        outs = list(TRIM) + ["airspeed", "alpha", "beta", "thrust", "gps_north", "gps_east",
                             "gps_v_north", "gps_v_east", "sat_time_elevator",
                             "sat_time_rudder", "sat_time_thrust"]
        for name in outs:
            setattr(self, name, TRIM.get(name, 0.0))
            self.register_variable(Real(name, causality=Fmi2Causality.output))
        self.airspeed = 8.0
        for key in TRIM:
            setattr(self, "init_" + key, TRIM[key])
            self.register_variable(Real("init_" + key, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))

    def exit_initialization_mode(self):
        for key in TRIM:
            setattr(self, key, getattr(self, "init_" + key))
        self.gps_north, self.gps_east = self.north, self.east

    def do_step(self, current_time, step_size):
        self.psi += 2.0 * (self.rudder_cmd - 0.1255) * step_size
        self.north += self.airspeed * math.cos(self.psi) * step_size
        self.east += self.airspeed * math.sin(self.psi) * step_size
        self.gps_north, self.gps_east = self.north, self.east
        self.gps_v_north = self.airspeed * math.cos(self.psi)
        self.gps_v_east = self.airspeed * math.sin(self.psi)
        self.thrust = self.thrust_cmd
        return True

    def unit(self, name):
        return UNITS.get(name[5:] if name.startswith("init_") else name)  # init_x: x's unit
