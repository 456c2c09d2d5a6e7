"""Actuators over CAN (python-can): the host side of `hal.can_protocol`.

One owner per bus: the control loop calls `_poll()` (inside `read()`), which drains every frame
waiting on the bus without blocking and keeps the latest per board, with counters; sends happen
only from the control loop, each with a timeout. Every cycle's command goes to every board (the
boards' watchdogs need it). Faults raised here: BUS_OFF (send failures or a burst of error
frames), LINK_LOST (a bus that cannot be opened again or read), plus STALE_FEEDBACK,
HEARTBEAT_LOST, WATCHDOG and ESTOP as in `hal.interfaces`. On a bus that loops frames back to
their sender (python-can's `udp_multicast`), the host's own SETPOINT, CLEAR, ESTOP and LIMITS
frames are ignored. Activation as in `hal.interfaces` (protocol version checked), then every
board gets its limits (LIMITS) before the first SETPOINT; `calibration` is applied at the wire
(lengths offset, current zero).
"""

from __future__ import annotations

import contextlib
import socket
from collections.abc import Callable
from dataclasses import dataclass, field

import can
import numpy as np
from tensegrity_roll.hal.interfaces import Actuators, ActuatorState, open_error
from tensegrity_roll.hal.safety import Fault
from tensegrity_roll.hal.wire import can_protocol as proto

ERROR_FRAMES_FOR_BUS_OFF = 50  # error frames within one second
RECEIVE_QUEUE = 2 << 20  # bytes of kernel receive buffer for a bus on a socket (udp_multicast)
HOST_COMMANDS = (proto.ESTOP, proto.SETPOINT, proto.CLEAR, proto.LIMITS)


@dataclass
class BoardView:
    """What the host knows of one board."""

    lengths: list[float] = field(default_factory=lambda: [0.0] * proto.SLOTS)
    previous: list[float] = field(default_factory=lambda: [0.0] * proto.SLOTS)
    currents: list[float] = field(default_factory=lambda: [0.0] * proto.SLOTS)
    length_time: float = -np.inf
    previous_time: float = -np.inf
    heartbeat: proto.Heartbeat | None = None
    counters: dict[int, int] = field(default_factory=dict)


@dataclass
class LinkStats:
    frames: int = 0
    decode_errors: int = 0
    unknown: int = 0
    counter_gaps: int = 0
    error_frames: int = 0
    send_failures: int = 0


def widen_receive_queue(bus: can.BusABC) -> None:
    """Give a bus on a UDP socket (python-can's udp_multicast) a receive buffer of `RECEIVE_QUEUE`
    bytes. The kernel's default (~208 KiB, charged ~0.8 KiB per datagram) holds ~250 frames: the
    twelve-rod's boards send ~3 200 frames/s, so a process descheduled for ~80 ms lost frames
    (stale feedback, lost CLEARs). Other interfaces are left as they are."""
    udp = getattr(getattr(bus, "_multicast", None), "_socket", None)
    if isinstance(udp, socket.socket):
        with contextlib.suppress(OSError):  # capped by net.core.rmem_max; the default is no worse
            udp.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_QUEUE)


def board_name(node: int) -> str:
    return f"board {node}"


