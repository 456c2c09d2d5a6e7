"""Exit statuses of `tensegrity run` and `tensegrity bench`: one table, printed by `run --help`
and in the README."""

from __future__ import annotations

import sys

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
