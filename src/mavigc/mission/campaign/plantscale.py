"""Plant parameter scalings for campaigns, kept per run and in memory.

A scaling is a factor on a parameter of the plant's data file (`plant.params.SCHEMA`:
``mass``, ``s_xx``, ``Cm_de``, ...), or on a group:

* ``inertia``: s_xx, s_yy, s_zz and s_xz together (every moment and product of inertia);
  the second moments one at a time move two principal moments each (Ixx = s_yy + s_zz,
  Iyy = s_xx + s_zz, Izz = s_xx + s_yy) and are always realisable, which independent
  factors on Ixx, Iyy, Izz of this flat airframe (Izz = 0.97 (Ixx + Iyy)) are not;
* ``elevator_effectiveness``, ``rudder_effectiveness``, ``thrust_effectiveness``: the
  control's effect on the *deviation from trim*: the plant flies with
  ``u_eff = u_trim + k (sat(u) - u_trim)`` in place of the command u, where u_trim is the
  trim command of the controller's gain file (``trim.u_trim``: the operating point its
  law ``U = U_trim + F (Y - Y_trim)`` is built around) and sat the actuator limits. So
  the aircraft trims where it did, and every effect of the surface (lift, moments, side
  force) or of the thrust scales by k about that point, limits included (the plant's
  limits become ``u_trim + k (limit - u_trim)``, so a saturated command still counts as
  saturated). Thrust stays >= 0 N. The plant's ``elevator``/``rudder`` outputs are then
  the effective deflections.

The scaled data file is the run's own: built in memory from the file the run names
(`param_file`, else the packaged mav150.toml), checked by `plant.params.params_from_dict`
like any data file (mass > 0, realisable inertia, ...). In process the plant's stepper is
wrapped (`scaled_stepper`); through the FMUs (runner = "fmu") the same document is written
at full precision to a file in the run's temporary folder and set as its `param_file`, so
both give the same parameter values to the bit. Effectiveness needs the in-process runner.
"""

from __future__ import annotations

import inspect
import json
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

from mavigc.components.plant.params import (
    DEFAULT_FILE,
    SCHEMA,
    PlantParams,
    load_params,
    params_from_dict,
)
from mavigc.fmi.component import Stepper
from mavigc.fmi.errors import InputError

__all__ = ["scale_names", "scaled_doc", "scaled_params", "check_factors", "dump_doc",
           "scaled_stepper", "EFFECTIVENESS", "INERTIA"]

INERTIA = ("s_xx", "s_yy", "s_zz", "s_xz")
#: scaling name -> (input slot, limit names) of the command it scales
EFFECTIVENESS = {"elevator_effectiveness": (0, "elevator_min", "elevator_max"),
                 "rudder_effectiveness": (1, "rudder_min", "rudder_max"),
                 "thrust_effectiveness": (2, "thrust_min", "thrust_max")}

_DOCS: dict[str, dict] = {}  # data file -> parsed document (per process)
_TRIMS: dict[str, tuple[float, float, float]] = {}  # gain file -> u_trim


def _default_path() -> Path:
    return Path(inspect.getfile(load_params)).resolve().parent / "data" / DEFAULT_FILE


def scale_names() -> set[str]:
    return set(SCHEMA) | {"inertia"} | set(EFFECTIVENESS)


def _base_doc(param_file: str) -> dict:
    path = str(Path(param_file).resolve()) if param_file else str(_default_path())
    if path not in _DOCS:
        from mavigc.fmi.datafile import read_toml

        _DOCS[path] = read_toml(path, "plant data file")  # one line naming the file
    return _DOCS[path]


def _file_factors(factors: dict[str, float]) -> dict[str, float]:
    """Factors by data-file key (groups expanded; effectiveness is not a file factor)."""
    out: dict[str, float] = {}
    for name, k in factors.items():
        for key in (INERTIA if name == "inertia" else () if name in EFFECTIVENESS
                    else (name,)):
            out[key] = out.get(key, 1.0) * k
    return out


def scaled_doc(param_file: str, factors: dict[str, float],
               u_trim: tuple[float, float, float] | None = None) -> dict:
    """The data-file document of a run: the base file's entries times their factors, and
    the limits of the effectiveness scalings (`u_trim` needed when there are any)."""
    base = _base_doc(param_file)
    doc = {sec: (dict(tab) if isinstance(tab, dict) else tab) for sec, tab in base.items()}
    file_factors = _file_factors(factors)
    limits: dict[str, float] = {}
    for name, (slot, lo_key, hi_key) in EFFECTIVENESS.items():
        if name in factors:
            if u_trim is None:
                raise InputError("effectiveness scaling needs the trim commands")
            k, t = factors[name], u_trim[slot]
            for key in (lo_key, hi_key):
                lim = _entry(base, key)["value"]
                v = t + k * (lim - t)
                if name == "thrust_effectiveness":
                    v = max(v, 0.0)
                limits[key] = v
    for key in set(file_factors) | set(limits):
        sec = SCHEMA[key][0]
        entry = dict(_entry(base, key))
        if key in limits:
            entry["value"] = limits[key]
            entry["source"] = f"{entry['source']}; campaign: limit of an effectiveness scaling"
        if key in file_factors:
            entry["value"] = entry["value"] * file_factors[key]
            entry["source"] = f"{entry['source']}; campaign: x {file_factors[key]!r}"
        doc[sec] = dict(doc[sec])
        doc[sec][key] = entry
    return doc


