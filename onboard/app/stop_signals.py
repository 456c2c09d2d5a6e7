"""SIGINT and SIGTERM as a request to stop, so a run loop can hold, write its summary and exit.

Inside `StopSignals()`, the first SIGINT or SIGTERM sets `requested` (the signal number); the
loop sees it at its next tick and ends cleanly. A second signal interrupts at once (the
actuators are still shut down by the caller's `finally`). The previous handlers come back on exit.
"""

from __future__ import annotations

import signal
from types import FrameType


class StopSignals:
    def __init__(self) -> None:
        self.requested: int | None = None
        self._previous: dict[int, object] = {}

    def __enter__(self) -> StopSignals:
        for signum in (signal.SIGINT, signal.SIGTERM):
            self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def _handle(self, signum: int, _frame: FrameType | None) -> None:
        if self.requested is not None:
            raise KeyboardInterrupt if signum == signal.SIGINT else SystemExit(128 + signum)
        self.requested = signum

    def __exit__(self, *_exc: object) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)  # type: ignore[arg-type]

    @property
    def exit_code(self) -> int | None:
        """128 + the signal number when a stop was requested, else None."""
        return None if self.requested is None else 128 + self.requested
