"""The Environment's interface, declared once (`DECLARATION`).

The FMU registers its variables from it, the mission layer builds the environment role
from it, the in-process loop takes its names from it, and a test holds README.md's table
to it. Parameter start values come from `data/environment.toml` (their one home, with
units and sources).
"""

from __future__ import annotations

from mavigc.components.environment.params import DEFAULTS
from mavigc.components.plant.paper import INITIAL_ALTITUDE
from mavigc.fmi.component import Declaration, integer, real, string
from mavigc.fmi.noise import MAX_SEED

__all__ = ["DECLARATION"]

_D = DEFAULTS
_DERIVE = "; negative: MIL-F-8785C low altitude"

DECLARATION = Declaration(
    model_name="MavEnvironment",
    role="environment",
    description=("Wind for the MAV: steady wind with linear shear, Dryden turbulence "
                 "(MIL-F-8785C low altitude, exact discretisation, counter-based seeded "
                 "noise) and discrete 1-cosine gusts"),
    step=_D["sample_period"],
    variable_step=True,
    internal_step=_D["sample_period"],  # samples at k * sample_period
    variables=(
        real("h", "input", "m",
             "aircraft altitude above home (h = -down), used by the wind shear only",
             INITIAL_ALTITUDE),
        real("wind_north", "output", "m/s",
             "wind velocity north, relative to NED, expressed in NED (mean + shear + "
             "turbulence + gusts)", 0.0),
        real("wind_east", "output", "m/s",
             "wind velocity east, relative to NED, expressed in NED", 0.0),
        real("wind_down", "output", "m/s",
             "wind velocity down, relative to NED, expressed in NED", 0.0),
        real("u_g", "output", "m/s",
             "turbulence velocity along the turbulence axis (horizontal, azimuth "
             "turbulence_axis)", 0.0),
        real("v_g", "output", "m/s",
             "turbulence velocity horizontal, 90 deg right of the turbulence axis", 0.0),
        real("w_g", "output", "m/s", "turbulence velocity down", 0.0),
        real("p_g", "output", "rad/s",
             "turbulence roll rate (MIL-F-8785C H_p; aircraft axes when flying along the "
             "turbulence axis, wings level); MavPlant has no input for it", 0.0),
        real("q_g", "output", "rad/s",
             "turbulence pitch rate (H_q = -s/V/(1 + 4b/(pi V) s) H_w); not used by "
             "MavPlant", 0.0),
        real("r_g", "output", "rad/s",
             "turbulence yaw rate (H_r = s/V/(1 + 3b/(pi V) s) H_v); not used by MavPlant",
             0.0),
        integer("seed", "parameter",
                "noise seed, 0 .. 2^31 - 1: equal seeds give bit-identical turbulence",
                _D["seed"], min=0, max=MAX_SEED),
        real("sample_period", "parameter", "s",
             "turbulence and gust sample period (samples at k * sample_period)",
             _D["sample_period"], min=0.0),
        real("mean_wind_north", "parameter", "m/s",
             "steady wind north at shear_altitude, relative to NED", _D["mean_wind_north"]),
        real("mean_wind_east", "parameter", "m/s",
             "steady wind east at shear_altitude, relative to NED", _D["mean_wind_east"]),
        real("mean_wind_down", "parameter", "m/s", "steady wind down, relative to NED",
             _D["mean_wind_down"]),
        real("shear_north", "parameter", "1/s",
             "linear shear d wind_north / d h", _D["shear_north"]),
        real("shear_east", "parameter", "1/s", "linear shear d wind_east / d h",
             _D["shear_east"]),
        real("shear_altitude", "parameter", "m",
             "altitude at which the wind is mean_wind_*", _D["shear_altitude"]),
        real("w20", "parameter", "m/s",
             "wind speed at 20 ft (6.1 m) setting the MIL-F-8785C intensities; 0: none",
             _D["w20"], min=0.0),
        real("altitude", "parameter", "m",
             "altitude of the turbulence intensities and scale lengths (10 to 1000 ft)",
             _D["altitude"]),
        real("airspeed", "parameter", "m/s",
             "airspeed V of the frozen-field hypothesis (time = distance / V)",
             _D["airspeed"], min=0.0),
        real("wingspan", "parameter", "m", "wing span b for the angular turbulence",
             _D["wingspan"], min=0.0),
        real("turbulence_axis", "parameter", "rad",
             "azimuth of u_g, clockwise from north (MIL-F-8785C low altitude: along the "
             "mean wind)", _D["turbulence_axis"]),
        real("sigma_u", "parameter", "m/s", "intensity of u_g" + _DERIVE, _D["sigma_u"]),
        real("sigma_v", "parameter", "m/s", "intensity of v_g" + _DERIVE, _D["sigma_v"]),
        real("sigma_w", "parameter", "m/s", "intensity of w_g" + _DERIVE, _D["sigma_w"]),
        real("scale_u", "parameter", "m", "scale length L_u" + _DERIVE, _D["scale_u"]),
        real("scale_v", "parameter", "m", "scale length L_v" + _DERIVE, _D["scale_v"]),
        real("scale_w", "parameter", "m", "scale length L_w" + _DERIVE, _D["scale_w"]),
        string("gusts", "parameter",
               "1-cosine gusts 'start,duration,north,east,down;...' [s, s, m/s x3: the "
               "peak vector]", _D["gusts"]),
        *(real(f"turb_sigma_{a}", "calculatedParameter", "m/s",
               f"intensity of {a}_g in use (explicit or MIL-F-8785C)", 0.0, min=0.0)
          for a in "uvw"),
        *(real(f"turb_scale_{a}", "calculatedParameter", "m",
               f"scale length L_{a} in use (explicit or MIL-F-8785C)", 0.0, min=0.0)
          for a in "uvw"),
        *(real(f"turb_sigma_{a}", "calculatedParameter", "rad/s",
               f"standard deviation of {a}_g (from the forming filter)", 0.0, min=0.0)
          for a in "pqr"),
    ),
)
