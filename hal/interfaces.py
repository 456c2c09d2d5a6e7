"""The hardware abstraction: what the onboard code sees of actuators and the IMU.

Everything above the HAL (stepper, controller) uses only these types, so it runs unchanged on the
robot (CAN or serial backends), on a bench against device emulators, and in pure simulation.
SI units at this boundary: m, m/s, A, N, °C, s, m/s², rad/s.

Lifecycle (as ROS 2 managed nodes): UNCONFIGURED → configure() → INACTIVE → activate() → ACTIVE
→ deactivate() → INACTIVE → shutdown() → FINALIZED. Commands are accepted only when ACTIVE.
`shutdown()` is idempotent and leaves every actuator holding; `install_signal_handlers` makes
Ctrl-C and SIGTERM do the same.
"""

from __future__ import annotations

import abc
import enum
import signal
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from tensegrity_roll.hal.calibration import Calibration
from tensegrity_roll.hal.safety import CommandLimiter, Fault, FaultLatch
from tensegrity_roll.onboard.core.errors import TensegrityError


class Lifecycle(enum.Enum):
    UNCONFIGURED = "unconfigured"
    INACTIVE = "inactive"
    ACTIVE = "active"
    FINALIZED = "finalized"


class HalError(TensegrityError):
    """A HAL call made in the wrong lifecycle state, a link that cannot be opened, or a device
    that does not answer. The command line prints it as one line."""


@dataclass(frozen=True)
class ActuatorState:
    """Latest feedback of one actuator (cable). `age` is how old the reading is, s."""

    cable: int
    length: float  # m
    velocity: float  # m/s
    current: float  # A
    tension: float  # N, estimated
    temperature: float | None  # °C, where the device reports one
    faults: frozenset[str] = frozenset()
    age: float = 0.0


@dataclass(frozen=True)
class ImuSample:
    """One IMU sample in the IMU (body) frame; `time` is the device timestamp, s."""

    time: float
    accel: np.ndarray  # (3,) m/s², specific force (reads +g upward at rest)
    gyro: np.ndarray  # (3,) rad/s
    orientation: np.ndarray | None = None  # (4,) quaternion w, x, y, z, when the device gives one


@dataclass
class CommandResult:
    """What the HAL actually sent for each commanded cable (after clamping and rate limiting)."""

    sent: dict[int, float] = field(default_factory=dict)  # cable -> m
    clamped: list[int] = field(default_factory=list)  # cables whose request was changed
    refused: bool = False  # nothing sent: e-stop latched, not active, or a fault


