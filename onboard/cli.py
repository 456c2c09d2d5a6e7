"""The `tensegrity` command line: one subcommand per job, each in `onboard.commands` or `tools`.

Errors a user can cause print one line, `tensegrity: error: ...`, and exit with status 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from onboard.errors import TensegrityError

COMMANDS = {
    "robot": "onboard.commands.robot",
    "relax": "onboard.commands.relax",
    "greedy": "onboard.commands.greedy",
    "mgmc": "tools.cli_mgmc",
    "policy": "onboard.commands.policy",
    "recompute": "onboard.commands.recompute",
    "bench": "onboard.commands.bench",
    "run": "onboard.commands.run",
    "benchmark": "tools.benchmark",
    "tradeoff": "tools.tradeoff",
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tensegrity", description="Rolling spherical tensegrity robots: shapes, policies, hardware."
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, module_name in COMMANDS.items():
        module = importlib.import_module(module_name)
        command = sub.add_parser(name, help=module.HELP, description=module.__doc__)
        module.add_arguments(command)
        command.set_defaults(handler=module.run)
    return parser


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
