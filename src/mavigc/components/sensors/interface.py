"""The Sensors' interface, declared once (`DECLARATION`).

The FMU registers its variables from it, the mission layer builds the sensors role from
it, the in-process loop takes its names from it, and a test holds README.md's table to
it. Parameter start values come from `data/sensors.toml` (their one home, with units and
sources): the "typical" errors of a small-UAV sensor set.
"""

from __future__ import annotations

from math import pi

from mavigc.components.plant.paper import INITIAL_ALTITUDE
from mavigc.components.sensors.params import CHANNELS, DEFAULTS
from mavigc.fmi.component import Declaration, integer, real
from mavigc.fmi.noise import MAX_SEED

__all__ = ["DECLARATION", "REPLACES", "TRUTH", "UNITS"]

_D = DEFAULTS

#: truth inputs (MavPlant outputs of the same names): name -> (unit, description)
TRUTH = {
    "north": ("m", "true position north of home, NED"),
    "east": ("m", "true position east of home, NED"),
    "h": ("m", "true altitude above home (h = -down)"),
    "u": ("m/s", "true body-x velocity relative to NED, body axes"),
    "v": ("m/s", "true body-y velocity relative to NED, body axes"),
    "w": ("m/s", "true body-z velocity relative to NED, body axes"),
    "p": ("rad/s", "true roll rate, body axes"),
    "q": ("rad/s", "true pitch rate, body axes"),
    "r": ("rad/s", "true yaw rate, body axes"),
    "phi": ("rad", "true roll angle, 3-2-1 Euler"),
    "theta": ("rad", "true pitch angle, 3-2-1 Euler"),
    "psi": ("rad", "true heading, 3-2-1 Euler, clockwise from north"),
    "airspeed": ("m/s", "true airspeed Va, relative to the air mass"),
}
#: channel -> unit of its value
UNITS = {c: TRUTH[c][0] for c in CHANNELS}
_WHAT = {"p": "roll rate", "q": "pitch rate", "r": "yaw rate", "phi": "roll angle",
         "theta": "pitch angle", "psi": "heading", "h": "altitude", "airspeed": "airspeed"}


def _channel_parameters(c: str):
    unit = UNITS[c]
    return (
        real(f"noise_{c}", "parameter", unit, f"{_WHAT[c]}: white noise sigma", _D[f"noise_{c}"],
             min=0.0),
        real(f"bias_{c}", "parameter", unit, f"{_WHAT[c]}: constant bias", _D[f"bias_{c}"]),
        real(f"bias_sigma_{c}", "parameter", unit,
             f"{_WHAT[c]}: Gauss-Markov bias, stationary sigma", _D[f"bias_sigma_{c}"],
             min=0.0),
        real(f"bias_tau_{c}", "parameter", "s",
             f"{_WHAT[c]}: Gauss-Markov bias time constant", _D[f"bias_tau_{c}"], min=0.0),
    )


DECLARATION = Declaration(
    model_name="MavSensors",
    role="sensors",
    description=("Sensor errors between the MAV's truth and its guidance and control: GPS "
                 "fixes with white noise, Gauss-Markov bias and latency, held between fixes; "
                 "noise and biases on rates, attitudes, altitude and airspeed (counter-based "
                 "seeded noise; zero errors pass the truth through unchanged)"),
    step=_D["sample_period"],
    variable_step=True,
    internal_step=_D["sample_period"],  # samples at k * sample_period
    variables=(
        *(real(name, "input", unit, desc, INITIAL_ALTITUDE if name == "h" else 0.0)
          for name, (unit, desc) in TRUTH.items()),
        real("gps_north", "output", "m",
             "GPS position north, NED (fix held until the next one is published)", 0.0),
        real("gps_east", "output", "m", "GPS position east, NED (held)", 0.0),
        real("gps_v_north", "output", "m/s",
             "GPS ground velocity north, relative to NED, expressed in NED (held)", 0.0),
        real("gps_v_east", "output", "m/s",
             "GPS ground velocity east, relative to NED, expressed in NED (held)", 0.0),
        real("gps_course", "output", "rad",
             "GPS course over ground atan2(gps_v_east, gps_v_north), clockwise from north "
             "(held; meaningless at low ground speed)", 0.0, min=-pi, max=pi),
        integer("gps_fixes", "output",
                "number of GPS fixes published so far (the initial fix counts one)", 1,
                min=1),
        *(real(f"{c}_meas", "output", UNITS[c], f"measured {_WHAT[c]} (truth + errors)", 0.0)
          for c in CHANNELS),
        integer("seed", "parameter",
                "noise seed, 0 .. 2^31 - 1: equal seeds give bit-identical errors", _D["seed"],
                min=0, max=MAX_SEED),
        real("sample_period", "parameter", "s",
             "sample period of the rate, attitude, altitude and airspeed channels",
             _D["sample_period"], min=0.0),
        real("gps_period", "parameter", "s",
             "GPS fix period (a multiple of sample_period)", _D["gps_period"], min=0.0),
        real("gps_latency", "parameter", "s",
             "GPS latency: a fix is published at the first sample at or after its time "
             "plus this", _D["gps_latency"], min=0.0),
        real("gps_noise", "parameter", "m", "GPS position white noise sigma, per axis",
             _D["gps_noise"], min=0.0),
        real("gps_bias_sigma", "parameter", "m",
             "GPS position Gauss-Markov bias, stationary sigma per axis", _D["gps_bias_sigma"],
             min=0.0),
        real("gps_bias_tau", "parameter", "s", "GPS position Gauss-Markov time constant",
             _D["gps_bias_tau"], min=0.0),
        real("gps_vel_noise", "parameter", "m/s", "GPS velocity white noise sigma, per axis",
             _D["gps_vel_noise"], min=0.0),
        *(v for c in CHANNELS for v in _channel_parameters(c)),
        real("gps_latency_used", "calculatedParameter", "s",
             "latency in effect: gps_latency rounded up to the sample grid", 0.0, min=0.0),
    ),
)

#: plant output -> the output of this component that the flight software (supervisor,
#: controller) reads instead when the sensors are in the loop: the GPS, and each channel
REPLACES = {**{g: g for g in ("gps_north", "gps_east", "gps_v_north", "gps_v_east")},
            **{c: f"{c}_meas" for c in CHANNELS}}
