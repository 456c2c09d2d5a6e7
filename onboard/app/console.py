"""The `tensegrity` console script (and `python -m tensegrity_roll.onboard`): the command line,
`cli.main`, imported inside the guard, so a Ctrl-C at any moment, even while the command line and
its subcommand are still being imported, ends with one line and exit status 130, no traceback.
It imports only `exit_codes`, so that the unguarded part (importing this module) is as short as can be.
"""

from __future__ import annotations

from tensegrity_roll.onboard.app.exit_codes import interrupted


def main() -> int:
    """Run the command line on `sys.argv`; its exit status."""
    try:
        from tensegrity_roll.onboard.app.cli import main as command_line

        return command_line()
    except KeyboardInterrupt:
        return interrupted()
