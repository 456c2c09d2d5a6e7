"""The `tensegrity` console script (and `python -m tensegrity_roll.onboard`): the command line,
`cli.main`, imported inside the guard, so a Ctrl-C at any moment, even while the command line and
its subcommand are still being imported, ends with one line and exit status 130, no traceback.
Standard library only, so that the unguarded part (importing this module) is as short as can be.
"""

from __future__ import annotations

import sys

from tensegrity_roll.onboard.app import exit_codes


def interrupted() -> int:
    """Say so on standard error, in one line; the exit status of a Ctrl-C."""
    print("tensegrity: interrupted", file=sys.stderr)
    return exit_codes.SIGINT


def main() -> int:
    """Run the command line on `sys.argv`; its exit status."""
    try:
        from tensegrity_roll.onboard.app.cli import main as command_line

        return command_line()
    except KeyboardInterrupt:
        return interrupted()
