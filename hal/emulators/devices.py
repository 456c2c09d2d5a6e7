"""Protocol-accurate device emulators backed by a simulated world (a `Plant`), for bench runs and tests.

`CanBoardsEmulator` plays every actuator board of `hal.can_protocol` on a python-can bus
(normally the in-process `virtual` interface); `SerialBoardEmulator` and `SerialImuEmulator` play
the one spool board and the IMU of `hal.serial_protocol` on the master side of a pty. They run in
the caller's loop: `service()` handles what the host sent, `publish()` sends feedback, both on the
simulated clock, so bench runs are deterministic.

Each board is a `BoardLogic` (hal/emulators/board.py): the state machine of docs/hal-protocol.md,
boot in IDLE, limits from LIMITS, watchdog, e-stop, latched error bits; targets it refused as
outside its limits are logged (`refused`), so a test can assert that none was sent. Feedback and
heartbeats are unsolicited, in every state. Fault injection: `drop_rate` (frames lost),
`error_frame_rate` (CAN error frames), `corrupt_rate` (serial bytes flipped), `silent` (the
device stops talking), `reading = False` (it stops reading the host; its watchdog runs on).
Frames that boards send are ignored when they come back (python-can's udp_multicast loops a
sender's frames back to it).
"""

from __future__ import annotations

import contextlib
import os

import can
import numpy as np
from tensegrity_roll.hal.backends.sim_hal import AMPS_PER_NEWTON
from tensegrity_roll.hal.emulators.board import BoardLogic
from tensegrity_roll.hal.wire import can_protocol as cp
from tensegrity_roll.hal.wire import serial_protocol as sp
from tensegrity_roll.hal.world.plant import Plant

HEARTBEAT_PERIOD = 0.1  # s
TEMPERATURE = 36  # °C reported by every emulated board
BOARD_SENT = (cp.FEEDBACK_LENGTH, cp.FEEDBACK_CURRENT, cp.HEARTBEAT)


