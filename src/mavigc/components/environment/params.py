"""The Environment's packaged defaults and presets (`data/environment.toml`), in SI."""

from __future__ import annotations

from importlib import resources
from types import MappingProxyType

from mavigc.fmi.datafile import Entry, parse_toml, read_entries

__all__ = ["DATA_FILE", "DEFAULTS", "W20_PRESETS", "PARAMETER_KEYS", "load_defaults"]

DATA_FILE = "environment.toml"

#: FMU parameters whose start values the data file holds, in declaration order
PARAMETER_KEYS = ("seed", "sample_period", "mean_wind_north", "mean_wind_east",
                  "mean_wind_down", "shear_north", "shear_east", "shear_altitude", "w20",
                  "altitude", "airspeed", "wingspan", "turbulence_axis", "sigma_u",
                  "sigma_v", "sigma_w", "scale_u", "scale_v", "scale_w", "gusts")
_PRESET_KEYS = ("w20_light", "w20_moderate", "w20_severe")


def load_defaults() -> dict:
    """Every entry of the packaged data file, SI (`mavigc.fmi.datafile.read_entries`)."""
    # __package__, not a literal: the FMU builder vendors this package under another name
    text = resources.files(__package__).joinpath("data", DATA_FILE).read_text()
    source = f"environment/data/{DATA_FILE}"
    return read_entries(parse_toml(text, source), source,
                        {k: Entry(text=True) for k in PARAMETER_KEYS + _PRESET_KEYS})


_ALL = load_defaults()
#: parameter name -> default (SI)
DEFAULTS = MappingProxyType({k: _ALL[k] for k in PARAMETER_KEYS})
#: MIL-F-8785C turbulence severity -> W20 [m/s] ("none" is calm)
W20_PRESETS = MappingProxyType({"none": 0.0, "light": _ALL["w20_light"],
                                "moderate": _ALL["w20_moderate"],
                                "severe": _ALL["w20_severe"]})
