"""One actuator board's protocol state machine, as docs/hal-protocol.md ("The board") defines it.

Transport-free: the CAN and serial emulators decode frames and call `setpoint`, `limits`,
`estop`, `clear`, `malformed` and `tick`; they read `state`, `errors`, `refused_count` and
`limited` into FEEDBACK and HEARTBEAT. The plant is a simulated world (`hal.world.plant.Plant`); the board drives the
cables listed in `cables` (slot i → cable `cables[i]`).

States: IDLE at boot (actuators hold where they are, no limits, watchdog disarmed), TRACKING
(following SETPOINTs, watchdog armed), HOLDING (after a HOLD, a watchdog trip or a cleared
e-stop), ESTOP. Every error bit latches until a CLEAR names it; WATCHDOG, ESTOP and OVERCURRENT
hold the actuators and make the board ignore SETPOINTs while set.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from tensegrity_roll.hal.wire import can_protocol as cp
from tensegrity_roll.hal.world.plant import Plant

_TOLERANCE = 1e-9  # m: a target on the limit's 10 µm grid point is inside


@dataclass
class BoardLogic:
    """The state machine of one board driving `cables` of `robot`; times in s, lengths in m."""

    robot: Plant
    cables: list[int]
    watchdog_timeout: float = cp.WATCHDOG_TIMEOUT  # s
    version: int = cp.PROTOCOL_VERSION
    state: int = cp.STATE_IDLE
    errors: int = 0
    limits: list[tuple[float, float] | None] = field(default_factory=list)
    refused: list[tuple[float, int, float]] = field(default_factory=list)  # (time, cable, m) refused targets
    refused_count: int = 0  # refused slot targets since boot (the heartbeat sends it modulo 256)
    accepted: int = 0  # slot targets applied
    malformed_count: int = 0
    last_setpoint: float = 0.0
    last_counter: int | None = None

    def __post_init__(self) -> None:
        self.limits = [None] * len(self.cables)
        self._freeze()  # boot: hold where the actuators are

    @property
    def limited(self) -> int:
        """Slots whose limits the host has set."""
        return sum(limit is not None for limit in self.limits)

    def setpoint(self, now: float, counter: int | None, mode: int, targets: list[float | None]) -> None:
        """A well-formed SETPOINT (CAN) or SETPOINTS (serial): `targets[i]` m for slot i, None = keep.
        `counter`: the SETPOINT counter (CAN); None where the link counts every message (serial)."""
        if counter is not None:
            self.count(counter)
        if mode not in (cp.MODE_HOLD, cp.MODE_TRACK):
            self.malformed()
            return
        if self.errors & cp.BLOCKING_ERRORS:
            return  # holding until CLEAR: ignored, neither applied nor refused
        self.last_setpoint = now
        if mode == cp.MODE_HOLD:
            if self.state != cp.STATE_HOLDING:
                self._freeze()
                self.state = cp.STATE_HOLDING
            return
        wanted = {slot: v for slot, v in enumerate(targets) if v is not None and slot < len(self.cables)}
        outside = [slot for slot, v in wanted.items() if not self._within(slot, v)]
        if outside:  # the whole frame is refused: a partial shape change is no safer than none
            self.refused += [(now, self.cables[slot], wanted[slot]) for slot in outside]
            self.refused_count += len(outside)
            self.errors |= cp.ERRORS["LIMIT_REFUSED"]
            return
        self.robot.set_targets({self.cables[slot]: v for slot, v in wanted.items()})
        self.accepted += len(wanted)
        self.state = cp.STATE_TRACKING

    def set_limits(self, slot: int, d_min: float, d_max: float, version: int) -> None:
        """A LIMITS frame for one slot (m), in protocol `version`."""
        if version != self.version:
            self.errors |= cp.ERRORS["VERSION"]
            return
        if not 0 <= slot < len(self.cables):
            self.malformed()
            return
        cable = self.cables[slot]
        structure = self.robot.structure
        low, high = max(d_min, float(structure.d_min[cable])), min(d_max, float(structure.d_max[cable]))
        if self.state == cp.STATE_TRACKING or low > high + _TOLERANCE:
            self.errors |= cp.ERRORS["LIMIT_REFUSED"]  # not while moving; nothing inside the travel
            return
        self.limits[slot] = (low, high)

    def estop(self) -> None:
        self.errors |= cp.ERRORS["ESTOP"]
        self._freeze()
        self.state = cp.STATE_ESTOP

    def clear(self, mask: int) -> None:
        """CLEAR: drop the named bits; a cleared e-stop leaves the board HOLDING."""
        self.errors &= ~mask
        if self.state == cp.STATE_ESTOP and not self.errors & cp.ERRORS["ESTOP"]:
            self.state = cp.STATE_HOLDING

    def malformed(self) -> None:
        """A frame addressed to this board that does not decode: ignored, flagged."""
        self.malformed_count += 1
        self.errors |= cp.ERRORS["MALFORMED"]

    def tick(self, now: float) -> None:
        """The watchdog: TRACKING with no SETPOINT for `watchdog_timeout` s → HOLDING + WATCHDOG."""
        if self.state == cp.STATE_TRACKING and now - self.last_setpoint > self.watchdog_timeout:
            self.errors |= cp.ERRORS["WATCHDOG"]
            self._freeze()
            self.state = cp.STATE_HOLDING

    def _within(self, slot: int, value: float) -> bool:
        limit = self.limits[slot]
        return limit is not None and limit[0] - _TOLERANCE <= value <= limit[1] + _TOLERANCE

    def count(self, counter: int) -> None:
        """A rolling counter received: a jump (not last + 1 mod 256) while TRACKING latches
        COUNTER_GAP (elsewhere nothing moves, and a new host starts its counters afresh)."""
        gap = self.last_counter is not None and counter != (self.last_counter + 1) & 0xFF
        if gap and self.state == cp.STATE_TRACKING:
            self.errors |= cp.ERRORS["COUNTER_GAP"]
        self.last_counter = counter

    def _freeze(self) -> None:
        lengths = self.robot.lengths
        self.robot.set_targets({cable: float(lengths[cable]) for cable in self.cables})
