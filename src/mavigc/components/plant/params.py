"""Typed, frozen plant parameters loaded from a TOML data file.

Every entry of the data file is a table ``key = {value = ..., unit = "...", source = "..."}``
inside a section. The loader rejects unknown keys, missing keys, a unit that differs from
the one the model expects, a missing source and non-finite values, naming the file and
the key. `plant/data/mav150.toml` is the default aircraft (written by `plant.calibrate`).
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass, fields, replace
from pathlib import Path

from mavigc.fmi.datafile import DataFileError, Entry, read_entries, read_toml
from mavigc.fmi.errors import FileReadError, InputError

__all__ = ["PlantParams", "ParameterFileError", "ParamsCache", "load_params", "SCHEMA",
           "DEFAULT_FILE", "default_params_path", "dump_params_toml"]


class ParameterFileError(InputError):
    """A plant data file is malformed (unknown/missing key, wrong unit, non-finite value)."""


#: name -> (section, unit, one-line meaning). The order is the order of the data file.
SCHEMA: dict[str, tuple[str, str, str]] = {
    # environment
    "rho_air": ("environment", "kg/m3", "air density"),
    "g": ("environment", "m/s2", "gravitational acceleration"),
    # mass properties (second moments of mass about the CG, body FRD axes)
    "mass": ("mass", "kg", "take-off mass"),
    "s_xx": ("mass", "kg.m2", "second moment of mass sum(m x^2)"),
    "s_yy": ("mass", "kg.m2", "second moment of mass sum(m y^2)"),
    "s_zz": ("mass", "kg.m2", "second moment of mass sum(m z^2)"),
    "s_xz": ("mass", "kg.m2", "product sum(m x z) (= Ixz)"),
    # geometry
    "span": ("geometry", "m", "wing span b"),
    "chord": ("geometry", "m", "wing chord c (rectangular planform)"),
    "fin_arm": ("geometry", "m", "fin aerodynamic centre behind the CG, l_v"),
    "fin_height": ("geometry", "m", "fin aerodynamic centre above the CG, z_v"),
    # longitudinal aerodynamics (coefficients on S = b c, c, dynamic pressure of the free stream)
    "CL0": ("aero", "1", "lift coefficient at alpha = 0"),
    "CL_alpha": ("aero", "1/rad", "lift-curve slope (wing-body)"),
    "CL_q": ("aero", "1/rad", "lift due to pitch rate (per q c/2V)"),
    "CL_de": ("aero", "1/rad", "lift due to elevator (free stream; tail share scaled by wash)"),
    "alpha_stall": ("aero", "rad", "stall angle of attack (blend centre)"),
    "stall_sharpness": ("aero", "1/rad", "sigmoid sharpness M of the stall blend"),
    "CD0": ("aero", "1", "zero-lift drag coefficient"),
    "CD_k": ("aero", "1", "induced-drag factor K in CD = CD0 + K CL_w^2 (K = 1/(pi e A))"),
    "CD_beta": ("aero", "1/rad2", "drag due to sideslip squared"),
    "Cm0": ("aero", "1", "pitching moment at alpha = 0, wing-body"),
    "Cm_alpha": ("aero", "1/rad", "pitch stiffness, wing-body part"),
    "Cm0_tail": ("aero", "1", "tail pitching moment at alpha = 0 (scaled by tail wash)"),
    "Cm_alpha_tail": ("aero", "1/rad", "pitch stiffness, horizontal tail (scaled by wash)"),
    "Cm_q": ("aero", "1/rad", "pitch damping (per q c/2V; scaled by wash)"),
    "Cm_de": ("aero", "1/rad", "elevator power (scaled by wash)"),
    "CY_beta": ("aero", "1/rad", "side force due to sideslip, wing-body (fin excluded)"),
    "CY_beta_fin": ("aero", "1/rad", "fin side-force slope a_v S_v / S (negative)"),
    "CY_dr": ("aero", "1/rad", "fin side force due to rudder (scaled by wash)"),
    "Cl_beta": ("aero", "1/rad", "dihedral effect, wing-body (fin excluded)"),
    "Cl_p": ("aero", "1/rad", "roll damping (per p b/2V)"),
    "Cl_r": ("aero", "1/rad", "roll due to yaw rate, wing (per r b/2V)"),
    "Cn_beta": ("aero", "1/rad", "weathercock stiffness, wing-body (fin excluded)"),
    "Cn_p": ("aero", "1/rad", "yaw due to roll rate, wing (per p b/2V)"),
    "Cn_r": ("aero", "1/rad", "yaw damping, wing-body (fin excluded; per r b/2V)"),
    # propulsion
    "prop_diameter": ("propulsion", "m", "propeller diameter D"),
    "prop_ct0": ("propulsion", "1", "thrust coefficient C_T(J) = ct0 + ct1 J"),
    "prop_ct1": ("propulsion", "1", "thrust coefficient slope in advance ratio J"),
    "prop_cp0": ("propulsion", "1", "power coefficient C_P(J) = cp0 + cp1 J + cp2 J^2"),
    "prop_cp1": ("propulsion", "1", "power coefficient, linear term"),
    "prop_cp2": ("propulsion", "1", "power coefficient, quadratic term"),
    "prop_inertia": ("propulsion", "kg.m2", "rotor (prop + motor bell) inertia about its axis"),
    "prop_sense": ("propulsion", "1", "+1 if the prop turns clockwise seen from behind"),
    "prop_x": ("propulsion", "m", "propeller disc ahead of the CG (body x)"),
    "thrust_z": ("propulsion", "m", "thrust line below the CG (body z)"),
    "thrust_yaw": ("propulsion", "rad", "side-thrust angle, positive to the right"),
    "wash_tail": ("propulsion", "1", "fraction of the horizontal tail in the slipstream"),
    "wash_fin": ("propulsion", "1", "fraction of the fin and rudder in the slipstream"),
    "wash_wing": ("propulsion", "1", "fraction of the wing lift in the slipstream"),
    "swirl_gain": ("propulsion", "1", "slipstream swirl at the fin per momentum-theory swirl"),
    # servos (paper: s^2 + 72.22 s + 2367)
    "servo_wn2": ("servo", "1/s2", "servo omega_n^2"),
    "servo_2zwn": ("servo", "1/s", "servo 2 zeta omega_n"),
    # actuator limits (paper section V)
    "elevator_min": ("limits", "rad", "elevator lower limit"),
    "elevator_max": ("limits", "rad", "elevator upper limit"),
    "rudder_min": ("limits", "rad", "rudder lower limit"),
    "rudder_max": ("limits", "rad", "rudder upper limit"),
    "thrust_min": ("limits", "N", "thrust lower limit"),
    "thrust_max": ("limits", "N", "thrust upper limit"),
}


@dataclass(frozen=True)
class PlantParams:
    """Plant parameters, SI units (see SCHEMA for units and meaning)."""

    rho_air: float
    g: float
    mass: float
    s_xx: float
    s_yy: float
    s_zz: float
    s_xz: float
    span: float
    chord: float
    fin_arm: float
    fin_height: float
    CL0: float
    CL_alpha: float
    CL_q: float
    CL_de: float
    alpha_stall: float
    stall_sharpness: float
    CD0: float
    CD_k: float
    CD_beta: float
    Cm0: float
    Cm_alpha: float
    Cm0_tail: float
    Cm_alpha_tail: float
    Cm_q: float
    Cm_de: float
    CY_beta: float
    CY_beta_fin: float
    CY_dr: float
    Cl_beta: float
    Cl_p: float
    Cl_r: float
    Cn_beta: float
    Cn_p: float
    Cn_r: float
    prop_diameter: float
    prop_ct0: float
    prop_ct1: float
    prop_cp0: float
    prop_cp1: float
    prop_cp2: float
    prop_inertia: float
    prop_sense: float
    prop_x: float
    thrust_z: float
    thrust_yaw: float
    wash_tail: float
    wash_fin: float
    wash_wing: float
    swirl_gain: float
    servo_wn2: float
    servo_2zwn: float
    elevator_min: float
    elevator_max: float
    rudder_min: float
    rudder_max: float
    thrust_min: float
    thrust_max: float

    # ---- derived quantities -------------------------------------------------
    @property
    def area(self) -> float:
        """Wing reference area S = b c [m^2] (rectangular planform, paper table 1)."""
        return self.span * self.chord

    @property
    def inertia(self) -> tuple[float, float, float, float]:
        """(Ixx, Iyy, Izz, Ixz) [kg m^2] from the second moments of mass (always realisable)."""
        return (self.s_yy + self.s_zz, self.s_xx + self.s_zz, self.s_xx + self.s_yy, self.s_xz)

    def with_values(self, **changes: float) -> PlantParams:
        """A copy with some values changed (unknown names raise TypeError)."""
        return replace(self, **changes)


_FIELDS = [f.name for f in fields(PlantParams)]
assert _FIELDS == list(SCHEMA), "SCHEMA and PlantParams must list the same keys in order"

DEFAULT_FILE = "mav150.toml"


class ParamsCache:
    """`cache(p)`: `build(p)`, built once per PlantParams object and dropped with it.

    For what is derived from a parameter set and costly to rebuild on the hot path (the
    model's folded constants, the loaded kernel with its constant array): kept here, apart
    from the frozen dataclass, which holds parameters only. Keyed by identity (hashing the
    58 fields costs a third of a compiled plant step); a weak reference drops the entry
    when `p` is collected, before its id can be reused. `build` must not keep `p` alive.
    """

    __slots__ = ("_build", "_values", "_refs")

    def __init__(self, build):
        self._build = build
        self._values: dict[int, object] = {}  # id(p) -> build(p)
        self._refs: dict[int, weakref.ref] = {}  # id(p) -> its weak reference

    def __call__(self, p: PlantParams):
        try:
            return self._values[id(p)]
        except KeyError:
            return self._add(p)

    def _add(self, p: PlantParams):
        value = self._build(p)
        key, values, refs = id(p), self._values, self._refs

        def drop(_ref, key=key):
            values.pop(key, None)
            refs.pop(key, None)

        refs[key] = weakref.ref(p, drop)
        values[key] = value
        return value

    def __len__(self) -> int:
        return len(self._values)


def default_params_path() -> Path:
    """The packaged data file (mav150.toml), wherever this package lives (also vendored)."""
    return Path(__file__).resolve().parent / "data" / DEFAULT_FILE


_default_path = default_params_path


def load_params(path: str | Path | None = None) -> PlantParams:
    """Load and check a plant data file (default: the packaged mav150.toml)."""
    path = Path(path) if path is not None else _default_path()
    try:  # not found, a folder, not UTF-8, not TOML, a name too long: one line
        doc = read_toml(path, "plant data file")
    except FileReadError as exc:
        raise ParameterFileError(str(exc)) from None
    return params_from_dict(doc, origin=str(path))


def params_from_dict(doc: dict, origin: str = "<dict>") -> PlantParams:
    """Build PlantParams from a parsed data-file document (sections of {value, unit, source};
    each key in its SCHEMA section and unit, no conversion; an optional `prior`)."""
    schema = {k: Entry(unit=unit, section=sec) for k, (sec, unit, _m) in SCHEMA.items()}
    try:
        values = read_entries(doc, origin, schema, optional_fields=("prior",), skip=("meta",))
    except DataFileError as exc:
        raise ParameterFileError(str(exc)) from None
    params = PlantParams(**values)
    _check_physical(params, origin)
    return params


def _check_physical(p: PlantParams, origin: str) -> None:
    for name in ("mass", "span", "chord", "rho_air", "g", "prop_diameter", "servo_wn2",
                 "servo_2zwn", "s_xx", "s_yy", "s_zz"):
        if getattr(p, name) <= 0.0:
            raise ParameterFileError(f"{origin}: key '{name}' must be > 0, got {getattr(p, name)}")
    if p.s_xz**2 > p.s_xx * p.s_zz:
        raise ParameterFileError(
            f"{origin}: key 's_xz' = {p.s_xz} is not realisable: s_xz^2 > s_xx s_zz")
    for lo, hi in (("elevator_min", "elevator_max"), ("rudder_min", "rudder_max"),
                   ("thrust_min", "thrust_max")):
        if getattr(p, lo) >= getattr(p, hi):
            raise ParameterFileError(f"{origin}: '{lo}' must be below '{hi}'")


def dump_params_toml(p: PlantParams, sources: dict[str, str], header: str = "",
                     priors: dict[str, float] | None = None) -> str:
    """Render parameters as a data file (used by plant.calibrate)."""
    out = [header.rstrip() + "\n"] if header else []
    current = None
    for key, (sec, unit, meaning) in SCHEMA.items():
        if sec != current:
            out.append(f"\n[{sec}]\n")
            current = sec
        value = getattr(p, key)
        prior = ""
        if priors and key in priors and not math.isclose(priors[key], value, rel_tol=1e-12):
            prior = f", prior = {priors[key]:.6g}"
        src = sources[key].replace('"', "'")
        out.append(f'{key} = {{ value = {value:.6g}, unit = "{unit}"{prior}, source = "{src}" }}'
                   f"  # {meaning}\n")
    return "".join(out)
