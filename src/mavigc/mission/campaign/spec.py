"""The campaign file (TOML): base scenarios, dispersions, runs, one master seed.

Format in docs/campaigns.md. Everything is checked before anything runs, every run's
scenario included (each is validated like a scenario file, with its dispersed values); a
problem is one `CampaignError` line naming the campaign file and the key, e.g.::

    campaigns/x.toml: key 'dispersions."plant.parameters.wind_eastt"': MavPlant (plant)
    has no variable 'wind_eastt'

Reproducibility: the values of run i come from ``numpy.random.SeedSequence(seed,
spawn_key=(i, crc32(column)))`` alone, one generator per run and dispersed column, so a
table does not depend on the number of workers, the scheduling order, the backend, or on
which other dispersions the file has; grid cells are assigned by run index.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import re
import tomllib
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from mavigc.fmi.datafile import decode, parse_toml, read_bytes
from mavigc.fmi.errors import FileReadError, InputError
from mavigc.mission.scenario import build_system, load_scenario, lookup_bases

__all__ = ["CampaignError", "Distribution", "Dispersion", "Campaign", "RunSpec",
           "load_campaign", "set_key", "get_key", "DISTRIBUTIONS", "RUNNERS", "MAX_RUNS",
           "MAX_TIMEOUT"]

DISTRIBUTIONS = ("uniform", "normal", "choice", "grid", "integers", "seed", "constant")
RUNNERS = ("direct", "fmu", "native")


def default_runner() -> str:
    """"native" where the native FMUs can be built (a C compiler), else "direct"."""
    from mavigc.mission.native import available

    return "native" if available() else "direct"


_TOP_KEYS = {"name", "description", "scenarios", "runs", "seed", "runner", "timeout",
             "dispersions", "plant_scaling", "wind", "output"}
_DIST_KEYS = {"uniform": {"low", "high"}, "normal": {"mean", "std", "low", "high"},
              "choice": {"values", "weights"}, "grid": {"values"},
              "integers": {"low", "high"}, "seed": set(), "constant": {"value"}}
_WIND_KEYS = {"speed", "from", "from_deg", "initial", "north_key", "east_key"}
_OUTPUT_KEYS = {"dir", "plots", "track_period"}
#: file-valued keys: a dispersed value is a file name relative to the campaign file
_FILE_KEYS = ("fmu", "gain_file", "rollhold_gain_file", "param_file")
_SEED_MAX = 2**31 - 1
#: the most runs a campaign may have (every run's scenario is validated before the first
#: flies; 100 000 rectangle runs take about 9 h on two cores)
MAX_RUNS = 100_000
#: the longest per-run wall-time limit [s] (one day)
MAX_TIMEOUT = 86_400.0


class CampaignError(InputError):
    """A campaign file is malformed, or one of its runs would be a bad scenario."""


def _show(v: Any) -> str:
    return repr(v) if not isinstance(v, (dict, list)) else type(v).__name__ + " " + repr(v)[:40]


def _num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


# ---- key paths ------------------------------------------------------------------------

_SEGMENT = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")


def _parse_key(key: str) -> list[str | int]:
    """'supervisor.waypoints[0][1]' -> ['supervisor', 'waypoints', 0, 1] (ValueError)."""
    out: list[str | int] = []
    for seg in key.split("."):
        m = _SEGMENT.match(seg)
        if not m:
            raise ValueError(f"not a key path (name.name[index]...): {key!r}")
        out.append(m.group(1))
        out += [int(i) for i in re.findall(r"\[(\d+)\]", m.group(2))]
    return out


def set_key(doc: dict, key: str, value: Any) -> None:
    """Set `key` (a dotted path, list indices as [i]) in a parsed TOML document; missing
    tables are created, list indices must exist (ValueError)."""
    path = _parse_key(key)
    node: Any = doc
    for i, part in enumerate(path[:-1]):
        nxt = path[i + 1]
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                raise ValueError(f"index [{part}] is not in the scenario")
            node = node[part]
            continue
        if not isinstance(node, dict):
            raise ValueError(f"'{part}' is under a value, not a table")
        if part not in node:
            if isinstance(nxt, int):
                raise ValueError(f"'{part}' is not a list in the scenario")
            node[part] = {}
        node = node[part]
    last = path[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or last >= len(node):
            raise ValueError(f"index [{last}] is not in the scenario")
        node[last] = value
    else:
        if not isinstance(node, dict):
            raise ValueError(f"'{last}' is under a value, not a table")
        node[last] = value


def get_key(doc: Mapping, key: str, default: Any = None) -> Any:
    node: Any = doc
    for part in _parse_key(key):
        try:
            node = node[part]
        except (KeyError, IndexError, TypeError):
            return default
    return node


# ---- distributions --------------------------------------------------------------------

@dataclass(frozen=True)
class Distribution:
    """One distribution of a campaign file (see docs/campaigns.md)."""

    kind: str
    args: Mapping[str, Any]

    @property
    def grid_size(self) -> int:
        return len(self.args["values"]) if self.kind == "grid" else 1

    def draw(self, rng: np.random.Generator, cell: int = 0) -> Any:
        a = self.args
        k = self.kind
        if k == "constant":
            return a["value"]
        if k == "grid":
            return a["values"][cell]
        if k == "uniform":
            return float(a["low"] + (a["high"] - a["low"]) * rng.random())
        if k == "normal":
            lo, hi = a.get("low", -math.inf), a.get("high", math.inf)
            for _ in range(10000):
                v = float(a["mean"] + a["std"] * rng.standard_normal())
                if lo <= v <= hi:
                    return v
            raise CampaignError("normal truncated to an interval it never samples")
        if k == "choice":
            w = a.get("weights")
            p = None if w is None else np.asarray(w, float) / float(np.sum(w))
            return a["values"][int(rng.choice(len(a["values"]), p=p))]
        if k == "integers":
            return int(rng.integers(a["low"], a["high"], endpoint=True))
        if k == "seed":
            return int(rng.integers(0, _SEED_MAX, endpoint=True))
        raise AssertionError(k)

    def describe(self) -> str:
        a = self.args
        if self.kind == "uniform":
            return f"uniform [{a['low']:g}, {a['high']:g}]"
        if self.kind == "normal":
            s = f"normal mean {a['mean']:g}, std {a['std']:g}"
            if "low" in a or "high" in a:
                s += f", within [{a.get('low', -math.inf):g}, {a.get('high', math.inf):g}]"
            return s
        if self.kind in ("choice", "grid"):
            return f"{self.kind} of {list(a['values'])}"
        if self.kind == "integers":
            return f"integers {a['low']}..{a['high']}"
        if self.kind == "constant":
            return f"constant {a['value']!r}"
        return "a seed per run"


def _distribution(err, data: Any, key: str) -> Distribution:
    if not isinstance(data, dict):
        if isinstance(data, (str, bool)) or _num(data):
            return Distribution("constant", {"value": data})
        raise err(key, f"expected a distribution table {{dist = ...}} or a value, got "
                  f"{_show(data)}")
    kind = data.get("dist")
    if kind not in DISTRIBUTIONS:
        raise err(f"{key}.dist", f"expected one of {', '.join(DISTRIBUTIONS)}, got "
                  f"{_show(kind)}")
    allowed = _DIST_KEYS[kind]
    unknown = sorted(set(data) - allowed - {"dist"})
    if unknown:
        raise err(f"{key}.{unknown[0]}", f"unknown key for dist = {kind!r} (allowed: "
                  f"{', '.join(sorted(allowed | {'dist'}))})")
    args = {k: v for k, v in data.items() if k != "dist"}

    def need_num(name, optional=False):
        if name not in args:
            if optional:
                return
            raise err(f"{key}.{name}", "missing")
        if not _num(args[name]):
            raise err(f"{key}.{name}", f"expected a finite number, got {_show(args[name])}")

    if kind == "uniform":
        need_num("low")
        need_num("high")
        if not args["low"] <= args["high"]:
            raise err(f"{key}.high", f"expected high >= low ({args['low']}), got "
                      f"{args['high']}")
    elif kind == "normal":
        for n in ("mean", "std"):
            need_num(n)
        for n in ("low", "high"):
            need_num(n, optional=True)
        if args["std"] <= 0:
            raise err(f"{key}.std", f"expected a number > 0, got {args['std']}")
        if args.get("low", -math.inf) >= args.get("high", math.inf):
            raise err(f"{key}.high", "expected high > low")
    elif kind in ("choice", "grid"):
        vals = args.get("values")
        if not isinstance(vals, list) or not vals:
            raise err(f"{key}.values", f"expected a non-empty list, got {_show(vals)}")
        for i, v in enumerate(vals):
            if not (isinstance(v, (str, bool)) or _num(v)):
                raise err(f"{key}.values[{i}]", f"expected a number, true/false or a "
                          f"string, got {_show(v)}")
        if "weights" in args:
            w = args["weights"]
            if (not isinstance(w, list) or len(w) != len(vals) or not all(_num(x) and x >= 0
                                                                         for x in w)
                    or sum(w) <= 0):
                raise err(f"{key}.weights", f"expected {len(vals)} numbers >= 0 with a "
                          f"positive sum, got {_show(w)}")
    elif kind == "integers":
        for n in ("low", "high"):
            v = args.get(n)
            if isinstance(v, bool) or not isinstance(v, int):
                raise err(f"{key}.{n}", f"expected an integer, got {_show(v)}")
        if args["low"] > args["high"]:
            raise err(f"{key}.high", "expected high >= low")
    elif kind == "constant":
        if "value" not in args:
            raise err(f"{key}.value", "missing")
    return Distribution(kind, args)


@dataclass(frozen=True)
class Dispersion:
    """A dispersed column: where it goes (`kind`, `target`) and its distribution."""

    column: str  # table column name
    kind: str  # "key" (a scenario key path) | "scale" (plant) | "wind"
    target: str  # key path, plant parameter name, or "speed" / "from"
    dist: Distribution
    file_key: str  # the campaign-file key, for messages

    @property
    def salt(self) -> int:
        return zlib.crc32(self.column.encode())


# ---- the campaign ---------------------------------------------------------------------

@dataclass(frozen=True)
class BaseScenario:
    path: Path  # as resolved (absolute)
    label: str  # the scenario's name
    raw: Mapping[str, Any]
    digest: str  # sha256 of the file's bytes
    n_waypoints: int


@dataclass(frozen=True)
class WindSpec:
    initial: str  # "air": init_u/v/w are relative to the air; "ground": as in the scenario
    north_key: str
    east_key: str


@dataclass(frozen=True)
class RunSpec:
    """Run i of a campaign: its base scenario and its dispersed values by column."""

    index: int
    scenario: int  # index into Campaign.scenarios
    values: dict[str, Any]


@dataclass(frozen=True)
class Campaign:
    path: Path
    name: str
    description: str
    scenarios: tuple[BaseScenario, ...]
    runs: int
    seed: int
    runner: str
    timeout: float  # [s] wall time per run
    dispersions: tuple[Dispersion, ...]
    wind: WindSpec | None
    out_dir: Path | None
    plots: bool
    track_period: float  # [s] the trajectory kept per run for the overlay plot
    digest: str = field(default="", compare=False)  # campaign + scenario file contents

    # ---- the plan ---------------------------------------------------------------------
    @property
    def cells(self) -> int:
        """Grid cells: base scenarios x every grid dispersion's values."""
        n = len(self.scenarios)
        for d in self.dispersions:
            n *= d.dist.grid_size
        return n

    def _cell(self, index: int) -> tuple[int, dict[str, int]]:
        c = index % self.cells
        scen = c % len(self.scenarios)
        c //= len(self.scenarios)
        where = {}
        for d in self.dispersions:
            if d.dist.kind == "grid":
                where[d.column] = c % d.dist.grid_size
                c //= d.dist.grid_size
        return scen, where

    def run(self, index: int) -> RunSpec:
        """The values of run `index`: a function of (seed, index) and the file alone."""
        if not 0 <= index < self.runs:
            raise IndexError(index)
        scen, grid = self._cell(index)
        values: dict[str, Any] = {}
        for d in self.dispersions:
            rng = np.random.default_rng(np.random.SeedSequence(self.seed,
                                                               spawn_key=(index, d.salt)))
            values[d.column] = d.dist.draw(rng, grid.get(d.column, 0))
        return RunSpec(index, scen, values)

    def plan(self) -> list[RunSpec]:
        return [self.run(i) for i in range(self.runs)]

    def columns(self) -> list[str]:
        cols = [d.column for d in self.dispersions]
        if self.wind is not None:
            cols += [self.wind.north_key, self.wind.east_key]
        return cols

    # ---- one run's inputs -------------------------------------------------------------
    def scenario_doc(self, spec: RunSpec) -> tuple[dict, dict[str, Any]]:
        """(the run's scenario document, derived values such as the wind components)."""
        base = self.scenarios[spec.scenario]
        doc = copy.deepcopy(dict(base.raw))
        derived: dict[str, Any] = {}
        for d in self.dispersions:
            if d.kind == "key":
                set_key(doc, d.target, spec.values[d.column])
        if self.wind is not None:
            speed = spec.values.get("wind.speed", 0.0)
            frm = (math.radians(spec.values["wind.from_deg"]) if "wind.from_deg" in spec.values
                   else spec.values.get("wind.from", 0.0))
            wn, we = -speed * math.cos(frm), -speed * math.sin(frm)  # blowing towards
            set_key(doc, self.wind.north_key, wn)
            set_key(doc, self.wind.east_key, we)
            derived[self.wind.north_key], derived[self.wind.east_key] = wn, we
            # the scenario's plant.initial_velocity says what init_u, v, w are relative to
            doc.setdefault("plant", {})["initial_velocity"] = self.wind.initial
        return doc, derived

    def plant_factors(self, spec: RunSpec) -> dict[str, float]:
        return {d.target: float(spec.values[d.column]) for d in self.dispersions
                if d.kind == "scale"}

    def task(self, spec: RunSpec, timeseries: bool = False) -> dict[str, Any]:
        """Everything a worker needs for run `spec` (plain data: picklable, small)."""
        doc, derived = self.scenario_doc(spec)
        base = self.scenarios[spec.scenario]
        return {"index": spec.index, "scenario_path": str(base.path),
                "scenario_label": base.label, "doc": doc, "values": dict(spec.values),
                "derived": derived, "plant_factors": self.plant_factors(spec),
                "runner": self.runner, "timeout": self.timeout, "timeseries": timeseries,
                "track_period": self.track_period}

    def with_runs(self, runs: int) -> Campaign:
        """The first `runs` runs of the same plan (their rows are those of the full one)."""
        if not 1 <= runs <= MAX_RUNS or runs % self.cells:
            raise CampaignError(f"{self.path}: --runs {runs}: expected a positive multiple "
                                f"of the campaign's {self.cells} grid cells, at most "
                                f"{MAX_RUNS}")
        longer = replace(self, runs=runs)
        if runs > self.runs:  # the runs the file did not ask for are checked too
            from mavigc.mission.campaign.plantscale import check_factors

            def err(key: str, what: str) -> CampaignError:
                return CampaignError(f"{self.path}: key '{key}': {what}")

            _check_runs(longer, err, check_factors, start=self.runs)
        return longer

    def runner_label(self) -> str:
        """The runner, and where the native runner flies in process instead (and why)."""
        if self.runner != "native":
            return self.runner
        from mavigc.mission.native import plan

        why = set()
        for b in self.scenarios:
            try:
                why.add(plan(load_scenario(b.path, check_fmus=False, data=b.raw)).why)
            except InputError:
                continue
        if set(self.plant_factors(self.run(0))) & {"elevator_effectiveness",
                                                   "rudder_effectiveness",
                                                   "thrust_effectiveness"}:
            why.add("control effectiveness scales the in-process plant")
        why.discard("")
        return "native" + (f" (in process: {'; '.join(sorted(why))})" if why else "")

    def identity(self) -> dict[str, Any]:
        """What --resume compares: the same files, seed and runner (the run count may
        differ: the runs are a prefix of one plan, so a resume can extend a campaign)."""
        return {"name": self.name, "digest": self.digest, "runs": self.runs,
                "seed": self.seed, "runner": self.runner}


