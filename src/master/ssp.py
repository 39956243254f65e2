"""`mav-igc export-ssp SCENARIO`: export a scenario as an SSP 1.0 package.

Not implemented yet (a later issue fills it in); the command exits with code 1.
"""

from __future__ import annotations

import sys
from pathlib import Path

__all__ = ["add_arguments_export_ssp", "run_export_ssp"]


def add_arguments_export_ssp(parser) -> None:
    parser.add_argument("scenario", type=Path, help="scenario TOML file")
    parser.add_argument("--out", type=Path, default=None, help="output .ssp file")


def run_export_ssp(args) -> int:
    print("mav-igc export-ssp: not implemented yet (SSP export is planned in a later "
          "issue)", file=sys.stderr)
    return 1
