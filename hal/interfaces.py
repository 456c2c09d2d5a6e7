"""The hardware abstraction: what the onboard code sees of actuators and the IMU.

Everything above the HAL (stepper, controller) uses only these types, so it runs unchanged on the
robot (CAN or serial backends), on a bench against device emulators, and in pure simulation.
SI units at this boundary: m, m/s, A, N, °C, s, m/s², rad/s.

Lifecycle (as ROS 2 managed nodes): UNCONFIGURED → configure() → INACTIVE → activate() → ACTIVE
→ deactivate() → INACTIVE → shutdown() → FINALIZED. Commands are accepted only when ACTIVE.
`shutdown()` is idempotent and leaves every actuator holding; `install_signal_handlers` makes
Ctrl-C and SIGTERM do the same.

Host behaviour shared by every wired backend (docs/robot-path.md has the same in prose):

* **Activation.** `activate()` sends HOLD setpoints every `SOLICIT_PERIOD` (a board may answer
  only SETPOINTs; HOLD moves nothing) until every board has sent feedback and a heartbeat, for
  at most `ACTIVATION_WAIT` s; a board of another protocol version refuses activation, and so
  does one that reports ESTOP latched (an e-stop is cleared deliberately, never on start-up). Latched WATCHDOG,
  COUNTER_GAP and LIMIT_REFUSED (left latched by an earlier host; protocol v2 boards boot clear) are
  sent a CLEAR; activation waits until a heartbeat sent after `CLEAR_GRACE` s shows them gone.
  Then the rate limiter starts from the measured lengths and `_enable()` begins tracking (the
  backends: HOLD, LIMITS for every slot, the first tracking SETPOINT at the measured lengths).
* **Device faults.** Error bits a board reports in a heartbeat (WATCHDOG, ESTOP, OVERCURRENT, …)
  raise the host fault of that name whenever a heartbeat carries them — except for `CLEAR_GRACE`
  s after the host sent a CLEAR for that bit (heartbeats already in flight). Link faults:
  LINK_LOST (port gone, EIO, a bus that cannot be read), WRITE_BLOCKED (a board that stops
  reading: its port takes no more), BUS_OFF, STALE_FEEDBACK (feedback older than `stale_after`), HEARTBEAT_LOST (no
  heartbeat for `HEARTBEAT_TIMEOUT`). Never a traceback: transport errors become these faults.
* **Recovery** (`recover()`, called by the controller every tick): STALE_FEEDBACK,
  HEARTBEAT_LOST and WRITE_BLOCKED clear once their condition has been absent for
  `RECOVERY_QUIET` s; then, with the link healthy, a WATCHDOG latched for `RECOVERY_QUIET` s (so
  the controller has seen it and aborted its step) is cleared on the host and the board (CLEAR)
  and the rate limiter restarts from the measured lengths. A board that latches again (a lost
  CLEAR, a board that stopped reading) raises it again; the controller ends a run whose FAULT
  keeps coming back. ESTOP, LINK_LOST,
  BUS_OFF, OVERCURRENT and DEVICE_FAULT are never cleared automatically.
"""

from __future__ import annotations

import abc
import enum
import errno
import signal
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from tensegrity_roll.hal.calibration import Calibration
from tensegrity_roll.hal.safety import CommandError, CommandLimiter, Fault, FaultLatch
from tensegrity_roll.hal.wire.can_protocol import ERRORS
from tensegrity_roll.onboard.core.errors import TensegrityError

ACTIVATION_WAIT = 2.0  # s of wall clock to wait for every board's first feedback and heartbeat
SOLICIT_PERIOD = 0.02  # s between HOLD setpoints while waiting
HEARTBEAT_PERIOD = 0.1  # s, the boards' heartbeat period
HEARTBEAT_TIMEOUT = 3 * HEARTBEAT_PERIOD  # s without a heartbeat: HEARTBEAT_LOST
CLEAR_GRACE = 1.5 * HEARTBEAT_PERIOD  # s after a CLEAR during which a board's old heartbeats are ignored
RECOVERY_QUIET = 0.2  # s a clearable fault's condition must be absent before it is cleared
RECOVERABLE = (Fault.STALE_FEEDBACK, Fault.HEARTBEAT_LOST, Fault.WRITE_BLOCKED)  # cleared when their cause ends
BOOT_LATCHES = (Fault.WATCHDOG, Fault.COUNTER_GAP, Fault.LIMIT_REFUSED)  # cleared on activation
DEVICE_BLOCKING = (Fault.WATCHDOG, Fault.ESTOP, Fault.OVERCURRENT)  # device error bits that raise a host fault


