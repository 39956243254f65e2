"""The [controller] section of a scenario flying the IGC: `gain_file`.

Gain files (`gain_file`, and `rollhold_gain_file` given as a parameter) are resolved
relative to the scenario file once every key is checked (`context.file`).
"""

from __future__ import annotations

from mavigc.fmi.tables import Reader, Setter

__all__ = ["translate"]


def translate(ctx: Reader, data: dict, put: Setter, context) -> None:
    """`gain_file` -> the IGC's gain_file parameter (a path, resolved later)."""
    if "gain_file" in data:
        put("gain_file", ctx.string(data, "gain_file", "controller.gain_file"), "gain_file")
        context.file("gain_file", "controller.gain_file", "gain")
    if isinstance(data.get("parameters", {}).get("rollhold_gain_file"), str):
        context.file("rollhold_gain_file", "controller.parameters.rollhold_gain_file", "gain")
