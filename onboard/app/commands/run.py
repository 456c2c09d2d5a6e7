"""`tensegrity run --config NAME|FILE`: drive the robot with the HAL named in a run config.

A run config (YAML; every key in the example below) names the robot, the bus
(serial or CAN) and its ports, the IMU's port, the goal and the number of steps. Shipped configs
are found by name — six-rod-serial, six-rod-can, twelve-rod-serial, twelve-rod-can — and drive
`tensegrity emulate --config` of the same name as they are. Without `start`, the base polygon is
identified from the IMU at rest.

The loop runs at `rate_hz` on the monotonic clock. Progress (activation, each landing, faults)
goes to standard error, the summary as JSON to standard output and to the log. Device failures
end the run in FAULT with the actuators holding; Ctrl-C or SIGTERM ends it at the next tick, the
same way.
"""

from __future__ import annotations

import argparse
import ast
import importlib.util
from pathlib import Path

from tensegrity_roll.onboard.app import exit_codes


def config_example() -> str:
    """The run config documentation (`run_config`'s docstring: its example, every key), read
    without importing that module (help stays fast)."""
    spec = importlib.util.find_spec("tensegrity_roll.onboard.app.run_config")
    source = Path(spec.origin).read_text(encoding="utf-8") if spec and spec.origin else ""
    return ast.get_docstring(ast.parse(source)) or ""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = f"{config_example()}\n\n{exit_codes.table_text()}"
    parser.add_argument("--config", required=True,
                        help="run config: a YAML file or a shipped name (e.g. six-rod-serial, twelve-rod-can)")
    parser.add_argument("--max-seconds", type=float, default=3600.0, help="stop after this long (s)")
    parser.add_argument("--quiet", action="store_true", help="no progress lines on standard error")


def run(args: argparse.Namespace) -> int:
    import math
    import sys

    from tensegrity_roll.onboard.app.cli_args import print_json
    from tensegrity_roll.onboard.app.ending import ending
    from tensegrity_roll.onboard.app.robot_run import RobotRun
    from tensegrity_roll.onboard.app.run_config import load_run_config
    from tensegrity_roll.onboard.app.stop_signals import StopSignals
    from tensegrity_roll.onboard.core.atomic import writable_folder
    from tensegrity_roll.onboard.core.errors import TensegrityError

    if not (math.isfinite(args.max_seconds) and args.max_seconds > 0):
        raise TensegrityError(f"--max-seconds must be a positive number, got {args.max_seconds}")
    config = load_run_config(args.config)
    writable_folder(config.log, "run config: log")  # before the devices are opened: the log is the run's record

    def progress(line: str) -> None:
        if not args.quiet:
            print(f"run: {line}", file=sys.stderr, flush=True)

    with StopSignals() as stop:
        summary, code = RobotRun(config).execute(stop, args.max_seconds, progress)
    words = ending(summary["outcome"], summary.get("steps_completed", 0), summary.get("steps_attempted", 0),
                   config.controller.max_steps, stop.requested)  # fmt: skip
    progress(f"{words}, exit status {code}")
    print_json(summary)
    return code