def _entry(doc: dict, key: str) -> dict:
    sec = SCHEMA[key][0]
    try:
        return doc[sec][key]
    except (KeyError, TypeError):
        raise InputError(f"plant data file: no key '{sec}.{key}' to scale") from None


def scaled_params(param_file: str, factors: dict[str, float],
                  u_trim: tuple[float, float, float] | None = None) -> PlantParams:
    origin = f"{param_file or 'mav150.toml'} scaled by {factors}"
    return params_from_dict(scaled_doc(param_file, factors, u_trim), origin=origin)


def controller_trim(gain_file: str) -> tuple[float, float, float]:
    """The trim commands (elevator, rudder [rad], thrust [N]) of a gain file's law."""
    from mavigc.components.igc.gains import default_gain_path

    path = str(Path(gain_file).resolve()) if gain_file else str(default_gain_path("igc"))
    if path not in _TRIMS:
        try:
            doc = json.loads(Path(path).read_text())
            _TRIMS[path] = tuple(float(v) for v in doc["trim"]["u_trim"])
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise InputError(f"gain file {path}: no trim.u_trim ({exc})") from None
    return _TRIMS[path]


def check_factors(factors: dict[str, float], plant_parameters: dict[str, Any],
                  gain_file: str = "") -> PlantParams:
    """Raise an InputError naming the scaling when a run's factors are not usable."""
    for name, k in factors.items():
        if not (math.isfinite(k) and k > 0):
            raise InputError(f"scaling '{name}' must be a factor > 0, got {k!r}")
    trim = controller_trim(gain_file) if set(factors) & set(EFFECTIVENESS) else None
    return scaled_params(str(plant_parameters.get("param_file", "")), factors, trim)


def dump_doc(doc: dict) -> str:
    """A data-file document as TOML, values at full precision (repr)."""
    lines = []
    for sec, tab in doc.items():
        lines.append(f"[{sec}]")
        for key, entry in tab.items():
            if not isinstance(entry, dict):
                lines.append(f"{key} = {json.dumps(entry)}")
                continue
            parts = []
            for k, v in entry.items():
                parts.append(f"{k} = {v!r}" if isinstance(v, float) else
                             f"{k} = {json.dumps(v)}")
            lines.append(f"{key} = {{ {', '.join(parts)} }}")
        lines.append("")
    return "\n".join(lines)


def scaled_stepper(base: Stepper, factors: dict[str, float], gain_file: str = "") -> Stepper:
    """The plant's stepper flying the run's scaled parameters (and effectiveness)."""
    eff = {EFFECTIVENESS[n][0]: k for n, k in factors.items() if n in EFFECTIVENESS}
    trim = controller_trim(gain_file) if eff else None

    def configure(values):
        from mavigc.components.plant.stepper import with_params

        cfg = base.configure(values)
        return with_params(cfg, scaled_params(str(values.get("param_file", "")), factors,
                                              trim))

    if not eff:
        return replace(base, configure=configure)
    nominal = _base_limits

    def effective(u, cfg):
        v = list(u)
        for slot, k in eff.items():
            lo, hi = nominal(cfg, slot)
            c = lo if u[slot] < lo else hi if u[slot] > hi else u[slot]
            v[slot] = trim[slot] + k * (c - trim[slot])
        return u._make(v)

    def configure_eff(values):
        cfg = configure(values)
        base_p = base.configure(values).plant
        return _EffConfig(cfg, base_p)

    def initial(t0, u, cfg):
        return base.initial(t0, effective(u, cfg), cfg.cfg)

    def output(t, x, u, cfg):
        return base.output(t, x, effective(u, cfg), cfg.cfg)

    def step(t, dt, x, u, cfg):
        return base.step(t, dt, x, effective(u, cfg), cfg.cfg)

    calculated = None
    if base.calculated is not None:
        def calculated(cfg):
            return base.calculated(cfg.cfg)

    return replace(base, configure=configure_eff, initial=initial, output=output, step=step,
                   calculated=calculated, restore=lambda data, cfg: base.restore(data, cfg.cfg))


class _EffConfig:
    """The wrapped plant's config plus the unscaled limits (what the command is clipped to)."""

    __slots__ = ("cfg", "limits")

    def __init__(self, cfg, nominal: PlantParams):
        self.cfg = cfg
        self.limits = ((nominal.elevator_min, nominal.elevator_max),
                       (nominal.rudder_min, nominal.rudder_max),
                       (nominal.thrust_min, nominal.thrust_max))


def _base_limits(cfg: _EffConfig, slot: int) -> tuple[float, float]:
    return cfg.limits[slot]
