"""The actuator CAN protocol: ids, byte layouts, scaling. Pure codec (struct), no bus.

Documented in docs/hal-protocol.md. Classic CAN 2.0A, 11-bit ids, 1 Mbit/s, little-endian.

Arbitration id = node << 5 | command (as ODrive CANSimple). Node 0 is the broadcast address;
e-stop is id 0x000, the highest priority on the bus. Each controller board (node 1..31) drives
`SLOTS` = 3 actuators; board b (1-based) drives cables 3(b−1) .. 3(b−1)+2.

| cmd | name             | dir         | payload (8 bytes unless noted)                                   |
|-----|------------------|-------------|------------------------------------------------------------------|
| 0x00| ESTOP            | host → all  | counter u8, magic 0xE5 (2 bytes), node 0 only                    |
| 0x01| SETPOINT         | host → board| counter u8, mode u8 (0 hold, 1 track), 3 × length u16 (10 µm)     |
| 0x02| FEEDBACK_LENGTH  | board → host| counter u8, status u8, 3 × length u16 (10 µm)                    |
| 0x03| FEEDBACK_CURRENT | board → host| counter u8, status u8, 3 × current i16 (mA)                      |
| 0x04| HEARTBEAT        | board → host| counter u8, state u8, errors u16, temperature i8 (°C), refused u8,|
|     |                  |             | version u8, limited u8 (slots whose limits are set)              |
| 0x05| CLEAR            | host → board| counter u8, mask u16 (error bits to clear) (3 bytes)             |
| 0x06| LIMITS           | host → board| counter u8, slot u8, d_min u16, d_max u16 (10 µm), version u8, 0 |

A length of 0xFFFF in a SETPOINT means "no new target for this slot". Error bits: see `ERRORS`.
`PROTOCOL_VERSION` travels in HEARTBEAT (board → host) and LIMITS (host → board); each side
refuses the other's other versions. The board's state machine is in docs/hal-protocol.md.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

SLOTS = 3
LENGTH_LSB = 1e-5  # m per count (10 µm)
CURRENT_LSB = 1e-3  # A per count
NO_TARGET = 0xFFFF
ESTOP_MAGIC = 0xE5
WATCHDOG_TIMEOUT = 0.1  # s: a TRACKING board with no SETPOINT for this long holds, WATCHDOG latched
PROTOCOL_VERSION = 2  # 0: a board from before the version field (its spare byte reads 0)

ESTOP, SETPOINT, FEEDBACK_LENGTH, FEEDBACK_CURRENT, HEARTBEAT, CLEAR, LIMITS = range(7)
COMMAND_NAMES = {ESTOP: "ESTOP", SETPOINT: "SETPOINT", FEEDBACK_LENGTH: "FEEDBACK_LENGTH",
                 FEEDBACK_CURRENT: "FEEDBACK_CURRENT", HEARTBEAT: "HEARTBEAT", CLEAR: "CLEAR",
                 LIMITS: "LIMITS"}  # fmt: skip
MODE_HOLD, MODE_TRACK = 0, 1
STATE_IDLE, STATE_TRACKING, STATE_HOLDING, STATE_ESTOP = range(4)
STATE_NAMES = {STATE_IDLE: "idle", STATE_TRACKING: "tracking", STATE_HOLDING: "holding", STATE_ESTOP: "estop"}
ERRORS = {  # heartbeat error bits; every bit latches until a CLEAR naming it (docs/hal-protocol.md)
    "WATCHDOG": 1 << 0,  # no SETPOINT for the watchdog time while tracking: holding until cleared
    "ESTOP": 1 << 1,  # e-stop latched
    "LIMIT_REFUSED": 1 << 2,  # a setpoint outside the slot's limits (or a LIMITS) was refused
    "OVERCURRENT": 1 << 3,
    "OVERTEMPERATURE": 1 << 4,
    "COUNTER_GAP": 1 << 5,  # setpoint counter jumped (frames lost)
    "VERSION": 1 << 6,  # a LIMITS frame of another protocol version was refused
    "MALFORMED": 1 << 7,  # a frame addressed to the board did not decode
}
BLOCKING_ERRORS = ERRORS["WATCHDOG"] | ERRORS["ESTOP"] | ERRORS["OVERCURRENT"]  # the board holds while set

_SETPOINT = struct.Struct("<BB3H")
_FEEDBACK_LENGTH = struct.Struct("<BB3H")
_FEEDBACK_CURRENT = struct.Struct("<BB3h")
_HEARTBEAT = struct.Struct("<BBHbBBB")
_CLEAR = struct.Struct("<BH")
_LIMITS = struct.Struct("<BBHHBx")
_ESTOP = struct.Struct("<BB")


class FrameError(ValueError):
    """A frame that does not decode: wrong length, unknown command, bad magic."""


def arbitration_id(node: int, command: int) -> int:
    if not 0 <= node < 32 or not 0 <= command < 32:
        raise ValueError(f"node {node} / command {command} out of range")
    return node << 5 | command


def split_id(arbitration: int) -> tuple[int, int]:
    return arbitration >> 5, arbitration & 0x1F


def board_of(cable: int) -> tuple[int, int]:
    """(node, slot) driving a cable."""
    return cable // SLOTS + 1, cable % SLOTS


def to_counts(length: float) -> int:
    """A length (m) as 10 µm counts; ValueError when it is not finite or does not fit."""
    if not math.isfinite(length):
        raise ValueError(f"length {length} m is not finite")
    counts = round(length / LENGTH_LSB)
    if not 0 <= counts < NO_TARGET:
        raise ValueError(f"length {length} m does not fit the protocol's 0..0.65534 m")
    return counts


def saturated_count(value: float, lsb: float, low: int, high: int) -> int:
    """`value` in units of `lsb`, rounded and saturated to [low, high] (a measurement that does
    not fit reads full scale); ValueError when it is not finite (NaN or inf never go on the wire)."""
    if not math.isfinite(value):
        raise ValueError(f"value {value} is not finite")
    return max(low, min(high, round(value / lsb)))


@dataclass(frozen=True)
class Setpoint:
    counter: int
    mode: int
    lengths: tuple[float | None, float | None, float | None]  # m; None: no new target


@dataclass(frozen=True)
class Feedback:
    counter: int
    status: int
    values: tuple[float, float, float]  # m (length frame) or A (current frame)


@dataclass(frozen=True)
class Heartbeat:
    counter: int
    state: int
    errors: int
    temperature: int
    refused: int
    version: int = PROTOCOL_VERSION
    limited: int = 0  # slots whose limits the host has set

    def error_names(self) -> list[str]:
        return [name for name, bit in ERRORS.items() if self.errors & bit]


def encode_setpoint(counter: int, mode: int, lengths: list[float | None]) -> bytes:
    counts = [NO_TARGET if v is None else to_counts(v) for v in lengths]
    return _SETPOINT.pack(counter & 0xFF, mode, *counts)


def decode_setpoint(data: bytes) -> Setpoint:
    if len(data) != _SETPOINT.size:
        raise FrameError(f"SETPOINT needs {_SETPOINT.size} bytes, got {len(data)}")
    counter, mode, *counts = _SETPOINT.unpack(data)
    if mode not in (MODE_HOLD, MODE_TRACK):
        raise FrameError(f"SETPOINT mode {mode} unknown")
    return Setpoint(counter, mode, tuple(None if c == NO_TARGET else c * LENGTH_LSB for c in counts))  # type: ignore[arg-type]


def encode_feedback_length(counter: int, status: int, lengths: list[float]) -> bytes:
    counts = [saturated_count(v, LENGTH_LSB, 0, NO_TARGET - 1) for v in lengths]
    return _FEEDBACK_LENGTH.pack(counter & 0xFF, status, *counts)


def encode_feedback_current(counter: int, status: int, currents: list[float]) -> bytes:
    counts = [saturated_count(a, CURRENT_LSB, -32768, 32767) for a in currents]
    return _FEEDBACK_CURRENT.pack(counter & 0xFF, status, *counts)


def decode_feedback(command: int, data: bytes) -> Feedback:
    if command not in (FEEDBACK_LENGTH, FEEDBACK_CURRENT):
        raise FrameError(f"command {command} is not a feedback frame")
    layout, scale = ((_FEEDBACK_LENGTH, LENGTH_LSB) if command == FEEDBACK_LENGTH else (_FEEDBACK_CURRENT, CURRENT_LSB))
    if len(data) != layout.size:
        raise FrameError(f"{COMMAND_NAMES[command]} needs {layout.size} bytes, got {len(data)}")
    counter, status, *values = layout.unpack(data)
    return Feedback(counter, status, tuple(v * scale for v in values))  # type: ignore[arg-type]


def encode_heartbeat(counter: int, state: int, errors: int, temperature: int, refused: int,
                     version: int = PROTOCOL_VERSION, limited: int = 0) -> bytes:  # fmt: skip
    return _HEARTBEAT.pack(counter & 0xFF, state, errors & 0xFFFF, max(-128, min(127, temperature)), refused & 0xFF,
                           version & 0xFF, limited & 0xFF)  # fmt: skip


def decode_heartbeat(data: bytes) -> Heartbeat:
    if len(data) != _HEARTBEAT.size:
        raise FrameError(f"HEARTBEAT needs {_HEARTBEAT.size} bytes, got {len(data)}")
    return Heartbeat(*_HEARTBEAT.unpack(data))


def encode_clear(counter: int, mask: int) -> bytes:
    return _CLEAR.pack(counter & 0xFF, mask & 0xFFFF)


def decode_clear(data: bytes) -> tuple[int, int]:
    if len(data) != _CLEAR.size:
        raise FrameError(f"CLEAR needs {_CLEAR.size} bytes, got {len(data)}")
    return _CLEAR.unpack(data)


@dataclass(frozen=True)
class Limits:
    counter: int
    slot: int
    d_min: float  # m
    d_max: float  # m
    version: int


def encode_limits(counter: int, slot: int, d_min: float, d_max: float, version: int = PROTOCOL_VERSION) -> bytes:
    """LIMITS for one slot: [d_min, d_max] m on the 10 µm grid, rounded inward."""
    low, high = math.ceil(d_min / LENGTH_LSB - 1e-6), math.floor(d_max / LENGTH_LSB + 1e-6)
    if not 0 <= low <= high < NO_TARGET:
        raise ValueError(f"limits [{d_min}, {d_max}] m do not fit the protocol's 0..0.65534 m")
    return _LIMITS.pack(counter & 0xFF, slot, low, high, version & 0xFF)


def decode_limits(data: bytes) -> Limits:
    if len(data) != _LIMITS.size:
        raise FrameError(f"LIMITS needs {_LIMITS.size} bytes, got {len(data)}")
    counter, slot, low, high, version = _LIMITS.unpack(data)
    if low > high or high >= NO_TARGET or data[7] != 0:
        raise FrameError(f"LIMITS [{low}, {high}] counts malformed")
    return Limits(counter, slot, low * LENGTH_LSB, high * LENGTH_LSB, version)


def encode_estop(counter: int) -> bytes:
    return _ESTOP.pack(counter & 0xFF, ESTOP_MAGIC)


def decode_estop(data: bytes) -> int:
    if len(data) != _ESTOP.size or data[1] != ESTOP_MAGIC:
        raise FrameError("ESTOP frame malformed")
    return data[0]


def frame_bits(payload_bytes: int, stuffing: bool = True) -> int:
    """Bits on the wire for a classic standard-id frame (incl. 3-bit interframe space).

    44 bits of overhead + 8 per data byte; worst-case bit stuffing adds one bit per four of the
    34 + 8n stuffable bits."""
    bits = 47 + 8 * payload_bytes
    if stuffing:
        bits += (34 + 8 * payload_bytes - 1) // 4
    return bits


def bus_load(boards: int, rate_hz: float, heartbeat_hz: float, bitrate: float = 1e6, stuffing: bool = True) -> float:
    """Fraction of a CAN bus used by the protocol: per board and cycle one SETPOINT and two
    FEEDBACK frames (8 bytes), plus heartbeats."""
    per_second = boards * (3 * rate_hz * frame_bits(8, stuffing) + heartbeat_hz * frame_bits(8, stuffing))
    return per_second / bitrate
