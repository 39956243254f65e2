"""The `mav-igc` executable (pyproject's [project.scripts]): Ctrl-C and SIGTERM are handled
from its first line (`cosim.interrupt.exit_at_once`: one line, exit 130 / 143, while the
command line module and the sub-commands are imported), then `mission.cli.console_main`.

Nothing but the standard library and `cosim.interrupt` may be imported above the handler.
"""

from mavigc.cosim.interrupt import exit_at_once

exit_at_once()


def main() -> None:
    from mavigc.mission.cli import console_main

    console_main()
