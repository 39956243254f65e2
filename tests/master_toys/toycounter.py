"""Toy counter for the master tests: counts its doStep calls.

Outputs count (Integer), t_seen [s] (currentCommunicationPoint of the last step),
h_seen [s] (its step size), done (Boolean: count >= limit), parity (Integer,
count % 2, registered after the Boolean so output types interleave).
"""

from pythonfmu import Boolean, Fmi2Causality, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from unitslave import UnitSlave


class ToyCounter(UnitSlave):
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=0.01)
    UNITS = {"t_seen": "s", "h_seen": "s"}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.count = 0
        self.limit = 1000000  # steps; never reached unless a test sets a smaller limit
        self.t_seen = -1.0
        self.h_seen = 0.0
        self.done = False
        self.register_variable(Integer("limit", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        self.register_variable(Integer("count", causality=Fmi2Causality.output))
        self.register_variable(Real("t_seen", causality=Fmi2Causality.output))
        self.register_variable(Real("h_seen", causality=Fmi2Causality.output))
        self.register_variable(Boolean("done", causality=Fmi2Causality.output))
        self.parity = 0  # an Integer after a Boolean: outputs of mixed types interleave
        self.register_variable(Integer("parity", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.count += 1
        self.t_seen = current_time
        self.h_seen = step_size
        self.done = self.count >= self.limit
        self.parity = self.count % 2
        return True
