"""Serial framing and messages for one board driving many spools, and for a serial IMU.

Frame on the wire: 0x00 ‖ COBS(length u16 LE ‖ payload ‖ CRC-16/CCITT-FALSE over length ‖
payload, big-endian) ‖ 0x00. The leading delimiter resynchronises after line noise (without it the
first good frame after garbage fuses with the garbage and is lost). The length prefix is part of
the framing and covered by the CRC: a frame cut short (a flipped bit that turns a COBS code into a
delimiter, e.g. the final `01` when the CRC's low byte is 0x00) never matches its own length, so
it is refused whatever the CRC of the shortened bytes. `FrameDecoder` parses incrementally and
counts every error.

Payload: type u8, sequence u8, body (little-endian):

| type | name       | body                                                                |
|------|------------|---------------------------------------------------------------------|
| 0x01 | SETPOINTS  | mode u8 (0 hold, 1 track), n u8, n × length u16 (10 µm; 0xFFFF none) |
| 0x02 | FEEDBACK   | status u8, n u8, n × (length u16 (10 µm), current i16 (mA))         |
| 0x03 | HEARTBEAT  | state u8, errors u16 (bits as CAN), temperature i8 (°C), refused u8, version u8, limited u8 |
| 0x04 | ESTOP      | magic u8 = 0xE5                                                     |
| 0x05 | CLEAR      | mask u16                                                            |
| 0x06 | LIMITS     | version u8, n u8, n × (d_min u16, d_max u16) (10 µm)                |
| 0x10 | IMU        | time u32 (µs), accel 3 × i16 (±16 g full scale), gyro 3 × i16 (±2000 °/s) |
"""

from __future__ import annotations

import binascii
import math
import struct
from dataclasses import dataclass, field

import numpy as np
from tensegrity_roll.hal.wire.can_protocol import LENGTH_LSB, MODE_HOLD, MODE_TRACK, saturated_count, to_counts

