"""Protocol-accurate device emulators backed by a `SimulatedRobot`, for bench runs and tests.

`CanBoardsEmulator` plays every actuator board of `hal.can_protocol` on a python-can bus
(normally the in-process `virtual` interface); `SerialBoardEmulator` and `SerialImuEmulator` play
the one spool board and the IMU of `hal.serial_protocol` on the master side of a pty. They run in
the caller's loop: `service()` handles what the host sent, `publish()` sends feedback, both on the
simulated clock, so bench runs are deterministic.

Device-side safety, as the firmware would do it: a command outside a slot's [d_min, d_max], or
for a spool the board does not drive, is refused and logged (`refused`), so a test can assert that
none was sent; a frame with an unknown mode is a decode error; a board that hears no SETPOINT for
`watchdog_timeout` holds and latches WATCHDOG until CLEAR; ESTOP latches until CLEAR.
Fault injection: `drop_rate` (frames lost), `error_frame_rate` (CAN error frames), `corrupt_rate`
(serial bytes flipped), `silence()` (the device stops talking).
"""

from __future__ import annotations

import contextlib
import os
from dataclasses import dataclass, field

import can
import numpy as np
from tensegrity_roll.hal.backends.sim_hal import AMPS_PER_NEWTON
from tensegrity_roll.hal.wire import can_protocol as cp
from tensegrity_roll.hal.wire import serial_protocol as sp
from tensegrity_roll.hal.world.quasi_static import SimulatedRobot


@dataclass
class DeviceSafety:
    """Per-cable device-side state shared by the CAN boards and the serial board."""

    robot: SimulatedRobot
    watchdog_timeout: float = 0.1
    errors: int = 0
    last_command: float = 0.0
    refused: list[tuple[float, int, float]] = field(default_factory=list)  # (time, cable, m)
    accepted: int = 0

    def apply(self, now: float, mode: int, targets: dict[int, float]) -> None:
        self.last_command = now
        if self.errors & (cp.ERRORS["ESTOP"] | cp.ERRORS["WATCHDOG"]):
            return
        if mode == cp.MODE_HOLD:
            self.robot.hold()
            return
        structure = self.robot.structure
        good = {}
        for cable, value in targets.items():
            known = 0 <= cable < structure.n_cables  # a frame naming more spools than the board drives
            if not known or not structure.d_min[cable] - 1e-9 <= value <= structure.d_max[cable] + 1e-9:
                self.refused.append((now, cable, value))
                self.errors |= cp.ERRORS["LIMIT_REFUSED"]
            else:
                good[cable] = value
        self.accepted += len(good)
        self.robot.set_targets(good)

    def estop(self) -> None:
        self.errors |= cp.ERRORS["ESTOP"]
        self.robot.hold()

    def clear(self, mask: int) -> None:
        self.errors &= ~mask

    def check_watchdog(self, now: float) -> None:
        if now - self.last_command > self.watchdog_timeout and not self.errors & cp.ERRORS["WATCHDOG"]:
            self.errors |= cp.ERRORS["WATCHDOG"]
            self.robot.hold()

    @property
    def state(self) -> int:
        if self.errors & cp.ERRORS["ESTOP"]:
            return cp.STATE_ESTOP
        return cp.STATE_HOLDING if self.errors & cp.ERRORS["WATCHDOG"] else cp.STATE_TRACKING


