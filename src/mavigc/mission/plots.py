"""PNG plots of a mission run, laid out like the paper's figures (section V).

Each plot answers one question; its title says the mission's outcome (right, green when
complete, red otherwise) and a run that did not complete has a red line where it ended.

xy.png          Where did it fly? Ground track (east horizontal, north vertical, equal
                aspect) coloured by the supervisor's mode (IGC / roll-hold), the planned
                legs, the start with its initial heading, the waypoints (coincident ones
                share one label, e.g. "0, 6") with their r_t circles and reach times, where
                each waypoint was reached and where the mode switched, where a failed
                run ended, and the steady wind (an arrow the way the air moves, its speed
                and where it blows from) when there is one.
miss_rho.png    Is the guidance converging? Miss distance d [m] and rho [deg] with the
                +-rho_switch band; roll-hold periods shaded, waypoint events marked.
states.png      Is the attitude sane? Bank phi with phi_ref (the roll-hold holds it),
                pitch theta, heading psi (wrapped to one turn, compass ticks; the bearing
                to the active waypoint beside it) and the body rates.
inputs.png      Are the controls within their limits, and what do they do? Elevator /
                rudder [deg], thrust [N]: the command (dashed, on top) and the actual value,
                each axis zoomed on what they do, the trim as a dotted line, the limits
                drawn when near and named in the legend when off the axis (share of time
                at a limit); airspeed with the stall line.
altitude.png    Is the altitude held? h [m] and h_ref (one value, or one per waypoint);
                the ground-contact line when the run came near it.
A panel whose signals were not recorded is left out. Matplotlib's Agg backend only.

A run of up to `MAX_ROWS` rows is drawn from every row. A longer one is read in one
streaming pass (`RunResult.chunks`, so the plots of a run of any length hold the same
memory) and each line is drawn from the least and the greatest value of every bucket of
rows, in time order (about `MAX_ROWS` points: a one-tick spike still shows); the ground
track and the lines combining signals from every bucket's first row; mode switches,
roll-hold periods and the last values are exact.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mavigc.cosim.result import CHUNK_ROWS, short_reason

__all__ = ["PlotContext", "make_plots", "wrap_deg", "heading_cut", "waypoint_labels",
           "PLOT_FILES", "MAX_ROWS"]

#: the plots of a run, in the order they are drawn
PLOT_FILES = ("xy.png", "miss_rho.png", "states.png", "inputs.png", "altitude.png")
#: a run with more rows is drawn from bucket extremes (module doc)
MAX_ROWS = 20_000

_OK, _BAD, _HOLD = "#2ca02c", "#d62728", "#ff7f0e"
_PATH = "#1f77b4"


@dataclass(frozen=True)
class PlotContext:
    """What the plots draw besides the signals, from the mission that flew (not copies).

    waypoints: ((north, east), ...) [m]; r_t: reach radius [m] or None.
    limits: {"elevator": (lo, hi) [rad], "rudder": (lo, hi) [rad], "thrust": (lo, hi) [N]}
        of the plant that flew (its data file); empty: none drawn.
    stall_speed [m/s] (the scenario's stop condition), rho_switch [rad] (the supervisor's),
    h_ref [m]: one altitude, or one per waypoint (drawn as the active waypoint's), or None.
    min_altitude [m]: the ground-contact stop (drawn when the run came within 5 m of it).
    wind: (north, east) [m/s] of the steady wind, relative to NED, or None.
    trim: {"elevator": rad, "rudder": rad, "thrust": N} the controller's trim, or None.
    """

    waypoints: tuple = ()
    r_t: float | None = None
    limits: dict | None = None
    stall_speed: float | None = None
    rho_switch: float | None = None
    h_ref: float | Sequence[float] | None = None
    min_altitude: float | None = None
    wind: tuple[float, float] | None = None
    trim: dict | None = None


def wrap_deg(x_deg, low: float = -180.0) -> np.ndarray:
    """Angles [deg] wrapped into [low, low + 360)."""
    return np.mod(np.asarray(x_deg, dtype=float) - low, 360.0) + low


def heading_cut(psi_deg) -> float:
    """Where to cut the heading circle [deg]: 0 (a compass, 0-360) unless the heading
    dwells near north and would cross it over and over; then the multiple of 15 deg it
    crosses least (a turn, not a leg it flies along, takes the wrap)."""
    psi = np.asarray(psi_deg, dtype=float)
    psi = psi[np.isfinite(psi)]
    if len(psi) < 2:
        return 0.0
    counts = {float(c): int(np.sum(np.abs(np.diff(wrap_deg(psi, c))) > 180.0))
              for c in np.arange(0.0, 360.0, 15.0)}
    least = min(counts.values())
    if counts[0.0] <= least + 2:
        return 0.0
    return min(counts, key=lambda c: (counts[c], c))


def _broken(y: np.ndarray, jump: float = 180.0) -> np.ndarray:
    """y with NaN inserted where it wraps (no vertical line across the plot)."""
    y = np.asarray(y, dtype=float).copy()
    k = np.nonzero(np.abs(np.diff(y)) > jump)[0]
    y[k + 1] = np.nan
    return y


def _outcome(summary: dict) -> tuple[str, str]:
    """(text, colour) of the mission's outcome, for the titles."""
    wps = summary.get("waypoints") or []
    n_ok = sum(w["status"] in ("reached", "infeasible") for w in wps)
    status = summary.get("status", "")
    if status == "complete":
        return (f"COMPLETE: {n_ok} of {len(wps)} waypoints in "
                f"{summary.get('sim_time_s', 0):.1f} s", _OK)
    return (f"{status.upper()}: {short_reason(summary.get('reason', ''))}; "
            f"{n_ok} of {len(wps)} waypoints", _BAD)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) index pairs of the True runs of mask (end exclusive)."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    d = np.diff(m.astype(int))
    return list(zip(np.nonzero(d == 1)[0], np.nonzero(d == -1)[0], strict=True))


