"""Campaign throughput: runs per second with 1 and 2 local workers, the scaling ratio, the
Dask overhead per run against the local pool on the same campaign, and (on request) the
1000-run rectangle campaign. Figures are measured, never asserted.

    python -m benchmarks.campaign [--rounds 3] [--runs 40] [--big 1000] [--out FILE]

Every measurement is the `mav-igc campaign` command in a fresh process, timed from its
start to its written report (validation, helper start-up and the report included; plots
off for the throughput rounds, on for the 1000-run campaign), with the peak RSS of its
largest process. The campaign is campaigns/wind.toml (the rectangle in steady wind), its
first --runs runs. Rounds are interleaved (1 worker, 2 workers, Dask with 2 workers, the
order rotated each round) and the ratios paired within a round, because this VM's speed
drifts; medians over the rounds. The Dask cluster is a distributed.LocalCluster on this
machine (2 worker processes, 1 thread each), started before the round's timing: the
overhead is what the scheduler round trips and the client add, per run.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.run import MAV_IGC, ROOT, _timed_child

CAMPAIGN = ROOT / "campaigns" / "wind.toml"


def _one(runs: int, tmp: Path, label: str, workers: int | None = None,
         scheduler: str | None = None, plots: bool = False, runner: str = "direct") -> dict:
    cmd = [str(MAV_IGC), "campaign", str(CAMPAIGN), "--runs", str(runs), "--quiet",
           "--out", str(tmp / label), "--runner", runner]
    if workers is not None:
        cmd += ["--workers", str(workers)]
    if scheduler is not None:
        cmd += ["--scheduler", scheduler]
    if not plots:
        cmd.append("--no-plots")
    load0 = os.getloadavg()[0]
    wall, rss, rc, err, cpu = _timed_child(cmd, ROOT, with_cpu=True)
    summary = {}
    if rc == 0:
        summary = json.loads((tmp / label / "summary.json").read_text())
    return {"label": label, "runs": runs, "wall_s": wall, "runs_per_s": runs / wall,
            "cpu_s": cpu, "runner": runner,
            "peak_rss_mb": rss, "exit_code": rc, "error": err if rc else "",
            "load_1min_before": load0, "load_1min_after": os.getloadavg()[0],
            "complete": summary.get("success", {}).get("complete"),
            "statuses": summary.get("status_counts")}


def bench_campaign(rounds: int = 3, runs: int = 40, big: int | None = None,
                   stage=None, native_runs: int | None = 1000) -> dict:
    """The measurements of the module doc; stage: a `mission.progress.Stage` advanced once
    per timed campaign (the warm-up counts as one)."""

    def done(what: str, m: dict | None = None) -> None:
        if stage is not None:
            stage.advance(1, last=what + ("" if m is None else f" {m['runs_per_s']:.2f} runs/s"))

    from distributed import LocalCluster

    per: dict[str, list[dict]] = {"w1": [], "w2": [], "dask": [], "native-w2": []}
    with tempfile.TemporaryDirectory() as tmp_s:
        tmp = Path(tmp_s)
        _one(2, tmp, "warmup", workers=2)  # imports, kernel cache, file cache
        _one(2, tmp, "warmup-native", workers=2, runner="native")  # the native FMUs built
        done("warm-up")
        for r in range(rounds):
            with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                              dashboard_address=":0") as cluster:
                kinds = [("w1", {"workers": 1}), ("w2", {"workers": 2}),
                         ("dask", {"scheduler": cluster.scheduler_address}),
                         ("native-w2", {"workers": 2, "runner": "native"})]
                kinds = kinds[r % 4:] + kinds[:r % 4]
                for label, kw in kinds:
                    per[label].append(_one(runs, tmp, f"{label}-{r}", **kw))
                    done(f"round {r + 1} {label}", per[label][-1])
        tables = {label: (tmp / f"{label}-0" / "table.csv").read_text()
                  for label in per if (tmp / f"{label}-0" / "table.csv").is_file()}
        big_run = _one(big, tmp, "big", workers=2, plots=True) if big else None
        if big_run is not None:
            done(f"{big} runs", big_run)
        # the issue-24 figure: the whole wind campaign on the native runner, 2 workers,
        # plots on (the command from start to written report)
        native_big = (_one(native_runs, tmp, "native-big", workers=2, plots=True,
                           runner="native") if native_runs else None)
        if native_big is not None:
            done(f"{native_runs} native runs", native_big)
    med = {k: statistics.median(m["wall_s"] for m in v) for k, v in per.items()}
    out = {
        "campaign": str(CAMPAIGN.relative_to(ROOT)), "runs": runs, "rounds": rounds,
        "campaign_runs_per_s": {"1": runs / med["w1"], "2": runs / med["w2"]},
        "campaign_runs_per_s_dask_2": runs / med["dask"],
        "campaign_scaling": statistics.median(
            a["wall_s"] / b["wall_s"] for a, b in zip(per["w1"], per["w2"], strict=True)),
        "campaign_dask_overhead_per_run_s": statistics.median(
            (d["wall_s"] - b["wall_s"]) / runs for d, b in zip(per["dask"], per["w2"],
                                                               strict=True)),
        "campaign_peak_rss_mb": max(m["peak_rss_mb"] for v in per.values() for m in v),
        "tables_equal": len(set(tables.values())) == 1 and len(tables) == 4,
        "campaign_native_runs_per_s_40": runs / med["native-w2"],
        "campaign_native_vs_direct_2": statistics.median(
            b["wall_s"] / a["wall_s"] for a, b in zip(per["native-w2"], per["w2"],
                                                      strict=True)),
        "campaign_cpu_per_run_s": {k: statistics.median(m["cpu_s"] for m in v) / runs
                                   for k, v in per.items()},
        "measurements": per,
    }
    if big_run is not None:
        out["campaign_1000"] = big_run
    if native_big is not None:
        out["campaign_native_big"] = native_big
        out["campaign_native_runs_per_s"] = native_big["runs_per_s"]
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.campaign",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--runs", type=int, default=40, help="runs per throughput measurement")
    ap.add_argument("--big", type=int, default=None,
                    help="also time one campaign of this many runs (2 workers, plots on)")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "bench" / "campaign.json")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    res = bench_campaign(args.rounds, args.runs, args.big)
    res["bench_wall_s"] = time.perf_counter() - t0
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(res, indent=1) + "\n")
    print(format_campaign(res))
    print(f"\nwritten {args.out}")
    return 0


def format_campaign(c: dict) -> str:
    rps = c["campaign_runs_per_s"]
    lines = [f"campaign {c['campaign']}, first {c['runs']} runs, median of {c['rounds']} "
             "interleaved rounds (each the whole command in a fresh process)",
             f"  runs/s: 1 worker {rps['1']:.2f}, 2 workers {rps['2']:.2f} (scaling "
             f"{c['campaign_scaling']:.2f}x), Dask LocalCluster 2 workers "
             f"{c['campaign_runs_per_s_dask_2']:.2f}",
             f"  Dask overhead per run vs the local pool (2 workers): "
             f"{c['campaign_dask_overhead_per_run_s'] * 1e3:.0f} ms; tables equal: "
             f"{c['tables_equal']}; peak RSS (largest process) {c['campaign_peak_rss_mb']:.0f} MB"]
    cpr = c.get("campaign_cpu_per_run_s", {})
    lines.append(f"  native runner, 2 workers: {c.get('campaign_native_runs_per_s_40', 0):.2f} "
                 f"runs/s on {c['runs']} runs ({c.get('campaign_native_vs_direct_2', 0):.1f}x "
                 "the direct runner, paired); CPU per run (the command and its helpers): "
                 + ", ".join(f"{k} {1e3 * v:.0f} ms" for k, v in cpr.items()))
    nb = c.get("campaign_native_big")
    if nb:
        lines.append(f"  {nb['runs']}-run wind campaign, native runner, 2 workers, plots on: "
                     f"{nb['wall_s']:.1f} s ({nb['runs_per_s']:.1f} runs/s; target >= 40, "
                     f"<= 30 s), exit {nb['exit_code']}, CPU {nb['cpu_s']:.1f} s, 1-min "
                     f"load {nb['load_1min_before']:.1f} before / {nb['load_1min_after']:.1f}"
                     f" after; {nb['complete']} complete")
    big = c.get("campaign_1000")
    if big:
        lines.append(f"  {big['runs']}-run campaign, 2 workers, plots on: {big['wall_s']:.0f} s "
                     f"({big['runs_per_s']:.2f} runs/s), exit {big['exit_code']}, peak RSS "
                     f"{big['peak_rss_mb']:.0f} MB, 1-min load {big['load_1min_before']:.1f} "
                     f"before / {big['load_1min_after']:.1f} after; {big['complete']} "
                     "complete")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
