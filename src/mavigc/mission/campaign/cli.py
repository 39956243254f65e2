"""`mav-igc campaign CAMPAIGN.toml [--workers N] [--scheduler ADDRESS] [--out DIR]
[--resume] [--runs N] [--runner native|direct|fmu] [--quiet] [--timeseries] [--no-plots]`.

Exit codes: 0 every run finished (whatever their outcomes: they are in the table), 1 the
Dask scheduler was lost or a file could not be written (a full disk; one line naming it:
what finished is kept, --resume completes it), 2 bad input (one line naming the file and
key; nothing written; also another writer holding --out), 130 interrupted by Ctrl-C
(SIGINT), 143 by SIGTERM (what finished is kept and reported; --resume completes it), as
`mav-igc run` (cosim.interrupt).
"""

from __future__ import annotations

import argparse
import signal
import sys

__all__ = ["add_arguments_campaign", "run_campaign"]


def add_arguments_campaign(p: argparse.ArgumentParser) -> None:
    p.add_argument("campaign", help="campaign file (TOML; format in docs/campaigns.md)")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: the usable cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on a Dask distributed cluster, e.g. tcp://host:8786 "
                        "(default: $DASK_SCHEDULER_ADDRESS; unset: local workers)")
    p.add_argument("--out", default=None, help="output folder (default: the campaign's "
                   "[output] dir, else results/campaigns/<name>)")
    p.add_argument("--resume", action="store_true",
                   help="complete an interrupted campaign in --out (same file and seed)")
    p.add_argument("--quiet", action="store_true",
                   help="no progress (no bar, no start and end lines) and no summary line")
    p.add_argument("--timeseries", action="store_true",
                   help="also write every run's time series (timeseries/run-NNNNNN.csv)")
    p.add_argument("--runner", choices=("direct", "fmu", "native"), default=None,
                   help="override the file's runner: native (the native C FMUs through the "
                        "C tick loop; the default where a C compiler is found), direct (in "
                        "process) or fmu (every run through the FMUs and fmpy)")
    p.add_argument("--runs", type=int, default=None, metavar="N",
                   help="only the first N runs of the plan (a multiple of its grid cells; "
                        "the rows are those of the full campaign); --resume with a larger N "
                        "extends it")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")


def run_campaign(args: argparse.Namespace) -> int:
    from mavigc.cosim.interrupt import Interrupted, exit_code, signal_name
    from mavigc.mission.campaign.execute import run_campaign as execute
    from mavigc.mission.campaign.spec import load_campaign
    from mavigc.mission.progress import Console

    got = [signal.SIGINT]  # Ctrl-C raises a plain KeyboardInterrupt

    def terminate(signum, frame):  # `kill`: stop like Ctrl-C (keep and report what finished)
        got[0] = signum
        raise Interrupted(signum)

    signal.signal(signal.SIGTERM, terminate)
    camp = load_campaign(args.campaign, runner=args.runner)
    if args.runs is not None and args.runs != camp.runs:
        camp = camp.with_runs(args.runs)
    res = execute(camp, args.out, workers=args.workers, scheduler=args.scheduler,
                  resume=args.resume, timeseries=args.timeseries,
                  plots=False if args.no_plots else None, console=Console(quiet=args.quiet))
    s = res.summary["success"]
    lo, hi = s["ci95"]
    if not args.quiet or res.interrupted:
        rate = "-" if s["rate"] is None else f"{100 * s['rate']:.1f} %"
        ci = "" if lo is None else f", 95 % CI {100 * lo:.1f}-{100 * hi:.1f} %"
        print(f"{camp.name}: {res.summary['finished']} of {camp.runs} runs, {s['complete']} "
              f"complete ({rate}{ci}); {res.out_dir}", file=sys.stdout)
    if res.lost:
        where = res.summary["timing"].get("scheduler") or "of the campaign"
        print(f"mav-igc campaign: lost the connection to the Dask scheduler {where} "
              f"({res.lost}); {res.summary['finished']} of {camp.runs} runs kept in "
              f"{res.out_dir}, the runs in flight not recorded (--resume completes it)",
              file=sys.stderr)
        return 1
    if res.interrupted:
        print(f"mav-igc campaign: interrupted by {signal_name(got[0])}; "
              f"{res.summary['finished']} of {camp.runs} runs kept in {res.out_dir} "
              "(--resume completes it)", file=sys.stderr)
        return exit_code(got[0])
    return 0
