"""Safety pieces of the HAL: command clamping and rate limits, latched named faults with a log.

Never command an actuator outside its limits: `CommandLimiter` clamps every request to the
cable's [d_min, d_max] (quantised inward onto the wire's 10 µm grid) and moves at most
`max_speed` × elapsed time (at most `MAX_GAP`) from the last value sent, refuses unknown cables
and non-finite values, and reports what it actually sent.
"""

from __future__ import annotations

import enum
import json
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tensegrity_roll.onboard.core.errors import TensegrityError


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


LENGTH_GRID = 1e-5  # m: the length unit of both wire protocols (10 µm counts)
MAX_GAP = 0.1  # s: a longer silence between commands counts as this long for the rate limit


class CommandError(TensegrityError):
    """A command the limiter refuses outright: an unknown cable, a non-finite target or time."""


def quantise_inward(d_min: np.ndarray, d_max: np.ndarray, grid: float = LENGTH_GRID) -> tuple[np.ndarray, np.ndarray]:
    """(d_min, d_max) moved inward onto multiples of `grid` (m), so that a value inside them stays
    inside after the wire rounds it to the grid. Limits already on the grid (within 1e-6 counts)
    stay where they are."""
    counts_min = np.ceil(np.asarray(d_min, float) / grid - 1e-6)
    counts_max = np.floor(np.asarray(d_max, float) / grid + 1e-6)
    return counts_min / round(1 / grid), counts_max / round(1 / grid)


class CommandLimiter:
    """Clamp to [d_min, d_max] (m) and to a rate limit (m/s) per cable.

    The limits are quantised inward onto the wire's 10 µm grid (`quantise_inward`). A request is
    refused (`CommandError`) when it names no cable of the robot (cables are ints 0..C−1: a
    negative, float, string or bool key is refused), when a target is not finite, or when `now`
    is not finite; nothing is stored then. The rate limit counts at most `MAX_GAP` s since the
    last command, so a long silence never allows a jump across the range.
    """

    def __init__(self, d_min: np.ndarray, d_max: np.ndarray, max_speed: float) -> None:
        d_min, d_max = quantise_inward(d_min, d_max)
        if np.any(d_min > d_max):
            raise ValueError("d_min must not exceed d_max (on the 10 µm grid)")
        if not max_speed > 0:
            raise ValueError(f"max_speed must be positive, got {max_speed}")
        self.d_min, self.d_max, self.max_speed = d_min, d_max, float(max_speed)
        self.last = np.clip((d_min + d_max) / 2, d_min, d_max)
        self.last_time: float | None = None

    def reset(self, lengths: np.ndarray, now: float) -> None:
        """Start from measured lengths (clamped), e.g. on activation or after a fault clears."""
        self._check_time(now)
        self.last = np.clip(np.asarray(lengths, float), self.d_min, self.d_max)
        self.last_time = now

    def limit(self, targets: dict[int, float], now: float) -> tuple[dict[int, float], list[int]]:
        """(values to send, cables whose request was changed); `CommandError` on a bad request."""
        self._check_time(now)
        checked = self.checked(targets)
        elapsed = 0.0 if self.last_time is None else min(MAX_GAP, max(0.0, now - self.last_time))
        step = self.max_speed * elapsed
        sent, changed = {}, []
        for cable, wanted in checked.items():
            value = min(max(wanted, self.d_min[cable]), self.d_max[cable])
            value = min(max(value, self.last[cable] - step), self.last[cable] + step)
            if abs(value - wanted) > 1e-12:
                changed.append(cable)
            sent[cable] = value
            self.last[cable] = value
        self.last_time = now
        return sent, changed

    def checked(self, targets: dict[int, float]) -> dict[int, float]:
        """`targets` as {cable: float m}, or `CommandError` naming the first bad cable or value."""
        n = self.d_min.size
        out = {}
        for cable, wanted in targets.items():
            if isinstance(cable, bool) or not isinstance(cable, (int, np.integer)) or not 0 <= cable < n:
                raise CommandError(f"no cable {cable!r}: the robot has cables 0..{n - 1}")
            if isinstance(wanted, bool) or not isinstance(wanted, (int, float, np.integer, np.floating)):
                raise CommandError(f"target for cable {cable} is not a number of metres ({wanted!r})")
            value = float(wanted)
            if not math.isfinite(value):
                raise CommandError(f"target for cable {cable} is not finite ({value})")
            out[int(cable)] = value
        return out

    @staticmethod
    def _check_time(now: float) -> None:
        if not isinstance(now, (int, float, np.floating)) or not math.isfinite(now):
            raise CommandError(f"command time {now!r} is not a finite number of seconds")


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