def waypoint_labels(waypoints, statuses) -> list[tuple[float, float, list[int], str]]:
    """One label per waypoint position: (north, east, indices, text). Coincident waypoints
    share it, one line each: "index: time reached", or "index: status [time]"."""
    status_of = {w["index"]: w for w in statuses}
    by_pos: dict[tuple[float, float], list[int]] = {}
    for i, (wn, we) in enumerate(waypoints):
        by_pos.setdefault((float(wn), float(we)), []).append(i)
    out = []
    for (wn, we), idx in by_pos.items():
        lines = []
        for i in idx:
            w = status_of.get(i, {})
            st, tt = w.get("status", "pending"), w.get("time_s")
            when = "" if tt is None else f" {tt:.1f} s"
            lines.append(f"{i}:{when}" if st == "reached" else f"{i}: {st}{when}")
        out.append((wn, we, idx, "\n".join(lines)))
    return out


def _label_side(start, wps: np.ndarray, i: int, centre: np.ndarray) -> np.ndarray:
    """Unit (north, east) direction from waypoint i to its label: across the route, on the
    side of the waypoints' centre (inside a closed route), else on the right of travel."""
    prev = np.asarray(start, dtype=float) if i == 0 else wps[i - 1]
    nxt = wps[i + 1] if i + 1 < len(wps) else wps[i]
    tang = nxt - prev
    if float(np.hypot(*tang)) < 1e-9:
        tang = wps[i] - prev
    if float(np.hypot(*tang)) < 1e-9:
        return np.array([1.0, 1.0]) / np.sqrt(2.0)
    tang = tang / np.hypot(*tang)
    right = np.array([-tang[1], tang[0]])  # (north, east) of travel rotated clockwise
    inward = centre - wps[i]
    if float(np.hypot(*inward)) > 1e-6 and abs(float(np.dot(inward, right))) > 1e-6:
        return right if np.dot(inward, right) > 0 else -right
    return right