class CanBoardsEmulator:
    """Every actuator board of the robot on one CAN bus."""

    def __init__(self, robot: SimulatedRobot, channel: str, interface: str = "virtual",
                 watchdog_timeout: float = 0.1, seed: int = 0) -> None:  # fmt: skip
        self.robot = robot
        self.safety = DeviceSafety(robot, watchdog_timeout, last_command=robot.time)
        self.bus = can.Bus(interface=interface, channel=channel)
        n = robot.structure.n_cables
        self.nodes = list(range(1, (n + cp.SLOTS - 1) // cp.SLOTS + 1))
        self.counter = 0
        self.last_heartbeat = -np.inf
        self.drop_rate = 0.0
        self.error_frame_rate = 0.0
        self.silent = False
        self.rng = np.random.default_rng(seed)
        self.decode_errors = 0
        self.frames_in = 0

    def service(self) -> None:
        now = self.robot.time
        while (message := self.bus.recv(timeout=0.0)) is not None:
            self.frames_in += 1
            node, command = cp.split_id(message.arbitration_id)
            try:
                if command == cp.ESTOP and node == 0:
                    cp.decode_estop(bytes(message.data))
                    self.safety.estop()
                elif command == cp.SETPOINT and node in self.nodes:
                    setpoint = cp.decode_setpoint(bytes(message.data))
                    first, n = (node - 1) * cp.SLOTS, self.robot.structure.n_cables
                    targets = {first + s: v for s, v in enumerate(setpoint.lengths) if v is not None and first + s < n}
                    self.safety.apply(now, setpoint.mode, targets)
                elif command == cp.CLEAR and node in self.nodes:
                    _, mask = cp.decode_clear(bytes(message.data))
                    self.safety.clear(mask)
            except cp.FrameError:
                self.decode_errors += 1
        self.safety.check_watchdog(now)

    def _send(self, node: int, command: int, data: bytes) -> None:
        if self.silent or self.rng.random() < self.drop_rate:
            return
        if self.rng.random() < self.error_frame_rate:
            self.bus.send(can.Message(is_error_frame=True), timeout=0.01)
            return
        self.bus.send(can.Message(arbitration_id=cp.arbitration_id(node, command), data=data, is_extended_id=False),
                      timeout=0.01)  # fmt: skip

    def publish(self) -> None:
        now = self.robot.time
        self.counter = (self.counter + 1) & 0xFF
        lengths, tensions = self.robot.lengths, self.robot.measured_tensions()
        n = self.robot.structure.n_cables
        for node in self.nodes:
            cables = [(node - 1) * cp.SLOTS + s for s in range(cp.SLOTS)]
            slot_lengths = [float(lengths[c]) if c < n else 0.0 for c in cables]
            currents = [float(tensions[c] * AMPS_PER_NEWTON) if c < n else 0.0 for c in cables]
            status = self.safety.state
            self._send(node, cp.FEEDBACK_LENGTH, cp.encode_feedback_length(self.counter, status, slot_lengths))
            self._send(node, cp.FEEDBACK_CURRENT, cp.encode_feedback_current(self.counter, status, currents))
        if now - self.last_heartbeat >= 0.1 - 1e-9:
            self.last_heartbeat = now
            for node in self.nodes:
                self._send(node, cp.HEARTBEAT, cp.encode_heartbeat(self.counter, self.safety.state, self.safety.errors,
                                                                   36, len(self.safety.refused)))  # fmt: skip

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

    def send(self, payload: bytes) -> None:
        if self.silent:
            return
        frame = bytearray(sp.encode_frame(payload))
        if self.corrupt_rate and self.rng.random() < self.corrupt_rate:
            frame[self.rng.integers(1, len(frame) - 1)] ^= 0x5A
        with contextlib.suppress(BlockingIOError):  # a full pty drops the frame, as a UART would
            self.bytes_out += os.write(self.master, bytes(frame))

    def next_seq(self) -> int:
        self.seq = (self.seq + 1) & 0xFF
        return self.seq


class SerialBoardEmulator(_PtyDevice):
    """One controller board driving every spool, on the master side of a pty."""

    def __init__(self, robot: SimulatedRobot, master: int, watchdog_timeout: float = 0.1, seed: int = 0) -> None:
        super().__init__(master, seed)
        self.robot = robot
        self.safety = DeviceSafety(robot, watchdog_timeout, last_command=robot.time)
        self.last_heartbeat = -np.inf

    def service(self) -> None:
        now = self.robot.time
        for message in self.receive():
            if message.kind == sp.SETPOINTS:
                targets = {c: v for c, v in enumerate(message.body["lengths"]) if v is not None}
                self.safety.apply(now, message.body["mode"], targets)
            elif message.kind == sp.ESTOP:
                self.safety.estop()
            elif message.kind == sp.CLEAR:
                self.safety.clear(message.body["mask"])
        self.safety.check_watchdog(now)

    def publish(self) -> None:
        now = self.robot.time
        tensions = self.robot.measured_tensions()
        self.send(sp.encode_feedback(self.next_seq(), self.safety.state, self.robot.lengths.tolist(),
                                     (tensions * AMPS_PER_NEWTON).tolist()))  # fmt: skip
        if now - self.last_heartbeat >= 0.1 - 1e-9:
            self.last_heartbeat = now
            self.send(sp.encode_heartbeat(self.next_seq(), self.safety.state, self.safety.errors, 36,
                                          len(self.safety.refused)))  # fmt: skip


class SerialImuEmulator(_PtyDevice):
    """The robot's IMU streaming samples on the master side of a pty."""

    def __init__(self, robot: SimulatedRobot, master: int, seed: int = 0) -> None:
        super().__init__(master, seed)
        self.robot = robot

    def publish(self) -> None:
        for t, accel, gyro in self.robot.take_imu():
            self.send(sp.encode_imu(self.next_seq(), t, accel, gyro))
