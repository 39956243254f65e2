"""Numbers the paper publishes about the aircraft that several modules use (one copy).

Units SI and radians; frames as in `plant.state` (body velocity relative to NED, expressed
in FRD body axes; 3-2-1 Euler angles).
"""

from __future__ import annotations

__all__ = ["PAPER_TRIM", "INITIAL_ALTITUDE", "DESIGN_POINT", "PAPER_OPEN_LOOP", "STALL_SPEED",
           "CONTROL_PERIOD", "GPS_PERIOD", "ROLL_HOLD_SWITCH", "ROLL_HOLD_BANK",
           "REACH_RADIUS"]

#: paper, table "Initial conditions used for the non-linear simulation" (straight level
#: flight at 8 m/s): airspeed [m/s], alpha, beta, theta, phi, elevator, rudder [rad],
#: thrust [N], body velocity u, v, w [m/s]
PAPER_TRIM = {"airspeed": 8.0, "alpha": 0.2286, "beta": -0.0532, "theta": 0.2304,
              "phi": -0.0361, "elevator": -0.2592, "rudder": 0.1255, "thrust": 0.231,
              "u": 7.78, "v": -0.43, "w": 1.81}

#: altitude of both missions [m] (paper section V: altitude hold at 20 m)
INITIAL_ALTITUDE = 20.0

#: the paper's linearisation / IGC design point (section IV-A): airspeed [m/s], turn rate
#: [rad/s], climb rate [m/s]
DESIGN_POINT = (8.0, 0.8, 1.0)

#: paper, table "Poles of linear state space model - IGC framework" at DESIGN_POINT:
#: natural frequency wn [rad/s], damping zeta [-], real poles [1/s] (spiral unstable)
PAPER_OPEN_LOOP = {"short_period": {"wn": 35.6, "zeta": 0.285},
                   "phugoid": {"wn": 1.15, "zeta": 0.219},
                   "dutch_roll": {"wn": 43.8, "zeta": 0.337},
                   "roll_subsidence": {"pole": -2.44}, "spiral": {"pole": 1.51}}

#: stall speed [m/s] (paper, table 1): the missions' stall stop condition
STALL_SPEED = 6.0

#: control update period [s] (paper section V: "control input ... updated every 0.02 s",
#: 50 Hz): the controllers' and the supervisor's sample period, every FMU's default step
CONTROL_PERIOD = 0.02

#: GPS fix period [s] (paper section V: 1 Hz GPS)
GPS_PERIOD = 1.0

#: Algorithm I (paper section IV-B, V): roll-hold above |rho| = 20 deg with a constant bank
#: command of 10 deg; a waypoint is reached within r_t = 10 m (the authors' commented-out
#: text of section IV-B: worst-case GPS error 7.5 m -> 10 m) [rad, rad, m]
ROLL_HOLD_SWITCH = 0.3490658503988659  # 20 deg
ROLL_HOLD_BANK = 0.17453292519943295  # 10 deg
REACH_RADIUS = 10.0
