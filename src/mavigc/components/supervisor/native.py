"""The native WaypointSupervisor: Algorithm I in C (c/supervisor_model.c), its codes and
choices generated from the Python.

Generated (`WaypointSupervisor_gen.c`): the mode and event codes (supervisor.algorithm.Mode,
Event), the choices of on_missed, reach_check, chi_source, feasibility, missed_arming,
feasibility_sin, reach_position and feasibility_target
(supervisor.params, with the tuple text its messages quote), MIN_COURSE_SPEED
(supervisor.algorithm), pi and the sample clock's tolerance. The parameters are the FMU's
own (waypoints, r_t, R_min, ...), parsed and checked in C as supervisor.params does, with
its messages. `check_contract` holds the declaration and the state to what the C reads,
writes and keeps.
"""

from __future__ import annotations

import math

from mavigc.fmi.native.build import NativeContractError
from mavigc.fmi.native.cgen import c_double

__all__ = ["check_contract", "generated_c", "sources"]

MODEL_C = "supervisor_model.c"
INPUTS = ("gps_north", "gps_east", "psi", "gps_v_north", "gps_v_east")
OUTPUTS = ("miss_distance", "rho", "range", "mode", "phi_ref", "waypoint_index",
           "mission_complete", "n_reached", "n_infeasible", "n_missed", "last_event",
           "course", "h_ref", "cross_track", "track_angle_error")
PARAMETERS = ("waypoints", "r_t", "R_min", "phi_r", "rho_switch", "sample_period",
              "on_missed", "reach_check", "missed_samples", "missed_margin", "chi_source",
              "rho_hysteresis", "feasibility", "missed_arming", "h_ref_default",
              "rollhold_extend", "R_rollhold", "airspeed", "rollhold_margin",
              "feasibility_sin", "reach_position", "propagation_max", "feasibility_target",
              "rollhold_tight")
STATE = ("waypoint_index", "mode", "mission_complete", "n_reached", "n_infeasible",
         "n_missed", "last_event", "last_event_time", "range_prev", "range_min",
         "n_increase", "armed", "range_max", "crab", "fix_north", "fix_east", "fix_v_north",
         "fix_v_east", "statuses", "extending", "leg_north", "leg_east", "seen_north",
         "seen_east", "seen_time", "tight")
#: the string parameters' choices as the C has them: (C name, params constant, choices,
#: the choice the C tests for by name)
CHOICES = (("ON_MISSED", "ON_MISSED_CHOICES", ("continue", "advance"), "ADVANCE"),
           ("REACH_CHECK", "REACH_CHECK_CHOICES", ("igc", "any"), "ANY"),
           ("CHI_SOURCE", "CHI_SOURCE_CHOICES", ("course", "heading"), "COURSE"),
           ("FEASIBILITY", "FEASIBILITY_CHOICES", ("igc", "always"), "ALWAYS"),
           ("MISSED_ARMING", "MISSED_ARMING_CHOICES", ("igc", "closing"), "CLOSING"),
           ("FEASIBILITY_SIN", "FEASIBILITY_SIN_CHOICES", ("signed", "abs"), "SIGNED"),
           ("REACH_POSITION", "REACH_POSITION_CHOICES", ("fix", "propagated"), "PROPAGATED"),
           ("FEASIBILITY_TARGET", "FEASIBILITY_TARGET_CHOICES", ("point", "disc"), "DISC"))
#: the C macro of the tested choice of each
_TESTED = {"ON_MISSED": "SUP_ON_MISSED_ADVANCE", "REACH_CHECK": "SUP_REACH_ANY",
           "CHI_SOURCE": "SUP_CHI_COURSE", "FEASIBILITY": "SUP_FEASIBILITY_ALWAYS",
           "MISSED_ARMING": "SUP_ARMING_CLOSING", "FEASIBILITY_SIN": "SUP_FEASIBILITY_SIGNED",
           "REACH_POSITION": "SUP_REACH_PROPAGATED", "FEASIBILITY_TARGET": "SUP_FEASIBILITY_DISC"}


def check_contract() -> None:
    from dataclasses import fields

    from mavigc.components.supervisor import params as sp
    from mavigc.components.supervisor.algorithm import SupervisorState
    from mavigc.components.supervisor.interface import DECLARATION as d

    problems = []
    if d.inputs != INPUTS:
        problems.append(f"inputs {d.inputs} (the C reads {INPUTS})")
    if d.outputs != OUTPUTS:
        problems.append(f"outputs {d.outputs} (the C writes {OUTPUTS})")
    if d.parameters != PARAMETERS:
        problems.append(f"parameters {d.parameters} (the C reads {PARAMETERS})")
    state = tuple(f.name for f in fields(SupervisorState))
    if state != STATE:
        problems.append(f"SupervisorState fields {state} (the C keeps {STATE})")
    for _c, const, choices, _t in CHOICES:
        if getattr(sp, const, None) != choices:
            problems.append(f"supervisor.params.{const} = {getattr(sp, const, None)} (the C "
                            f"has {choices})")
    if (d.var("rollhold_extend").type != "Boolean" or d.var("rollhold_tight").type != "Boolean"
            or d.var("missed_samples").type != "Integer"):
        problems.append("rollhold_extend and rollhold_tight must be Booleans and "
                        "missed_samples an Integer")
    if problems:
        raise NativeContractError("the WaypointSupervisor changed: " + "; ".join(problems)
                                  + f"; update src/mavigc/components/supervisor/c/{MODEL_C} "
                                  "and supervisor/native.py")


def generated_c() -> str:
    from mavigc.components.supervisor.algorithm import MIN_COURSE_SPEED, Event, Mode
    from mavigc.components.supervisor.params import G0
    from mavigc.fmi.component import SampleClock

    check_contract()
    out = ["/* Generated by supervisor.native from supervisor/algorithm.py and",
           "   supervisor/params.py: do not edit. */", "",
           f"#define SUP_PI ({c_double(math.pi)})",
           f"#define SUP_G0 ({c_double(G0)})  /* m/s^2, supervisor.params.G0 (min_turn_radius) */",
           f"#define SUP_CLOCK_RTOL ({c_double(SampleClock(1.0).rel_tol)})",
           f"#define SUP_MIN_COURSE_SPEED ({c_double(MIN_COURSE_SPEED)})  /* m/s */",
           *[f"#define SUP_MODE_{m.name} {int(m)}" for m in Mode],
           *[f"#define SUP_EVENT_{e.name} {int(e)}" for e in Event]]
    for name, const, choices, tested in CHOICES:
        out.append(f"/* supervisor.params.{const} */")
        out.append(f"static const char *const SUP_{name}[{len(choices)}] = {{"
                   + ", ".join(f'"{c}"' for c in choices) + "};")
        out.append(f'#define SUP_{name}_REPR "{choices!r}"')
        (choice,) = [c for c in choices if c.upper() == tested]
        out.append(f'#define {_TESTED[name]} "{choice}"')
    assert [e.name for e in Event] == ["NONE", "REACHED", "INFEASIBLE", "MISSED"]
    assert [m.name for m in Mode] == ["IGC", "ROLL_HOLD"]
    return "\n".join(out) + "\n"


def sources() -> list[tuple[str, str]]:
    return [("WaypointSupervisor_gen.c", generated_c())]