class CanBoardsEmulator:
    """Every actuator board of the robot on one CAN bus, one `BoardLogic` per node."""

    def __init__(self, robot: Plant, channel: str, interface: str = "virtual",
                 watchdog_timeout: float = cp.WATCHDOG_TIMEOUT, seed: int = 0, version: int = cp.PROTOCOL_VERSION,
                 bus_options: dict | None = None) -> None:  # fmt: skip
        self.robot = robot
        self.bus = can.Bus(interface=interface, channel=channel, **(bus_options or {}))
        n = robot.structure.n_cables
        self.nodes = list(range(1, (n + cp.SLOTS - 1) // cp.SLOTS + 1))
        self.boards = {node: BoardLogic(robot, [c for c in range((node - 1) * cp.SLOTS, node * cp.SLOTS) if c < n],
                                        watchdog_timeout, version, last_setpoint=robot.time)
                       for node in self.nodes}  # fmt: skip
        self.counters = {command: 0 for command in (cp.FEEDBACK_LENGTH, cp.HEARTBEAT)}
        self.last_heartbeat = -np.inf
        self.drop_rate = 0.0
        self.error_frame_rate = 0.0
        self.silent = False
        self.reading = True
        self.rng = np.random.default_rng(seed)
        self.decode_errors = 0
        self.frames_in = 0

    @property
    def refused(self) -> list[tuple[float, int, float]]:
        """(time s, cable, m) of every target a board refused as outside its limits."""
        return [r for board in self.boards.values() for r in board.refused]

    def service(self) -> None:
        now = self.robot.time
        while self.reading and (message := self.bus.recv(timeout=0.0)) is not None:
            self.frames_in += 1
            if message.is_error_frame or message.is_extended_id or message.is_remote_frame:
                continue  # not protocol frames
            node, command = cp.split_id(message.arbitration_id)
            if command in BOARD_SENT:
                continue  # a board's own frame, looped back
            targets = list(self.boards.values()) if node == 0 else [self.boards[node]] if node in self.boards else []
            if node == 0 and command not in (cp.ESTOP, cp.CLEAR):
                targets = []  # only ESTOP and CLEAR are broadcast; SETPOINT and LIMITS are per board
            for board in targets:
                self._handle(board, now, command, bytes(message.data))
        for board in self.boards.values():
            board.tick(now)

    def _handle(self, board: BoardLogic, now: float, command: int, data: bytes) -> None:
        try:
            if command == cp.ESTOP:
                cp.decode_estop(data)
                board.estop()
            elif command == cp.SETPOINT:
                setpoint = cp.decode_setpoint(data)
                board.setpoint(now, setpoint.counter, setpoint.mode, list(setpoint.lengths))
            elif command == cp.CLEAR:
                board.clear(cp.decode_clear(data)[1])
            elif command == cp.LIMITS:
                limits = cp.decode_limits(data)
                board.set_limits(limits.slot, limits.d_min, limits.d_max, limits.version)
            else:
                raise cp.FrameError(f"command {command} is not for a board")
        except cp.FrameError:
            self.decode_errors += 1
            board.malformed()

    def _send(self, node: int, command: int, data: bytes) -> None:
        if self.silent or self.rng.random() < self.drop_rate:
            return
        if self.rng.random() < self.error_frame_rate:
            self.bus.send(can.Message(is_error_frame=True), timeout=0.01)
            return
        self.bus.send(can.Message(arbitration_id=cp.arbitration_id(node, command), data=data, is_extended_id=False),
                      timeout=0.01)  # fmt: skip

    def _next(self, command: int) -> int:
        counter = self.counters[command]
        self.counters[command] = (counter + 1) & 0xFF
        return counter

    def publish(self) -> None:
        """FEEDBACK_LENGTH and FEEDBACK_CURRENT from every board (one control period); HEARTBEAT
        when a heartbeat period has passed. Unsolicited, in every state."""
        now = self.robot.time
        lengths, tensions = self.robot.lengths, self.robot.measured_tensions()
        counter = self._next(cp.FEEDBACK_LENGTH)
        beat = self._next(cp.HEARTBEAT) if now - self.last_heartbeat >= HEARTBEAT_PERIOD - 1e-9 else None
        for node, board in self.boards.items():
            cables = board.cables + [None] * (cp.SLOTS - len(board.cables))
            slot_lengths = [float(lengths[c]) if c is not None else 0.0 for c in cables]
            currents = [float(tensions[c] * AMPS_PER_NEWTON) if c is not None else 0.0 for c in cables]
            self._send(node, cp.FEEDBACK_LENGTH, cp.encode_feedback_length(counter, board.state, slot_lengths))
            self._send(node, cp.FEEDBACK_CURRENT, cp.encode_feedback_current(counter, board.state, currents))
            if beat is not None:
                self._send(node, cp.HEARTBEAT, cp.encode_heartbeat(beat, board.state, board.errors, TEMPERATURE,
                                                                   board.refused_count, board.version,
                                                                   board.limited))  # fmt: skip
        if beat is not None:
            self.last_heartbeat = now

    def close(self) -> None:
        self.bus.shutdown()


class _PtyDevice:
    """The device end of a pty: non-blocking reads of the master fd, framed writes."""

    def __init__(self, master: int, seed: int) -> None:
        os.set_blocking(master, False)
        self.master = master
        self.decoder = sp.FrameDecoder()
        self.rng = np.random.default_rng(seed)
        self.corrupt_rate = 0.0
        self.silent = False
        self.seq = 0
        self.bytes_in = 0  # read from the master fd so far (the rig synchronises on these counts)
        self.bytes_out = 0  # written to the master fd so far

    def receive(self) -> list[sp.Message]:
        messages = []
        while True:
            try:
                data = os.read(self.master, 4096)
            except BlockingIOError:
                break
            if not data:
                break
            self.bytes_in += len(data)
            for payload in self.decoder.feed(data):
                try:
                    messages.append(sp.decode_message(payload))
                except sp.MessageError:
                    self.decoder.framing_errors += 1
        return messages

    def send(self, *payloads: bytes) -> None:
        """Frame the payloads and write them in one go (one write per sample costs ~1 ms on a
        loaded machine, 200 times a second for the IMU)."""
        if self.silent or not payloads:
            return
        data = bytearray()
        for payload in payloads:
            frame = bytearray(sp.encode_frame(payload))
            if self.corrupt_rate and self.rng.random() < self.corrupt_rate:
                frame[self.rng.integers(1, len(frame) - 1)] ^= 0x5A
            data += frame
        with contextlib.suppress(BlockingIOError):  # a full pty drops the frames, as a UART would
            self.bytes_out += os.write(self.master, bytes(data))

    def next_seq(self) -> int:
        self.seq = (self.seq + 1) & 0xFF
        return self.seq


class SerialBoardEmulator(_PtyDevice):
    """One controller board driving every spool, on the master side of a pty."""

    def __init__(self, robot: Plant, master: int, watchdog_timeout: float = cp.WATCHDOG_TIMEOUT, seed: int = 0,
                 version: int = sp.PROTOCOL_VERSION) -> None:  # fmt: skip
        super().__init__(master, seed)
        self.robot = robot
        self.board = BoardLogic(robot, list(range(robot.structure.n_cables)), watchdog_timeout, version,
                                last_setpoint=robot.time)  # fmt: skip
        self.last_heartbeat = -np.inf
        self.reading = True

    @property
    def refused(self) -> list[tuple[float, int, float]]:
        return self.board.refused

    def service(self) -> None:
        now = self.robot.time
        board, n = self.board, len(self.board.cables)
        for message in self.receive() if self.reading else []:
            board.count(message.seq)  # one sequence for every message the host sends
            if message.kind == sp.SETPOINTS and len(message.body["lengths"]) == n:
                board.setpoint(now, None, message.body["mode"], message.body["lengths"])
            elif message.kind == sp.LIMITS and len(message.body["limits"]) == n:
                for slot, (low, high) in enumerate(message.body["limits"]):
                    board.set_limits(slot, low, high, message.body["version"])
            elif message.kind == sp.ESTOP:
                board.estop()
            elif message.kind == sp.CLEAR:
                board.clear(message.body["mask"])
            else:
                board.malformed()
        board.tick(now)

    def receive(self) -> list[sp.Message]:
        errors = self.decoder.errors
        messages = super().receive()
        if self.decoder.errors > errors:
            self.board.malformed()
        return messages

    def publish(self) -> None:
        now = self.robot.time
        board = self.board
        tensions = self.robot.measured_tensions()
        self.send(sp.encode_feedback(self.next_seq(), board.state, self.robot.lengths.tolist(),
                                     (tensions * AMPS_PER_NEWTON).tolist()))  # fmt: skip
        if now - self.last_heartbeat >= HEARTBEAT_PERIOD - 1e-9:
            self.last_heartbeat = now
            self.send(sp.encode_heartbeat(self.next_seq(), board.state, board.errors, TEMPERATURE,
                                          board.refused_count, board.version, board.limited))  # fmt: skip


class SerialImuEmulator(_PtyDevice):
    """The robot's IMU streaming samples on the master side of a pty."""

    def __init__(self, robot: Plant, master: int, seed: int = 0) -> None:
        super().__init__(master, seed)
        self.robot = robot

    def publish(self) -> None:
        self.send(*(sp.encode_imu(self.next_seq(), t, accel, gyro) for t, accel, gyro in self.robot.take_imu()))
