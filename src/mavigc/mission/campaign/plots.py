"""The plots of a campaign (matplotlib's Agg backend only).

trajectories.png     every run's ground track (east horizontal, north vertical, equal
                     aspect), complete runs in blue, the others in red with a cross where
                     each ended; the start, the planned legs, waypoints (coincident ones
                     share a label) and r_t (in the legend)
success.png          complete runs [%] against each dispersed variable: binned for numbers
                     (equal-count bins), per value otherwise, with the 95 % Wilson interval,
                     the runs per bin and the campaign's overall rate as a dashed line
cross_track_cdf.png  empirical CDFs of the per-run RMS and maximum cross-track error, all
                     finished runs and complete runs only; medians and 95th percentiles in
                     the legend
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mavigc.mission.campaign.spec import Campaign
from mavigc.mission.stats import wilson

__all__ = ["make_plots"]

_OK, _BAD = "#1f77b4", "#d62728"


def _numeric(values) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def _label(col: str) -> str:
    units = {"wind.speed": "wind speed [m/s]", "wind.from": "wind from [deg]",
             "wind.from_deg": "wind from [deg]",
             "plant.parameters.wind_north": "wind north [m/s]",
             "plant.parameters.wind_east": "wind east [m/s]"}
    if col in units:
        return units[col]
    if col.startswith("plant_scaling."):
        name = col.split(".", 1)[1]
        moves = {"s_xx": " (scales Iyy, Izz)", "s_yy": " (scales Ixx, Izz)",
                 "s_zz": " (scales Ixx, Iyy)"}
        return f"{name} factor{moves.get(name, '')}"
    return col


class _Plots:
    """What the plots of a campaign share (its rows, its title, the files written so far);
    one method per plot."""

    def __init__(self, campaign: Campaign, out_dir: Path, rows: list[dict]):
        import matplotlib.pyplot as plt

        self.plt = plt
        self.campaign, self.out_dir, self.rows = campaign, out_dir, rows
        self.made: list[str] = []
        self.n = n = len(rows)
        self.k = k = sum(r["status"] == "complete" for r in rows)
        self.title = f"{campaign.name}: {k}/{n} complete"

    def save(self, fig, name, layout=True):
        import io

        from mavigc.mission.campaign.store import write_atomic

        if layout:
            fig.tight_layout()
        buf = io.BytesIO()
        try:
            fig.savefig(buf, dpi=110, format="png")
        finally:
            self.plt.close(fig)
        write_atomic(Path(self.out_dir) / name, buf.getvalue())  # whole or not at all
        self.made.append(name)

    # ---- trajectories: streamed from runs.jsonl (the tracks are not kept in memory) -------

    def trajectories(self) -> None:
        fig, ax = self.plt.subplots(figsize=(9.5, 6.2))
        starts = self._tracks(ax)
        r_ts = self._scenario_marks(ax, starts)
        for sn, se in sorted(starts)[:1]:
            ax.plot(se, sn, "s", color="k", ms=7, zorder=6, label="start")
        ax.autoscale()
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("east [m]")
        ax.set_ylabel("north [m]")
        ax.set_title(f"{self.title}: ground tracks", loc="left", fontsize=10)
        ax.grid(alpha=0.3)
        self._tracks_legend(ax, r_ts)
        self.save(fig, "trajectories.png")

    def _tracks(self, ax) -> set:
        """Every run's track, complete or not, and a cross where each that did not complete
        ended; the starts ((north, east) to 0.1 m)."""
        from matplotlib.collections import LineCollection

        from mavigc.mission.campaign.store import read_rows

        alpha = max(0.05, min(0.6, 20.0 / max(self.n, 1)))
        segs: dict[bool, list] = {True: [], False: []}
        ends, starts = [], set()
        for r in read_rows(Path(self.out_dir) / "runs.jsonl", keep_track=True):
            tr = r.get("track") or []
            if len(tr) > 1:
                a = np.asarray(tr, dtype=float)
                ok = r["status"] == "complete"
                segs[ok].append(np.column_stack([a[:, 1], a[:, 0]]))
                starts.add((round(float(a[0, 0]), 1), round(float(a[0, 1]), 1)))
                if not ok:
                    ends.append(a[-1])
        for ok, color, label in ((True, _OK, "complete"), (False, _BAD, "not complete")):
            if segs[ok]:
                ax.add_collection(LineCollection(segs[ok], colors=color, linewidths=0.8,
                                                 alpha=alpha,
                                                 label=f"{label} ({len(segs[ok])})"))
        if ends:
            e = np.asarray(ends)
            ax.plot(e[:, 1], e[:, 0], "x", color=_BAD, ms=4, mew=0.8, alpha=0.8, zorder=4,
                    label=f"where a run that did not complete ended ({len(e)})")
        return starts

    def _scenario_marks(self, ax, starts) -> set:
        """Each scenario's planned legs and waypoints (one label per position) with their
        r_t circles; the r_t values drawn."""
        from mavigc.mission.scenario import load_scenario, scenario_r_t

        r_ts = set()
        for s in self.campaign.scenarios:
            sc = load_scenario(s.path, check_fmus=False, data=s.raw)
            wps, r_t = sc.waypoints, scenario_r_t(sc)
            names: dict[tuple, list[str]] = {}
            for i, (wn, we) in enumerate(wps):
                names.setdefault((wn, we), []).append(str(i))
            start = next(iter(sorted(starts)), None)
            if start is not None and wps:
                legs = np.array([start, *wps], dtype=float)
                ax.plot(legs[:, 1], legs[:, 0], "--", color="0.35", lw=0.9, zorder=3,
                        label="planned legs" if not r_ts else None)
            for (wn, we), idx in names.items():
                ax.plot(we, wn, "o", mfc="white", mec="k", ms=6, zorder=5)
                ax.annotate(", ".join(idx), (we, wn), textcoords="offset points",
                            xytext=(5, 5), fontsize=8, zorder=6,
                            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none",
                                  "alpha": 0.8})
                if r_t:
                    ax.add_patch(self.plt.Circle((we, wn), r_t, fill=False, ls="--", lw=0.7,
                                                 color="k", zorder=5))
            if r_t:
                r_ts.add(float(r_t))
        return r_ts

    @staticmethod
    def _tracks_legend(ax, r_ts) -> None:
        """The legend beside the axes: the lines, the waypoint marker and each r_t."""
        from matplotlib.lines import Line2D

        h, lab = ax.get_legend_handles_labels()
        h.append(Line2D([], [], ls="none", marker="o", mfc="white", mec="k", ms=6))
        lab.append("waypoint (label: index)")
        for r_t in sorted(r_ts):
            h.append(Line2D([], [], ls="none", marker="o", ms=13, mfc="none", mec="k",
                            mew=0.7))
            lab.append(f"reach radius r_t = {r_t:g} m")
        leg = ax.legend(h, lab, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8,
                        borderaxespad=0.0)
        for handle in leg.legend_handles:
            handle.set_alpha(1.0)

    # ---- success against each dispersed variable ------------------------------------------

    def success(self) -> None:
        campaign, rows, n, k = self.campaign, self.rows, self.n, self.k
        # the wind's north and east components follow from its speed and direction: their
        # panels would repeat those two
        derived = ({campaign.wind.north_key, campaign.wind.east_key}
                   if campaign.wind is not None else set())
        cols = [c for c in campaign.columns()
                if c not in derived and len({repr(r.get(c)) for r in rows}) > 1]
        if len(campaign.scenarios) > 1:
            cols = ["scenario", *cols]
        if not cols:
            return
        overall = k / n if n else None
        nc = 2 if len(cols) in (2, 4) else min(3, len(cols))
        nr = math.ceil(len(cols) / nc)
        fig, axes = self.plt.subplots(nr, nc, figsize=(4.4 * nc, 3.3 * nr), squeeze=False)
        for ax, col in zip(axes.flat, cols, strict=False):
            self._success_panel(ax, col, overall)
        for ax in list(axes.flat)[len(cols):]:
            ax.set_visible(False)
        handles, labels = axes.flat[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="lower center", ncol=len(handles), fontsize=8,
                   frameon=False)  # below the panels: never over a point
        fig.suptitle(f"{self.title}: success against each dispersed value (bars: 95 % "
                     "Wilson interval; numbers below 0: runs per bin)", fontsize=10)
        fig.tight_layout(rect=(0, 0.05, 1, 0.97))
        self.save(fig, "success.png", layout=False)

    def _success_panel(self, ax, col, overall) -> None:
        """Complete runs [%] against one variable, with the overall rate dashed."""
        vals = [r.get(col) for r in self.rows]
        ok = np.array([r["status"] == "complete" for r in self.rows])
        if overall is not None:
            ax.axhline(100 * overall, color="0.4", ls="--", lw=0.8,
                       label=f"all runs {100 * overall:.1f} %")
        if _numeric(vals):
            _binned(ax, col, vals, ok)
        else:
            _per_value(ax, vals, ok)
        ax.set_ylim(-13, 105)  # the strip below 0: the runs per bin
        ax.set_yticks([0, 20, 40, 60, 80, 100])
        ax.set_xlabel(_label(col))
        ax.set_ylabel("complete runs [%]")
        ax.grid(alpha=0.3)

    # ---- CDF of the cross-track error -----------------------------------------------------

    def cross_track_cdf(self) -> None:
        rows = self.rows
        fig, ax = self.plt.subplots(figsize=(8, 4.6))
        any_line = False
        for key, ls, what in (("cross_track_rms_m", "-", "RMS"), ("cross_track_max_m", "--",
                                                                    "maximum")):
            for subset, color, lab in ((rows, "k", "all finished"),
                                       ([r for r in rows if r["status"] == "complete"], _OK,
                                        "complete")):
                v = np.sort([r["metrics"][key] for r in subset
                             if r["metrics"].get(key) is not None])
                if len(v):
                    p50, p95 = np.percentile(v, 50), np.percentile(v, 95)
                    ax.step(v, 100 * np.arange(1, len(v) + 1) / len(v), where="post", ls=ls,
                            color=color, label=f"{what}, {lab} ({len(v)} runs): median "
                            f"{p50:.1f} m, 95 % below {p95:.1f} m")
                    any_line = True
        if not any_line:
            self.plt.close(fig)
            return
        for q in (50, 95):
            ax.axhline(q, color="0.6", lw=0.6, ls=":")
        ax.set_xlabel("cross-track error per run [m] (distance from the active leg)")
        ax.set_ylabel("runs at or below [%]")
        ax.set_ylim(0, 102)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
        ax.set_title(f"{self.title}: cross-track error, cumulative", loc="left", fontsize=10)
        self.save(fig, "cross_track_cdf.png")


def _rate(k: int, n: int) -> tuple[float, float, float]:
    """Complete runs [%] and the distances below and above it of the 95 % Wilson
    interval [%]."""
    a, c = wilson(k, n)
    return 100 * k / n, 100 * (k / n - a), 100 * (c - k / n)


def _binned(ax, col, vals, ok) -> None:
    """A numeric variable: the rate per equal-count bin (at the bin's mean), the runs per
    bin below 0."""
    x = np.asarray(vals, dtype=float)
    if col == "wind.from":  # radians in the file: shown in degrees
        x = np.rad2deg(x)
    nb = int(max(2, min(10, round(math.sqrt(len(x) / 4)))))
    edges = np.unique(np.quantile(x, np.linspace(0, 1, nb + 1)))
    which = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, len(edges) - 2)
    centres, rate, lo, hi, cnt = [], [], [], [], []
    for b in range(len(edges) - 1):
        sel = which == b
        if not sel.any():
            continue
        kk, nn = int(ok[sel].sum()), int(sel.sum())
        centres.append(float(np.mean(x[sel])))
        r, below, above = _rate(kk, nn)
        rate.append(r)
        lo.append(below)
        hi.append(above)
        cnt.append(nn)
    ax.errorbar(centres, rate, yerr=[lo, hi], fmt="o-", color=_OK, capsize=3,
                label="complete, 95 % interval")
    for xc, c in zip(centres, cnt, strict=True):
        ax.text(xc, -7, str(c), fontsize=7, ha="center", va="center", color="0.4")
    if col in ("wind.from", "wind.from_deg"):
        ax.set_xticks([0, 90, 180, 270, 360], ["0 N", "90 E", "180 S", "270 W", "360 N"])


def _per_value(ax, vals, ok) -> None:
    """Any other variable: one bar per value (first-seen order), the runs below 0."""
    labels = list(dict.fromkeys(vals))
    rate, lo, hi, cnt = [], [], [], []
    for v in labels:
        sel = np.array([x == v for x in vals])
        kk, nn = int(ok[sel].sum()), int(sel.sum())
        r, below, above = _rate(kk, nn)
        rate.append(r)
        lo.append(below)
        hi.append(above)
        cnt.append(nn)
    pos = np.arange(len(labels))
    ax.bar(pos, rate, yerr=[lo, hi], color=_OK, alpha=0.8, capsize=3,
           label="complete, 95 % interval")
    for xc, c in zip(pos, cnt, strict=True):
        ax.text(xc, -7, str(c), fontsize=7, ha="center", va="center", color="0.4")
    ax.set_xticks(pos, [str(v) for v in labels], fontsize=8)


def make_plots(campaign: Campaign, out_dir: Path, rows: list[dict]) -> list[str]:
    """Draw the campaign's plots (module doc) into `out_dir`; the names of the files
    written, in the order drawn."""
    import matplotlib

    matplotlib.use("Agg")
    plots = _Plots(campaign, out_dir, rows)
    plots.trajectories()
    plots.success()
    plots.cross_track_cdf()
    return plots.made
