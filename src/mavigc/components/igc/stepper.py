"""The IgcController as a pure discrete-time stepper (`STEPPER`), no FMI.

The law (`igc.law`) samples on the grid k * 0.02 s. `step(t, dt, x, u, params)`
runs the law from the inputs present at t (zero-order hold of u over the step) at every
sample instant in [t, t + dt) and holds its command until the next one: the state x is the
law's state (`igc.law.LawState`: the held command [elevator rad, rudder rad,
thrust N], the transfer offset, the shaped altitude reference, the last mode, waypoint and
roll reference); the output is the held command. With a Gauss-Seidel
master in the order supervisor -> controller -> plant, the command applied over
[t_k, t_k+1) was computed from the plant outputs at t_k: one sample, no extra delay.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from mavigc.components.igc.gains import SAMPLE_PERIOD, default_gain_path
from mavigc.components.igc.interface import DECLARATION, LAW_OPTIONS, LAW_SWITCHES
from mavigc.components.igc.law import (
    N_STATE,
    check_options,
    check_switches,
    initial,
    load_law_params,
    output,
    step,
)
from mavigc.fmi.component import FileCache, SampleClock, SampledLaw, Stepper, flat_state

__all__ = ["Config", "STEPPER", "configure"]

_Outputs = DECLARATION.Outputs
_new = tuple.__new__  # the Outputs tuple from the law's 3 commands, without _make's check
Config = SampledLaw  # the stepper's params: the law (igc.law.LawParams) and its clock


def configure(values: dict[str, Any]) -> Config:
    """Parameters by FMU variable name -> `Config`; a bad gain file raises an InputError
    naming the file and the problem."""
    files = (str(values["gain_file"]) or str(default_gain_path("igc")),
             str(values["rollhold_gain_file"]) or str(default_gain_path("rollhold")))
    law = _GAIN_FILES.get(files, lambda f: load_law_params(f[0], f[1], SAMPLE_PERIOD))
    options = check_options({name: values[name] for name in LAW_OPTIONS})
    switches = check_switches({name: values[name] for name in LAW_SWITCHES})
    return Config(replace(law, **options, **switches), SampleClock(SAMPLE_PERIOD))


_GAIN_FILES = FileCache()  # validated gain files, read once while unchanged


def _initial(t0: float, u, cfg: Config):
    return initial(cfg.law)


def _output(t: float, x, u, cfg: Config) -> tuple:
    return _new(_Outputs, output(t, x, u, cfg.law))


def _step(t: float, dt: float, x, u, cfg: Config):
    ticks = cfg.clock.ticks(t, dt)
    if len(ticks):
        period, law = cfg.clock.period, cfg.law
        for k in ticks:
            x = step(k * period, x, u, law, period)
    return x, _new(_Outputs, output(t + dt, x, u, cfg.law))


_save, _restore = flat_state(N_STATE, "controller")


STEPPER = Stepper(declaration=DECLARATION, configure=configure, initial=_initial,
                  output=_output, step=_step, save=_save, restore=_restore)