# ---- loading --------------------------------------------------------------------------

def _resolve(path: Path, value: str) -> Path | None:
    p = Path(value)
    if p.is_absolute():
        return p if p.is_file() else None
    for base in lookup_bases(path.parent):  # as a scenario's files (mission.scenario)
        if (base / p).is_file():
            return (base / p).resolve()
    return None


def load_campaign(path: Path | str, check_runs: bool = True, runner: str | None = None,
                  controller: Mapping[str, Any] | None = None) -> Campaign:
    """Read and validate a campaign file, its base scenarios and (check_runs) every run's
    scenario as it will fly. runner: overrides the file's `runner` (--runner).
    controller: the `[controller]` section every base scenario flies instead of its own
    (`mav-igc compare`: the same runs with another controller).
    Raises `CampaignError` (one line: file, key, what)."""
    from mavigc.mission.campaign.plantscale import check_factors

    path = Path(path)

    def err(key: str, what: str) -> CampaignError:
        return CampaignError(f"{path}: key '{key}': {what}")

    try:  # not found, a folder, not UTF-8, not TOML, a name too long: one line
        blob = read_bytes(path, "campaign file")
        raw = parse_toml(decode(blob, path, "campaign file"), path, "campaign file")
    except FileReadError as exc:
        raise CampaignError(str(exc)) from None
    name, description, runs, seed, runner, timeout = _header(raw, err, runner)
    dispersions = _dispersions(raw, err, path, runner)
    wind = _wind(raw, err)
    if wind is not None:
        dispersions += wind[1]
        wind = wind[0]
    cols = [d.column for d in dispersions]
    if len(set(cols)) != len(cols):
        dup = next(c for c in cols if cols.count(c) > 1)
        raise err(dup, "dispersed twice")
    if wind is not None:
        for k in (wind.north_key, wind.east_key):
            if k in cols:
                raise err(f'dispersions."{k}"', "also set by [wind]")
    out_dir, plots, track = _output(raw, err)
    digest = hashlib.sha256(blob)
    if controller is not None:
        digest.update(canonical({"controller": controller}).encode())
    bases = _bases(raw, err, path, digest, controller)
    camp = Campaign(path=path, name=name, description=description, scenarios=tuple(bases),
                    runs=runs, seed=seed, runner=runner, timeout=float(timeout),
                    dispersions=tuple(dispersions), wind=wind,
                    out_dir=Path(out_dir) if out_dir else None, plots=plots,
                    track_period=float(track), digest=digest.hexdigest())
    if runs % camp.cells:
        raise err("runs", f"expected a multiple of the {camp.cells} grid cells "
                  f"({len(bases)} scenario(s) x the grid dispersions' values), got {runs}")
    if check_runs:
        _check_runs(camp, err, check_factors)
    return camp


