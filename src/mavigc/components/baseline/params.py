"""Parameters of the baseline controller: the law's numbers (`BaselineParams`, read from
`data/baseline.toml`, which `baseline.design` writes) and the design's targets
(`DesignSpec`, read from `data/baseline_design.toml`).

Both files hold one ``{value, unit, source}`` table per key. Units are SI, except that an
angle may be given in "deg" and an angular rate in "deg/s" (converted to rad, rad/s on
load: SI and radians inside). Unknown, missing or non-finite keys, a unit that does not
fit the key, or a bad choice raise `BaselineParamError` naming the file and the key.
Standard library only (the FMU ships this module).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path

from mavigc.components.plant.paper import CONTROL_PERIOD
from mavigc.fmi.datafile import DataFileError, Entry, parse_toml, read_entries, read_toml
from mavigc.fmi.errors import FileReadError, InputError

__all__ = ["BaselineParamError", "BaselineParams", "DesignSpec", "GUIDANCE_CHOICES",
           "G0", "SAMPLE_PERIOD", "PARAM_FILE", "DESIGN_FILE", "load_params", "load_design_spec",
           "read_tables", "packaged_path"]

G0 = 9.80665
"""Standard gravity [m/s^2] (the plant's and the supervisor's)."""

SAMPLE_PERIOD = CONTROL_PERIOD
"""The law's sample period [s]: the IGC's (paper: control update every 0.02 s)."""

#: the lateral guidance of the baseline: the IGC's PN to the waypoint, or L1 path following
GUIDANCE_CHOICES = ("pn", "l1")

PARAM_FILE = "baseline.toml"
DESIGN_FILE = "baseline_design.toml"


class BaselineParamError(InputError):
    """A baseline parameter (file key or FMU parameter) is unknown, missing or invalid."""


def _unit(f) -> str:
    return f.metadata["unit"]


def _check_finite(obj) -> None:
    """Every field of the dataclass `obj` a finite number, else the error naming it."""
    for f in fields(obj):
        v = getattr(obj, f.name)
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise BaselineParamError(f"{f.name}: must be a finite number, got {v!r}")


def _field(unit: str, doc: str):
    return field(metadata={"unit": unit, "doc": doc})


@dataclass(frozen=True)
class BaselineParams:
    """The law's numbers (SI, radians), in the order of `data/baseline.toml`.

    Operating point (the plant's trim, straight and level at `airspeed`), the actuator
    limits, the gains of the separated loops (README, "Law"), the guidance constants and
    the reference shaping. Deviations are from the trim values."""

    airspeed: float = _field("m/s", "trim airspeed V0, the speed the pitch loop holds")
    theta_trim: float = _field("rad", "trim pitch angle")
    phi_trim: float = _field("rad", "trim bank angle (wings level needs a bank: no ailerons)")
    elevator_trim: float = _field("rad", "trim elevator")
    rudder_trim: float = _field("rad", "trim rudder")
    thrust_trim: float = _field("N", "trim thrust")
    yaw_damper_trim: float = _field("rad/s", "r - (g/V) sin(phi) cos(theta) at the trim")
    elevator_min: float = _field("rad", "elevator command limit, low")
    elevator_max: float = _field("rad", "elevator command limit, high")
    rudder_min: float = _field("rad", "rudder command limit, low")
    rudder_max: float = _field("rad", "rudder command limit, high")
    thrust_min: float = _field("N", "thrust command limit, low")
    thrust_max: float = _field("N", "thrust command limit, high")
    k_yaw: float = _field("s", "yaw damper: rudder per (r - (g/V) sin(phi) cos(theta))")
    k_theta: float = _field("1", "pitch loop: elevator per rad of (theta - theta_c)")
    k_q: float = _field("s", "pitch damper: elevator per rad/s of q")
    elevator_filter: float = _field("rad/s", "bandwidth of the elevator command roll-off")
    k_phi: float = _field("1", "bank loop: rudder per rad of (phi_c - phi)")
    k_phi_i: float = _field("1/s", "bank loop: rudder per rad s of the integral")
    k_speed: float = _field("rad s/m", "speed loop: pitch command per m/s of (V0 - Va)")
    k_speed_i: float = _field("rad/m", "speed loop: pitch command per m of the integral")
    k_energy: float = _field("N/m", "energy loop: thrust per m of specific energy error")
    k_energy_i: float = _field("N/(m s)", "energy loop: thrust per m s of the integral")
    k_mix: float = _field("rad/N", "thrust-to-elevator mix: elevator per N of thrust")
    nav_constant: float = _field("1", "PN navigation constant N")
    reference_range: float = _field("m", "PN: the gain is N Va^2 / max(r_a, r0)^2")
    pn_airspeed: float = _field("m/s", "PN: the Va of N Va^2 (the IGC's design airspeed)")
    l1_period: float = _field("s", "L1 period T")
    l1_damping: float = _field("1", "L1 damping zeta")
    l1_min: float = _field("m", "shortest L1 distance")
    l1_capture: float = _field("rad", "L1 capture angle: |asin(e / L1)| at most this")
    l1_past_time: float = _field("s", "fly straight to the waypoint once this far past it")
    ground_speed_min: float = _field("m/s", "L1: ground speeds below this count as it")
    phi_max: float = _field("rad", "bank command limit about the trim bank")
    bank_rate_max: float = _field("rad/s", "bank command rate limit (0: none)")
    climb_rate_max: float = _field("m/s", "rate limit of the shaped altitude reference")
    h_error_max: float = _field("m", "altitude error clipped to +- this")
    theta_c_max: float = _field("rad", "pitch command limit about the trim pitch")
    airspeed_min: float = _field("m/s", "the yaw damper's g/V uses at least this speed")

    def __post_init__(self) -> None:
        _check_finite(self)
        positive = ("airspeed", "elevator_filter", "nav_constant", "reference_range",
                    "pn_airspeed", "l1_period", "l1_damping", "l1_min", "l1_capture",
                    "ground_speed_min", "phi_max", "airspeed_min")
        for name in positive:
            if not getattr(self, name) > 0.0:
                raise BaselineParamError(f"{name}: must be > 0, got {getattr(self, name)!r}")
        for name in ("bank_rate_max", "climb_rate_max", "h_error_max", "theta_c_max",
                     "l1_past_time"):
            if getattr(self, name) < 0.0:
                raise BaselineParamError(f"{name}: must be >= 0, got {getattr(self, name)!r}")
        for lo, hi in (("elevator_min", "elevator_max"), ("rudder_min", "rudder_max"),
                       ("thrust_min", "thrust_max")):
            if not getattr(self, lo) < getattr(self, hi):
                raise BaselineParamError(f"{lo} < {hi} needed, got {getattr(self, lo)!r}, "
                                         f"{getattr(self, hi)!r}")
        if not self.l1_capture < 0.5 * math.pi:
            raise BaselineParamError(f"l1_capture: must be < pi/2 rad, got {self.l1_capture!r}")


@dataclass(frozen=True)
class DesignSpec:
    """The design's targets and fixed choices (`data/baseline_design.toml`), SI, radians.

    The trim, the successive loop closure's damping and bandwidth targets (README,
    "Design"), and the law's constants that are chosen, not designed (copied into the law's
    file with their sources)."""

    airspeed: float = _field("m/s", "trim airspeed of the design (straight and level)")
    zeta_dutch_roll: float = _field("1", "yaw damper: Dutch roll damping target")
    zeta_short_period: float = _field("1", "pitch damper: short-period damping target")
    pitch_bandwidth: float = _field("rad/s", "pitch loop crossover")
    bank_bandwidth: float = _field("rad/s", "bank loop crossover")
    speed_separation: float = _field("1", "pitch crossover / speed crossover")
    energy_separation: float = _field("1", "speed crossover / energy crossover")
    guidance_separation: float = _field("1", "bank crossover / L1 natural frequency")
    integral_ratio: float = _field("1", "PI zero at crossover / this")
    filter_min: float = _field("rad/s", "elevator roll-off search: lowest bandwidth")
    filter_max: float = _field("rad/s", "elevator roll-off search: highest bandwidth")
    yaw_damper_max: float = _field("s", "yaw damper root-locus search range")
    pitch_damper_max: float = _field("s", "pitch damper root-locus search range")
    l1_damping: float = _field("1", "L1 damping zeta")
    l1_min: float = _field("m", "shortest L1 distance")
    l1_capture: float = _field("rad", "L1 capture angle")
    l1_past_time: float = _field("s", "fly straight to the waypoint once this far past it")
    ground_speed_min: float = _field("m/s", "L1: lowest ground speed used")
    nav_constant: float = _field("1", "PN navigation constant N")
    reference_range: float = _field("m", "PN reference range r0")
    phi_max: float = _field("rad", "bank command limit")
    bank_rate_max: float = _field("rad/s", "bank command rate limit")
    climb_rate_max: float = _field("m/s", "altitude reference rate limit")
    h_error_max: float = _field("m", "altitude error clip")
    theta_c_max: float = _field("rad", "pitch command limit about the trim")
    airspeed_min: float = _field("m/s", "lowest speed in the yaw damper's g/V")
    elevator_min: float = _field("rad", "elevator command limit, low")
    elevator_max: float = _field("rad", "elevator command limit, high")
    rudder_min: float = _field("rad", "rudder command limit, low")
    rudder_max: float = _field("rad", "rudder command limit, high")
    thrust_min: float = _field("N", "thrust command limit, low")
    thrust_max: float = _field("N", "thrust command limit, high")

    def __post_init__(self) -> None:
        _check_finite(self)


def packaged_path(name: str) -> Path:
    """A packaged data file (`data/<name>`); __package__, not a literal: the FMU builder
    vendors this package under another name."""
    return Path(str(resources.files(__package__).joinpath("data", name)))


def read_tables(cls, path: str | Path | None, default: str, what: str) -> tuple[dict, dict]:
    """The ``{value, unit, source}`` tables of a file as (values in SI by key, sources by
    key), checked against the fields of `cls` (`mavigc.fmi.datafile.read_entries`: an
    angle may be in deg, a rate in deg/s; every other unit is the field's)."""
    if path is None or str(path) == "":
        text = resources.files(__package__).joinpath("data", default).read_text()
        source = f"baseline/data/{default}"
    else:
        source = str(path)
    try:
        if source != str(path):
            doc = parse_toml(text, source, what)
        else:
            doc = read_toml(path, what)
        schema = {f.name: Entry(si=_unit(f)) if _unit(f) in ("rad", "rad/s")
                  else Entry(unit=_unit(f)) for f in fields(cls)}
        values = read_entries(doc, source, schema)
    except (DataFileError, FileReadError) as exc:
        raise BaselineParamError(str(exc)) from None
    return values, {k: str(doc[k]["source"]) for k in values}


def load_params(path: str | Path | None = None) -> BaselineParams:
    """`BaselineParams` from a law file (None or "": the packaged `data/baseline.toml`)."""
    values, _ = read_tables(BaselineParams, path, PARAM_FILE, "baseline parameter file")
    try:
        return BaselineParams(**values)
    except BaselineParamError as exc:
        raise BaselineParamError(f"{path or 'baseline/data/' + PARAM_FILE}: {exc}") from None


def load_design_spec(path: str | Path | None = None) -> tuple[DesignSpec, dict]:
    """(`DesignSpec`, sources by key) from a design file (None: the packaged one)."""
    values, sources = read_tables(DesignSpec, path, DESIGN_FILE, "baseline design file")
    return DesignSpec(**values), sources
