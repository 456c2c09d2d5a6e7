"""The conformance suite's side of one board: documented messages only, over a python-can bus or
a pyserial port (the same interfaces the HAL uses), and what the board sent back.

`BoardWire.poll()` drains what arrived and keeps the latest feedback (lengths m per slot, status),
the latest heartbeat, and frame and counter-gap counts per message type. Lengths are raw wire
values: the suite calibrates nothing.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, field

import can
from tensegrity_roll.hal.wire import can_protocol as cp
from tensegrity_roll.hal.wire import serial_protocol as sp


@dataclass
class Stream:
    """Frames of one type from the board: how many, counter gaps, last counter, time of the last."""

    frames: int = 0
    gaps: int = 0
    last: int | None = None
    times: list[float] = field(default_factory=list)

    def add(self, counter: int, now: float) -> None:
        if self.last is not None and counter != (self.last + 1) & 0xFF:
            self.gaps += 1
        self.last = counter
        self.frames += 1
        self.times.append(now)


@dataclass
class Heard:
    """What the board has said so far."""

    lengths: list[float] = field(default_factory=list)  # m per slot, latest FEEDBACK
    currents: list[float] = field(default_factory=list)  # A per slot
    status: int | None = None  # the FEEDBACK status byte: the board's state
    heartbeat: dict | None = None  # state, errors, temperature, refused, version, limited
    streams: dict[str, Stream] = field(default_factory=dict)

    def stream(self, name: str) -> Stream:
        return self.streams.setdefault(name, Stream())

    @property
    def errors(self) -> int:
        return self.heartbeat["errors"] if self.heartbeat else 0


class BoardWire(abc.ABC):
    """One board seen through documented messages; `slots` is how many actuators it drives."""

    slots: int

    def __init__(self, clock) -> None:
        self.clock = clock
        self.heard = Heard()

    @abc.abstractmethod
    def send_setpoint(self, mode: int, lengths: list[float | None], skip: int = 0) -> None:
        """SETPOINT(S); `skip` > 0 jumps the rolling counter (to provoke COUNTER_GAP)."""

    @abc.abstractmethod
    def send_limits(self, limits: list[tuple[float, float]], version: int = cp.PROTOCOL_VERSION) -> None: ...

    @abc.abstractmethod
    def send_estop(self) -> None: ...

    @abc.abstractmethod
    def send_clear(self, mask: int = 0xFFFF, broadcast: bool = False) -> None:
        """CLEAR `mask` to this board, or to every board (CAN node 0) with `broadcast`."""

    @abc.abstractmethod
    def malformed_frames(self) -> dict[str, bytes]:
        """Named malformed frames addressed to the board (raw, ready for `send_raw`)."""

    @abc.abstractmethod
    def send_raw(self, frame: bytes) -> None: ...

    @abc.abstractmethod
    def poll(self) -> None:
        """Drain what arrived (never blocks)."""

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release the link."""


class CanBoardWire(BoardWire):
    """Board `node` on a python-can bus. Wires made by `for_nodes` share the bus: whichever
    polls routes every frame to the wire of its node (`peers`)."""

    slots = cp.SLOTS

    def __init__(self, bus: can.BusABC, node: int, clock, slots: int = cp.SLOTS) -> None:
        super().__init__(clock)
        self.bus, self.node, self.slots = bus, node, slots
        self.counters: dict[int, int] = {}
        self.heard.lengths, self.heard.currents = [0.0] * cp.SLOTS, [0.0] * cp.SLOTS
        self.peers: dict[int, CanBoardWire] = {node: self}
        self.strangers: dict[int, int] = {}  # frames from nodes without a wire

    @classmethod
    def for_nodes(cls, bus: can.BusABC, nodes: list[int], clock) -> list[CanBoardWire]:
        wires = [cls(bus, node, clock) for node in nodes]
        peers = {wire.node: wire for wire in wires}
        for wire in wires:
            wire.peers = peers
            wire.strangers = wires[0].strangers
        return wires

    def _next(self, command: int, skip: int = 0) -> int:
        self.counters[command] = (self.counters.get(command, -1) + 1 + skip) & 0xFF
        return self.counters[command]

    def _send(self, node: int, command: int, data: bytes) -> None:
        self.bus.send(can.Message(arbitration_id=cp.arbitration_id(node, command), data=data, is_extended_id=False),
                      timeout=0.05)  # fmt: skip

    def send_setpoint(self, mode: int, lengths: list[float | None], skip: int = 0) -> None:
        padded = list(lengths) + [None] * (cp.SLOTS - len(lengths))
        self._send(self.node, cp.SETPOINT, cp.encode_setpoint(self._next(cp.SETPOINT, skip), mode, padded))

    def send_limits(self, limits: list[tuple[float, float]], version: int = cp.PROTOCOL_VERSION) -> None:
        counter = self._next(cp.LIMITS)
        for slot, (low, high) in enumerate(limits):
            self._send(self.node, cp.LIMITS, cp.encode_limits(counter, slot, low, high, version))

    def send_estop(self) -> None:
        self._send(0, cp.ESTOP, cp.encode_estop(self._next(cp.ESTOP)))

    def send_clear(self, mask: int = 0xFFFF, broadcast: bool = False) -> None:
        self._send(0 if broadcast else self.node, cp.CLEAR, cp.encode_clear(self._next(cp.CLEAR), mask))

    def malformed_frames(self) -> dict[str, bytes]:
        good = cp.encode_setpoint(self._next(cp.SETPOINT), cp.MODE_TRACK, [None] * cp.SLOTS)
        return {"SETPOINT of 3 bytes": bytes([cp.SETPOINT]) + good[:3],
                "SETPOINT with mode 7": bytes([cp.SETPOINT]) + good[:1] + b"\x07" + good[2:],
                "CLEAR of 8 bytes": bytes([cp.CLEAR]) + bytes(8),
                "LIMITS with d_min above d_max": bytes([cp.LIMITS]) + bytes([0, 0]) + (2000).to_bytes(2, "little")
                + (1000).to_bytes(2, "little") + bytes([cp.PROTOCOL_VERSION, 0])}  # fmt: skip

    def send_raw(self, frame: bytes) -> None:
        self._send(self.node, frame[0], frame[1:])

    def poll(self) -> None:
        while (message := self.bus.recv(timeout=0.0)) is not None:
            if message.is_error_frame:
                continue
            node, command = cp.split_id(message.arbitration_id)
            if command not in (cp.HEARTBEAT, cp.FEEDBACK_LENGTH, cp.FEEDBACK_CURRENT):
                continue  # host frames (a bus that loops them back)
            if node not in self.peers:
                self.strangers[node] = self.strangers.get(node, 0) + 1
                continue
            heard, now = self.peers[node].heard, self.clock()
            try:
                if command == cp.HEARTBEAT:
                    beat = cp.decode_heartbeat(bytes(message.data))
                    heard.heartbeat = {k: getattr(beat, k) for k in ("state", "errors", "temperature", "refused",
                                                                     "version", "limited")}  # fmt: skip
                    heard.stream("HEARTBEAT").add(beat.counter, now)
                elif command in (cp.FEEDBACK_LENGTH, cp.FEEDBACK_CURRENT):
                    feedback = cp.decode_feedback(command, bytes(message.data))
                    if command == cp.FEEDBACK_LENGTH:
                        heard.lengths, heard.status = list(feedback.values), feedback.status
                    else:
                        heard.currents = list(feedback.values)
                    heard.stream(cp.COMMAND_NAMES[command]).add(feedback.counter, now)
            except cp.FrameError:
                heard.stream("undecodable").frames += 1