def _header(raw: dict, err, runner: str | None):
    """name, description, runs, seed, runner, timeout (the top-level keys)."""
    unknown = sorted(set(raw) - _TOP_KEYS)
    if unknown:
        raise err(unknown[0], f"unknown key (allowed: {', '.join(sorted(_TOP_KEYS))})")
    name = raw.get("name")
    if not isinstance(name, str) or not name or "/" in name or name.startswith("."):
        raise err("name", f"expected a plain, non-empty name, got {_show(name)}")
    description = raw.get("description", "")
    if not isinstance(description, str):
        raise err("description", f"expected a string, got {_show(description)}")
    runs = raw.get("runs")
    if isinstance(runs, bool) or not isinstance(runs, int) or not 1 <= runs <= MAX_RUNS:
        raise err("runs", f"expected an integer in [1, {MAX_RUNS}], got {_show(runs)}")
    seed = raw.get("seed")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise err("seed", f"expected an integer >= 0, got {_show(seed)}")
    if runner is None:
        runner = raw.get("runner", None)
        runner = default_runner() if runner is None else runner
    if runner not in RUNNERS:
        raise err("runner", f"expected one of {', '.join(RUNNERS)}, got {_show(runner)}")
    timeout = raw.get("timeout", 600.0)
    if not _num(timeout) or not 0 < timeout <= MAX_TIMEOUT:
        raise err("timeout", f"expected a number of seconds in (0, {MAX_TIMEOUT:g}], got "
                  f"{_show(timeout)}")
    return name, description, runs, seed, runner, timeout