class Lifecycle(enum.Enum):
    UNCONFIGURED = "unconfigured"
    INACTIVE = "inactive"
    ACTIVE = "active"
    FINALIZED = "finalized"


class HalError(TensegrityError):
    """A HAL call made in the wrong lifecycle state, a link that cannot be opened, or a device
    that does not answer. The command line prints it as one line."""


class PortAbsentError(HalError):
    """A port or bus whose device is not there at all (ENOENT: no such path; ENODEV: no such
    interface), so nothing is running behind it — unlike one that exists and refuses (permission,
    busy, not a serial device). Only this case says to start the devices (`onboard.app.wiring`)."""


def open_error(message: str, error: BaseException) -> HalError:
    """The error for a port or bus that failed to open with `error`: PortAbsentError when its
    errno says no device is there (ENOENT, ENODEV), else HalError; `message` names it."""
    absent = getattr(error, "errno", None) in (errno.ENOENT, errno.ENODEV)
    return (PortAbsentError if absent else HalError)(message)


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
    """All actuators of a robot. Subclasses implement the `_`-prefixed transport hooks.

    A wired backend reports what it hears through `_heard_feedback(board, now)` and
    `_heard_heartbeat(board, errors, now)`, and its transport errors through `_link_lost(detail)`
    and `_write_blocked(detail)`; the checks, activation and recovery above live here.
    """

    def __init__(self, d_min: np.ndarray, d_max: np.ndarray, max_speed: float, stale_after: float,
                 clock: Callable[[], float]) -> None:  # fmt: skip
        self.limiter = CommandLimiter(np.asarray(d_min, float), np.asarray(d_max, float), max_speed)
        self.faults = FaultLatch(clock)
        self.stale_after = stale_after
        self.clock = clock
        self.state = Lifecycle.UNCONFIGURED
        self.feedback_time: dict[str, float] = {}  # board -> when its last feedback arrived (clock s)
        self.heartbeat_time: dict[str, float] = {}  # board -> when its last heartbeat arrived
        self.device_errors: dict[str, int] = {}  # board -> error bits of its last heartbeat
        self.versions: dict[str, int] = {}  # board -> protocol version of its last heartbeat
        self._grace_until: dict[str, float] = {}  # error name -> until when a board's reports are ignored
        self._healthy_since: dict[str, float | None] = dict.fromkeys(RECOVERABLE)
        self._last_write_blocked = -np.inf
        self._watchdog_raised = -np.inf  # when a board's WATCHDOG was last latched here
        self.calibration = Calibration.identity(self.n_cables)  # applied by the wire backends

    @property
    def n_cables(self) -> int:
        return int(self.limiter.d_min.size)

    protocol_version = 0  # what a wired backend speaks (its codec's PROTOCOL_VERSION)

    @property
    def boards(self) -> list[str]:
        """Names of the boards this backend expects to hear (empty: no device link)."""
        return []

    # lifecycle -------------------------------------------------------------------------------
    def configure(self) -> None:
        self._require(Lifecycle.UNCONFIGURED, "configure")
        self._open()
        self.state = Lifecycle.INACTIVE

    def activate(self, wait: Callable[[float], None] = time.sleep) -> None:
        """Run the activation sequence (module docstring) and start tracking the measured lengths.

        `wait(seconds)` passes time while waiting for the boards: `time.sleep` on the robot, the
        world's advance on a bench on a simulated clock. HalError names a board that does not answer.
        """
        self._require(Lifecycle.INACTIVE, "activate")
        self._await_boards(wait)
        self._clear_boot_latches(wait)
        self.limiter.reset(self._initial_lengths(), self.clock())
        self._enable()
        self.state = Lifecycle.ACTIVE

    def _await_boards(self, wait: Callable[[float], None]) -> None:
        deadline = time.monotonic() + ACTIVATION_WAIT
        while True:
            self._poll()
            silent = [b for b in self.boards if b not in self.feedback_time or b not in self.heartbeat_time]
            if Fault.LINK_LOST in self.faults.active:
                raise HalError(f"link to the boards lost: {self.faults.active[Fault.LINK_LOST]}")
            if not silent:
                break
            if time.monotonic() > deadline:
                heard = "no feedback" if any(b not in self.feedback_time for b in silent) else "no heartbeat"
                raise HalError(f"{heard} from {self._describe(silent)} within {ACTIVATION_WAIT} s")
            self._send_hold()  # a board may answer only SETPOINTs; HOLD moves nothing
            wait(SOLICIT_PERIOD)
        for board in self.boards:
            if self.versions[board] != self.protocol_version:
                raise HalError(f"{self._describe([board])} speaks protocol version {self.versions[board]}; "
                               f"this host speaks {self.protocol_version}")  # fmt: skip

    def _clear_boot_latches(self, wait: Callable[[float], None]) -> None:
        estopped = [b for b, errors in self.device_errors.items() if errors & ERRORS[Fault.ESTOP]]
        if estopped:
            raise HalError(f"{self._describe(estopped)} report(s) ESTOP latched: clear the e-stop deliberately first")
        mask = sum(ERRORS[name] for name in BOOT_LATCHES)
        if not any(errors & mask for errors in self.device_errors.values()):
            return
        deadline = time.monotonic() + ACTIVATION_WAIT
        sent = -np.inf
        while True:
            now = self.clock()
            answered = {b: self.heartbeat_time.get(b, -np.inf) >= sent + CLEAR_GRACE for b in self.boards}
            latched = [b for b in self.boards if answered[b] and self.device_errors.get(b, 0) & mask]
            if all(answered.values()) and not latched:
                break
            if latched or sent == -np.inf:  # (again: a CLEAR can be lost on a lossy link)
                sent = now
                for name in BOOT_LATCHES:
                    self._grace_until[name] = sent + CLEAR_GRACE
                self._send_clear_mask(mask)
            if time.monotonic() > deadline:
                late = latched or [b for b, ok in answered.items() if not ok]
                raise HalError(f"{self._describe(late)} kept WATCHDOG latched after CLEAR within {ACTIVATION_WAIT} s")
            self._send_hold()
            wait(SOLICIT_PERIOD)
            self._poll()
        for name in BOOT_LATCHES:
            self.faults.clear(name)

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
        actually sent are returned. Nothing is sent while e-stopped, faulted or not active, nor
        on feedback older than `stale_after` (checked here, at the moment of sending).
        """
        if self.state is Lifecycle.ACTIVE:
            self._poll()
            self._check_feedback_age(self.clock())
        if self.state is not Lifecycle.ACTIVE or self.faults.blocks_motion:
            return CommandResult(refused=True)
        wanted = dict(targets.items()) if isinstance(targets, Mapping) else dict(enumerate(targets))
        try:
            sent, clamped = self.limiter.limit(wanted, self.clock())
        except CommandError as error:
            raise HalError(str(error)) from None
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
            mask = ERRORS.get(name, 0) | (ERRORS[Fault.WATCHDOG] if name == Fault.ESTOP else 0)
            if mask:
                for bit_name, bit in ERRORS.items():
                    if mask & bit:
                        self._grace_until[bit_name] = self.clock() + CLEAR_GRACE
                self._send_clear_mask(mask)
            if not self.faults.blocks_motion:
                self.limiter.reset(np.array([s.length for s in self.read()]), self.clock())
        return cleared

    def recover(self) -> list[str]:
        """Clear the faults whose cause has ended (the policy in the module docstring); returns
        the names cleared. Called by the controller every tick."""
        now = self.clock()
        cleared = []
        for name in RECOVERABLE:
            since = self._healthy_since[name]
            if name in self.faults.active and since is not None and now - since >= RECOVERY_QUIET:
                self.faults.clear(name)
                cleared.append(name)
        link_faults = {*RECOVERABLE, Fault.LINK_LOST, Fault.BUS_OFF}
        latched_for = now - self._watchdog_raised
        if (Fault.WATCHDOG in self.faults.active and latched_for >= RECOVERY_QUIET
                and not link_faults & set(self.faults.active)):  # fmt: skip
            self.clear_fault(Fault.WATCHDOG)
            cleared.append(Fault.WATCHDOG)
        elif cleared and not self.faults.blocks_motion:
            self.limiter.reset(np.array([s.length for s in self.read()]), self.clock())
        return cleared

    def read(self) -> list[ActuatorState]:
        """Latest state of every actuator; raises STALE_FEEDBACK when a reading is too old."""
        states = self._read_states()
        now = self.clock()
        if self.state is Lifecycle.ACTIVE:
            self._check_feedback_age(now, states)
            self._check_heartbeats(now)
            self._track_health(Fault.WRITE_BLOCKED, now - self._last_write_blocked > RECOVERY_QUIET, now)
        return states

    def tensions(self) -> np.ndarray:
        """(C,) N: tension estimates of every cable."""
        return np.array([s.tension for s in self.read()])

    def lengths(self) -> np.ndarray:
        """(C,) m: measured lengths of every cable."""
        return np.array([s.length for s in self.read()])

    # what the backends report ----------------------------------------------------------------
    def _heard_feedback(self, board: str, now: float) -> None:
        self.feedback_time[board] = now

    def _heard_heartbeat(self, board: str, errors: int, version: int, now: float) -> None:
        self.heartbeat_time[board] = now
        self.device_errors[board] = errors
        self.versions[board] = version
        for name in DEVICE_BLOCKING:
            reported = errors & ERRORS[name] and now >= self._grace_until.get(name, -np.inf)
            if reported and self.faults.raise_fault(name, f"reported by {self._describe([board])}"):
                self._watchdog_raised = now if name == Fault.WATCHDOG else self._watchdog_raised

    def _link_lost(self, detail: str) -> None:
        self.faults.raise_fault(Fault.LINK_LOST, detail)

    def _write_blocked(self, detail: str) -> None:
        self._last_write_blocked = self.clock()
        self.faults.raise_fault(Fault.WRITE_BLOCKED, detail)

    # checks ----------------------------------------------------------------------------------
    def _check_feedback_age(self, now: float, states: list[ActuatorState] | None = None) -> None:
        if states is None:
            ages = {b: now - t for b, t in self.feedback_time.items()}
            stale = [b for b, age in ages.items() if age > self.stale_after]
            detail = f"no feedback from {self._describe(stale)} in {self.stale_after} s"
        else:
            stale = [s.cable for s in states if s.age > self.stale_after]
            detail = f"no feedback for cables {stale[:6]} in {self.stale_after} s"
        if stale:
            self.faults.raise_fault(Fault.STALE_FEEDBACK, detail)
        self._track_health(Fault.STALE_FEEDBACK, not stale, now)

    def _check_heartbeats(self, now: float) -> None:
        silent = [b for b, t in self.heartbeat_time.items() if now - t > HEARTBEAT_TIMEOUT]
        if silent:
            oldest = max(now - self.heartbeat_time[b] for b in silent)
            self.faults.raise_fault(Fault.HEARTBEAT_LOST, f"{self._describe(silent)} silent for {oldest:.2f} s")
        self._track_health(Fault.HEARTBEAT_LOST, not silent, now)

    def _track_health(self, name: str, healthy: bool, now: float) -> None:
        if not healthy:
            self._healthy_since[name] = None
        elif self._healthy_since[name] is None:
            self._healthy_since[name] = now

    def _describe(self, boards: list[str]) -> str:
        return ", ".join(boards)

    # transport hooks -------------------------------------------------------------------------
    def _poll(self) -> None:  # noqa: B027 - a backend with nothing to drain need not override it
        """Handle whatever the boards sent (non-blocking)."""

    def _send_clear_mask(self, mask: int) -> None:  # noqa: B027 - no device to clear by default
        """Send CLEAR with these error bits to every board."""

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
    def _read_states(self) -> list[ActuatorState]: ...


class Imu(abc.ABC):
    """An IMU: timestamped samples since the last call. `fault` names a lost link (None: fine)."""

    fault: str | None = None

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
