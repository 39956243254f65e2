"""The BaselineController as a pure discrete-time stepper (`STEPPER`), no FMI.

The law (`baseline.law`) samples on the grid k * 0.02 s, as the IGC does. `step(t, dt, x,
u, cfg)` runs the law from the inputs present at t (zero-order hold of u over the step) at
every sample instant in [t, t + dt) and holds its command until the next one: the state x
is the law's (`baseline.law.LawState`), the output the held command. With a Gauss-Seidel
master in the order supervisor -> controller -> plant, the command applied over
[t_k, t_k+1) was computed from the plant outputs at t_k: one sample, no extra delay.
"""

from __future__ import annotations

from typing import Any

from mavigc.components.baseline.interface import DECLARATION, SAMPLE_PERIOD
from mavigc.components.baseline.law import N_STATE, initial, make_law, output, step
from mavigc.components.baseline.params import GUIDANCE_CHOICES, BaselineParamError, load_params
from mavigc.fmi.component import FileCache, SampleClock, SampledLaw, Stepper, flat_state

__all__ = ["Config", "STEPPER", "configure"]

_Outputs = DECLARATION.Outputs
_new = tuple.__new__  # the Outputs tuple from the law's 3 commands, without _make's check
Config = SampledLaw  # the stepper's params: the law (baseline.law.Law) and its clock


_FILES = FileCache()  # validated parameter files, read once while unchanged


def configure(values: dict[str, Any]) -> Config:
    """Parameters by FMU variable name -> `Config`; a bad file or guidance raises an
    InputError naming it (`BaselineParamError`)."""
    guidance = str(values["guidance"])
    if guidance not in GUIDANCE_CHOICES:
        raise BaselineParamError(f"parameter 'guidance' must be one of {GUIDANCE_CHOICES}, "
                                 f"got {guidance!r}")
    path = str(values["param_file"])
    params = _FILES.get(path, lambda f: load_params(f or None)) if path else _PACKAGED
    return Config(make_law(params, guidance, SAMPLE_PERIOD), SampleClock(SAMPLE_PERIOD))


_PACKAGED = load_params()


def _initial(t0: float, u, cfg: Config) -> tuple:
    return initial(cfg.law)


def _output(t: float, x: tuple, u, cfg: Config) -> tuple:
    return _new(_Outputs, output(x))


def _step(t: float, dt: float, x: tuple, u, cfg: Config):
    ticks = cfg.clock.ticks(t, dt)
    if len(ticks):
        period, law = cfg.clock.period, cfg.law
        for k in ticks:
            x = step(k * period, x, u, law)
    return x, _new(_Outputs, output(x))


_save, _restore = flat_state(N_STATE, "baseline")


STEPPER = Stepper(declaration=DECLARATION, configure=configure, initial=_initial,
                  output=_output, step=_step, save=_save, restore=_restore)
