"""Stand-in for the IgcController role (master tests and plumbing runs only).

Same variables, causalities, types and units as the contract in docs/develop.md, but
the law is open loop: it holds the paper's trim commands (elevator -0.2592 rad,
rudder 0.1255 rad, thrust 0.231 N; paper table of initial conditions).
"""

from pythonfmu import Fmi2Causality, Fmi2Variability, Integer, Real, String
from pythonfmu.default_experiment import DefaultExperiment
from unitslave import UnitSlave


class IgcControllerStandin(UnitSlave):
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=0.02)
    UNITS = {"q": "rad/s", "p": "rad/s", "r": "rad/s", "theta": "rad", "phi": "rad",
             "h": "m", "miss_distance": "m", "phi_ref": "rad", "h_ref": "m", "range": "m",
             "airspeed": "m/s",
             "elevator_cmd": "rad", "rudder_cmd": "rad", "thrust_cmd": "N",
             "sample_period": "s"}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in ("q", "theta", "h", "p", "r", "phi", "miss_distance", "phi_ref", "h_ref",
                     "range", "airspeed"):
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        self.mode = 0
        self.register_variable(Integer("mode", causality=Fmi2Causality.input))
        self.waypoint_index = 0
        self.register_variable(Integer("waypoint_index", causality=Fmi2Causality.input))
        self.elevator_cmd, self.rudder_cmd, self.thrust_cmd = -0.2592, 0.1255, 0.231
        for name in ("elevator_cmd", "rudder_cmd", "thrust_cmd"):
            self.register_variable(Real(name, causality=Fmi2Causality.output))
        self.sample_period = 0.02
        self.register_variable(Real("sample_period", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed))
        self.gain_file = ""
        self.register_variable(String("gain_file", causality=Fmi2Causality.parameter,
                                      variability=Fmi2Variability.fixed))

    def do_step(self, current_time, step_size):
        return True