def _dispersions(raw: dict, err, path: Path, runner: str) -> list[Dispersion]:
    """[dispersions] (scenario key paths) and [plant_scaling]."""
    from mavigc.mission.campaign.plantscale import scale_names

    dispersions: list[Dispersion] = []
    disp = raw.get("dispersions", {})
    if not isinstance(disp, dict):
        raise err("dispersions", f"expected a table of key path = distribution, got "
                  f"{_show(disp)}")
    for key, data in disp.items():
        fkey = f'dispersions."{key}"'
        try:
            _parse_key(key)
        except ValueError as exc:
            raise err(fkey, str(exc)) from None
        d = _distribution(err, data, fkey)
        if key.rsplit(".", 1)[-1].split("[")[0] in _FILE_KEYS:
            d = _files(err, path, d, fkey)
        dispersions.append(Dispersion(key, "key", key, d, fkey))
    scal = raw.get("plant_scaling", {})
    if not isinstance(scal, dict):
        raise err("plant_scaling", f"expected a table of parameter = distribution, got "
                  f"{_show(scal)}")
    names = scale_names()
    for key, data in scal.items():
        fkey = f"plant_scaling.{key}"
        if key not in names:
            raise err(fkey, "not a plant parameter or scaling group (see docs/campaigns.md: "
                      "a key of the plant data file, 'inertia', or "
                      "'<elevator|rudder|thrust>_effectiveness')")
        d = _distribution(err, data, fkey)
        if d.kind in ("choice", "grid", "constant"):
            vals = d.args["values"] if "values" in d.args else [d.args["value"]]
            if not all(_num(v) for v in vals):
                raise err(fkey, "expected numeric factors")
        if runner == "fmu" and key.endswith("_effectiveness"):
            raise err(fkey, "control effectiveness needs runner = \"direct\" (it scales the "
                      "commands inside the in-process plant; an FMU's cannot be)")
        dispersions.append(Dispersion(fkey, "scale", key, d, fkey))
    return dispersions


