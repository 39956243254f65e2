"""The `mav-igc` command line.

Every sub-command lives in the mission package (`mission.*cli`, `mission.campaign.cli`,
`mission.ssp`; `build` in mavigc.fmi) and is imported lazily: only the module of the
sub-command given is imported, so `mav-igc run` imports neither the synthesis stack
(cvxpy) nor scipy.optimize (the trim) nor matplotlib until plots are drawn, and
`mav-igc trim` does not import fmpy (docs/benchmarks.md, "What a run imports").

Exit codes: 0 success, 1 a mission or check that ran but failed, 2 bad input
(one line on stderr naming the file, key or variable; no traceback; a usage error too),
130 / 143 interrupted by SIGINT (Ctrl-C) / SIGTERM (`cosim.interrupt`). A closed
standard output (`| head`) ends the output, not the command: its exit code stays.
"""

from __future__ import annotations

if __name__ == "__main__":  # `python -m mavigc.mission.cli`: signals first (mission.entry)
    from mavigc.cosim.interrupt import exit_at_once

    exit_at_once()

import argparse
import errno
import importlib
import logging
import os
import sys

from mavigc.fmi.errors import InputError

__all__ = ["main", "console_main"]

# sub-command -> (module, function that adds arguments, function that runs)
_COMMANDS: dict[str, tuple[str, str]] = {
    "trim": ("mavigc.mission.plantcli",
             "Trim the MAV (straight level flight or a steady climbing turn)."),
    "modes": ("mavigc.mission.plantcli", "Linearise about a trim and name the modes, beside the "
              "paper's table."),
    "design": ("mavigc.mission.designcli", "Synthesise the IGC and roll-hold gains and screen them "
               "on missions."),
    "robustness": ("mavigc.mission.robustnesscli", "Fly the mission suite x stepping schemes x "
                   "perturbed plants and print the table."),
    "run": ("mavigc.mission.runcli", "Run a scenario file through the three FMUs."),
    "export-ssp": ("mavigc.mission.ssp", "Export a scenario as an SSP 1.0 package."),
    "campaign": ("mavigc.mission.campaign.cli", "Run a Monte Carlo campaign of dispersed scenarios "
                 "(local cores or a Dask cluster)."),
    "compare": ("mavigc.mission.comparecli", "Fly two or more controllers on the same "
                "missions and campaigns (paired) and write a report."),
    "build": ("mavigc.mission.buildcli", "Build the FMUs (same code as build_fmus.py)."),
}


class _Parser(argparse.ArgumentParser):
    """A usage error is one line (the program and what is wrong), exit code 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}\n")


class _PipeSafe:
    """sys.stdout that survives a closed pipe (`mav-igc modes | head`): the first write
    that fails sends the rest to /dev/null, and the command goes on to its own exit
    code (a failure stays a failure)."""

    def __init__(self, stream):
        self._stream = stream
        self.broken = False

    def _broke(self) -> None:
        self.broken = True
        try:  # what is still buffered for the dead pipe goes nowhere, quietly, at exit too
            null = os.open(os.devnull, os.O_WRONLY)
            os.dup2(null, self._stream.fileno())
            os.close(null)
        except (OSError, ValueError, AttributeError):
            pass

    def write(self, text):
        if not self.broken:
            try:
                return self._stream.write(text)
            except BrokenPipeError:
                self._broke()
        return len(text)

    def flush(self):
        if not self.broken:
            try:
                self._stream.flush()
            except BrokenPipeError:
                self._broke()

    def __getattr__(self, name):
        return getattr(self._stream, name)


#: OSError numbers that mean a path we were given cannot be used (exit 2, bad input)
_PATH_ERRNOS = {errno.ENOENT, errno.ENOTDIR, errno.EISDIR, errno.ENAMETOOLONG, errno.EACCES,
                errno.EPERM, errno.EROFS, errno.ELOOP, errno.EEXIST}


def _parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The parser of `argv` (default: sys.argv[1:]). Every sub-command is named with its
    help text, but only the chosen one's module is imported (its arguments added): the
    first word of argv that is not an option; `mav-igc --help` imports none of them, so
    `mav-igc run` costs what a run needs, not scipy.optimize for `trim` (issue 24)."""
    argv = sys.argv[1:] if argv is None else argv
    chosen = next((a for a in argv if not a.startswith("-")), None)
    parser = _Parser(
        prog="mav-igc",
        description=("Integrated guidance and control of a 150 mm MAV as FMI co-simulation "
                     "components."),
    )
    parser.add_argument("-v", "--verbose", action="store_true",
                        help="debug logging (every log record, with its level and logger)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True,
                                parser_class=_Parser)
    for name, (module, help_text) in _COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(_module=module, _name=name)
        if name != chosen:
            continue
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as exc:  # a component not installed / not built yet
            p.set_defaults(_missing=str(exc))
            p.add_argument("rest", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
            continue
        getattr(mod, "add_arguments_" + name.replace("-", "_"))(p)
    return parser


class _PlainFormatter(logging.Formatter):
    """`warning: text` for a person: no logger name; the level only when it is not INFO."""

    def format(self, record: logging.LogRecord) -> str:
        text = super().format(record)
        if record.levelno == logging.INFO:
            return text
        return f"{record.levelname.lower()}: {text}"


def _logging(verbose: bool) -> None:
    """Log lines a person reads: warnings and errors, plain (`warning: ...`); with -v every
    record down to DEBUG, with its level and logger (`DEBUG cosim.engine: ...`). What a
    command has to say (progress, results) it prints itself (`mission.progress`), so a log
    of a run holds its result without logger noise."""
    handler = logging.StreamHandler()
    if verbose:
        handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
    else:
        handler.setFormatter(_PlainFormatter("%(message)s"))
    logging.basicConfig(level=logging.DEBUG if verbose else logging.WARNING,
                        handlers=[handler])


def main(argv: list[str] | None = None) -> int:
    parser = _parser(argv)
    args = parser.parse_args(argv)
    _logging(args.verbose)
    if getattr(args, "_missing", None):
        print(f"mav-igc {args._name}: error: not available ({args._missing})", file=sys.stderr)
        return 1
    from mavigc.cosim.interrupt import end_start_up, restore, signal_name, terminate_like_ctrl_c
    from mavigc.mission.extras import MissingExtraError

    end_start_up()  # from here a signal is an exception (cleanups run), no longer an exit
    old_term = terminate_like_ctrl_c()  # SIGTERM: an exception like Ctrl-C; cleanups run
    mod = importlib.import_module(args._module)
    run = getattr(mod, "run_" + args._name.replace("-", "_"))
    stdout = sys.stdout
    sys.stdout = _PipeSafe(stdout)
    try:
        code = int(run(args) or 0)
    except InputError as exc:
        print(f"mav-igc {args._name}: error: {exc}", file=sys.stderr)
        code = 2
    except BrokenPipeError:  # a pipe other than our stdout: nothing more to deliver
        code = 1
    except OSError as exc:  # a path the checks did not foresee: still one line
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"mav-igc {args._name}: error: {where}{exc.strerror or exc}", file=sys.stderr)
        code = 2 if exc.errno in _PATH_ERRNOS else 1
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM (cosim.interrupt.Interrupted)
        signum = getattr(exc, "signum", 2)
        print(f"mav-igc {args._name}: interrupted by {signal_name(signum)}", file=sys.stderr)
        code = 128 + signum
    except (MissingExtraError, ImportError) as exc:  # an optional extra missing: one line
        code = _missing_extra(args._name, exc)
    finally:
        sys.stdout.flush()
        sys.stdout = stdout
        restore(old_term)
    return code


