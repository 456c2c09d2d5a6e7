"""Argument parsers whose errors are one line, `PROG: error: MESSAGE (PROG --help for usage)`, and
exit status 2, instead of argparse's usage block followed by the error.

`OneLineParser` is the top level (`tensegrity`, `python -m tensegrity_roll.tools.NAME`); its
subcommands' parsers are `CommandParser`s, which report arguments they do not know themselves, so
`tensegrity relax six-rod --frobnicate` names `tensegrity relax`, not the top level. Standard
library only, and not even `typing` (6 ms here): `tensegrity --help` imports it.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence


class OneLineParser(argparse.ArgumentParser):
    """`argparse.ArgumentParser` whose errors are one line naming the command and its --help."""

    def add_subparsers(self, **kwargs: object) -> argparse._SubParsersAction:
        """As argparse's, its parsers CommandParsers."""
        return super().add_subparsers(**{"parser_class": CommandParser, **kwargs})

    def error(self, message: str) -> None:  # never returns: exits 2
        self.exit(2, f"{self.prog}: error: {message} ({self.prog} --help for usage)\n")


class CommandParser(OneLineParser):
    """A subcommand's (or verb's) parser: an argument it does not know is its own error."""

    def parse_known_args(
        self, args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> tuple[argparse.Namespace, list[str]]:
        namespace, extras = super().parse_known_args(args, namespace)
        if extras:
            self.error(f"unrecognized arguments: {' '.join(extras)}")
        return namespace, extras