def _table(data, key: str, allowed: set[str], err) -> dict:
    """`data` if it is a table with only `allowed` keys, else the error naming the key."""
    if not isinstance(data, dict):
        raise err(key, f"expected a table, got {_show(data)}")
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise err(f"{key}.{unknown[0]}", f"unknown key (allowed: {', '.join(sorted(allowed))})")
    return data


def _wind(raw: dict, err) -> tuple[WindSpec, list[Dispersion]] | None:
    """[wind]: the spec and its two dispersions (speed, from), or None."""
    if "wind" not in raw:
        return None
    w = _table(raw["wind"], "wind", _WIND_KEYS, err)
    if w.get("initial") not in ("air", "ground"):
        raise err("wind.initial", "expected \"air\" (the scenario's init_u, init_v, "
                  "init_w are relative to the air) or \"ground\" (relative to NED, as "
                  f"the scenario says), got {_show(w.get('initial'))}")
    dispersions = []
    if "from" in w and "from_deg" in w:
        raise err("wind.from_deg", "give the direction once: from_deg [deg] (as a scenario's "
                  "wind_from_deg) or from [rad], not both")
    frm = "from_deg" if "from_deg" in w else "from"
    for part in ("speed", frm):
        if part not in w:
            raise err(f"wind.{part}", "missing (speed [m/s], and from_deg [deg] or from [rad]: "
                      "the direction the wind blows from, clockwise from north)")
        d = _distribution(err, w[part], f"wind.{part}")
        vals = d.args.get("values", [d.args.get("value", 0.0)])
        if not all(_num(v) for v in vals):
            raise err(f"wind.{part}", "expected numbers")
        dispersions.append(Dispersion(f"wind.{part}", "wind", part, d, f"wind.{part}"))
    keys = {}
    for k, default in (("north_key", "plant.parameters.wind_north"),
                       ("east_key", "plant.parameters.wind_east")):
        keys[k] = w.get(k, default)
        if not isinstance(keys[k], str):
            raise err(f"wind.{k}", f"expected a key path, got {_show(keys[k])}")
        try:
            _parse_key(keys[k])
        except ValueError as exc:
            raise err(f"wind.{k}", str(exc)) from None
    return WindSpec(w["initial"], keys["north_key"], keys["east_key"]), dispersions


