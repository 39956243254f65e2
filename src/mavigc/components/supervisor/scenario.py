"""The [supervisor] section of a scenario file: the waypoints and the reach radius r_t.

`waypoints` = [[north, east], [north, east, altitude], ...] in metres (NED; an altitude is
the altitude reference while that waypoint is current, above the ground: stop.min_altitude),
`r_t` [m]; the scenario's top-level `h_ref` becomes the supervisor's h_ref_default.
"""

from __future__ import annotations

import math

from mavigc.components.supervisor.params import Waypoint, format_waypoints
from mavigc.fmi.tables import Reader, Setter, show

__all__ = ["read_waypoints", "translate", "waypoints_to_string"]


def translate(ctx: Reader, data: dict, put: Setter, context) -> None:
    """waypoints, r_t and the top-level h_ref -> the supervisor's parameters."""
    put("waypoints", waypoints_to_string(read_waypoints(ctx, data, context.min_altitude)),
        "waypoints")
    if "r_t" in data:
        put("r_t", ctx.number(data, "r_t", "supervisor.r_t", positive=True), "r_t")
    put("h_ref_default", context.h_ref, "/h_ref")


def waypoints_to_string(waypoints) -> str:
    """[(n, e) or (n, e, h), ...] -> "n1,e1;n2,e2,h2" (the `waypoints` parameter),
    repr-exact."""
    return format_waypoints(tuple(Waypoint(*(float(x) for x in wp)) for wp in waypoints))


def read_waypoints(ctx: Reader, data: dict, floor: float) -> tuple[tuple[float, ...], ...]:
    if "waypoints" not in data:
        raise ctx.err("supervisor.waypoints", "missing (a list of [north, east] or "
                      "[north, east, altitude] in metres)")
    wps = data["waypoints"]
    if not isinstance(wps, list):
        raise ctx.err("supervisor.waypoints",
                      f"expected a list of [north, east] pairs, got {show(wps)}")
    if len(wps) < 1:
        raise ctx.err("supervisor.waypoints", "expected at least one waypoint, got none")
    out = []
    for i, wp in enumerate(wps):
        key = f"supervisor.waypoints[{i}]"
        ok = isinstance(wp, list) and len(wp) in (2, 3) and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in wp)
        if not ok:
            bad = wp
            if isinstance(wp, list):
                bad = next((x for x in wp if isinstance(x, bool) or not isinstance(
                    x, (int, float))), wp)
            raise ctx.err(key, f"expected [north, east] or [north, east, altitude] numbers, "
                          f"got {show(bad)}")
        if not all(math.isfinite(x) for x in wp):
            raise ctx.err(key, f"expected finite numbers, got {wp}")
        n, e = float(wp[0]), float(wp[1])
        if out and out[-1][:2] == (n, e):
            raise ctx.err(key, f"duplicate of waypoint {i - 1} ({n:g}, {e:g})")
        if len(wp) == 3 and not float(wp[2]) > floor:
            raise ctx.err(key, f"altitude {float(wp[2]):g} m is at or below the ground "
                               f"(stop.min_altitude = {floor:g} m)")
        out.append((n, e) if len(wp) == 2 else (n, e, float(wp[2])))
    return tuple(out)
