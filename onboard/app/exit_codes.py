"""Exit statuses of `tensegrity run` and `tensegrity bench`: one table, printed by `run --help`
and in the README; and `guarded`, the one place where an error a user caused becomes one line and
an exit status, for `tensegrity` and for every `python -m tensegrity_roll.tools.NAME`."""

from __future__ import annotations

import sys
from collections.abc import Callable

from tensegrity_roll.onboard.core.errors import DeviceFaultError, TensegrityError

OK = 0  # the run ended as asked: its steps done, or the goal reached
INCOMPLETE = 1  # ended early without a device fault: no step possible, the time limit, (bench) no step made
USAGE = 2  # bad input (config, scene, flags): one line naming the problem
DEVICE_FAULT = 3  # a device fault ended the run in FAULT: link lost, stall not cleared, bus-off, …
ESTOP = 4  # the e-stop ended the run
SIGINT = 130  # Ctrl-C: summary written, actuators holding
SIGTERM = 143  # SIGTERM: summary written, actuators holding

TABLE = (
    (OK, "steps done or goal reached"),
    (INCOMPLETE, "ended early without a device fault (no step possible, time limit; bench: no step made)"),
    (USAGE, "bad input: config, scene or flags (one line names the problem)"),
    (DEVICE_FAULT, "a device fault ended the run (named in the summary's outcome and in the log)"),
    (ESTOP, "e-stop"),
    (SIGINT, "SIGINT (Ctrl-C): summary written, actuators holding (neither yet before the run has started)"),
    (SIGTERM, "SIGTERM: summary written, actuators holding"),
)


def for_outcome(outcome: str) -> int:
    """The exit status of a controller outcome (`Controller.done`)."""
    if outcome in ("steps done", "goal reached"):
        return OK
    if outcome.startswith("fault"):
        return DEVICE_FAULT
    if outcome == "e-stop":
        return ESTOP
    return INCOMPLETE


def table_text() -> str:
    """The table as plain text lines, for --help."""
    return "exit status:\n" + "\n".join(f"  {code:3d}  {meaning}" for code, meaning in TABLE)


def interrupted() -> int:
    """Say so on standard error, in one line; the exit status of a Ctrl-C (the command line's, when
    no run summary is written)."""
    print("tensegrity: interrupted", file=sys.stderr)
    return SIGINT


def guarded(prog: str, call: Callable[[], int]) -> int:
    """Run `call`; its exit status, or that of the one line printed on standard error for what a
    user caused: a `DeviceFaultError` is `PROG: device fault: MESSAGE` (DEVICE_FAULT), another
    `TensegrityError` `PROG: error: MESSAGE` (USAGE), a Ctrl-C `tensegrity: interrupted` (SIGINT),
    and a reader that closed the pipe (`tensegrity greedy --json | head -1`) ends it quietly (OK)."""
    try:
        return int(call())
    except DeviceFaultError as error:
        print(f"{prog}: device fault: {error}", file=sys.stderr)
        return DEVICE_FAULT
    except TensegrityError as error:
        print(f"{prog}: error: {error}", file=sys.stderr)
        return USAGE
    except KeyboardInterrupt:
        return interrupted()
    except BrokenPipeError:
        return OK