def _output(raw: dict, err) -> tuple[str | None, bool, float]:
    """[output]: dir, plots, track_period."""
    ou = _table(raw.get("output", {}), "output", _OUTPUT_KEYS, err)
    out_dir = ou.get("dir")
    if out_dir is not None and (not isinstance(out_dir, str) or not out_dir):
        raise err("output.dir", f"expected a folder name, got {_show(out_dir)}")
    plots = ou.get("plots", True)
    if not isinstance(plots, bool):
        raise err("output.plots", f"expected true or false, got {_show(plots)}")
    track = ou.get("track_period", 1.0)
    if not _num(track) or track <= 0:
        raise err("output.track_period", f"expected a number of seconds > 0, got "
                  f"{_show(track)}")
    return out_dir, plots, track


def _bases(raw: dict, err, path: Path, digest, controller) -> list[BaseScenario]:
    """The base scenarios, each loaded like `mav-igc run` would (its FMUs: per run)."""
    scen_list = raw.get("scenarios")
    if not isinstance(scen_list, list) or not scen_list or not all(
            isinstance(s, str) for s in scen_list):
        raise err("scenarios", f"expected a non-empty list of scenario files, got "
                  f"{_show(scen_list)}")
    bases = []
    for i, s in enumerate(scen_list):
        sp = _resolve(path, s)
        if sp is None:
            raise err(f"scenarios[{i}]", f"scenario file {s!r} not found (relative to the "
                      "campaign file, the repository root or the working directory)")
        data = read_bytes(sp, "scenario file")
        try:
            doc = tomllib.loads(decode(data, sp))
        except (tomllib.TOMLDecodeError, FileReadError):
            doc = None
        if controller is not None and isinstance(doc, dict):
            doc["controller"] = copy.deepcopy(dict(controller))
        try:
            sc = load_scenario(sp, check_fmus=False, data=doc if controller else None)
        except InputError as exc:
            raise err(f"scenarios[{i}]", str(exc)) from None
        digest.update(data)
        bases.append(BaseScenario(sp, sc.name, doc, hashlib.sha256(data).hexdigest(),
                                  len(sc.waypoints)))
    return bases


