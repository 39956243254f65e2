"""The `mav-igc` executable (pyproject's [project.scripts]): Ctrl-C and SIGTERM are handled
from its first line (`cosim.interrupt.exit_at_once`: one line, exit 130 / 143, while the
command line module and the sub-commands are imported), then `mission.cli.console_main`.

Nothing but the standard library and `cosim.interrupt` may be imported above the handler.
A multiprocessing "spawn" child (the robustness screen's pool) imports the executable's
script again as its `__mp_main__`: it keeps Python's own handlers (its parent ends it with
SIGTERM, silently).
"""

import sys

from mavigc.cosim.interrupt import exit_at_once

if "multiprocessing.spawn" not in sys.modules:  # the executable itself, not a pool child
    exit_at_once()


def main() -> None:
    from mavigc.mission.cli import console_main

    console_main()
