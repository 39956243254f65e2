"""Toy plant for the master tests: x' = u, integrated exactly over each step.

Outputs x [m] (no direct feedthrough: x depends only on past inputs), steps (Integer,
number of doStep calls), t_seen [s] (the currentCommunicationPoint of the last step).
Parameter x0 [m] is visible as the output x during initialization.
"""

from pythonfmu import Fmi2Causality, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from unitslave import UnitSlave


class ToyIntegrator(UnitSlave):
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=0.5)
    UNITS = {"x": "m", "u": "m/s", "x0": "m", "t_seen": "s"}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x = 0.0
        self.x0 = 0.0
        self.u = 0.0
        self.steps = 0
        self.t_seen = -1.0
        self.register_variable(Real("x0", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable,
                                    setter=self._set_x0))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("x", causality=Fmi2Causality.output))
        self.register_variable(Integer("steps", causality=Fmi2Causality.output))
        self.register_variable(Real("t_seen", causality=Fmi2Causality.output))

    def _set_x0(self, value):
        self.x0 = value
        self.x = value

    def do_step(self, current_time, step_size):
        self.x += step_size * self.u
        self.steps += 1
        self.t_seen = current_time
        return True