def _missing_extra(command: str, exc: Exception) -> int:
    """One line for a command that needs an extra (cvxpy for design, matplotlib for the
    plots) that is not installed (`mission.extras`); another ImportError is a bug."""
    from mavigc.mission.extras import MissingExtraError, extra_of, install_hint

    if isinstance(exc, MissingExtraError):
        print(f"mav-igc {command}: error: {exc}", file=sys.stderr)
        return 1
    extra = extra_of(getattr(exc, "name", None))
    if extra is None:
        raise exc
    print(f"mav-igc {command}: error: needs the {extra} extra ({exc}): {install_hint(extra)}",
          file=sys.stderr)
    return 1


def single_thread_blas() -> None:
    """One OpenBLAS thread for this process and its workers unless the user chose
    (OPENBLAS_NUM_THREADS set): OpenBLAS starts a thread per core when numpy is imported,
    0.13 s of CPU per process measured here (2 cores), and no flight or campaign uses BLAS
    (the laws run on floats, the plant in C or on small arrays); a campaign's workers are
    processes already, and `design` pins one thread itself (`mission.designenv`). Must run
    before numpy is imported to take effect."""
    if "numpy" not in sys.modules:
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def console_main() -> None:
    """The `mav-igc` executable: `main`, then exit with its code.

    Once a pythonfmu FMU was loaded, the process ends with os._exit after flushing:
    pythonfmu 0.7.0's exit-time finalizer reads memory a static destructor freed just
    before. Whether that aborts depends on the heap ("corrupted double-linked list",
    SIGABRT, or a segfault after an fmi2Fatal) and would replace our exit code after all
    results were written: measured with fmpy.simulate_fmu on MavPlant.fmu, 7 of 30 runs
    aborted, 0 of 30 with os._exit (docs/interop.md). Nothing of ours needs the C exit
    handlers. In-process callers (tests) use `main` and never reach this.

    `mav-igc design` first re-executes itself on the pinned numerics of
    `mission.designenv` (reproducible gains), unless they are pinned already.
    """
    single_thread_blas()
    # `design` runs on the reference numerics (pinned BLAS kernels): it re-executes itself
    # (designenv imports importlib.metadata and more: 65 ms, so only for design)
    if next((a for a in sys.argv[1:] if not a.startswith("-")), None) == "design":
        from mavigc.mission.designenv import maybe_reexec

        maybe_reexec(sys.argv[1:], __spec__.name if __spec__ else __name__)
    try:
        code = main()
    except SystemExit as exc:  # argparse: --help (0), a usage error (2)
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except KeyboardInterrupt as exc:  # outside a command's own handling: still one line
        from mavigc.cosim.interrupt import signal_name

        signum = getattr(exc, "signum", 2)
        print(f"mav-igc: interrupted by {signal_name(signum)}", file=sys.stderr)
        code = 128 + signum
    except BaseException:  # a bug: show it, then exit like any failure
        import traceback

        traceback.print_exc()
        code = 1
    if sys.modules.get("mavigc.cosim.engine") is not None or sys.modules.get("pythonfmu"):
        import os

        logging.shutdown()
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (BrokenPipeError, OSError, ValueError):
                pass  # a closed pipe (`| head`): nothing more to deliver
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":
    console_main()
