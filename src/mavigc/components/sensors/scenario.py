"""The [sensors] section of a scenario file -> MavSensors parameters.

Keys (scenarios/README.md): `seed`, `errors` ("typical": the data file's, or "none"),
`gps_period`, `gps_latency`.
"""

from __future__ import annotations

from mavigc.components.sensors.params import ERROR_PARAMETERS as SENSOR_ERRORS
from mavigc.fmi.noise import MAX_SEED
from mavigc.fmi.tables import Reader, Setter

__all__ = ["translate"]


def translate(ctx: Reader, data: dict, put: Setter, context) -> None:
    """The [sensors] keys (scenarios/README.md) -> MavSensors parameters (`put`)."""
    if "seed" in data:
        put("seed", ctx.integer(data, "seed", "sensors.seed", 0, MAX_SEED), "seed")
    errors = ctx.string(data, "errors", "sensors.errors", "typical")
    if errors not in ("typical", "none"):
        raise ctx.err("sensors.errors", f"expected 'typical' or 'none', got {errors!r}")
    if errors == "none":  # every error 0; explicit [sensors.parameters] still win
        for name in SENSOR_ERRORS:
            put(name, 0.0, "errors", default=True)
    if "gps_period" in data:
        put("gps_period", ctx.number(data, "gps_period", "sensors.gps_period", positive=True),
            "gps_period")
    if "gps_latency" in data:
        put("gps_latency", ctx.number(data, "gps_latency", "sensors.gps_latency",
                                      nonneg=True), "gps_latency")
