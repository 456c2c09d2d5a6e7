"""Subcommands of the `tensegrity` command line, one module each (listed in `onboard.app.cli.COMMANDS`
with their one-line help).

Each module defines `add_arguments(parser)` and `run(args) -> int`, or `VERBS` (a `Verb` per nested
verb, as `policy show|expand|check`), and imports only what building the parser needs at module
level; the work's imports happen inside `run`, so `tensegrity CMD --help` stays fast.
"""

from __future__ import annotations

from argparse import ArgumentParser, Namespace
from collections.abc import Callable
from typing import NamedTuple


class Verb(NamedTuple):
    """One verb of a nested command: `tensegrity COMMAND VERB ...`."""

    help: str
    add_arguments: Callable[[ArgumentParser], None] | None  # the verb's own arguments, if any
    run: Callable[[Namespace], int]
