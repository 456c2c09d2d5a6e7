"""Work beside the control loop: one job at a time on a worker thread, so the loop never waits.

On the robot the planner's search (library lookups, the onboard recompute with its budget of
seconds) and the failure monitor's tension prediction (a relaxation, tens of ms) run here while
the fixed-rate loop keeps reading feedback and sending commands. On a simulated clock (the
bench) `background=False` runs each job inline at once, so runs stay deterministic.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any


class Worker:
    """`start(job, *args)` when idle; `take()` returns (True, result) once the job is done."""

    def __init__(self, background: bool, name: str) -> None:
        self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix=name) if background else None
        self._future: Future | None = None
        self._inline: tuple[bool, Any] = (False, None)

    @property
    def busy(self) -> bool:
        return self._future is not None and not self._future.done()

    @property
    def pending(self) -> bool:
        """A job was started whose result has not been taken (running, or done and waiting)."""
        return self._future is not None or self._inline[0]

    def start(self, job: Callable[..., Any], *args: Any) -> bool:
        """Start `job(*args)` unless a job is pending; True if started."""
        if self.pending:
            return False
        if self._executor is None:
            self._inline = (True, job(*args))
        else:
            self._future = self._executor.submit(job, *args)
        return True

    def take(self) -> tuple[bool, Any]:
        """(True, the job's result) once it is done — its exception is raised here — else (False, None)."""
        if self._inline[0]:
            result, self._inline = self._inline, (False, None)
            return result
        if self._future is None or not self._future.done():
            return False, None
        future, self._future = self._future, None
        return True, future.result()

    def drop(self) -> None:
        """Forget the pending job: its result is never taken (a running job finishes unseen)."""
        self._inline = (False, None)
        if self._future is not None and not self._future.cancel():
            self._future.add_done_callback(lambda f: f.exception())  # nobody waits for it
        self._future = None

    def close(self) -> None:
        """Stop taking jobs; a running one finishes in the background."""
        if self._executor is not None:
            self._executor.shutdown(wait=False, cancel_futures=True)
