"""The `tensegrity` command line: one subcommand per job, each in `onboard.commands` or `tools`.

Errors a user can cause print one line, `tensegrity: error: ...`, and exit with status 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from tensegrity_roll.onboard.core.errors import TensegrityError

COMMANDS = {
    "robot": "tensegrity_roll.onboard.app.commands.robot",
    "relax": "tensegrity_roll.onboard.app.commands.relax",
    "greedy": "tensegrity_roll.onboard.app.commands.greedy",
    "evaluate": "tensegrity_roll.onboard.app.commands.evaluate",
    "mgmc": "tensegrity_roll.tools.cli_mgmc",
    "policy": "tensegrity_roll.onboard.app.commands.policy",
    "recompute": "tensegrity_roll.onboard.app.commands.recompute",
    "bench": "tensegrity_roll.onboard.app.commands.bench",
    "run": "tensegrity_roll.onboard.app.commands.run",
    "hw": "tensegrity_roll.onboard.app.commands.hw",
    "emulate": "tensegrity_roll.onboard.app.commands.emulate",
    "benchmark": "tensegrity_roll.tools.benchmark",
    "tradeoff": "tensegrity_roll.tools.tradeoff",
    "robustness": "tensegrity_roll.tools.robustness",
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tensegrity", description="Rolling spherical tensegrity robots: shapes, policies, hardware."
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {package_version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, module_name in COMMANDS.items():
        module = importlib.import_module(module_name)
        command = sub.add_parser(name, help=module.HELP, description=module.__doc__)
        module.add_arguments(command)
        command.set_defaults(handler=module.run)
    return parser


def package_version() -> str:
    """The installed distribution's version (the pyproject's, for an editable install)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("tensegrity-roll")
    except PackageNotFoundError:
        return "unknown (not installed)"


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args))
    except TensegrityError as error:
        print(f"tensegrity: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("tensegrity: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    raise SystemExit(main())
