"""Build the mav-igc FMUs: `python build_fmus.py --out fmus [--only NAME ...]`.

A shim over `fmikit.buildall` (the same code as `mav-igc build`); bad input exits 2.
"""

import argparse
import sys

from fmikit.buildall import add_arguments_build, run_build
from fmikit.errors import InputError, MavIgcError


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments_build(parser)
    args = parser.parse_args(argv)
    try:
        return run_build(args)
    except InputError as exc:
        print(f"build_fmus: error: {exc}", file=sys.stderr)
        return 2
    except MavIgcError as exc:
        print(f"build_fmus: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
