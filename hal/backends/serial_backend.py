"""Actuators and IMU over serial (pyserial), the host side of `hal.serial_protocol`.

Ports are opened from a URL or device path (`serial.serial_for_url`: `loop://` for codec tests,
a pty's slave path for an emulated device, /dev/ttyACM0 on the robot), non-blocking: `poll()`
reads what `in_waiting` reports and parses incrementally, so a garbled or partial frame never
stalls the control loop. Writes never block either: a frame goes out whole at once on the
port's non-blocking descriptor or not at all (a partial frame is dropped by the board's framing;
pyserial's own write timeout raised even after writing everything when the process was
descheduled). Transport errors are named faults, never exceptions: a port that fails (EIO when
the device goes away, a closed pty) raises LINK_LOST and is closed; a frame the port cannot take
(its output queue full: a board that stops reading) raises WRITE_BLOCKED. STALE_FEEDBACK,
HEARTBEAT_LOST, WATCHDOG and ESTOP as in `hal.interfaces`; activation as there (protocol
version checked), then LIMITS before the first SETPOINTS; calibration applied at the wire.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable

import numpy as np
import serial
from tensegrity_roll.hal.interfaces import Actuators, ActuatorState, Imu, ImuSample, open_error
from tensegrity_roll.hal.wire import serial_protocol as sp
from tensegrity_roll.hal.wire.can_protocol import MODE_HOLD, MODE_TRACK

BOARD = "the spool board"


def open_port(url: str, baudrate: int = 921_600) -> serial.SerialBase:
    """The port at `url` (device path or pyserial URL), non-blocking; PortAbsentError when the
    path does not exist (nothing is running there), HalError for any other refusal."""
    try:
        return serial.serial_for_url(url, baudrate=baudrate, timeout=0, write_timeout=0.05)
    except (serial.SerialException, OSError, ValueError) as error:  # the OS's reason once, not pyserial's twice
        reason = os.strerror(error.errno) if getattr(error, "errno", None) else str(error)
        raise open_error(f"cannot open serial port {url!r}: {reason}", error) from None


class _Link:
    """One serial port: framed reads and writes; `error` names why it failed, `blocked` counts
    frames the port could not take at once."""

    def __init__(self, url: str, baudrate: int) -> None:
        self.url, self.baudrate = url, baudrate
        self.port: serial.SerialBase | None = None
        self.decoder = sp.FrameDecoder()
        self.message_errors = 0
        self.seq_gaps = 0
        self.blocked = 0
        self.error: str | None = None
        self.bytes_in = 0  # read from the port so far (a bench rig synchronises on these counts)
        self.bytes_out = 0  # written to the port so far
        self._last_seq: int | None = None
        self._seq = 0

    def open(self) -> None:
        self.port = open_port(self.url, self.baudrate)

    def close(self) -> None:
        if self.port is not None:
            with contextlib.suppress(serial.SerialException, OSError):  # a port that already failed
                self.port.close()
            self.port = None

    def _fail(self, what: str, error: Exception) -> None:
        self.error = f"{what} {self.url} failed: {error}"
        self.close()

    def messages(self) -> list[sp.Message]:
        if self.port is None:
            return []
        try:
            waiting = self.port.in_waiting
            data = self.port.read(waiting) if waiting else b""
        except (serial.SerialException, OSError) as error:
            self._fail("reading", error)
            return []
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

    def write(self, payload: bytes) -> bool:
        """Send one frame; False when the port could not take it whole (it stays open) or failed."""
        if self.port is None:
            return False
        frame = sp.encode_frame(payload)
        fd = getattr(self.port, "fd", None)  # a device or pty (non-blocking); None for loop:// and the like
        try:
            written = self.port.write(frame) if fd is None else os.write(fd, frame)
        except BlockingIOError:
            written = 0
        except (serial.SerialException, OSError) as error:
            self._fail("writing to", error)
            return False
        written = len(frame) if written is None else written
        self.bytes_out += written
        if written < len(frame):
            self.blocked += 1
            return False
        return True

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
        self._temperature: float | None = None

    protocol_version = sp.PROTOCOL_VERSION

    @property
    def boards(self) -> list[str]:
        return [BOARD]

    def _describe(self, boards: list[str]) -> str:
        return f"{', '.join(boards)} on {self.link.url}"

    def _open(self) -> None:
        self.link.open()

    def _close(self) -> None:
        self.link.close()

    def _initial_lengths(self) -> np.ndarray:
        return self._true_lengths()

    def _true_lengths(self) -> np.ndarray:
        return self._lengths + self.calibration.length_offset

    def _enable(self) -> None:
        """HOLD, LIMITS for every spool (on the wire's side of the calibration), first SETPOINTS."""
        self._send_hold()
        offset = self.calibration.length_offset
        limits = list(zip((self.limiter.d_min - offset).tolist(), (self.limiter.d_max - offset).tolist(), strict=True))
        self._write(sp.encode_limits(self.link.next_seq(), limits))
        self._send_targets({})

    def _write(self, payload: bytes) -> None:
        if not self.link.write(payload):
            self._check_link()
            if self.link.error is None and self.link.port is not None:
                self._write_blocked(f"{BOARD} on {self.link.url} is not reading ({self.link.blocked} frames not sent)")

    def _send_targets(self, targets: dict[int, float]) -> None:
        wire = self.limiter.last - self.calibration.length_offset
        self._write(sp.encode_setpoints(self.link.next_seq(), MODE_TRACK, wire.tolist()))

    def _send_hold(self) -> None:
        self._write(sp.encode_setpoints(self.link.next_seq(), MODE_HOLD, [None] * self.n_cables))

    def _send_estop(self) -> None:
        self._write(sp.encode_estop(self.link.next_seq()))

    def _send_clear_mask(self, mask: int) -> None:
        self._write(sp.encode_clear(self.link.next_seq(), mask))

    def _check_link(self) -> None:
        if self.link.error is not None:
            self._link_lost(self.link.error)

    def _poll(self) -> None:
        now = self.clock()
        for message in self.link.messages():
            if message.kind == sp.FEEDBACK and len(message.body["lengths"]) == self.n_cables:
                self._previous, self._previous_time = self._lengths, self._time
                self._lengths, self._time = np.array(message.body["lengths"]), now
                self._currents = np.array(message.body["currents"])
                self._heard_feedback(BOARD, now)
            elif message.kind == sp.HEARTBEAT:
                self._temperature = float(message.body["temperature"])
                self._heard_heartbeat(BOARD, message.body["errors"], message.body["version"], now)
        self._check_link()

    def _read_states(self) -> list[ActuatorState]:
        self._poll()
        now = self.clock()
        elapsed = self._time - self._previous_time
        velocity = (self._lengths - self._previous) / elapsed if 0 < elapsed < 1.0 else np.zeros(self.n_cables)
        lengths, currents = self._true_lengths(), self._currents - self.calibration.current_zero
        return [ActuatorState(cable=c, length=float(lengths[c]), velocity=float(velocity[c]),
                              current=float(currents[c]),
                              tension=max(0.0, float(currents[c]) * self.newtons_per_amp),
                              temperature=self._temperature, age=now - self._time)
                for c in range(self.n_cables)]  # fmt: skip


IMU_WRAP = 2**32 * 1e-6  # s: the IMU's u32 µs clock wraps after this long


class SerialImu(Imu):
    """An IMU streaming `IMU` messages on a serial link; a failed port sets `fault`. The device's
    u32 µs clock is unwrapped, so sample times keep increasing past its 4295 s wrap."""

    def __init__(self, url: str, baudrate: int = 921_600) -> None:
        self.link = _Link(url, baudrate)
        self.link.open()
        self._wraps = 0
        self._last_time: float | None = None

    def _unwrapped(self, device_time: float) -> float:
        if self._last_time is not None and device_time < self._last_time - IMU_WRAP / 2:
            self._wraps += 1
        self._last_time = device_time
        return device_time + self._wraps * IMU_WRAP

    def samples(self) -> list[ImuSample]:
        samples = [ImuSample(time=self._unwrapped(m.body["time"]), accel=m.body["accel"], gyro=m.body["gyro"])
                   for m in self.link.messages() if m.kind == sp.IMU]  # fmt: skip
        self.fault = self.link.error
        return samples

    def close(self) -> None:
        self.link.close()
