"""What every `python -m tensegrity_roll.tools.NAME` main shares with the `tensegrity` command line:
bad input ends with one line naming the problem and exit status 2, never a traceback.

`one_line_errors(PROG)` wraps a main in `onboard.app.exit_codes.guarded`, as `onboard.app.cli.main`
does for `tensegrity`: a `TensegrityError` prints `PROG: error: MESSAGE` (status 2), a
`DeviceFaultError` `PROG: device fault: MESSAGE` (3), a Ctrl-C `tensegrity: interrupted` (130).
Its parser is a `OneLineParser`, whose errors are one line too; `onboard.app.arg_types` has the
argparse types that refuse, in that one line, a count or an amount no computation could use
(`--workers 0` would otherwise end in a traceback from the process pool).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import TypeVar

from tensegrity_roll.onboard.app import exit_codes

Main = TypeVar("Main", bound=Callable[..., int])


def one_line_errors(prog: str) -> Callable[[Main], Main]:
    """A decorator for a tool's `main`: its exit status, or that of the one line it prints for
    an error the user caused (see the module's docstring). `prog` is the name the line starts with."""

    def wrap(main: Main) -> Main:
        @functools.wraps(main)
        def guarded(*args: object, **kwargs: object) -> int:
            return exit_codes.guarded(prog, lambda: main(*args, **kwargs))

        guarded.one_line_errors = prog  # type: ignore[attr-defined]  # marks a guarded main (tests check all are)
        return guarded  # type: ignore[return-value]

    return wrap
