"""Run logs: JSON lines, one event per line, flushed (and fsynced) per line so a crash loses none."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from tensegrity_roll.onboard.core.jsonable import jsonable


class RunLog:
    """Append-only JSON-lines log. Every event has `t` (s, the run's clock) and `event`."""

    def __init__(self, path: str | Path, sync: bool = True) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._stream = open(self.path, "a", encoding="utf-8")  # noqa: SIM115 - held for the run's life
        self.sync = sync
        self.counts: dict[str, int] = {}

    def write(self, t: float, event: str, **fields: Any) -> None:
        self.counts[event] = self.counts.get(event, 0) + 1
        self._stream.write(json.dumps(jsonable({"t": round(t, 6), "event": event, **fields})) + "\n")
        self._stream.flush()
        if self.sync:
            os.fsync(self._stream.fileno())

    def close(self) -> None:
        if not self._stream.closed:
            self._stream.close()


def read_log(path: str | Path) -> list[dict]:
    """Every event of a log (a torn last line, from a crash mid-write, is skipped)."""
    events = []
    for line in Path(path).read_text(encoding="utf-8").splitlines():
        try:
            events.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return events