def _files(err, path: Path, d: Distribution, fkey: str) -> Distribution:
    """File-valued dispersions: names relative to the campaign file, made absolute."""
    def fix(v, where):
        if not isinstance(v, str):
            raise err(where, f"expected a file name, got {_show(v)}")
        if v == "":
            return v  # "" = the component's packaged default
        p = _resolve(path, v)
        if p is None:
            raise err(where, f"file {v!r} not found (relative to the campaign file, the "
                      "repository root or the working directory)")
        return str(p)

    args = dict(d.args)
    if "values" in args:
        args["values"] = [fix(v, f"{fkey}.values[{i}]") for i, v in enumerate(args["values"])]
    elif "value" in args:
        args["value"] = fix(args["value"], f"{fkey}.value" if d.kind == "constant" else fkey)
    else:
        raise err(fkey, "a file-valued key takes constant, choice or grid values")
    return Distribution(d.kind, args)


def _check_runs(camp: Campaign, err, check_factors, start: int = 0) -> None:
    """Every run's scenario, validated as a file would be, before anything runs.

    Structure (the scenario's keys, types and values) for every run; the system (the
    parameters exist in the components, their types) once per distinct set of the
    non-numeric values, since numbers of one type cannot change whether it builds.
    """
    by_column = {d.column: d for d in camp.dispersions}
    built: set = set()
    for i in range(start, camp.runs):
        spec = camp.run(i)
        base = camp.scenarios[spec.scenario]
        try:
            doc, _ = camp.scenario_doc(spec)
        except ValueError as exc:
            bad = next((d for d in camp.dispersions if d.kind == "key"), None)
            raise err(bad.file_key if bad else "dispersions", str(exc)) from None
        try:
            sc = load_scenario(base.path, check_fmus=camp.runner == "fmu", data=doc)
            shape = (spec.scenario, tuple(
                (k, type(v).__name__, v if not _num(v) else None)
                for k, v in spec.values.items() if by_column[k].kind == "key"))
            if shape not in built:
                # native: checked as in process (it flies the same components, and in
                # process where a role has no native build); its FMUs built here, once
                build_system(sc, direct=camp.runner != "fmu")
                if camp.runner == "native":
                    from mavigc.mission.native import plan

                    plan(sc)
                built.add(shape)
        except InputError as exc:
            raise err(_culprit(camp, str(exc)), f"run {i}: {exc}") from None
        factors = camp.plant_factors(spec)
        if factors:
            try:
                check_factors(factors, dict(sc.component("plant").parameters),
                              str(sc.component("controller").parameters.get("gain_file", "")))
            except InputError as exc:
                raise err(_culprit(camp, str(exc), "scale"), f"run {i}: {exc}") from None


def _culprit(camp: Campaign, message: str, kind: str = "key") -> str:
    """The campaign key a scenario message is about (its key path appears in it)."""
    for d in camp.dispersions:
        if d.kind == kind and (f"'{d.target}'" in message or d.target in message
                               or d.target.rsplit(".", 1)[-1] in message):
            return d.file_key
    if kind == "key" and camp.wind is not None:
        for part, key in (("north_key", camp.wind.north_key), ("east_key", camp.wind.east_key)):
            if key in message or key.rsplit(".", 1)[-1] in message:
                return f"wind.{part}"
        if "init_" in message and camp.wind.initial == "air":
            return "wind.initial"
    return "dispersions" if kind == "key" else "plant_scaling"


def canonical(obj: Any) -> str:
    """A stable JSON text of plain data (for digests and the identity check)."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"))
