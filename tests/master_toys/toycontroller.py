"""Toy sampled controller for the master tests: u = gain * (ref - y).

u is computed at exitInitializationMode from the initial input y and then once per
doStep from the input y at the start of the step (held over the step).
"""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.default_experiment import DefaultExperiment


class ToyController(Fmi2Slave):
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

    def to_xml(self, model_options=dict()):  # noqa: B006 - pythonfmu's signature
        root = super().to_xml(model_options)
        for sv in root.iter("ScalarVariable"):
            real = sv.find("Real")
            if real is not None and sv.get("name") in self.UNITS:
                real.set("unit", self.UNITS[sv.get("name")])
        return root