class _Series:
    """The signals the plots draw, read in one streaming pass (module doc).

    t, sig: aligned rows (every row, or every bucket's first row and the last row);
    line(name): (t, y) of one signal (every row, or the bucket extremes);
    last: the last row's values; switches: (north, east) where the mode changed;
    holds: (t start, t end) of each roll-hold period (mode == 1).
    """

    def __init__(self, result, names):
        names = [n for n in dict.fromkeys(names) if result.has(n)]
        n = result.n_rows
        self.n = n
        self.exact = n <= MAX_ROWS
        m = 1 if self.exact else int(math.ceil(n / (MAX_ROWS // 2)))
        self.step = m
        size = m * max(1, CHUNK_ROWS // m)
        col = {x: j for j, x in enumerate(names)}
        ts, rows, env_t, env_y = [], [], {x: [] for x in names}, {x: [] for x in names}
        self.switches: list[tuple[float, float]] = []
        self.holds: list[tuple[float, float]] = []
        mode_j = col.get("supervisor.mode")
        ne = (col.get("plant.north"), col.get("plant.east"))
        prev_mode, hold_from, t_prev = None, None, None
        last = None
        for _a, t, block in result.chunks(names, size=size) if names else ():
            ts.append(t[::m].copy())  # copies: a view would keep the whole block alive
            rows.append(block[::m].copy())
            if not self.exact:
                self._envelope(t, block, m, names, env_t, env_y)
            if mode_j is not None:
                mode = block[:, mode_j]
                before = np.concatenate([[mode[0] if prev_mode is None else prev_mode],
                                         mode[:-1]])
                changed = np.flatnonzero(mode != before)
                if prev_mode is None:
                    changed = changed[changed > 0]
                if None not in ne:
                    self.switches += [(float(block[k, ne[0]]), float(block[k, ne[1]]))
                                      for k in changed]
                held = mode == 1
                was = np.concatenate([[prev_mode == 1], held[:-1]])
                for k in np.flatnonzero(held != was):  # in time order: starts and ends
                    if held[k]:
                        hold_from = float(t[k])
                    else:
                        self.holds.append((hold_from, float(t[k])))
                        hold_from = None
                prev_mode = mode[-1]
            last, t_prev = block[-1], float(t[-1])
        if hold_from is not None:
            self.holds.append((hold_from, t_prev))
        if ts and (n - 1) % m:  # the last row is always drawn
            ts.append(np.array([t_prev]))
            rows.append(last[None, :])
        self.t = np.concatenate(ts) if ts else np.zeros(0)
        data = np.vstack(rows) if rows else np.zeros((0, len(names)))
        self.sig = {x: data[:, j] for x, j in col.items()}
        self.last = {x: float(last[j]) for x, j in col.items()} if last is not None else {}
        self._lines = ({x: (self.t, self.sig[x]) for x in names} if self.exact else
                       {x: (np.concatenate(env_t[x]), np.concatenate(env_y[x]))
                        for x in names})

    @staticmethod
    def _envelope(t, block, m, names, env_t, env_y) -> None:
        """Per bucket of m rows: the rows of its least and greatest value (time order)."""
        nb = len(t) // m
        for j, x in enumerate(names):
            y = block[:, j]
            keep = []
            if nb:
                yb = y[:nb * m].reshape(nb, m)
                lo = np.argmin(np.where(np.isnan(yb), np.inf, yb), axis=1)
                hi = np.argmax(np.where(np.isnan(yb), -np.inf, yb), axis=1)
                base = np.arange(nb) * m
                keep.append(np.sort(np.stack([base + lo, base + hi], axis=1), axis=1).ravel())
            if len(t) > nb * m:  # a last, partial bucket: its rows whole
                keep.append(np.arange(nb * m, len(t)))
            k = np.concatenate(keep) if keep else np.zeros(0, dtype=int)
            env_t[x].append(t[k])
            env_y[x].append(y[k])

    def has(self, name: str) -> bool:
        return name in self.sig

    def line(self, name: str, f=None):
        t, y = self._lines[name]
        return t, (y if f is None else f(y))


_NAMES = ("plant.north", "plant.east", "plant.psi", "plant.phi", "plant.theta", "plant.p",
          "plant.q", "plant.r", "plant.h", "plant.airspeed", "plant.elevator", "plant.rudder",
          "plant.thrust", "plant.sat_time_elevator", "plant.sat_time_rudder",
          "plant.sat_time_thrust", "controller.elevator_cmd", "controller.rudder_cmd",
          "controller.thrust_cmd", "supervisor.mode", "supervisor.miss_distance",
          "supervisor.rho", "supervisor.phi_ref", "supervisor.waypoint_index")


class _Stop(Exception):
    """after_each asked to stop (an interrupt): the plots written so far stay."""


def _wrapped(label: str, width: int) -> str:
    """A legend label in lines of at most `width` characters (its own line breaks kept)."""
    import textwrap

    if label.startswith("_"):  # matplotlib's "no label"
        return label
    return "\n".join(textwrap.fill(part, width) for part in label.split("\n"))


def _compass(from_rad: float) -> str:
    """'270 deg (W)': a direction [rad clockwise from north] for a person."""
    deg = float(np.rad2deg(from_rad)) % 360.0
    point = ["N", "NE", "E", "SE", "S", "SW", "W", "NW"][int((deg + 22.5) // 45) % 8]
    return f"{deg:.0f} deg ({point})"


class _Figures:
    """What the plots of one run share (the signals, the outcome, the layout, the files
    written so far); one method per plot, each drawing it and saving it or, when its
    signals were not recorded, nothing."""

    # legends beside the axes (right): never over the data, and no "best" placement,
    # whose search over every point of every line cost a third of the drawing
    side = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0,
            "fontsize": 7}
    narrow = {"left": 0.09, "right": 0.76, "top": 0.93, "bottom": 0.08, "hspace": 0.12}

    def __init__(self, out, result, summary, context, after_each):
        import matplotlib.pyplot as plt

        self.plt = plt
        self.out, self.summary, self.after_each = out, summary, after_each
        self.ctx = ctx = context or PlotContext()
        self.waypoints, self.r_t = tuple(ctx.waypoints or ()), ctx.r_t
        self.limits = ctx.limits or {}
        self.trim = ctx.trim or {}
        self.series = series = _Series(result, _NAMES)
        self.t, self.sig = series.t, series.sig
        self.line = series.line
        self.name = summary.get("scenario", "")
        self.outcome, self.outcome_color = _outcome(summary)
        complete = summary.get("status") == "complete"
        self.t_end = float(result.sim_time_s)
        self.end_label = None if complete else short_reason(summary.get("reason", ""))
        self.mode = self.sig.get("supervisor.mode")
        self.events = [(w["time_s"], w["index"], w["status"])
                       for w in summary.get("waypoints", []) if w.get("time_s") is not None]
        self.written: list[Path] = []
        self.coarse = "" if series.exact else f" (drawn from {series.n} rows: extremes of " \
            f"each {series.step} rows)"
        self.with_top: set[int] = set()  # axes with the waypoint index on a top axis

    # ---- shared by the plots --------------------------------------------------------------

    def titles(self, ax, what):
        pad = 14 if id(ax) in self.with_top else 6
        ax.set_title(f"{self.name}: {what}", loc="left", fontsize=10, pad=pad)
        # a long reason (13 waypoints pending: their list) would run into the left title
        outcome = self.outcome
        shown = outcome if len(outcome) <= 52 else outcome[:49] + "..."
        ax.set_title(shown, loc="right", fontsize=8, color=self.outcome_color, pad=pad)

    def legend(self, ax, **kw):
        """The legend beside the axes, its labels wrapped to the room there."""
        h, lab = ax.get_legend_handles_labels()
        width = 40 if kw.get("fontsize") == 8 else 30
        ax.legend(h, [_wrapped(x, width) for x in lab], **{**self.side, **kw})

    def save(self, fig, fname, margins):
        fig.subplots_adjust(**margins)  # fixed margins: tight_layout cost a quarter
        p = Path(self.out) / fname
        try:
            fig.savefig(p, dpi=110)
        except OSError as exc:
            raise OSError(exc.errno, exc.strerror, fname) from None
        finally:
            self.plt.close(fig)
        self.written.append(p)
        if self.after_each is not None and not self.after_each(p):
            raise _Stop

    def time_marks(self, axes, label_top=True, hold=True):
        """Roll-hold shading, waypoint events (labelled on the top axis), the end."""
        events = self.events
        for j, a in enumerate(axes):
            if hold:
                for k, (s, e) in enumerate(self.series.holds):
                    a.axvspan(s, e, color=_HOLD, alpha=0.12, lw=0,
                              label="roll-hold mode" if j == 0 and k == 0 else None)
            if events:  # one collection per axis, however many events
                a.vlines([te for te, _i, _st in events], 0, 1,
                         transform=a.get_xaxis_transform(), colors="0.45", lw=0.6,
                         linestyles=":")
            if label_top and j == 0 and events:  # the waypoint index on a top axis
                top = a.secondary_xaxis("top")
                every = -(-len(events) // 20)  # at most 20 labels: they must not overlap
                shown = events[::every]
                top.set_xticks([te for te, _i, _st in shown],
                               [f"{i}" if st == "reached" else f"{i} {st}"
                                for _te, i, st in shown], fontsize=7, color="0.3")
                top.tick_params(length=2, pad=1)
                self.with_top.add(id(a))
                a.plot([], [], ls=":", color="0.45", lw=0.8,
                       label="waypoint event\n(index above)")
            if self.end_label:
                a.axvline(self.t_end, color=_BAD, lw=1.2,
                          label=self.end_label if j == 0 else None)

    # ---- xy: where did it fly? ------------------------------------------------------------

    def xy(self) -> None:
        from matplotlib.lines import Line2D

        series, sig, r_t = self.series, self.sig, self.r_t
        if not (series.has("plant.north") and series.has("plant.east") and len(self.t)):
            return
        north, east = sig["plant.north"], sig["plant.east"]
        fig, ax = self.plt.subplots(figsize=(9.5, 6.2))
        handles = []
        self._flown(ax, north, east)
        start = (north[0], east[0])
        span = self._waypoint_marks(ax, start, north, east)
        self._waypoint_events(ax, north, east)
        self._start_and_end(ax, start, north, east, span)
        if r_t:
            handles.append(Line2D([], [], ls="none", marker="o", ms=13, mfc="none", mec=_BAD,
                                  mew=0.9, label=f"reach radius r_t = {r_t:g} m"))
        handles += self._wind(ax)
        h, lab = ax.get_legend_handles_labels()
        wp_handle = Line2D([], [], ls="none", marker="o", ms=7, mfc="none", mec=_BAD, mew=1.2,
                           label="waypoint  (label: index: time reached)")
        ax.legend(h + [wp_handle] + handles,
                  [_wrapped(x, 40) for x in lab + [wp_handle.get_label()]
                   + [x.get_label() for x in handles]], **{**self.side, "fontsize": 8})
        ax.set_aspect("equal", adjustable="datalim")
        ax.margins(0.06)
        ax.set_xlabel("east [m]" + self.coarse)
        ax.set_ylabel("north [m]")
        self.titles(ax, "ground track")
        ax.grid(True, alpha=0.3)
        self.save(fig, "xy.png", {"left": 0.08, "right": 0.68, "top": 0.93, "bottom": 0.09})

    def _flown(self, ax, north, east) -> None:
        """The track, coloured by the mode when it was recorded, and the mode switches."""
        mode, series = self.mode, self.series
        if mode is None:
            ax.plot(east, north, "-", color=_PATH, lw=1.5, label="flown")
            return
        for value, color, label in ((0, _PATH, "flown, IGC mode"),
                                    (1, _HOLD, "flown, roll-hold mode")):
            sel = mode == value
            sel = sel | np.concatenate([[False], sel[:-1]])  # join at the switches
            if sel.any():
                ax.plot(np.where(sel, east, np.nan), np.where(sel, north, np.nan),
                        "-", color=color, lw=1.5, label=label)
        if series.switches:
            sw = np.asarray(series.switches)
            ax.plot(sw[:, 1], sw[:, 0], "D", ms=4, mfc="white", mec="k", mew=0.8,
                    label=f"mode switch ({len(sw)})", zorder=4)

    def _waypoint_marks(self, ax, start, north, east) -> float:
        """The planned legs and the waypoints with their labels and r_t circles; the span
        of the plot [m] (the scale of the offsets and arrows)."""
        waypoints, r_t = self.waypoints, self.r_t
        if waypoints:
            legs = np.array([start, *waypoints], dtype=float)
            ax.plot(legs[:, 1], legs[:, 0], "--", color="0.55", lw=0.9, zorder=1,
                    label="planned legs (start, then 0, 1, ...)")
        wp_arr = np.array(waypoints, dtype=float) if waypoints else np.zeros((0, 2))
        centre = wp_arr.mean(axis=0) if len(wp_arr) else np.zeros(2)
        span = max(float(np.ptp(east)), float(np.ptp(north)),
                   float(np.ptp(wp_arr[:, 1])) if len(wp_arr) else 0.0,
                   float(np.ptp(wp_arr[:, 0])) if len(wp_arr) else 0.0, 1.0)
        # waypoints: one marker and one label per position (rectangle: "0: 9.0 s / 6: ...")
        for wn, we, idx, text in waypoint_labels(waypoints, self.summary.get("waypoints", [])):
            ax.plot(we, wn, "o", mfc="none", mec=_BAD, ms=7, mew=1.2, zorder=5)
            if r_t:
                ax.add_patch(self.plt.Circle((we, wn), r_t, color=_BAD, fill=False, ls=":",
                                             lw=0.9))
            dn, de = _label_side(start, wp_arr, idx[0], centre)
            off = (r_t or 0.02 * span) + 0.015 * span
            ax.annotate(text, (we + de * off, wn + dn * off), fontsize=8,
                        ha="center" if abs(de) < 0.4 else ("left" if de > 0 else "right"),
                        va="center" if abs(dn) < 0.4 else ("bottom" if dn > 0 else "top"),
                        bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "0.7",
                              "alpha": 0.85}, zorder=6)
        return span

    def _waypoint_events(self, ax, north, east) -> None:
        """Where each waypoint event happened (the MAV's position then)."""
        kinds = {"reached": ("o", _OK, "reached here"), "infeasible": ("s", _HOLD,
                                                                       "declared infeasible"),
                 "missed": ("X", _BAD, "missed here")}
        for kind, (mk, color, label) in kinds.items():
            ts = [te for te, _i, st in self.events if st == kind]
            if ts:
                k = np.clip(np.searchsorted(self.t, ts), 0, len(self.t) - 1)
                ax.plot(east[k], north[k], mk, color=color, ms=6, mec="k", mew=0.5,
                        zorder=7, label=f"waypoint {label} ({len(ts)})")

    def _start_and_end(self, ax, start, north, east, span) -> None:
        """The start with its initial heading; where a run that did not complete ended."""
        psi0 = float(self.sig["plant.psi"][0]) if self.series.has("plant.psi") else None
        ax.plot(start[1], start[0], "s", color="k", ms=7, zorder=7,
                label="start" + ("" if psi0 is None else
                                 f", heading {wrap_deg(np.rad2deg(psi0), 0.0):.0f} deg"))
        if psi0 is not None:
            arrow = 0.08 * span
            ax.annotate("", (start[1] + arrow * np.sin(psi0), start[0] + arrow * np.cos(psi0)),
                        (start[1], start[0]), zorder=7,
                        arrowprops={"arrowstyle": "-|>", "color": "k", "lw": 1.5})
        if self.end_label:
            ax.plot(east[-1], north[-1], "X", color=_BAD, ms=11, mec="k", mew=0.8, zorder=8,
                    label=f"end: {self.end_label}")

    def _wind(self, ax) -> list:
        """The steady wind in the axes' corner; its legend handle (none in still air)."""
        from matplotlib.lines import Line2D

        wind = self.ctx.wind
        if not (wind is not None and math.hypot(*wind) > 1e-9):
            return []
        wn_, we_ = float(wind[0]), float(wind[1])
        speed = math.hypot(wn_, we_)
        frm = math.atan2(-we_, -wn_)  # where it blows from, clockwise from north
        # in the axes' corner (lower right), the way the air moves, 0.1 of the axes
        cx, cy = 0.9, 0.12
        ux, uy = we_ / speed, wn_ / speed
        ax.annotate("", (cx + 0.06 * ux, cy + 0.06 * uy), (cx - 0.06 * ux, cy - 0.06 * uy),
                    xycoords="axes fraction", zorder=9,
                    arrowprops={"arrowstyle": "-|>", "color": "#17becf", "lw": 2.5})
        ax.text(cx, cy - 0.085, f"wind {speed:.1f} m/s\nfrom {_compass(frm)}",
                transform=ax.transAxes, ha="center", va="center", fontsize=8,
                color="#0e7c86", zorder=9)
        return [Line2D([], [], color="#17becf", lw=2.5, marker=">", ms=6,
                       label=f"steady wind {speed:.1f} m/s from\n{_compass(frm)}"
                       " (arrow: where the air goes)")]

    # ---- miss distance and rho: is the guidance converging? -------------------------------

    def miss_rho(self) -> None:
        series, line, ctx = self.series, self.line, self.ctx
        if not (series.has("supervisor.miss_distance") and series.has("supervisor.rho")):
            return
        fig, (a1, a2) = self.plt.subplots(2, 1, figsize=(9, 6), sharex=True)
        a1.plot(*line("supervisor.miss_distance"), "-", color=_PATH, lw=1.2,
                label="miss distance d")
        a1.axhline(0.0, color="k", lw=0.6)
        a1.set_ylabel("miss distance d [m]\n(> 0: waypoint to the right)")
        a1.grid(True, alpha=0.3)
        a2.plot(*line("supervisor.rho", np.rad2deg), "-", color=_PATH, lw=1.2, label="rho")
        if ctx.rho_switch is not None:
            sw = float(np.rad2deg(ctx.rho_switch))
            a2.axhspan(-sw, sw, color=_OK, alpha=0.1,
                       label=f"|rho| <= {sw:g} deg: IGC mode")
        a2.set_ylabel("rho: line of sight to the\nwaypoint vs velocity [deg]")
        a2.set_xlabel("time [s]" + self.coarse)
        a2.grid(True, alpha=0.3)
        self.time_marks((a1, a2))
        self.legend(a1)
        self.legend(a2)
        self.titles(a1, "miss distance and line-of-sight angle")
        self.save(fig, "miss_rho.png", self.narrow)

    # ---- states: is the attitude sane? ----------------------------------------------------

    def states(self) -> None:
        series, line, deg = self.series, self.line, np.rad2deg
        if not all(series.has(f"plant.{n}") for n in ("phi", "theta", "psi", "p", "q", "r")):
            return
        fig, ax = self.plt.subplots(4, 1, figsize=(9, 10), sharex=True,
                                    gridspec_kw={"height_ratios": [1.2, 0.8, 1.0, 1.0]})
        tp, phi = line("plant.phi", lambda y: wrap_deg(deg(y)))
        ax[0].plot(tp, _broken(phi), "-", color=_PATH, lw=1.2, label="bank phi")
        if series.has("supervisor.phi_ref"):
            ax[0].plot(*line("supervisor.phi_ref", deg), "--", color="k", lw=0.9,
                       label="phi_ref (roll-hold\nreference)")
        ax[0].set_ylabel("bank phi [deg]")
        tt, theta = line("plant.theta", lambda y: wrap_deg(deg(y)))
        ax[1].plot(tt, _broken(theta), "-", color=_PATH, lw=1.2, label="pitch theta")
        ax[1].set_ylabel("pitch theta [deg]")
        self._heading(ax[2])
        for n, c in (("p", "#1f77b4"), ("q", "#ff7f0e"), ("r", "#2ca02c")):
            ax[3].plot(*line(f"plant.{n}", deg), "-", color=c, lw=1.0, label=n)
        ax[3].set_ylabel("body rates [deg/s]")
        ax[3].set_xlabel("time [s]" + self.coarse)
        self._finish_stack(fig, ax, "attitude and body rates", "states.png", 0.95)

    def _finish_stack(self, fig, ax, what: str, fname: str, top: float,
                      hold: bool = True) -> None:
        """A stack of time plots: the time marks, grids and legends, the title, saved."""
        self.time_marks(ax, hold=hold)
        for a in ax:
            a.grid(True, alpha=0.3)
            self.legend(a)
        self.titles(ax[0], what)
        self.save(fig, fname, {**self.narrow, "top": top, "bottom": 0.06, "hspace": 0.1})

    def _heading(self, a) -> None:
        """Heading psi wrapped to one turn (compass ticks) and the bearing to the active
        waypoint; zoomed on the sector when the course stays within one."""
        deg = np.rad2deg
        tpsi, psi = self.line("plant.psi", deg)
        cut = heading_cut(psi)
        a.plot(tpsi, _broken(wrap_deg(psi, cut)), "-", color=_PATH, lw=1.2,
               label="heading psi")
        if self.series.has("supervisor.rho"):
            los = deg(self.sig["plant.psi"]) + deg(self.sig["supervisor.rho"])
            a.plot(self.t, _broken(wrap_deg(los, cut)), "--", color="0.4", lw=0.9,
                   label="bearing to the active\nwaypoint (psi + rho)")
        shown = wrap_deg(psi, cut)
        shown = shown[np.isfinite(shown)]
        lo, hi = (float(shown.min()), float(shown.max())) if len(shown) else (cut, cut + 360)
        if hi - lo < 150.0:  # a course held within a sector: zoom on it
            pad = max(10.0, 0.15 * (hi - lo))
            a.set_ylim(lo - pad, hi + pad)
        else:  # the whole compass
            ticks = np.arange(np.ceil(cut / 90.0) * 90.0, cut + 360.0 + 1e-9, 90.0)
            a.set_yticks(ticks, [f"{v % 360:.0f} {'NESW'[int(v % 360) // 90]}"
                                 for v in ticks])
            a.set_ylim(cut, cut + 360.0)
        a.set_ylabel("heading [deg from north]")

    # ---- inputs: are the controls within their limits? ------------------------------------

    def inputs(self) -> None:
        series, ctx, limits, deg = self.series, self.ctx, self.limits, np.rad2deg
        if not all(series.has(f"plant.{n}") for n in ("elevator", "rudder", "thrust",
                                                       "airspeed")):
            return
        fig, ax = self.plt.subplots(4, 1, figsize=(9, 9.5), sharex=True)
        for a, n, lim, unit, scale in (
                (ax[0], "elevator", limits.get("elevator", ()), "deg", deg),
                (ax[1], "rudder", limits.get("rudder", ()), "deg", deg),
                (ax[2], "thrust", limits.get("thrust", ()), "N", lambda x: x)):
            self._control(a, n, lim, unit, scale)
        ta, ys = self.line("plant.airspeed")
        ax[3].plot(ta, ys, "-", color=_PATH, lw=1.2, label="airspeed")
        if ctx.stall_speed is not None:
            ax[3].axhline(ctx.stall_speed, color=_BAD, ls="--", lw=0.8,
                          label=f"stall {ctx.stall_speed:g} m/s")
        ax[3].set_ylabel("airspeed [m/s]")
        ax[3].set_xlabel("time [s]" + self.coarse)
        self._finish_stack(fig, ax, "control inputs and airspeed", "inputs.png", 0.94,
                           hold=False)

    def _control(self, a, n, lim, unit, scale) -> None:
        """One control: actual and commanded, the trim, the limits (drawn when near, else
        named in the legend, with the share of time at a limit); zoomed on what it does."""
        series, trim, line = self.series, self.trim, self.line
        cmd = f"controller.{n}_cmd"
        ta, ya = line(f"plant.{n}", scale)
        a.plot(ta, ya, "-", color=_PATH, lw=1.6, label="actual", zorder=3)
        seen = [ya]
        if series.has(cmd):
            tc, yc = line(cmd, scale)
            a.plot(tc, yc, "--", color=_HOLD, lw=1.0, label="commanded", zorder=4)
            seen.append(yc)
        if n in trim and trim[n] is not None:
            a.axhline(scale(trim[n]), color="0.35", ls=":", lw=1.0, zorder=2,
                      label=f"trim {scale(trim[n]):.3g} {unit}")
        vals = np.concatenate(seen)
        vals = vals[np.isfinite(vals)]
        lo, hi = (float(vals.min()), float(vals.max())) if len(vals) else (0.0, 1.0)
        if n in trim and trim[n] is not None:
            lo, hi = min(lo, scale(trim[n])), max(hi, scale(trim[n]))
        pad = max(0.15 * (hi - lo), 0.02 * max(abs(lo), abs(hi)), 0.05 if unit == "deg"
                  else 0.002)
        view = (lo - pad, hi + pad)
        frac = None
        key = f"plant.sat_time_{n}"
        if key in series.last and self.t_end > 0:
            frac = series.last[key] / self.t_end
        at = "" if frac is None else f"\nat a limit {100 * frac:.1f} % of the time"
        lims = [scale(v) for v in lim]
        near = [x for x in lims if view[0] - 2 * pad <= x <= view[1] + 2 * pad]
        for j, x in enumerate(near):
            a.axhline(x, color=_BAD, ls="--", lw=0.8,
                      label=("limit" + at) if j == 0 else None)
        if near:
            view = (min(view[0], *near) - pad, max(view[1], *near) + pad)
        elif lims:
            a.plot([], [], color=_BAD, ls="--", lw=0.8,
                   label="limits " + " / ".join(f"{x:.3g}" for x in lims)
                   + f" {unit}\n(off the axis)" + at)
        a.set_ylim(*view)
        a.set_ylabel(f"{n} [{unit}]")

    # ---- altitude: is it held? ------------------------------------------------------------

    def altitude(self) -> None:
        series, ctx = self.series, self.ctx
        if not series.has("plant.h"):
            return
        fig, a = self.plt.subplots(figsize=(9, 3.8))
        th, h = self.line("plant.h")
        a.plot(th, h, "-", color=_PATH, lw=1.2, label="altitude h")
        href = ctx.h_ref
        if isinstance(href, (int, float)):
            a.axhline(float(href), color="k", ls="--", lw=0.9, label=f"h_ref {href:g} m")
        elif href is not None and len(href) and series.has("supervisor.waypoint_index"):
            ti, iv = self.line("supervisor.waypoint_index")
            i = np.clip(iv.astype(int), 0, len(href) - 1)
            a.step(ti, np.asarray(href, dtype=float)[i], "--", color="k", lw=0.9,
                   where="post", label="h_ref of the active\nwaypoint")
        if ctx.min_altitude is not None and len(h) and np.nanmin(h) < ctx.min_altitude + 5:
            a.axhline(ctx.min_altitude, color=_BAD, lw=0.8, ls="-.",
                      label=f"ground contact stop\n(h <= {ctx.min_altitude:g} m)")
        a.set_ylabel("altitude h [m]")
        a.set_xlabel("time [s]" + self.coarse)
        self.time_marks([a], hold=False)
        a.grid(True, alpha=0.3)
        self.legend(a)
        self.titles(a, "altitude")
        self.save(fig, "altitude.png", {**self.narrow, "top": 0.88, "bottom": 0.14})


def make_plots(out: Path, result, summary, context: PlotContext | None = None,
               after_each=None) -> list[Path]:
    """Draw the plots into `out`; the files written, in `PLOT_FILES` order.

    after_each(path) -> bool is called after each file is written; False stops (the
    files written so far are kept). An OSError while saving names the file.
    """
    import matplotlib

    matplotlib.use("Agg")
    figures = _Figures(out, result, summary, context, after_each)
    try:
        for draw in (figures.xy, figures.miss_rho, figures.states, figures.inputs,
                     figures.altitude):  # PLOT_FILES order
            draw()
    except _Stop:
        pass
    return figures.written
