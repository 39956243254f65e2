"""The [plant] section of a scenario file: `initial_velocity` -> the MavPlant parameter."""

from __future__ import annotations

from mavigc.fmi.tables import Reader, Setter

__all__ = ["translate"]


def translate(ctx: Reader, data: dict, put: Setter, context) -> None:
    """`initial_velocity` = "air" (init_u, v, w relative to the air mass: the plant adds
    the wind it receives at t = 0; the default) or "ground" (relative to NED) -> the
    plant's air_relative_start."""
    if "initial_velocity" in data:
        v = ctx.string(data, "initial_velocity", "plant.initial_velocity")
        if v not in ("air", "ground"):
            raise ctx.err("plant.initial_velocity", "expected 'air' (init_u, v, w relative "
                          f"to the air mass) or 'ground' (relative to NED), got {v!r}")
        put("air_relative_start", v == "air", "initial_velocity")
