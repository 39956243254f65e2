"""Toy component that fails: from t >= fail_time its doStep logs an error and returns
False (pythonfmu turns that into fmi2Discard). Output y [m] = time of the last step.
"""

from pythonfmu import Fmi2Causality, Fmi2Variability, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status
from unitslave import UnitSlave


class ToyFailer(UnitSlave):
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=0.1)
    UNITS = {"y": "m", "fail_time": "s"}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 0.0
        self.fail_time = 0.5
        self.register_variable(Real("fail_time", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        if current_time >= self.fail_time - 1e-12:  # [s]: float tolerance on t_k = k h
            self.log(f"toy failure: rotor fell off at t={current_time:g} s",
                     Fmi2Status.error)
            return False
        self.y = current_time + step_size
        return True
