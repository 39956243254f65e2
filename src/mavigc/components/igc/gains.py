"""Gain files: the designed SOF gain F (3x7 on Y_I, or 3x8 with the airspeed) with its
operating point and provenance.

JSON, format "mav-igc-gain/1" (see src/mavigc/components/igc/README.md for every key). Loading is
numpy-only (used inside the controller FMU): a file of the wrong shape, with non-finite
entries, or whose gain does not make the stored discrete design model Schur stable raises
`GainFileError` naming the file and the problem.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mavigc.components.plant.paper import CONTROL_PERIOD
from mavigc.fmi.datafile import read_json
from mavigc.fmi.errors import FileReadError, InputError

__all__ = ["SAMPLE_PERIOD", "GainFile", "GainFileError", "load_gain_file", "save_gain_file",
           "default_gain_path", "FORMAT", "Y_NAMES", "Y_NAMES_VA", "U_NAMES"]

SAMPLE_PERIOD = CONTROL_PERIOD  # [s] the paper's control update (plant.paper)

FORMAT = "mav-igc-gain/1"
Y_NAMES = ("q", "theta", "h", "p", "r", "phi", "x1")
#: the eighth output of the airspeed variant (a departure from the paper's seven)
Y_NAMES_VA = Y_NAMES + ("va",)
U_NAMES = ("elevator_cmd", "rudder_cmd", "thrust")
_DATA = Path(__file__).resolve().parent / "data"


class GainFileError(InputError):
    """A gain file that cannot be used (names the file and the problem)."""


def default_gain_path(kind: str = "igc") -> Path:
    """Packaged gain file: data/igc_gain.json or data/rollhold_gain.json (the robust design
    the stateful law flies)."""
    name = "igc_gain.json" if kind == "igc" else "rollhold_gain.json"
    return _DATA / name


@dataclass(frozen=True)
class GainFile:
    """A loaded gain file. Arrays in SI units (rad, rad/s, m, N)."""

    path: str
    kind: str  # "igc" or "rollhold"
    F: np.ndarray  # 3 x n_y (7, or 8 with airspeed), command [rad, rad, N] per unit of Y
    y_trim: np.ndarray  # n_y, operating point of Y (h entry unused: h - h_ref is fed back)
    u_trim: np.ndarray  # 3, operating point of U_I [rad, rad, N]
    sample_period: float  # s
    u_min: np.ndarray  # 3, command limits
    u_max: np.ndarray
    spectral_radius: float  # of the stored discrete design model with F (recomputed)
    doc: dict = field(repr=False, default_factory=dict)  # the whole JSON document
    ff_u: np.ndarray = field(default_factory=lambda: np.zeros(3))  # per rad of phi_ref
    ff_y: np.ndarray = field(default_factory=lambda: np.zeros(7))  # (roll-hold steady turn)
    climb_u: np.ndarray | None = None  # per m/s of climb (steady climb), or None
    climb_y: np.ndarray | None = None

    @property
    def outputs(self) -> tuple:
        return Y_NAMES_VA if self.F.shape[1] == 8 else Y_NAMES


def _fail(path, msg):
    raise GainFileError(f"gain file {path}: {msg}")


def _array(doc, key, shape, path):
    if not isinstance(doc, dict) or key not in doc:
        _fail(path, f"missing key '{key}'")
    try:
        a = np.asarray(doc[key], dtype=float)
    except (TypeError, ValueError):
        _fail(path, f"'{key}' is not a numeric array")
    if a.shape != shape:
        _fail(path, f"'{key}' has shape {a.shape}, expected {shape}")
    if not np.all(np.isfinite(a)):
        _fail(path, f"'{key}' has non-finite entries")
    return a


def load_gain_file(path: str | Path | None = None, kind: str = "igc") -> GainFile:
    """Load and validate a gain file (default: the packaged one of `kind`, see
    `default_gain_path`)."""
    path = Path(path) if path else default_gain_path(kind)
    try:
        doc = read_json(path, "gain file")
    except FileReadError as exc:
        raise GainFileError(str(exc)) from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        _fail(path, f"'format' must be '{FORMAT}'")
    outputs = tuple(doc.get("outputs", Y_NAMES))
    if outputs not in (Y_NAMES, Y_NAMES_VA):
        _fail(path, f"'outputs' must be {list(Y_NAMES)} or {list(Y_NAMES_VA)}, got "
                    f"{list(outputs)}")
    ny = len(outputs)
    F = _array(doc, "F", (3, ny), path)
    op = doc.get("trim")
    if not isinstance(op, dict):
        _fail(path, "missing table 'trim'")
    y_trim = _array(op, "y_trim", (ny,), path)
    u_trim = _array(op, "u_trim", (3,), path)
    dt = doc.get("sample_period")
    dt = float(dt) if isinstance(dt, int | float) and not isinstance(dt, bool) else math.nan
    if not math.isfinite(dt) or dt <= 0:
        _fail(path, f"'sample_period' must be a positive number of seconds, got {dt}")
    lim = doc.get("limits", {})
    u_min = _array(lim, "u_min", (3,), path)
    u_max = _array(lim, "u_max", (3,), path)
    if np.any(u_min >= u_max):
        _fail(path, "limits u_min must be below u_max")
    dm = doc.get("design_model")
    if not isinstance(dm, dict):
        _fail(path, "missing table 'design_model' (discrete Ad, Bd, C)")
    Ad = _array(dm, "Ad", (15, 15), path)
    Bd = _array(dm, "Bd", (15, 3), path)
    C = _array(dm, "C", (ny, 15), path)
    rho = float(np.max(np.abs(np.linalg.eigvals(Ad + Bd @ F @ C))))
    if not rho < 1.0:
        _fail(path, f"F does not stabilise the stored design model (spectral radius {rho:.6f})")
    ff = doc.get("feedforward")
    ff_u, ff_y = np.zeros(3), np.zeros(ny)
    if ff is not None:
        if not isinstance(ff, dict):
            _fail(path, "'feedforward' must be a table")
        ff_u = _array(ff, "u", (3,), path)
        ff_y = _array(ff, "y", (ny,), path)
    climb_u = climb_y = None
    cf = doc.get("climb_feedforward")
    if cf is not None:
        if not isinstance(cf, dict):
            _fail(path, "'climb_feedforward' must be a table")
        climb_u = _array(cf, "u", (3,), path)
        climb_y = _array(cf, "y", (ny,), path)
    if "reference_range" in doc:
        r0 = doc["reference_range"]
        if isinstance(r0, bool) or not isinstance(r0, int | float) or not r0 > 0 \
                or not math.isfinite(r0):
            _fail(path, f"'reference_range' must be a positive number of m, got {r0!r}")
    return GainFile(str(path), str(doc.get("kind", kind)), F, y_trim, u_trim, dt, u_min, u_max,
                    rho, doc, ff_u, ff_y, climb_u, climb_y)


def save_gain_file(path: str | Path, doc: dict) -> Path:
    """Write a gain document atomically (temp file + rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(_jsonable(doc), indent=1) + "\n")
    tmp.replace(path)
    return path


def _jsonable(o):
    if isinstance(o, dict):
        return {str(k): _jsonable(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [_jsonable(v) for v in o]
    if isinstance(o, np.ndarray):
        return _jsonable(o.tolist())
    if isinstance(o, np.floating | np.integer | np.bool_):
        return o.item()
    if isinstance(o, float) and not math.isfinite(o):
        return None if math.isnan(o) else ("inf" if o > 0 else "-inf")
    return o
