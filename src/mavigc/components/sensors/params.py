"""The Sensors' packaged defaults (`data/sensors.toml`, "typical" errors), in SI."""

from __future__ import annotations

from importlib import resources
from types import MappingProxyType

from mavigc.fmi.datafile import Entry, parse_toml, read_entries

__all__ = ["CHANNELS", "DATA_FILE", "DEFAULTS", "ERROR_PARAMETERS", "PARAMETER_KEYS",
           "load_defaults"]

DATA_FILE = "sensors.toml"

#: the channels measured at every sample (truth input name = channel name): rates,
#: attitudes, barometric altitude, pitot airspeed
CHANNELS = ("p", "q", "r", "phi", "theta", "psi", "h", "airspeed")
_CHANNEL_KEYS = tuple(f"{kind}_{c}" for c in CHANNELS
                      for kind in ("noise", "bias", "bias_sigma", "bias_tau"))
_GPS_KEYS = ("gps_period", "gps_latency", "gps_noise", "gps_bias_sigma", "gps_bias_tau",
             "gps_vel_noise")
#: FMU parameters whose start values the data file holds, in declaration order
PARAMETER_KEYS = ("seed", "sample_period") + _GPS_KEYS + _CHANNEL_KEYS
#: the parameters that make an error (all 0: the truth passes through unchanged, at once);
#: (the latency counts: a delayed fix is not the truth); time constants and periods do not
ERROR_PARAMETERS = ("gps_latency", "gps_noise", "gps_bias_sigma", "gps_vel_noise") + tuple(
    k for k in _CHANNEL_KEYS if not k.startswith("bias_tau"))


def load_defaults() -> dict:
    """Every entry of the packaged data file, SI (`mavigc.fmi.datafile.read_entries`)."""
    # __package__, not a literal: the FMU builder vendors this package under another name
    text = resources.files(__package__).joinpath("data", DATA_FILE).read_text()
    source = f"sensors/data/{DATA_FILE}"
    return read_entries(parse_toml(text, source), source,
                        {k: Entry(text=True) for k in PARAMETER_KEYS})


DEFAULTS = MappingProxyType(load_defaults())
