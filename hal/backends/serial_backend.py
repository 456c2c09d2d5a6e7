"""Actuators and IMU over serial (pyserial), the host side of `hal.serial_protocol`.

Ports are opened from a URL or device path (`serial.serial_for_url`: `loop://` for codec tests,
a pty's slave path for an emulated device, /dev/ttyACM0 on the robot), non-blocking: `poll()`
reads what `in_waiting` reports and parses incrementally, so a garbled or partial frame never
stalls the control loop. Faults as the CAN backend (STALE_FEEDBACK, HEARTBEAT_LOST, WATCHDOG,
ESTOP mirrored from the board's error bits); activation as the CAN backend's (protocol version
checked, LIMITS before the first SETPOINTS, calibration applied at the wire).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import serial
from tensegrity_roll.hal.interfaces import Actuators, ActuatorState, HalError, Imu, ImuSample
from tensegrity_roll.hal.safety import MOTION_BLOCKING, Fault
from tensegrity_roll.hal.wire import serial_protocol as sp
from tensegrity_roll.hal.wire.can_protocol import ERRORS, MODE_HOLD, MODE_TRACK

HEARTBEAT_PERIOD = 0.1
ACTIVATION_WAIT = 1.0  # s of wall clock to wait for the first feedback before activating


def open_port(url: str, baudrate: int = 921_600) -> serial.SerialBase:
    try:
        return serial.serial_for_url(url, baudrate=baudrate, timeout=0, write_timeout=0.05)
    except (serial.SerialException, ValueError) as error:
        raise HalError(f"cannot open serial port {url!r}: {error}") from None


class _Link:
    def __init__(self, url: str, baudrate: int) -> None:
        self.url, self.baudrate = url, baudrate
        self.port: serial.SerialBase | None = None
        self.decoder = sp.FrameDecoder()
        self.message_errors = 0
        self.seq_gaps = 0
        self._last_seq: int | None = None
        self._seq = 0
        self.bytes_in = 0  # read from the port so far (a bench rig synchronises on these counts)
        self.bytes_out = 0  # written to the port so far

    def open(self) -> None:
        self.port = open_port(self.url, self.baudrate)

    def close(self) -> None:
        if self.port is not None:
            self.port.close()
            self.port = None

    def messages(self) -> list[sp.Message]:
        if self.port is None:
            return []
        waiting = self.port.in_waiting
        data = self.port.read(waiting) if waiting else b""
        self.bytes_in += len(data)
        out = []
        for payload in self.decoder.feed(data):
            try:
                message = sp.decode_message(payload)
            except sp.MessageError:
                self.message_errors += 1
                continue
            if self._last_seq is not None and message.seq != (self._last_seq + 1) & 0xFF:
                self.seq_gaps += 1
            self._last_seq = message.seq
            out.append(message)
        return out

    def write(self, payload: bytes) -> None:
        if self.port is not None:
            self.bytes_out += self.port.write(sp.encode_frame(payload)) or 0

    def next_seq(self) -> int:
        self._seq = (self._seq + 1) & 0xFF
        return self._seq


class SerialActuators(Actuators):
    """Every spool of one controller board on a serial link."""

    def __init__(self, d_min: np.ndarray, d_max: np.ndarray, *, url: str, baudrate: int = 921_600,
                 newtons_per_amp: float = 20.0, max_speed: float = 0.05, stale_after: float = 0.06,
                 clock: Callable[[], float]) -> None:  # fmt: skip
        super().__init__(d_min, d_max, max_speed, stale_after, clock)
        self.link = _Link(url, baudrate)
        self.newtons_per_amp = newtons_per_amp
        self._lengths = np.zeros(self.n_cables)
        self._previous = np.zeros(self.n_cables)
        self._currents = np.zeros(self.n_cables)
        self._time = -np.inf
        self._previous_time = -np.inf
        self._heartbeat: dict | None = None
        self._heartbeat_time = -np.inf

    def _open(self) -> None:
        self.link.open()

    def _close(self) -> None:
        self.link.close()

    def _initial_lengths(self) -> np.ndarray:
        """Measured lengths to start the rate limiter from; waits up to ACTIVATION_WAIT s (wall
        clock) for the first feedback, and refuses to activate without it: starting from a
        guess would command every actuator toward that guess."""
        deadline = time.monotonic() + ACTIVATION_WAIT
        self.poll()
        while (self._time == -np.inf or self._heartbeat is None) and time.monotonic() < deadline:
            time.sleep(0.002)
            self.poll()
        if self._time == -np.inf:
            raise HalError(f"no feedback from the spool board on {self.link.url} within {ACTIVATION_WAIT} s")
        version = self._heartbeat["version"] if self._heartbeat else None
        if version != sp.PROTOCOL_VERSION:
            raise HalError(f"the spool board on {self.link.url} speaks protocol version {version}; "
                           f"this host speaks {sp.PROTOCOL_VERSION}")  # fmt: skip
        return self._true_lengths()

    def _true_lengths(self) -> np.ndarray:
        return self._lengths + self.calibration.length_offset

    def _enable(self) -> None:
        """HOLD, LIMITS for every spool (on the wire's side of the calibration), first SETPOINTS."""
        self._send_hold()
        offset = self.calibration.length_offset
        limits = list(zip((self.limiter.d_min - offset).tolist(), (self.limiter.d_max - offset).tolist(), strict=True))
        self.link.write(sp.encode_limits(self.link.next_seq(), limits))
        self._send_targets({})

    def _send_targets(self, targets: dict[int, float]) -> None:
        wire = self.limiter.last - self.calibration.length_offset
        self.link.write(sp.encode_setpoints(self.link.next_seq(), MODE_TRACK, wire.tolist()))

    def _send_hold(self) -> None:
        self.link.write(sp.encode_setpoints(self.link.next_seq(), MODE_HOLD, [None] * self.n_cables))

    def _send_estop(self) -> None:
        self.link.write(sp.encode_estop(self.link.next_seq()))

    def _send_clear(self, name: str) -> None:
        mask = ERRORS.get(name, 0) | (ERRORS["WATCHDOG"] if name == Fault.ESTOP else 0)
        if mask:
            self.link.write(sp.encode_clear(self.link.next_seq(), mask))

    def poll(self) -> None:
        now = self.clock()
        for message in self.link.messages():
            if message.kind == sp.FEEDBACK and len(message.body["lengths"]) == self.n_cables:
                self._previous, self._previous_time = self._lengths, self._time
                self._lengths, self._time = np.array(message.body["lengths"]), now
                self._currents = np.array(message.body["currents"])
            elif message.kind == sp.HEARTBEAT:
                rising = message.body["errors"] & ~(self._heartbeat["errors"] if self._heartbeat else 0)
                self._heartbeat, self._heartbeat_time = message.body, now
                for name, bit in ERRORS.items():
                    if rising & bit and name in MOTION_BLOCKING:
                        self.faults.raise_fault(name, "reported by the spool board")
        if self._heartbeat_time > -np.inf and now - self._heartbeat_time > 3 * HEARTBEAT_PERIOD:
            self.faults.raise_fault(Fault.HEARTBEAT_LOST, f"spool board silent for {now - self._heartbeat_time:.2f} s")

    def _read_states(self) -> list[ActuatorState]:
        self.poll()
        now = self.clock()
        elapsed = self._time - self._previous_time
        velocity = (self._lengths - self._previous) / elapsed if 0 < elapsed < 1.0 else np.zeros(self.n_cables)
        temperature = float(self._heartbeat["temperature"]) if self._heartbeat else None
        lengths, currents = self._true_lengths(), self._currents - self.calibration.current_zero
        return [ActuatorState(cable=c, length=float(lengths[c]), velocity=float(velocity[c]),
                              current=float(currents[c]),
                              tension=max(0.0, float(currents[c]) * self.newtons_per_amp),
                              temperature=temperature, age=now - self._time)
                for c in range(self.n_cables)]  # fmt: skip


class SerialImu(Imu):
    """An IMU streaming `IMU` messages on a serial link."""

    def __init__(self, url: str, baudrate: int = 921_600) -> None:
        self.link = _Link(url, baudrate)
        self.link.open()

    def samples(self) -> list[ImuSample]:
        return [ImuSample(time=m.body["time"], accel=m.body["accel"], gyro=m.body["gyro"])
                for m in self.link.messages() if m.kind == sp.IMU]  # fmt: skip

    def close(self) -> None:
        self.link.close()
