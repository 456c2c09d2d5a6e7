"""The `tensegrity` command line: one subcommand per job, each in `onboard.app.commands` or `tools`.

`COMMANDS` names each subcommand's module and its one-line help, so the top-level parser is built
without importing any of them; only the module of the subcommand being run is imported (python-
can's interface table does the same). A command module defines either

* `add_arguments(parser)` and `run(args) -> int`, or
* `VERBS: dict[str, Verb]` for nested verbs (`tensegrity policy check ...`, `tensegrity hw scan
  ...`): each verb has its help, its own `add_arguments` (or None) and `run`; a module-level
  `add_arguments`, when present, adds the arguments every verb shares. `args.action` is the verb.

Errors a user can cause print one line, `tensegrity: error: ...`, and exit with status 2; a
device that does not answer (`DeviceFaultError`) prints `tensegrity: device fault: ...` and exits 3.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from types import ModuleType

from tensegrity_roll.onboard.app import exit_codes
from tensegrity_roll.onboard.app.one_line_parser import OneLineParser

_COMMANDS = "tensegrity_roll.onboard.app.commands"
COMMANDS: dict[str, tuple[str, str]] = {  # name -> (module, one-line help)
    "robot": (f"{_COMMANDS}.robot", "show a shipped robot or a robot file (--json for data, --yaml to copy the file)"),
    "relax": (f"{_COMMANDS}.relax", "relax a robot to its equilibrium shape for given cable lengths"),
    "greedy": (f"{_COMMANDS}.greedy", "find an actuation policy with the greedy best-first search"),
    "evaluate": (f"{_COMMANDS}.evaluate", "report h of every base edge, the first edge crossed, landing, energy and "
                                          "resting facet for lengths"),
    "mgmc": ("tensegrity_roll.tools.cli_mgmc", "multigeneration Monte Carlo search for a policy (workstation)"),
    "policy": (f"{_COMMANDS}.policy", "show, expand (through symmetry) or check a policy library"),
    "recompute": (f"{_COMMANDS}.recompute", "recompute a policy onboard after a cable breaks or an actuator jams"),
    "bench": (f"{_COMMANDS}.bench", "bench run: the simulated robot rolls toward a goal (default scene embedded)"),
    "run": (f"{_COMMANDS}.run", "run on the robot with the HAL named in a run config (a file or a shipped name)"),
    "hw": (f"{_COMMANDS}.hw", "bring-up tools: scan the bus, jog one cable, hold, clear faults, calibrate, "
                              "conformance"),
    "emulate": (f"{_COMMANDS}.emulate", "the robot's devices (boards, IMU, simulated world) as a real-time process "
                                        "for `run`"),
    "benchmark": ("tensegrity_roll.tools.benchmark", "print the benchmark figures (median of several runs) with "
                                                     "their references and targets"),
    "tradeoff": ("tensegrity_roll.tools.tradeoff", "measure the speed–accuracy trade of relaxation and search "
                                                   "settings"),
    "robustness": ("tensegrity_roll.tools.cli_robustness", "execute policies in the dynamic world over a perturbation "
                                                       "sweep (success, over-roll, wrong edge)"),
}  # fmt: skip


def _chosen(argv: Sequence[str]) -> str | None:
    """The subcommand named in `argv` (its first word that is not an option), if any."""
    word = next((a for a in argv if not a.startswith("-")), None)
    return word if word in COMMANDS else None


def _fill(parser: argparse.ArgumentParser, module: ModuleType) -> None:
    """The subcommand's arguments and handler, or its verbs' (each verb also gets the shared ones)."""
    parser.description = module.__doc__
    verbs = getattr(module, "VERBS", None)
    if verbs is None:
        module.add_arguments(parser)
        parser.set_defaults(handler=module.run)
        return
    sub = parser.add_subparsers(dest="action", required=True, metavar="VERB")
    for name, verb in verbs.items():
        verb_parser = sub.add_parser(name, help=verb.help, description=verb.help)
        if hasattr(module, "add_arguments"):
            module.add_arguments(verb_parser)
        if verb.add_arguments is not None:
            verb.add_arguments(verb_parser)
        verb_parser.set_defaults(handler=verb.run)


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The parser; with `argv`, only the subcommand it names is imported and filled in (the others
    are listed with their help), without, every subcommand is."""
    parser = OneLineParser(
        prog="tensegrity", description="Rolling spherical tensegrity robots: shapes, policies, hardware."
    )
    parser.add_argument("--version", action=_Version, help="print the version and exit")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    chosen = None if argv is None else _chosen(argv)
    for name, (module_name, help_text) in COMMANDS.items():
        command = sub.add_parser(name, help=help_text)
        if argv is None or name == chosen:
            _fill(command, importlib.import_module(module_name))
    return parser


def package_version() -> str:
    """The installed distribution's version (the pyproject's, for an editable install)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("tensegrity-roll")
    except PackageNotFoundError:
        return "unknown (not installed)"


class _Version(argparse.Action):
    """`--version`, looked up only when asked for (the metadata lookup costs a few ms)."""

    def __init__(self, option_strings: Sequence[str], dest: str, help: str | None = None) -> None:
        super().__init__(option_strings, dest, nargs=0, help=help)

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: object,
                 option_string: str | None = None) -> None:  # fmt: skip
        print(f"{parser.prog} {package_version()}")
        parser.exit()


def main(argv: Sequence[str] | None = None) -> int:
    """Parse `argv` (default `sys.argv[1:]`) and run the subcommand; its exit status. A Ctrl-C while
    the subcommand is imported or runs exits 130 (the console script, `console.main`, guards the
    import of this module too)."""
    argv = sys.argv[1:] if argv is None else list(argv)

    def dispatch() -> int:
        args = build_parser(argv).parse_args(argv)
        from tensegrity_roll.onboard.physics.heap import keep_heap

        keep_heap()  # the solver's batch arrays from the heap, not on fresh pages at every call (heap.py)
        return args.handler(args)

    return exit_codes.guarded("tensegrity", dispatch)

if __name__ == "__main__":
    raise SystemExit(main())
