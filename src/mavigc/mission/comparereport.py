"""The report of `mav-igc compare`: summary.md, and the plots (overlaid ground tracks of the
mission suite, the cross-track CDF and the success of each campaign).

Everything here reads what `mission.compare` computed (summary.json's document and the
flat rows): the figures in summary.md are those numbers, formatted.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from mavigc.mission.compare import METRICS

__all__ = ["summary_md", "make_plots"]


def _pct(r: dict) -> str:
    if r["rate"] is None:
        return "-"
    lo, hi = r["ci95"]
    return f"{r['k']}/{r['n']} = {100 * r['rate']:.1f} % ({100 * lo:.1f}-{100 * hi:.1f})"


def _num(v: Any, digits: int = 2) -> str:
    return "-" if v is None else f"{v:.{digits}f}"


def _p(v: Any) -> str:
    return "-" if v is None else (f"{v:.2g}" if v >= 0.001 else "<0.001")


def _success_table(camp: str, s: dict) -> list[str]:
    out = [f"### {camp}: outcomes", "",
           "| controller | runs | complete (Wilson 95 %) | complete, every waypoint reached |",
           "|---|---|---|---|"]
    for lab, c in s["controllers"].items():
        out.append(f"| {lab} | {c['runs']} | {_pct(c['complete'])} | "
                   f"{_pct(c['all_reached'])} |")
    return out + [""]


def _median_table(camp: str, s: dict) -> list[str]:
    labs = list(s["controllers"])
    out = [f"### {camp}: medians over the complete runs", "",
           "| figure | unit | " + " | ".join(labs) + " |", "|---|---|" + "---|" * len(labs)]
    for m, what, unit, _better in METRICS:
        out.append(f"| {what} | {unit} | " + " | ".join(
            _num(s["controllers"][lab]["median"][m]) for lab in labs) + " |")
    return out + [""]


def _paired_table(camp: str, s: dict, ref: str) -> list[str]:
    out = []
    for lab, p in s["paired"].items():
        t = p["outcome_sign_test"]
        out += [f"### {camp}: {lab} - {ref}, run by run", "",
                f"{p['pairs']} paired runs, {p['both_complete']} complete for both; complete "
                f"only with {ref}: {p['only_reference_complete']}, only with {lab}: "
                f"{p['only_other_complete']} (exact sign test p = {_p(t['p'])}).", "",
                "| figure | unit | pairs | median difference | bootstrap 95 % | "
                f"{lab} better / worse | sign test p |", "|---|---|---|---|---|---|---|"]
        for m, what, unit, better in METRICS:
            f = p["figures"][m]
            st = f["sign_test"]
            good, bad = ((st["negative"], st["positive"]) if better == "lower"
                         else (st["positive"], st["negative"]))
            lo, hi = f["ci95"]
            ci = "-" if lo is None else f"{lo:.2f} .. {hi:.2f}"
            out.append(f"| {what} | {unit} | {f['n']} | {_num(f['median_difference'])} | "
                       f"{ci} | {good} / {bad} | {_p(st['p'])} |")
        out.append("")
    return out


def _suite_table(rows: list[dict], labels: list[str]) -> list[str]:
    """Per mission and scheme, each controller's outcome and cross-track RMS / max [m]."""
    suite = [r for r in rows if r["campaign"] == "suite"]
    if not suite:
        return []
    out = ["## Missions, one by one (outcome; cross-track RMS / max [m]; time [s])", "",
           "| mission | scheme | " + " | ".join(labels) + " |",
           "|---|---|" + "---|" * len(labels)]
    keys = list(dict.fromkeys((r["scenario"], r["scheme"], r["index"]) for r in suite))
    by = {(r["index"], r["controller"]): r for r in suite}
    for name, scheme, i in keys:
        cells = []
        for lab in labels:
            r = by.get((i, lab))
            if r is None:
                cells.append("-")
                continue
            t = "-" if r["time_s"] is None else f"{r['time_s']:.0f}"
            cells.append(f"{r['outcome']}; {_num(r['cross_track_rms_m'], 1)} / "
                         f"{_num(r['cross_track_max_m'], 1)}; {t}")
        out.append(f"| {name} | {scheme} | " + " | ".join(cells) + " |")
    return out + [""]


def _margins_table(margins: dict) -> list[str]:
    out = ["## Margins at the plant input (disk margins; delay margin in samples)", "",
           "| controller | point | elevator | rudder | thrust | all at once | delay |",
           "|---|---|---|---|---|---|---|"]
    for lab, m in margins.items():
        if m is None:
            out.append(f"| {lab} | - | no linear design (an FMU): not computed | | | | |")
            continue
        for point, r in m.items():
            cells = [f"{r[ch]['gain_db']:.2f} dB / {r[ch]['phase_deg']:.1f} deg"
                     for ch in ("elevator", "rudder", "thrust", "all")]
            out.append(f"| {lab} | {point} | " + " | ".join(cells)
                       + f" | {r['delay_samples']:.2f} |")
    return out + [""]


