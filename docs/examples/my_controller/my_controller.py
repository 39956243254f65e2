"""MyController: a controller for mav-igc written with plain pythonfmu (no mav-igc import).

A conventional, separated guidance and control law in a few lines, to show what a
controller must and may declare (docs/components.md):

* outputs: the three commands the plant reads, elevator_cmd [rad], rudder_cmd [rad]
  (positive: nose right) and thrust_cmd [N];
* inputs: any signals the other components publish, by name: here the plant's q, theta,
  h, p, r, phi, airspeed and the supervisor's rho, range and h_ref;
* pythonfmu cannot declare units: the master accepts that with one warning line and
  takes every value in the role's SI units (radians, metres, seconds).

Two pythonfmu details keep `fmpy validate` (which the master runs) content: outputs are
declared with ``initial=Fmi2Initial.exact`` (pythonfmu 0.7 writes no InitialUnknowns), and
an Integer input would need ``variability=Fmi2Variability.discrete``.

The law, sampled every 0.02 s (SI units, radians):

    guidance  a_c   = N Va^2 sin(rho) / max(range, r0)     pure PN to the waypoint
              phi_c = clip(atan(a_c / g), -phi_max, phi_max)
    roll      rudder = rudder_trim + k_phi (phi_c - phi) - k_p p - k_r (r - g/Va sin(phi) cos(theta))
    speed     theta_c = theta_trim + k_va (airspeed - va_ref)  (pitch holds airspeed)
    pitch     elevator = elevator_trim + k_theta (theta - theta_c) + k_q q
    altitude  thrust = thrust_trim + k_h clip(h_ref - h, -dh, dh) + k_i integral(h_ref - h)

Build (from the repository root): pythonfmu build -f docs/examples/my_controller/my_controller.py -d fmus
Fly:                              mav-igc run docs/examples/my_controller/rectangle.toml
"""

import math

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.default_experiment import DefaultExperiment

G = 9.80665  # [m/s^2]
TRIM = {"elevator": -0.2592, "rudder": 0.1255, "thrust": 0.231, "theta": 0.2304}
GAINS = {  # name: (value, unit, what)
    "nav_constant": (3.0, "1", "PN navigation constant N"),
    "r0": (40.0, "m", "range below which PN's gain is held"),
    "phi_max": (0.349, "rad", "bank limit"),
    "k_phi": (0.5, "rad/rad", "rudder per bank error"),
    "k_p": (0.02, "rad/(rad/s)", "rudder per roll rate"),
    "k_r": (0.05, "rad/(rad/s)", "rudder per yaw-rate error (yaw damper)"),
    "va_ref": (8.0, "m/s", "airspeed reference"),
    "k_va": (0.05, "rad/(m/s)", "pitch command per airspeed error"),
    "k_theta": (0.5, "rad/rad", "elevator per pitch error"),
    "k_q": (0.02, "rad/(rad/s)", "elevator per pitch rate"),
    "k_h": (0.02, "N/m", "thrust per altitude error"),
    "k_i": (0.002, "N/(m s)", "thrust per integrated altitude error"),
    "dh": (5.0, "m", "altitude error clip"),
}
INPUTS = ("q", "theta", "h", "p", "r", "phi", "airspeed", "rho", "range", "h_ref")


class MyController(Fmi2Slave):
    author = "the mav-igc developers"
    description = "A separated PN + loop-closure controller for mav-igc, in plain pythonfmu"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=100.0, step_size=0.02)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in INPUTS:
            setattr(self, name, TRIM["theta"] if name == "theta" else 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        self.h, self.airspeed, self.h_ref, self.range = 20.0, 8.0, 20.0, 100.0
        for name, (value, _unit, what) in GAINS.items():
            setattr(self, name, value)
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.tunable,
                                        description=what))
        for name in ("elevator", "rudder", "thrust"):
            setattr(self, f"{name}_cmd", TRIM[name])
            self.register_variable(Real(f"{name}_cmd", causality=Fmi2Causality.output,
                                        initial=Fmi2Initial.exact))
        self.integral = 0.0  # [m s] of the altitude error

    def do_step(self, current_time, step_size):
        va = max(self.airspeed, 1.0)
        a_c = self.nav_constant * va * va * math.sin(self.rho) / max(self.range, self.r0)
        phi_c = max(-self.phi_max, min(self.phi_max, math.atan(a_c / G)))
        r_err = self.r - G / va * math.sin(self.phi) * math.cos(self.theta)
        rudder = TRIM["rudder"] + self.k_phi * (phi_c - self.phi) - self.k_p * self.p \
            - self.k_r * r_err
        theta_c = TRIM["theta"] + self.k_va * (self.airspeed - self.va_ref)
        elevator = TRIM["elevator"] + self.k_theta * (self.theta - theta_c) + self.k_q * self.q
        dh = max(-self.dh, min(self.dh, self.h_ref - self.h))
        self.integral += dh * step_size
        thrust = TRIM["thrust"] + self.k_h * dh + self.k_i * self.integral
        self.elevator_cmd, self.rudder_cmd, self.thrust_cmd = elevator, rudder, thrust
        return True