SETPOINTS, FEEDBACK, HEARTBEAT, ESTOP, CLEAR, LIMITS, IMU = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x10
PROTOCOL_VERSION = 2  # as the CAN protocol's; a 5-byte HEARTBEAT body is an unversioned board (0)
MAX_PAYLOAD = 512
ACCEL_LSB = 16 * 9.80665 / 32768  # m/s² per count
GYRO_LSB = math.radians(2000) / 32768  # rad/s per count


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE (check value 0x29B1 for b"123456789")."""
    return binascii.crc_hqx(data, 0xFFFF)


def cobs_encode(data: bytes) -> bytes:
    out, block = bytearray(), bytearray()
    for byte in data:
        if byte == 0:
            out.append(len(block) + 1)
            out += block
            block.clear()
        else:
            block.append(byte)
            if len(block) == 254:
                out.append(255)
                out += block
                block.clear()
    out.append(len(block) + 1)
    out += block
    return bytes(out)


def cobs_decode(data: bytes) -> bytes:
    out, index = bytearray(), 0
    while index < len(data):
        code = data[index]
        if code == 0 or index + code > len(data):
            raise ValueError("COBS code runs past the frame")
        block = data[index + 1 : index + code]
        if 0 in block:
            raise ValueError("zero byte inside a COBS frame")
        out += block
        index += code
        if code < 255 and index < len(data):
            out.append(0)
    return bytes(out)


def encode_frame(payload: bytes) -> bytes:
    """The frame carrying `payload` (at most MAX_PAYLOAD bytes), delimiters included."""
    if len(payload) > MAX_PAYLOAD:
        raise ValueError(f"payload of {len(payload)} bytes exceeds {MAX_PAYLOAD}")
    body = len(payload).to_bytes(2, "little") + payload
    return b"\x00" + cobs_encode(body + crc16(body).to_bytes(2, "big")) + b"\x00"


@dataclass
class FrameDecoder:
    """Incremental decoder: `feed(bytes)` returns the good payloads; errors are counted."""

    frames: int = 0
    crc_errors: int = 0
    framing_errors: int = 0
    oversize: int = 0
    _buffer: bytearray = field(default_factory=bytearray)

    def feed(self, data: bytes) -> list[bytes]:
        good = []
        for byte in data:
            if byte != 0:
                if len(self._buffer) > 2 * MAX_PAYLOAD:
                    self.oversize += 1
                    self._buffer.clear()
                self._buffer.append(byte)
                continue
            if self._buffer:
                payload = self._close(bytes(self._buffer))
                if payload is not None:
                    good.append(payload)
                self._buffer.clear()
        return good

    def _close(self, chunk: bytes) -> bytes | None:
        try:
            decoded = cobs_decode(chunk)
        except ValueError:
            self.framing_errors += 1
            return None
        if len(decoded) < 4 or int.from_bytes(decoded[:2], "little") != len(decoded) - 4:
            self.framing_errors += 1
            return None
        body, check = decoded[:-2], int.from_bytes(decoded[-2:], "big")
        if crc16(body) != check:
            self.crc_errors += 1
            return None
        self.frames += 1
        return body[2:]

    @property
    def errors(self) -> int:
        return self.crc_errors + self.framing_errors + self.oversize


class MessageError(ValueError):
    """A payload with a good CRC but an unknown type or a wrong length."""


@dataclass(frozen=True)
class Message:
    kind: int
    seq: int
    body: dict


def _counts(lengths: list[float | None]) -> list[int]:
    return [0xFFFF if v is None else to_counts(v) for v in lengths]


def encode_setpoints(seq: int, mode: int, lengths: list[float | None]) -> bytes:
    return struct.pack(f"<BBBB{len(lengths)}H", SETPOINTS, seq & 0xFF, mode, len(lengths), *_counts(lengths))


def encode_feedback(seq: int, status: int, lengths: list[float], currents: list[float]) -> bytes:
    values = []
    for length, current in zip(lengths, currents, strict=True):
        values += [saturated_count(length, LENGTH_LSB, 0, 0xFFFE), saturated_count(current, 1e-3, -32768, 32767)]
    return struct.pack(f"<BBBB{'Hh' * len(lengths)}", FEEDBACK, seq & 0xFF, status, len(lengths), *values)


def encode_heartbeat(seq: int, state: int, errors: int, temperature: int, refused: int,
                     version: int = PROTOCOL_VERSION, limited: int = 0) -> bytes:  # fmt: skip
    return struct.pack("<BBBHbBBB", HEARTBEAT, seq & 0xFF, state, errors & 0xFFFF, max(-128, min(127, temperature)),
                       refused & 0xFF, version & 0xFF, limited & 0xFF)  # fmt: skip


def encode_limits(seq: int, limits: list[tuple[float, float]], version: int = PROTOCOL_VERSION) -> bytes:
    """LIMITS for every slot, [(d_min, d_max)] m, on the 10 µm grid rounded inward."""
    counts = []
    for low, high in limits:
        c_low, c_high = math.ceil(low / 1e-5 - 1e-6), math.floor(high / 1e-5 + 1e-6)
        if not 0 <= c_low <= c_high < 0xFFFF:
            raise ValueError(f"limits [{low}, {high}] m do not fit the protocol")
        counts += [c_low, c_high]
    return struct.pack(f"<BBBB{len(counts)}H", LIMITS, seq & 0xFF, version & 0xFF, len(limits), *counts)


def encode_estop(seq: int) -> bytes:
    return struct.pack("<BBB", ESTOP, seq & 0xFF, 0xE5)


def encode_clear(seq: int, mask: int) -> bytes:
    return struct.pack("<BBH", CLEAR, seq & 0xFF, mask & 0xFFFF)


def encode_imu(seq: int, time_s: float, accel: np.ndarray, gyro: np.ndarray) -> bytes:
    a = [saturated_count(v, ACCEL_LSB, -32768, 32767) for v in accel]
    g = [saturated_count(v, GYRO_LSB, -32768, 32767) for v in gyro]
    if not math.isfinite(time_s):
        raise ValueError(f"IMU time {time_s} s is not finite")
    return struct.pack("<BBI6h", IMU, seq & 0xFF, int(time_s * 1e6) & 0xFFFFFFFF, *a, *g)


def decode_message(payload: bytes) -> Message:
    """Decode a payload; MessageError on an unknown type or a wrong length."""
    if len(payload) < 2:
        raise MessageError("payload shorter than its header")
    kind, seq, body = payload[0], payload[1], payload[2:]
    try:
        if kind == SETPOINTS:
            mode, n = body[0], body[1]
            if mode not in (MODE_HOLD, MODE_TRACK):
                raise MessageError(f"SETPOINTS mode {mode} unknown")
            counts = struct.unpack(f"<{n}H", body[2:])
            return Message(kind, seq, {"mode": mode, "lengths": [None if c == 0xFFFF else c * 1e-5 for c in counts]})
        if kind == FEEDBACK:
            status, n = body[0], body[1]
            values = struct.unpack(f"<{'Hh' * n}", body[2:])
            return Message(kind, seq, {"status": status, "lengths": [v * 1e-5 for v in values[0::2]],
                                       "currents": [v * 1e-3 for v in values[1::2]]})  # fmt: skip
        if kind == HEARTBEAT:
            version, limited = struct.unpack("<BB", body[5:]) if len(body) != 5 else (0, 0)
            state, errors, temperature, refused = struct.unpack("<BHbB", body[:5])
            return Message(kind, seq, {"state": state, "errors": errors, "temperature": temperature,
                                       "refused": refused, "version": version, "limited": limited})  # fmt: skip
        if kind == LIMITS:
            version, n = body[0], body[1]
            counts = struct.unpack(f"<{2 * n}H", body[2:])
            if any(low > high or high == 0xFFFF for low, high in zip(counts[0::2], counts[1::2], strict=True)):
                raise MessageError("LIMITS with d_min above d_max")
            return Message(kind, seq, {"version": version, "limits": [(low * 1e-5, high * 1e-5)
                                       for low, high in zip(counts[0::2], counts[1::2], strict=True)]})  # fmt: skip
        if kind == ESTOP:
            if body != b"\xe5":
                raise MessageError("ESTOP magic wrong")
            return Message(kind, seq, {})
        if kind == CLEAR:
            (mask,) = struct.unpack("<H", body)
            return Message(kind, seq, {"mask": mask})
        if kind == IMU:
            t, *values = struct.unpack("<I6h", body)
            return Message(kind, seq, {"time": t * 1e-6, "accel": np.array(values[:3]) * ACCEL_LSB,
                                       "gyro": np.array(values[3:]) * GYRO_LSB})  # fmt: skip
    except (struct.error, IndexError):
        raise MessageError(f"message type 0x{kind:02x} has the wrong length ({len(payload)} bytes)") from None
    raise MessageError(f"unknown message type 0x{kind:02x}")
