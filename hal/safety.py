"""Safety pieces of the HAL: command clamping and rate limits, latched named faults with a log.

Never command an actuator outside its limits: `CommandLimiter` clamps every request to the
cable's [d_min, d_max] and moves at most `max_speed` × elapsed time from the last value sent, and
reports what it actually sent.
"""

from __future__ import annotations

import enum
import json
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np


class Fault(str, enum.Enum):
    """Every fault name the HAL latches: raised by the host side, or reported by a device (the
    heartbeat error bits of `hal.wire.can_protocol.ERRORS`). A member compares and hashes equal
    to its name, so `Fault.ESTOP in latch.active` works on the plain strings the latch keeps."""

    ESTOP = "ESTOP"  # e-stop latched (host or device)
    BUS_OFF = "BUS_OFF"  # CAN send failed or too many error frames
    WATCHDOG = "WATCHDOG"  # a board got no setpoint for its watchdog time: holding
    STALE_FEEDBACK = "STALE_FEEDBACK"  # an actuator reading is older than `stale_after`
    HEARTBEAT_LOST = "HEARTBEAT_LOST"  # a board stopped sending heartbeats
    OVERCURRENT = "OVERCURRENT"
    OVERTEMPERATURE = "OVERTEMPERATURE"
    DEVICE_FAULT = "DEVICE_FAULT"
    LIMIT_REFUSED = "LIMIT_REFUSED"  # a device refused a setpoint outside its limits
    COUNTER_GAP = "COUNTER_GAP"  # setpoint counter jumped (frames lost)
    LINK_LOST = "LINK_LOST"  # the port or bus failed (EIO, device gone, unreadable bus)
    WRITE_BLOCKED = "WRITE_BLOCKED"  # the port takes no more: the board stopped reading
    IMU_LOST = "IMU_LOST"  # the IMU's port failed
    VERSION = "VERSION"  # a board refused LIMITS of another protocol version
    MALFORMED = "MALFORMED"  # a board received a frame that did not decode

    def __str__(self) -> str:
        return self.value


MOTION_BLOCKING = frozenset({Fault.ESTOP, Fault.BUS_OFF, Fault.WATCHDOG, Fault.STALE_FEEDBACK, Fault.HEARTBEAT_LOST,
                             Fault.OVERCURRENT, Fault.DEVICE_FAULT, Fault.LINK_LOST, Fault.WRITE_BLOCKED,
                             Fault.IMU_LOST})  # fmt: skip


class CommandLimiter:
    """Clamp to [d_min, d_max] (m) and to a rate limit (m/s) per cable."""

    def __init__(self, d_min: np.ndarray, d_max: np.ndarray, max_speed: float) -> None:
        if np.any(d_min > d_max):
            raise ValueError("d_min must not exceed d_max")
        if not max_speed > 0:
            raise ValueError(f"max_speed must be positive, got {max_speed}")
        self.d_min, self.d_max, self.max_speed = d_min, d_max, float(max_speed)
        self.last = np.clip((d_min + d_max) / 2, d_min, d_max)
        self.last_time: float | None = None

    def reset(self, lengths: np.ndarray, now: float) -> None:
        """Start from measured lengths (clamped), e.g. on activation or after a fault clears."""
        self.last = np.clip(np.asarray(lengths, float), self.d_min, self.d_max)
        self.last_time = now

    def limit(self, targets: dict[int, float], now: float) -> tuple[dict[int, float], list[int]]:
        """(values to send, cables whose request was changed)."""
        elapsed = 0.0 if self.last_time is None else max(0.0, now - self.last_time)
        step = self.max_speed * elapsed
        sent, changed = {}, []
        for cable, wanted in targets.items():
            value = min(max(wanted, self.d_min[cable]), self.d_max[cable])
            value = min(max(value, self.last[cable] - step), self.last[cable] + step)
            if abs(value - wanted) > 1e-12:
                changed.append(cable)
            sent[cable] = value
            self.last[cable] = value
        self.last_time = now
        return sent, changed


@dataclass(frozen=True)
class FaultRecord:
    time: float
    name: str
    event: str  # raised | cleared
    detail: str


class FaultLatch:
    """Named faults that stay set until cleared explicitly; every change is logged.

    `log_path`, when given, receives one JSON line per event, flushed at once.
    """

    def __init__(self, clock: Callable[[], float], log_path: str | Path | None = None) -> None:
        self.clock = clock
        self.active: dict[str, str] = {}
        self.log: list[FaultRecord] = []
        self._lock = threading.Lock()
        self._stream = open(log_path, "a", encoding="utf-8") if log_path else None  # noqa: SIM115

    def raise_fault(self, name: Fault | str, detail: str = "") -> bool:
        """Latch `name` (kept as its plain string); True if it was not set before."""
        name = str(name)
        with self._lock:
            if name in self.active:
                return False
            self.active[name] = detail
            self._record(name, "raised", detail)
            return True

    def clear(self, name: Fault | str) -> bool:
        name = str(name)
        with self._lock:
            if name not in self.active:
                return False
            del self.active[name]
            self._record(name, "cleared", "")
            return True

    @property
    def blocks_motion(self) -> bool:
        return any(name in MOTION_BLOCKING for name in self.active)

    def _record(self, name: str, event: str, detail: str) -> None:
        record = FaultRecord(self.clock(), name, event, detail)
        self.log.append(record)
        if self._stream:
            self._stream.write(json.dumps(vars(record)) + "\n")
            self._stream.flush()

    def close(self) -> None:
        if self._stream:
            self._stream.close()
            self._stream = None