class Actuators(abc.ABC):
    """All actuators of a robot. Subclasses implement the `_`-prefixed transport hooks."""

    def __init__(self, d_min: np.ndarray, d_max: np.ndarray, max_speed: float, stale_after: float,
                 clock: Callable[[], float]) -> None:  # fmt: skip
        self.limiter = CommandLimiter(np.asarray(d_min, float), np.asarray(d_max, float), max_speed)
        self.faults = FaultLatch(clock)
        self.stale_after = stale_after
        self.clock = clock
        self.state = Lifecycle.UNCONFIGURED
        self.calibration = Calibration.identity(self.n_cables)  # applied by the wire backends

    @property
    def n_cables(self) -> int:
        return int(self.limiter.d_min.size)

    # lifecycle -------------------------------------------------------------------------------
    def configure(self) -> None:
        self._require(Lifecycle.UNCONFIGURED, "configure")
        self._open()
        self.state = Lifecycle.INACTIVE

    def activate(self) -> None:
        self._require(Lifecycle.INACTIVE, "activate")
        lengths = self._initial_lengths()
        self.limiter.reset(lengths, self.clock())
        self._enable()
        self.state = Lifecycle.ACTIVE

    def deactivate(self) -> None:
        if self.state is Lifecycle.ACTIVE:
            self.hold()
            self.state = Lifecycle.INACTIVE

    def shutdown(self) -> None:
        """Hold every actuator and close the link; safe to call more than once."""
        if self.state is Lifecycle.FINALIZED:
            return
        if self.state is Lifecycle.ACTIVE:
            self.hold()
        if self.state is not Lifecycle.UNCONFIGURED:
            self._close()
        self.state = Lifecycle.FINALIZED

    def _require(self, state: Lifecycle, action: str) -> None:
        if self.state is not state:
            raise HalError(f"cannot {action}: actuators are {self.state.value}, not {state.value}")

    # commands --------------------------------------------------------------------------------
    def command(self, targets: Mapping[int, float] | Sequence[float] | np.ndarray) -> CommandResult:
        """Set target lengths (m) for all cables (a sequence) or some (a mapping cable -> m).

        Each target is clamped to the cable's [d_min, d_max] and to the rate limit; the values
        actually sent are returned. Nothing is sent while e-stopped, faulted or not active.
        """
        if self.state is not Lifecycle.ACTIVE or self.faults.blocks_motion:
            return CommandResult(refused=True)
        wanted = dict(targets.items()) if isinstance(targets, Mapping) else dict(enumerate(targets))
        for cable, value in wanted.items():
            if not 0 <= int(cable) < self.n_cables:
                raise HalError(f"no cable {cable}: the robot has cables 0..{self.n_cables - 1}")
            if not np.isfinite(value):
                raise HalError(f"target for cable {cable} is not finite ({value})")
        sent, clamped = self.limiter.limit({int(c): float(v) for c, v in wanted.items()}, self.clock())
        self._send_targets(sent)
        return CommandResult(sent=sent, clamped=clamped)

    def hold(self) -> None:
        """Stop every actuator where it is (targets := current lengths)."""
        self._send_hold()

    def estop(self) -> None:
        """Latch the e-stop: every actuator stops now, commands are refused until cleared."""
        self.faults.raise_fault(Fault.ESTOP, "e-stop requested")
        self._send_estop()

    def clear_fault(self, name: str) -> bool:
        """Clear one latched fault (the device side too); True if it was set."""
        cleared = self.faults.clear(name)
        if name == Fault.ESTOP:  # commands stop during an e-stop, so the device watchdog trips with it
            self.faults.clear(Fault.WATCHDOG)
        if cleared:
            self._send_clear(name)
            if not self.faults.blocks_motion:
                self.limiter.reset(np.array([s.length for s in self.read()]), self.clock())
        return cleared

    def read(self) -> list[ActuatorState]:
        """Latest state of every actuator; raises STALE_FEEDBACK when a reading is too old."""
        states = self._read_states()
        stale = [s.cable for s in states if s.age > self.stale_after]
        if stale and self.state is Lifecycle.ACTIVE:
            self.faults.raise_fault(Fault.STALE_FEEDBACK, f"no feedback for cables {stale[:6]} in {self.stale_after} s")
        return states

    def tensions(self) -> np.ndarray:
        """(C,) N: tension estimates of every cable."""
        return np.array([s.tension for s in self.read()])

    def lengths(self) -> np.ndarray:
        """(C,) m: measured lengths of every cable."""
        return np.array([s.length for s in self.read()])

    # transport hooks -------------------------------------------------------------------------
    @abc.abstractmethod
    def _open(self) -> None: ...

    @abc.abstractmethod
    def _close(self) -> None: ...

    @abc.abstractmethod
    def _initial_lengths(self) -> np.ndarray: ...

    @abc.abstractmethod
    def _enable(self) -> None: ...

    @abc.abstractmethod
    def _send_targets(self, targets: dict[int, float]) -> None: ...

    @abc.abstractmethod
    def _send_hold(self) -> None: ...

    @abc.abstractmethod
    def _send_estop(self) -> None: ...

    @abc.abstractmethod
    def _send_clear(self, name: str) -> None: ...

    @abc.abstractmethod
    def _read_states(self) -> list[ActuatorState]: ...


class Imu(abc.ABC):
    """An IMU: timestamped samples since the last call."""

    @abc.abstractmethod
    def samples(self) -> list[ImuSample]:
        """Samples that arrived since the previous call (oldest first)."""

    def close(self) -> None:  # noqa: B027 - optional hook, most IMUs hold nothing to release
        """Release the device (idempotent)."""


def install_signal_handlers(actuators: Actuators) -> None:
    """Make SIGINT and SIGTERM hold and shut the actuators down before the process exits."""

    def handler(signum: int, _frame: object) -> None:
        actuators.shutdown()
        raise KeyboardInterrupt if signum == signal.SIGINT else SystemExit(128 + signum)

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