class CanActuators(Actuators):
    """Actuators on a CAN bus. `channel`/`interface` name the bus explicitly (no config files);
    `bus_options` go to `can.Bus` as they are (e.g. `port` for udp_multicast)."""

    def __init__(self, d_min: np.ndarray, d_max: np.ndarray, *, channel: str, interface: str = "virtual",
                 bitrate: int = 1_000_000, newtons_per_amp: float = 20.0, max_speed: float = 0.05,
                 stale_after: float = 0.06, clock: Callable[[], float], send_timeout: float = 0.01,
                 bus_options: dict | None = None) -> None:  # fmt: skip
        super().__init__(d_min, d_max, max_speed, stale_after, clock)
        self.channel, self.interface, self.bitrate = channel, interface, bitrate
        self.bus_options = dict(bus_options or {})
        self.newtons_per_amp = newtons_per_amp
        self.send_timeout = send_timeout
        self.nodes = {node: BoardView() for node in range(1, self.n_cables // proto.SLOTS + 2)
                      if (node - 1) * proto.SLOTS < self.n_cables}  # fmt: skip
        self.stats = LinkStats()
        self.bus: can.BusABC | None = None
        self._counters: dict[int, int] = {}
        self._error_times: list[float] = []

    protocol_version = proto.PROTOCOL_VERSION

    @property
    def boards(self) -> list[str]:
        return [board_name(node) for node in self.nodes]

    def _describe(self, boards: list[str]) -> str:
        nodes = [b.removeprefix("board ") for b in boards]
        return f"board{'s' if len(nodes) > 1 else ''} {', '.join(nodes)} on {self.interface} {self.channel}"

    def _open(self) -> None:
        try:
            self.bus = can.Bus(interface=self.interface, channel=self.channel, bitrate=self.bitrate,
                               **self.bus_options)  # fmt: skip
        except (can.CanError, OSError, ImportError, RuntimeError, ValueError) as error:  # ENODEV: no such interface
            raise open_error(f"cannot open CAN bus {self.interface} {self.channel}: {error}", error) from None
        widen_receive_queue(self.bus)

    def _close(self) -> None:
        if self.bus is not None:
            with contextlib.suppress(can.CanError, OSError):  # a bus that already failed
                self.bus.shutdown()
            self.bus = None

    def _initial_lengths(self) -> np.ndarray:
        return np.array([self._measured(c) for c in range(self.n_cables)])

    def _measured(self, cable: int) -> float:
        node, slot = proto.board_of(cable)
        return self.calibration.from_wire(cable, self.nodes[node].lengths[slot])

    def _enable(self) -> None:
        """HOLD (a board left tracking by another host accepts no LIMITS), LIMITS for every
        slot, then the first tracking SETPOINT at the measured lengths."""
        self._send_hold()
        for node in self.nodes:
            counter = self._next(proto.LIMITS)
            for slot in range(proto.SLOTS):
                cable = (node - 1) * proto.SLOTS + slot
                if cable < self.n_cables:
                    low, high = (self.calibration.to_wire(cable, float(v[cable]))
                                 for v in (self.limiter.d_min, self.limiter.d_max))  # fmt: skip
                    self._send(node, proto.LIMITS, proto.encode_limits(counter, slot, low, high))
        self._send_targets({})

    def _next(self, command: int) -> int:
        """The rolling counter of one message type (every board sees the same sequence)."""
        self._counters[command] = (self._counters.get(command, -1) + 1) & 0xFF
        return self._counters[command]

    def _send(self, node: int, command: int, data: bytes) -> None:
        if self.bus is None:
            return
        message = can.Message(arbitration_id=proto.arbitration_id(node, command), data=data, is_extended_id=False)
        try:
            self.bus.send(message, timeout=self.send_timeout)
        except (can.CanError, OSError) as error:
            self.stats.send_failures += 1
            self.faults.raise_fault(Fault.BUS_OFF, f"send failed: {error}")

    def _send_targets(self, targets: dict[int, float]) -> None:
        counter = self._next(proto.SETPOINT)
        for node in self.nodes:
            slots = []
            for slot in range(proto.SLOTS):
                cable = (node - 1) * proto.SLOTS + slot
                fitted = cable < self.n_cables
                slots.append(self.calibration.to_wire(cable, float(self.limiter.last[cable])) if fitted else None)
            self._send(node, proto.SETPOINT, proto.encode_setpoint(counter, proto.MODE_TRACK, slots))

    def _send_hold(self) -> None:
        counter = self._next(proto.SETPOINT)
        for node in self.nodes:
            self._send(node, proto.SETPOINT, proto.encode_setpoint(counter, proto.MODE_HOLD, [None] * proto.SLOTS))

    def _send_estop(self) -> None:
        self._send(0, proto.ESTOP, proto.encode_estop(self._next(proto.ESTOP)))

    def _send_clear_mask(self, mask: int) -> None:
        counter = self._next(proto.CLEAR)
        for node in self.nodes:
            self._send(node, proto.CLEAR, proto.encode_clear(counter, mask))

    def _poll(self) -> None:
        """Drain the bus (non-blocking)."""
        while self.bus is not None:
            try:
                message = self.bus.recv(timeout=0.0)
            except (can.CanError, OSError) as error:
                self._link_lost(f"reading {self.interface} {self.channel} failed: {error}")
                self._close()
                return
            if message is None:
                return
            self._handle(message)

    def _handle(self, message: can.Message) -> None:
        now = self.clock()
        if message.is_error_frame:
            self.stats.error_frames += 1
            self._error_times = [t for t in self._error_times if now - t < 1.0] + [now]
            if len(self._error_times) >= ERROR_FRAMES_FOR_BUS_OFF:
                self.faults.raise_fault(Fault.BUS_OFF, f"{len(self._error_times)} error frames in 1 s")
            return
        node, command = proto.split_id(message.arbitration_id)
        if command in HOST_COMMANDS:  # our own frames, looped back
            return
        board = self.nodes.get(node)
        if board is None or command not in (proto.FEEDBACK_LENGTH, proto.FEEDBACK_CURRENT, proto.HEARTBEAT):
            self.stats.unknown += 1
            return
        try:
            if command == proto.HEARTBEAT:
                beat = proto.decode_heartbeat(bytes(message.data))
                self._count(board, command, beat.counter)
                board.heartbeat = beat
                self._heard_heartbeat(board_name(node), beat.errors, beat.version, now)
                return
            feedback = proto.decode_feedback(command, bytes(message.data))
        except proto.FrameError:
            self.stats.decode_errors += 1
            return
        self._count(board, command, feedback.counter)
        if command == proto.FEEDBACK_LENGTH:
            board.previous, board.previous_time = board.lengths, board.length_time
            board.lengths, board.length_time = list(feedback.values), now
            self._heard_feedback(board_name(node), now)
        else:
            board.currents = list(feedback.values)
        self.stats.frames += 1

    def _count(self, board: BoardView, command: int, counter: int) -> None:
        last = board.counters.get(command)
        if last is not None and counter != (last + 1) & 0xFF:
            self.stats.counter_gaps += 1
        board.counters[command] = counter

    def _read_states(self) -> list[ActuatorState]:
        self._poll()
        now = self.clock()
        states = []
        for cable in range(self.n_cables):
            node, slot = proto.board_of(cable)
            board = self.nodes[node]
            elapsed = board.length_time - board.previous_time
            velocity = (board.lengths[slot] - board.previous[slot]) / elapsed if 0 < elapsed < 1.0 else 0.0
            current = self.calibration.current(cable, board.currents[slot])
            states.append(ActuatorState(
                cable=cable, length=self._measured(cable), velocity=velocity, current=current,
                tension=max(0.0, current * self.newtons_per_amp),
                temperature=float(board.heartbeat.temperature) if board.heartbeat else None,
                faults=frozenset(board.heartbeat.error_names()) if board.heartbeat else frozenset(),
                age=now - board.length_time,
            ))  # fmt: skip
        return states
