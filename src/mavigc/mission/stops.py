"""The mission's stop conditions: complete, ground contact, stall held."""

from __future__ import annotations

from dataclasses import dataclass

from mavigc.components.plant.paper import STALL_SPEED
from mavigc.cosim.result import Threshold

__all__ = ["StopSpec", "mission_stops", "STOP_SIGNALS"]


@dataclass(frozen=True)
class StopSpec:
    """The scenario's `[stop]` table."""

    stall_speed: float = STALL_SPEED  # [m/s]
    stall_time: float = 2.0  # [s]
    min_altitude: float = 0.0  # [m] ground contact when h <= this
    check_finite: bool = True


def mission_stops(st: StopSpec) -> tuple[Threshold, ...]:
    """The mission's stop conditions: complete, ground contact, stall held."""
    return (Threshold("supervisor.mission_complete", "true", outcome="complete",
                      reason="all waypoints done"),
            Threshold("plant.h", "<=", st.min_altitude, 0.0, "failed",
                      f"ground contact (h <= {st.min_altitude:g} m)"),
            Threshold("plant.airspeed", "<", st.stall_speed, st.stall_time, "failed",
                      f"stall (airspeed < {st.stall_speed:g} m/s for more than "
                      f"{st.stall_time:g} s)"))


#: the signals the stop conditions read ("role.variable"): their roles must publish them
STOP_SIGNALS: tuple[str, ...] = tuple(t.signal for t in mission_stops(StopSpec()))