class SerialBoardWire(BoardWire):
    """The spool board on a pyserial port, driving `slots` spools."""

    def __init__(self, port, slots: int, clock) -> None:
        super().__init__(clock)
        self.port, self.slots = port, slots
        self.decoder = sp.FrameDecoder()
        self.seq = -1
        self.bytes_out = 0
        self.bytes_in = 0

    def _write(self, payload: bytes) -> None:
        self.send_raw(sp.encode_frame(payload))

    def _next(self, skip: int = 0) -> int:
        self.seq = (self.seq + 1 + skip) & 0xFF
        return self.seq

    def send_setpoint(self, mode: int, lengths: list[float | None], skip: int = 0) -> None:
        self._write(sp.encode_setpoints(self._next(skip), mode, list(lengths)))

    def send_limits(self, limits: list[tuple[float, float]], version: int = cp.PROTOCOL_VERSION) -> None:
        self._write(sp.encode_limits(self._next(), limits, version))

    def send_estop(self) -> None:
        self._write(sp.encode_estop(self._next()))

    def send_clear(self, mask: int = 0xFFFF, broadcast: bool = False) -> None:
        self._write(sp.encode_clear(self._next(), mask))  # one board on the link: always everyone

    def malformed_frames(self) -> dict[str, bytes]:
        lengths = [None] * self.slots
        bad_crc = bytearray(sp.encode_frame(sp.encode_setpoints(self._next(), cp.MODE_TRACK, lengths)))
        bad_crc[-2] ^= 0x01 if bad_crc[-2] != 0x01 else 0x03
        mode = bytearray(sp.encode_setpoints(self._next(), cp.MODE_TRACK, lengths))
        mode[2] = 7
        return {"SETPOINTS for one spool too many": sp.encode_frame(sp.encode_setpoints(self._next(), cp.MODE_TRACK,
                                                                                        [*lengths, None])),
                "SETPOINTS with mode 7": sp.encode_frame(bytes(mode)),
                "frame with a bad CRC": bytes(bad_crc),
                "message type 0x7f": sp.encode_frame(bytes([0x7F, self._next()]))}  # fmt: skip

    def send_raw(self, frame: bytes) -> None:
        self.bytes_out += self.port.write(frame) or 0

    def poll(self) -> None:
        heard = self.heard
        waiting = self.port.in_waiting
        data = self.port.read(waiting) if waiting else b""
        self.bytes_in += len(data)
        for payload in self.decoder.feed(data):
            now = self.clock()
            try:
                message = sp.decode_message(payload)
            except sp.MessageError:
                heard.stream("undecodable").frames += 1
                continue
            heard.stream("sequence").add(message.seq, now)
            if message.kind == sp.FEEDBACK:
                heard.lengths, heard.currents = message.body["lengths"], message.body["currents"]
                heard.status = message.body["status"]
                heard.stream("FEEDBACK").add(heard.stream("FEEDBACK").frames & 0xFF, now)
            elif message.kind == sp.HEARTBEAT:
                heard.heartbeat = dict(message.body)
                heard.stream("HEARTBEAT").add(heard.stream("HEARTBEAT").frames & 0xFF, now)

    def close(self) -> None:
        self.port.close()
