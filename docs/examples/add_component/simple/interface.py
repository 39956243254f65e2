"""SimpleController's interface, declared once (`DECLARATION`): a controller in the
controller role (the three commands the plant reads), reading the plant and supervisor
signals it needs by their names."""

from __future__ import annotations

from mavigc.fmi.component import Declaration, real

__all__ = ["DECLARATION", "TRIM"]

#: the commands at the paper's 8 m/s trim [rad, rad, N] and its pitch angle [rad]
TRIM = {"elevator": -0.2592, "rudder": 0.1255, "thrust": 0.231, "theta": 0.2304}

DECLARATION = Declaration(
    model_name="SimpleController",
    role="controller",
    description="Worked example: PN to the waypoint, bank through the rudder, pitch holds "
                "airspeed, thrust holds altitude",
    step=0.02,
    variable_step=False,  # one law sample per step: a fixed 0.02 s
    variables=(
        real("q", "input", "rad/s", "pitch rate, body axes", 0.0),
        real("theta", "input", "rad", "pitch angle, 3-2-1 Euler", TRIM["theta"]),
        real("h", "input", "m", "altitude", 20.0),
        real("p", "input", "rad/s", "roll rate, body axes", 0.0),
        real("r", "input", "rad/s", "yaw rate, body axes", 0.0),
        real("phi", "input", "rad", "roll angle, 3-2-1 Euler", 0.0),
        real("airspeed", "input", "m/s", "airspeed Va", 8.0),
        real("rho", "input", "rad", "LOS angle relative to the velocity (supervisor)", 0.0),
        real("range", "input", "m", "distance to the waypoint (supervisor)", 100.0),
        real("h_ref", "input", "m", "altitude reference (supervisor)", 20.0),
        real("elevator_cmd", "output", "rad", "elevator servo command", TRIM["elevator"]),
        real("rudder_cmd", "output", "rad", "rudder servo command (+ nose right)",
             TRIM["rudder"]),
        real("thrust_cmd", "output", "N", "thrust command", TRIM["thrust"]),
        real("k_phi", "parameter", "1", "rudder per bank error [rad/rad]", 0.5),
        real("phi_max", "parameter", "rad", "bank limit", 0.349, min=0.0),
    ),
)
