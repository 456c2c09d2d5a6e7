"""The last line of `run` and `bench` in words: how the run ended and how far it got.

`ending("stopped", completed=2, attempted=3, asked=10, stop_signal=signal.SIGINT)` is
"stopped by Ctrl-C after 2 of 10 steps (1 more begun, not completed)". The summary's `outcome`
(`Controller.done`, or the run's own: stopped, time limit, activation failed, error: …) stays
as it is in the JSON; this is only its reading for a person.
"""

from __future__ import annotations

import signal

WORDS = {  # outcome (or its prefix before ': ') -> what happened
    "steps done": "done",
    "goal reached": "goal reached",
    "time limit": "time limit reached",
    "no step possible": "no step possible from where it stands",
    "no step found within the budget": "no step found within the search budget",
    "e-stop": "stopped by the e-stop",
    "activation failed": "the boards did not activate",
    "fault": "device fault",
    "fault not cleared": "device fault not cleared",
    "tip cycles": "ended by tip cycles",
    "error": "ended by an error",
}


def stopped_by(stop_signal: int | None) -> str:
    """'stopped by Ctrl-C' (SIGINT), 'stopped by SIGTERM', or 'stopped' when no signal is known."""
    if stop_signal is None:
        return "stopped"
    return "stopped by " + ("Ctrl-C" if stop_signal == signal.SIGINT else signal.Signals(stop_signal).name)


def ending(outcome: str, completed: int, attempted: int, asked: int, stop_signal: int | None = None) -> str:
    """What happened and how far it got (see the module docstring); `completed` and `attempted`
    are the summary's steps_completed and steps_attempted, `asked` the steps the run was given."""
    head, _, detail = outcome.partition(": ")
    what = stopped_by(stop_signal) if outcome == "stopped" else WORDS.get(outcome) or WORDS.get(head)
    if what is None:
        what = outcome
    elif detail and outcome not in WORDS:
        what = f"{what} ({detail})"
    if attempted == 0:
        return f"{what} before the first of {asked} steps"
    begun = attempted - completed
    return f"{what} after {completed} of {asked} steps" + (f" ({begun} more begun, not completed)" if begun else "")
