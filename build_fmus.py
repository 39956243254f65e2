"""Build the mav-igc FMUs: `python build_fmus.py --out fmus [--only NAME ...] [--native]`.

A shim over `mavigc.fmi.buildall` (the same code as `mav-igc build`); `--native` builds the
native C FMUs (no Python at run time) into fmus/native. Exit codes: 0 all built, 1 some FMU
failed (one line each on stderr, the others are still built), 2 bad input.
"""

import argparse
import sys

from mavigc.fmi.errors import InputError
from mavigc.mission.buildcli import add_arguments_build, run_build


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments_build(parser)
    args = parser.parse_args(argv)
    try:
        return run_build(args)
    except InputError as exc:
        print(f"build_fmus: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
