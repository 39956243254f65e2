"""The [environment] section of a scenario file -> MavEnvironment parameters.

The keys (scenarios/README.md): a mean wind (`wind` = [north, east, down], or
`wind_speed` and `wind_from_deg`), `shear`, MIL-F-8785C turbulence (`turbulence` severity
or `w20`, `sigma`, `scale_length`, `altitude`, `airspeed`, `turbulence_axis_deg`), discrete
`[[environment.gust]]`s and the noise `seed`. Degrees only here, at the edge.
"""

from __future__ import annotations

import math

from mavigc.components.environment.dryden import LOW_ALTITUDE_RANGE
from mavigc.components.environment.params import DEFAULTS as ENVIRONMENT_DEFAULTS
from mavigc.components.environment.params import W20_PRESETS
from mavigc.components.environment.stepper import format_gusts
from mavigc.fmi.noise import MAX_SEED
from mavigc.fmi.tables import Reader, Setter, show

__all__ = ["translate"]

_GUST_KEYS = {"start", "duration", "length", "amplitude", "direction"}


def translate(ctx: Reader, data: dict, put: Setter, context) -> None:
    """The [environment] keys (scenarios/README.md) -> MavEnvironment parameters (`put`);
    the top-level h_ref is the default altitude of the shear and of the turbulence."""
    h_ref = context.h_ref
    if "seed" in data:
        put("seed", ctx.integer(data, "seed", "environment.seed", 0, MAX_SEED), "seed")
    polar = {"wind_speed", "wind_from_deg", "wind_down"} & set(data)
    if "wind" in data and polar:
        raise ctx.err("environment.wind", "give either 'wind' = [north, east, down] or "
                      f"'wind_speed' and 'wind_from_deg', not both (also got {sorted(polar)})")
    mean = None
    if "wind" in data:
        mean = ctx.vector(data, "wind", "environment.wind", 3)
        put("mean_wind_north", mean[0], "wind")
        put("mean_wind_east", mean[1], "wind")
        put("mean_wind_down", mean[2], "wind")
    elif polar:
        speed = ctx.number(data, "wind_speed", "environment.wind_speed", 0.0, nonneg=True)
        if speed > 0 and "wind_from_deg" not in data:
            raise ctx.err("environment.wind_from_deg", "missing (the direction the wind "
                          "blows from, clockwise from north [deg])")
        frm = math.radians(ctx.number(data, "wind_from_deg", "environment.wind_from_deg", 0.0))
        mean = (-speed * math.cos(frm), -speed * math.sin(frm),
                ctx.number(data, "wind_down", "environment.wind_down", 0.0))
        put("mean_wind_north", mean[0], "wind_speed")
        put("mean_wind_east", mean[1], "wind_speed")
        put("mean_wind_down", mean[2], "wind_down")
    if "shear" in data:
        sn, se = ctx.vector(data, "shear", "environment.shear", 2)
        put("shear_north", sn, "shear")
        put("shear_east", se, "shear")
    shear_alt = ctx.number(data, "shear_altitude", "environment.shear_altitude", h_ref)
    put("shear_altitude", shear_alt, "shear_altitude" if "shear_altitude" in data else "/h_ref",
        default="shear_altitude" not in data)
    if "turbulence" in data and "w20" in data:
        raise ctx.err("environment.w20", "give either 'turbulence' (a MIL-F-8785C severity) "
                      "or 'w20', not both")
    if "turbulence" in data:
        level = ctx.string(data, "turbulence", "environment.turbulence")
        if level not in W20_PRESETS:
            raise ctx.err("environment.turbulence", f"expected one of "
                          f"{', '.join(W20_PRESETS)}, got {level!r}")
        put("w20", W20_PRESETS[level], "turbulence")
    if "w20" in data:
        put("w20", ctx.number(data, "w20", "environment.w20", nonneg=True), "w20")
    if "sigma" in data:
        for a, v in zip("uvw", ctx.vector(data, "sigma", "environment.sigma", 3, nonneg=True),
                        strict=True):
            put(f"sigma_{a}", v, "sigma")
    if "scale_length" in data:
        for a, v in zip("uvw", ctx.vector(data, "scale_length", "environment.scale_length", 3,
                                          positive=True), strict=True):
            put(f"scale_{a}", v, "scale_length")
    altitude = ctx.number(data, "altitude", "environment.altitude", h_ref, positive=True)
    alt_key = "altitude" if "altitude" in data else "h_ref"
    turbulent = put.params.get("w20", 0.0) > 0 or any(put.params.get(f"sigma_{a}", -1.0) > 0
                                                  for a in "uvw")
    lo, hi = LOW_ALTITUDE_RANGE
    if turbulent and "scale_length" not in data and "altitude" not in put.given and not (
            lo <= altitude <= hi):
        raise ctx.err(f"environment.{alt_key}" if alt_key == "altitude" else "h_ref",
                      f"the MIL-F-8785C low-altitude turbulence needs an altitude in "
                      f"[{lo:.3f}, {hi:.1f}] m (10 to 1000 ft), got {altitude:g} m")
    put("altitude", altitude, alt_key if alt_key == "altitude" else "/h_ref",
        default=alt_key == "h_ref")
    if "airspeed" in data:
        put("airspeed", ctx.number(data, "airspeed", "environment.airspeed", positive=True),
            "airspeed")
    if "turbulence_axis_deg" in data:
        put("turbulence_axis", math.radians(ctx.number(
            data, "turbulence_axis_deg", "environment.turbulence_axis_deg")),
            "turbulence_axis_deg")
    elif mean is not None and (mean[0] != 0.0 or mean[1] != 0.0):
        put("turbulence_axis", math.atan2(mean[1], mean[0]), "wind", default=True)
    if "gust" in data:
        airspeed = put.params.get("airspeed", ENVIRONMENT_DEFAULTS["airspeed"])
        put("gusts", format_gusts(_gusts(ctx, data["gust"], airspeed)), "gust")


def _gusts(ctx: Reader, gusts, airspeed: float) -> list[tuple[float, ...]]:
    if not isinstance(gusts, list):
        raise ctx.err("environment.gust", "expected [[environment.gust]] tables, got "
                      f"{show(gusts)}")
    out = []
    for i, g in enumerate(gusts):
        key = f"environment.gust[{i}]"
        g = ctx.table(g, key, _GUST_KEYS)
        start = ctx.number(g, "start", f"{key}.start", nonneg=True)
        if ("duration" in g) == ("length" in g):
            raise ctx.err(f"{key}.duration", "give exactly one of 'duration' [s] (the whole "
                          "gust) and 'length' [m] (d_m, the distance to the peak)")
        if "duration" in g:
            duration = ctx.number(g, "duration", f"{key}.duration", positive=True)
        else:
            duration = 2.0 * ctx.number(g, "length", f"{key}.length", positive=True) / airspeed
        amplitude = ctx.number(g, "amplitude", f"{key}.amplitude", nonneg=True)
        if "direction" not in g:
            raise ctx.err(f"{key}.direction", "missing ([north, east, down] of the gust "
                          "velocity; normalised)")
        d = ctx.vector(g, "direction", f"{key}.direction", 3)
        norm = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        if norm == 0.0:
            raise ctx.err(f"{key}.direction", "expected a non-zero vector, got [0, 0, 0]")
        out.append((start, duration, *(amplitude * x / norm for x in d)))
    return out