def summary_md(doc: dict, plots: list[str], rows: list[dict] | None = None) -> str:
    """The comparison's summary.md from summary.json's document (and the flat rows: the
    suite's missions one by one)."""
    labels = doc["controllers"]
    ref = labels[0]
    lines = ["# Controller comparison", "",
             f"Command: `{doc['command']}`  ", f"Date: {doc['date']}; machine: "
             f"{doc['machine']}", "",
             "Controllers (each flies the same runs: same scenarios, schemes, dispersions and "
             "seeds):", ""]
    for c in doc["choices"]:
        lines.append(f"- **{c['label']}**: " + (f"component `{c['component']}`"
                                                 if c["component"] else f"FMU `{c['fmu']}`")
                     + (f", parameters {c['parameters']}" if c["parameters"] else ""))
    lines += ["", "Outcomes: *complete* is the mission run to its end (all waypoints reached "
              "or skipped by Algorithm I's feasibility rule); *every waypoint reached* counts "
              "the skipped apart. Paired differences are the other controller minus "
              f"**{ref}** over the runs both completed.", ""]
    for camp, s in doc["campaigns"].items():
        lines += [f"## Campaign `{camp}`", ""]
        lines += _success_table(camp, s) + _median_table(camp, s) + _paired_table(camp, s,
                                                                                    ref)
    lines += _suite_table(rows or [], labels) + _margins_table(doc["margins"])
    if plots:
        lines += ["## Plots", ""] + [f"![{p}]({p})" for p in plots] + [""]
    return "\n".join(lines)


# ------------------------------------------------------------------ plots
def make_plots(out: Path, runs: dict, rows: list[dict], labels: list[str],
               waypoints: dict | None = None) -> list[str]:
    """The PNGs (names relative to `out`): suite_tracks.png (each mission of the suite
    under its first scheme, every controller's track), <campaign>_cross_track_cdf.png and
    success.png."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    made = []
    if "suite" in runs:
        made.append(_tracks(plt, out, runs["suite"], labels, waypoints or {}))
    for camp in runs:
        made.append(_cdf(plt, out, camp, [r for r in rows if r["campaign"] == camp], labels))
    made.append(_success(plt, out, rows, labels, list(runs)))
    return made


def _tracks(plt, out: Path, suite: dict, labels: list[str], waypoints: dict) -> str:
    first = suite[labels[0]]
    schemes = [r.get("system.scheme") for r in first]
    keep = [i for i, r in enumerate(first) if r.get("system.scheme") == schemes[0]]
    n = len(keep)
    cols = min(4, n)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 3.0 * rows), squeeze=False)
    for ax, i in zip(axes.flat, keep, strict=False):
        for lab in labels:
            r = suite[lab][i]
            if r.get("track"):
                e = [p[1] for p in r["track"]]
                nn = [p[0] for p in r["track"]]
                ax.plot(e, nn, lw=1.0, label=lab)
        wp = waypoints.get(first[i]["scenario"], [])
        if wp:
            ax.plot([w[1] for w in wp], [w[0] for w in wp], "kx", ms=4, label="waypoints")
        ax.set_title(first[i]["scenario"], fontsize=8)
        ax.set_aspect("equal", adjustable="datalim")
        ax.tick_params(labelsize=6)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=6)
    fig.suptitle(f"ground tracks (east [m] right, north [m] up), {schemes[0]}", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "suite_tracks.png", dpi=110)
    plt.close(fig)
    return "suite_tracks.png"


def _cdf(plt, out: Path, camp: str, rows: list[dict], labels: list[str]) -> str:
    import numpy as np

    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    for lab in labels:
        v = np.sort([r["cross_track_rms_m"] for r in rows if r["controller"] == lab
                     and r["status"] == "complete" and r["cross_track_rms_m"] is not None])
        if len(v):
            ax.step(v, np.arange(1, len(v) + 1) / len(v), where="post", label=lab)
    ax.set_xlabel("cross-track error RMS [m] (complete runs)")
    ax.set_ylabel("fraction of runs")
    ax.set_title(f"{camp}: cross-track error", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    name = f"{camp}_cross_track_cdf.png"
    fig.savefig(out / name, dpi=110)
    plt.close(fig)
    return name


def _success(plt, out: Path, rows: list[dict], labels: list[str], camps: list[str]) -> str:
    from mavigc.mission.stats import wilson

    fig, ax = plt.subplots(figsize=(1.6 + 1.4 * len(camps), 3.4))
    width = 0.8 / len(labels)
    for j, lab in enumerate(labels):
        xs, ys, lo, hi = [], [], [], []
        for i, camp in enumerate(camps):
            sel = [r for r in rows if r["campaign"] == camp and r["controller"] == lab]
            k = sum(r["status"] == "complete" for r in sel)
            a, b = wilson(k, len(sel))
            rate = k / len(sel) if sel else 0.0
            xs.append(i + (j - (len(labels) - 1) / 2) * width)
            ys.append(100 * rate)
            lo.append(100 * (rate - (a or 0.0)))
            hi.append(100 * ((b or 0.0) - rate))
        ax.bar(xs, ys, width, yerr=[lo, hi], capsize=2, label=lab)
    ax.set_xticks(range(len(camps)), camps, fontsize=8)
    ax.set_ylabel("complete [%] (Wilson 95 %)")
    ax.set_ylim(0, 105)
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(out / "success.png", dpi=110)
    plt.close(fig)
    return "success.png"
