"""Toy sampled controller for the master tests: u = gain * (ref - y).

u is computed at exitInitializationMode from the initial input y and then once per
doStep from the input y at the start of the step (held over the step).
"""

from pythonfmu import Fmi2Causality, Fmi2Variability, Real
from pythonfmu.default_experiment import DefaultExperiment
from unitslave import UnitSlave


class ToyController(UnitSlave):
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=0.5)
    UNITS = {"y": "m", "u": "m/s", "ref": "m", "gain": "1/s"}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 0.0
        self.u = 0.0
        self.ref = 1.0
        self.gain = 1.0
        self.register_variable(Real("ref", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        self.register_variable(Real("gain", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        self.register_variable(Real("y", causality=Fmi2Causality.input))
        self.register_variable(Real("u", causality=Fmi2Causality.output))

    def exit_initialization_mode(self):
        self.u = self.gain * (self.ref - self.y)

    def do_step(self, current_time, step_size):
        self.u = self.gain * (self.ref - self.y)
        return True
